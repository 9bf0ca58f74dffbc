"""Expected improvement (eqs. 39-40), the acquisition function of the BO (section III-B)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import erfcx, ndtr

from gaitsym.errors import InputError

_SQRT_HALF_PI = math.sqrt(0.5 * math.pi)
INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)
"""1 / sqrt(2 pi): the standard normal density at 0."""


def ei_tau(z: np.ndarray) -> np.ndarray:
    """z Phi(z) + phi(z) >= 0, without cancellation for negative z (Mills ratio via erfcx)."""
    out = np.empty_like(z)
    pos = z >= 0.0
    zp = z[pos]
    out[pos] = zp * ndtr(zp) + INV_SQRT_2PI * np.exp(-0.5 * zp * zp)
    zn = -z[~pos]  # > 0; Phi(-t)/phi(t) = sqrt(pi/2) erfcx(t/sqrt 2)
    pdf = INV_SQRT_2PI * np.exp(-0.5 * zn * zn)
    out[~pos] = pdf * (1.0 - zn * _SQRT_HALF_PI * erfcx(zn / math.sqrt(2.0)))
    clipped: np.ndarray = np.maximum(out, 0.0)
    return clipped


def expected_improvement(
    mean: ArrayLike, std: ArrayLike, y_best: float, zeta: float = 0.0
) -> np.ndarray | float:
    """EI (eqs. 39-40): (mean - y_best - zeta) Phi(z) + std phi(z), z = (mean - y_best - zeta)/std.

    Maximisation convention (O_AAN is maximised). EI = 0 where ``std`` = 0 (the paper's rule);
    never negative, never a division warning. ``mean`` and ``std`` (>= 0, broadcast against
    each other) are the posterior mean and the posterior std of the latent objective;
    ``y_best`` is y+, the best observed objective (eq. 39), and ``zeta`` the
    exploration-exploitation trade-off (>= 0), both finite. Returns a float for scalar inputs.
    """
    m = np.asarray(mean, dtype=float)
    s = np.asarray(std, dtype=float)
    if np.any(s < 0.0):
        raise InputError("expected_improvement: std must be >= 0")
    if not math.isfinite(float(y_best)) or not math.isfinite(float(zeta)) or float(zeta) < 0.0:
        raise InputError(
            f"expected_improvement: y_best = {y_best!r} must be finite and zeta = {zeta!r} finite and >= 0"
        )
    m, s = np.broadcast_arrays(m, s)
    out = np.zeros(m.shape)
    ok = s > 0.0
    if np.any(ok):
        sk = s[ok]
        z = (m[ok] - float(y_best) - float(zeta)) / sk
        out[ok] = sk * ei_tau(z)
    if out.ndim == 0:
        return float(out)
    return out
