"""Rank-based post-hoc building blocks: the Kruskal-Wallis rank variance, Tukey-Kramer on mean
ranks (MATLAB's ``multcompare`` after ``kruskalwallis``) and Nemenyi after Friedman.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from gaitsym.errors import InputError


def _tie_sum(x: np.ndarray) -> float:
    """sum over tie groups of (t^3 - t)."""
    _, counts = np.unique(np.asarray(x, dtype=float), return_counts=True)
    counts = counts.astype(float)
    return float(np.sum(counts**3 - counts))


def kruskal_rank_variance(x: ArrayLike) -> float:
    """Tie-corrected variance of the pooled ranks of ``x`` (the Kruskal-Wallis sigma^2).

    sigma^2 = N (N + 1) / 12 - sum(t^3 - t) / (12 (N - 1)), where t runs over the sizes of the
    tie groups; this is MATLAB's ``kruskalwallis``/``multcompare`` value and equals the
    sample variance (ddof = 1) of the mid-ranks.
    """
    arr = np.asarray(x, dtype=float).ravel()
    n = arr.size
    if n < 2:
        raise InputError(f"rank variance needs at least 2 observations, found {n}")
    return n * (n + 1) / 12.0 - _tie_sum(arr) / (12.0 * (n - 1))


def _range_pairs(
    names: Sequence[str], mean_ranks: np.ndarray, var_of_mean: np.ndarray
) -> pd.DataFrame:
    """Tukey-Kramer pairs of mean ranks: q = |diff| / sqrt((v_a + v_b) / 2), df = Inf."""
    from scipy.stats import studentized_range

    k = len(names)
    rows = []
    for i in range(k):
        for j in range(i + 1, k):
            diff = float(mean_ranks[i] - mean_ranks[j])
            se = math.sqrt(float(var_of_mean[i] + var_of_mean[j]))
            if se > 0:
                q = abs(diff) / se * math.sqrt(2.0)
                p = float(studentized_range.sf(q, k, np.inf))
                p = min(max(p, 0.0), 1.0)
            else:  # every value tied: no evidence of any difference
                q, p = 0.0, 1.0
            rows.append(
                {
                    "a": names[i],
                    "b": names[j],
                    "mean_rank_a": float(mean_ranks[i]),
                    "mean_rank_b": float(mean_ranks[j]),
                    "diff": diff,
                    "se": se,
                    "q": q,
                    "p": p,
                }
            )
    return pd.DataFrame(rows)


def tukey_kramer_ranks(groups: Mapping[str, Sequence[float]]) -> pd.DataFrame:
    """MATLAB's ``multcompare(stats)`` after ``kruskalwallis``: Tukey-Kramer on mean ranks.

    ``groups``: group name -> its observations (at least two non-empty groups).

    All observations are ranked together (mid-ranks for ties); group i has mean rank R_i and
    size n_i. For each pair, se = sqrt(sigma^2 (1/n_a + 1/n_b)) with the tie-corrected
    sigma^2 of :func:`kruskal_rank_variance`, q = sqrt(2) ``|R_a - R_b|`` / se, and
    p = P(Q_{k, Inf} > q) from the studentized range with k groups and df = Inf.

    Returns one row per pair (in the mapping's order): a, b, mean_rank_a, mean_rank_b,
    diff (= mean_rank_a - mean_rank_b), se, q, p.
    """
    from scipy.stats import rankdata

    names = list(groups)
    arrays = [np.asarray(groups[g], dtype=float).ravel() for g in names]
    if len(names) < 2 or any(a.size == 0 for a in arrays):
        raise InputError("tukey_kramer_ranks needs at least 2 non-empty groups")
    pooled = np.concatenate(arrays)
    ranks = rankdata(pooled)
    sizes = np.array([a.size for a in arrays], dtype=float)
    bounds = np.cumsum(np.concatenate([[0], sizes.astype(int)]))
    mean_ranks = np.array([ranks[bounds[i] : bounds[i + 1]].mean() for i in range(len(names))])
    sigma2 = kruskal_rank_variance(pooled)
    return _range_pairs(names, mean_ranks, sigma2 / sizes)


def nemenyi_friedman(wide: pd.DataFrame) -> pd.DataFrame:
    """Nemenyi test on Friedman mean ranks (MATLAB's ``multcompare`` after ``friedman``).

    ``wide`` has one row per subject (complete cases) and one column per condition. Values
    are ranked within each subject (mid-ranks for ties); R_j is the mean rank of condition j
    over the n subjects. Under H0 the within-subject rank variance is
    sigma^2 = k (k + 1) / 12 * C with the Friedman tie factor
    C = 1 - sum(t^3 - t) / (n (k^3 - k)); each mean rank has variance sigma^2 / n and pairs
    are compared with the studentized range at df = Inf (the Nemenyi critical difference).

    Returns the same columns as :func:`tukey_kramer_ranks`.
    """
    from scipy.stats import rankdata

    x = wide.to_numpy(dtype=float)
    n, k = x.shape
    if n < 2 or k < 2:
        raise InputError(f"nemenyi_friedman needs >= 2 subjects and >= 2 conditions, found {n}x{k}")
    ranks = rankdata(x, axis=1)
    ties = sum(_tie_sum(row) for row in x)
    factor = 1.0 - ties / (n * (k**3 - k))
    sigma2 = k * (k + 1) / 12.0 * factor
    var_of_mean = np.full(k, sigma2 / n)
    return _range_pairs([str(c) for c in wide.columns], ranks.mean(axis=0), var_of_mean)
