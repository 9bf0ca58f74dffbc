"""Figures. matplotlib is imported inside each function (never at module import).

Figures are built on a bare :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot,
no global state), and saved without time stamps so the same inputs give the same bytes.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from gaitsym.stats import (
    CONDITION_LABELS,
    CONDITIONS,
    DEFAULT_POSTHOC,
    write_bytes_atomic,
)

# One colour per condition (Okabe-Ito, readable in grey scale and by colour-blind readers).
CONDITION_COLOURS: dict[str, str] = {
    "NORMAL": "#999999",
    "IMPAIRED": "#D55E00",
    "ASSISTED_PREDEFINED": "#56B4E9",
    "ASSISTED_OPTIMAL": "#0072B2",
}

# The five panels of the paper's results figure: title, y label, metrics (one bar group each)
# and the group labels on the x axis.
_PANELS: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("(a) SAP", "SAP (deg)", ("SAP_fle", "SAP_ex"), ("flexion", "extension")),
    ("(b) TAP", "TAP (%)", ("TAP_fle", "TAP_ex"), ("flexion", "extension")),
    ("(c) SI$_{ROM}$", "SI$_{ROM}$ (%)", ("SI_ROM",), ("",)),
    ("(d) SI$_{TOA}$", "SI$_{TOA}$ (1 = symmetric)", ("SI_TOA",), ("",)),
    ("(e) HPI", "HPI (NORMAL = 1)", ("HPI",), ("",)),
)


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*"


def table1_bar_figure(
    summary: pd.DataFrame,
    posthoc: pd.DataFrame,
    values: pd.DataFrame | None = None,
    *,
    method: str = DEFAULT_POSTHOC,
    alpha: float = 0.05,
    path_stem: str | os.PathLike[str] | None = None,
):
    """The paper's five-panel results figure (SAP, TAP, SI_ROM, SI_TOA, HPI).

    Bars are mean ± SEM per condition (``summary`` from :func:`gaitsym.stats.describe`,
    columns metric, condition, mean, sem); dots are the per-subject values (``values``,
    long format, optional); brackets with asterisks (* p < 0.05, ** p < 0.01,
    *** p < 0.001) mark the pairs of ``posthoc`` (columns metric, method, a, b, p and
    optionally ``significant``) for ``method`` that are significant. When ``posthoc`` has a
    ``significant`` column (as :class:`gaitsym.stats.StatsReport` does, which also requires
    the omnibus test to be significant) it is used, otherwise p < ``alpha``.

    Returns the :class:`matplotlib.figure.Figure`; with ``path_stem`` it is also saved as
    ``<path_stem>.png`` and ``<path_stem>.pdf`` (:func:`save_figure`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(16.0, 4.6), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(_PANELS), gridspec_kw={"width_ratios": [2, 2, 1.15, 1.15, 1.15]})
    stats_by = summary.set_index(["metric", "condition"])
    post = posthoc[posthoc["method"] == method] if len(posthoc) else posthoc
    n_cond = len(CONDITIONS)
    bar_w = 0.8 / n_cond

    for ax, (title, ylabel, metrics, group_labels) in zip(axes, _PANELS):
        ax.set_title(title, fontsize=11, loc="left")
        ax.set_ylabel(ylabel)
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.spines["top"].set_visible(False)
        ax.spines["right"].set_visible(False)
        present = [m for m in metrics if (summary["metric"] == m).any()]
        if not present:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            continue
        tops: dict[str, float] = {}
        lows: list[float] = [0.0]
        for gi, metric in enumerate(metrics):
            if metric not in present:
                continue
            top = 0.0
            for ci, cond in enumerate(CONDITIONS):
                x = gi + (ci - (n_cond - 1) / 2) * bar_w
                rec = stats_by.loc[(metric, cond)]
                mean, sem = float(rec["mean"]), float(rec["sem"])
                ax.bar(
                    x, mean, width=bar_w * 0.92, color=CONDITION_COLOURS[cond],
                    edgecolor="black", linewidth=0.6, zorder=2,
                )
                ax.errorbar(
                    x, mean, yerr=sem, color="black", capsize=3, linewidth=1.0, zorder=3
                )
                top = max(top, mean + sem)
                lows.append(mean - sem)
                if values is not None:
                    pts = values[(values["metric"] == metric) & (values["condition"] == cond)]
                    pts = pts.sort_values("subject")["value"].to_numpy(dtype=float)
                    if pts.size:
                        offs = np.linspace(-0.28, 0.28, pts.size) * bar_w if pts.size > 1 else [0.0]
                        ax.scatter(
                            x + np.asarray(offs), pts, s=12, facecolor="white",
                            edgecolor="black", linewidth=0.7, zorder=4,
                        )
                        top = max(top, float(pts.max()))
                        lows.append(float(pts.min()))
            tops[metric] = top
        lo, hi = min(lows), max(tops.values())
        span = max(hi - lo, 1e-12)
        step = 0.09 * span
        max_level = 0
        for gi, metric in enumerate(metrics):
            if metric not in present:
                continue
            sel = post[post["metric"] == metric]
            if "significant" in sel.columns:
                sel = sel[sel["significant"].astype(bool)]
            else:
                sel = sel[sel["p"] < alpha]
            pairs = []
            for r in sel.itertuples():
                ia, ib = CONDITIONS.index(r.a), CONDITIONS.index(r.b)
                pairs.append((min(ia, ib), max(ia, ib), float(r.p)))
            pairs.sort(key=lambda t: (t[1] - t[0], t[0]))
            levels: list[list[tuple[int, int]]] = []
            for ia, ib, p in pairs:
                level = 0
                while level < len(levels) and any(
                    not (ib < a0 or ia > b0) for a0, b0 in levels[level]
                ):
                    level += 1
                if level == len(levels):
                    levels.append([])
                levels[level].append((ia, ib))
                y = tops[metric] + step * (0.6 + level * 1.25)
                xa = gi + (ia - (n_cond - 1) / 2) * bar_w
                xb = gi + (ib - (n_cond - 1) / 2) * bar_w
                ax.plot(
                    [xa, xa, xb, xb], [y - 0.25 * step, y, y, y - 0.25 * step],
                    color="black", linewidth=0.9, zorder=5,
                )
                ax.text((xa + xb) / 2, y, _stars(p), ha="center", va="bottom", fontsize=10)
                max_level = max(max_level, level + 1)
        upper = hi + step * (0.6 + max_level * 1.25 + 0.3) if max_level else hi + 0.08 * span
        ax.set_ylim(min(lo - 0.08 * span, 0.0) if lo < 0 else 0.0, upper)
        ax.set_xlim(-0.5, len(metrics) - 0.5)
        ax.set_xticks(range(len(metrics)))
        ax.set_xticklabels(group_labels)
        if all(label == "" for label in group_labels):
            ax.tick_params(axis="x", length=0)

    handles = [
        Patch(facecolor=CONDITION_COLOURS[c], edgecolor="black", label=CONDITION_LABELS[c])
        for c in CONDITIONS
    ]
    legend_text = "bars: mean ± SEM; dots: subjects" if values is not None else "bars: mean ± SEM"
    fig.legend(
        handles=handles, loc="upper center", ncol=len(handles), frameon=False,
        bbox_to_anchor=(0.5, 1.0), title=(
            f"{legend_text}; brackets: {method} post-hoc, * p < {alpha:g}, ** p < 0.01, "
            "*** p < 0.001"
        ),
        title_fontsize=9,
    )
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.09, top=0.8, wspace=0.38)
    if path_stem is not None:
        save_figure(fig, path_stem)
    return fig


def figure_bytes(fig, fmt: str) -> bytes:
    """Render ``fig`` as ``png`` or ``pdf`` bytes without time stamps (deterministic)."""
    if fmt not in ("png", "pdf"):
        raise ValueError(f"figure format must be png or pdf, found {fmt!r}")
    buf = io.BytesIO()
    metadata = {"Software": None} if fmt == "png" else {"CreationDate": None, "Producer": None}
    fig.savefig(buf, format=fmt, dpi=150, metadata=metadata)
    return buf.getvalue()


def save_figure(
    fig, path_stem: str | os.PathLike[str], formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Save ``fig`` as ``<path_stem>.<fmt>`` for each format, each file written atomically."""
    stem = Path(path_stem)
    return [
        write_bytes_atomic(stem.with_name(f"{stem.name}.{fmt}"), figure_bytes(fig, fmt))
        for fmt in formats
    ]

