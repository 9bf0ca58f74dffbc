"""The assist-as-needed objective O_AAN (paper eqs. 27-29 and 42).

The objective scores one evaluation window (the last cycles of an episode, see
:mod:`gaitsym.control.hil`) from three numbers: the spatial symmetry error at peak hip flexion
``e_theta_fle_deg`` (deg), the temporal symmetry error at peak hip flexion ``e_varphi_fle``
(a phase fraction: 1.5 % of the gait cycle is 0.015) and the assistance magnitude
``f_mag_nm`` (N m)::

    O_AAN = -sum(gamma * [upsilon(e_theta, e_t_theta), upsilon(e_varphi, e_t_varphi), F_mag])

Eqs. 27-28 write ``-gamma (.) E^T`` with the Hadamard product; a Hadamard product is a vector,
but eq. 30 maximises O_AAN as a scalar, so the weighted terms are summed (a dot product).
Higher is better; 0 is the supremum (no asymmetry beyond tolerance and no assistance).

The activation (eq. 29)::

    upsilon(e, e_t) = |e| * [logistic(20 e / e_t - 10) + logistic(-20 e / e_t - 10)]

is below 2 % of ``|e|`` for ``|e|`` <= 0.3 e_t, equals ``|e|/2`` (i.e. e_t/4) at ``|e|`` = e_t/2 (the logistic
midpoint) and is ``|e|`` to within a relative 5e-5 for ``|e|`` >= e_t. It is evaluated with :func:`scipy.special.expit`, which never
overflows, so arbitrarily large errors give ``|e|`` without warnings.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from gaitsym.control._validate import check_range
from gaitsym.errors import ConfigError, InputError

__all__ = [
    "ObjectiveConfig",
    "ObjectiveTerms",
    "activation",
    "aan_objective",
    "finite_input",
    "objective_terms",
]


@dataclass(frozen=True)
class ObjectiveConfig:
    """Tolerances (eq. 42) and weights gamma (eqs. 27-28) of the AAN objective.

    ``e_t_theta_deg`` = 2.5 deg and ``e_t_varphi`` = 0.015 (1.5 % of the cycle) are the
    paper's tolerated errors (eq. 42). ``gamma`` = (1/deg, 1/phase fraction, 1/(N m)):
    the default (0.4, 1/0.015, 0.1) makes each symmetry term 1 when its error equals its
    tolerance (upsilon(e_t) ~= e_t, so gamma_i = 1/e_t_i) and the assistance term 1 at
    10 N m, about half the exoskeleton's 19.8 N m limit: one tolerance of asymmetry costs as
    much as 10 N m of assistance (the paper does not give gamma).
    """

    e_t_theta_deg: float = 2.5
    e_t_varphi: float = 0.015
    gamma: tuple[float, float, float] = (0.4, 1.0 / 0.015, 0.1)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_range(owner, "e_t_theta_deg", self.e_t_theta_deg, 0.0, 90.0, low_open=True)
        check_range(owner, "e_t_varphi", self.e_t_varphi, 0.0, 0.5, low_open=True)
        gamma = self.gamma
        if not isinstance(gamma, (tuple, list)) or len(gamma) != 3:
            raise ConfigError(
                f"{owner}.gamma = {gamma!r} must be a tuple of 3 non-negative weights "
                "(1/deg, 1/phase fraction, 1/(N m))"
            )
        for i, g in enumerate(gamma):
            check_range(owner, f"gamma[{i}]", g, 0.0, math.inf)
        if not any(float(g) > 0.0 for g in gamma):
            raise ConfigError(
                f"{owner}.gamma = {gamma!r} has no positive weight; at least one must be > 0"
            )
        object.__setattr__(self, "gamma", tuple(float(g) for g in gamma))

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class ObjectiveTerms:
    """The three weighted cost terms of one evaluation (each >= 0) and the objective."""

    spatial: float
    temporal: float
    assistance: float

    @property
    def objective(self) -> float:
        """O_AAN = -(spatial + temporal + assistance)."""
        return -(self.spatial + self.temporal + self.assistance)

    def to_dict(self) -> dict[str, float]:
        return {
            "spatial": self.spatial,
            "temporal": self.temporal,
            "assistance": self.assistance,
            "objective": self.objective,
        }


def activation(e: ArrayLike, e_t: float) -> np.ndarray | float:
    """Eq. 29, the activation upsilon(e, e_t) for a symmetry error ``e`` (vectorised).

    ``e`` and ``e_t`` share a unit (deg, or phase fraction). NaN propagates (NaN in, NaN out);
    +-inf gives inf. Returns a float for a scalar ``e``, else an array of ``e``'s shape.
    """
    e_t_f = float(e_t)
    if not math.isfinite(e_t_f) or e_t_f <= 0.0:
        raise InputError(f"activation: tolerated error e_t = {e_t!r} must be a finite number > 0")
    from scipy.special import expit  # lazy: scipy.special costs ~0.2 s to import

    arr = np.asarray(e, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        s = arr * (20.0 / e_t_f)
        weight = expit(s - 10.0) + expit(-s - 10.0)
        out: np.ndarray = np.abs(arr) * weight
    if np.ndim(out) == 0:
        return float(out)
    return out


def finite_input(where: str, name: str, value: object, *, nonnegative: bool = False) -> float:
    """``value`` as a float; InputError naming ``where`` and ``name`` if not finite (or negative)."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{where}: {name} = {value!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(
            f"{where}: {name} = {value!r} is not finite; pass only cycles with valid errors"
        )
    if nonnegative and v < 0.0:
        raise InputError(
            f"{where}: {name} = {value!r} is negative; the assistance magnitude F_mag is >= 0 (eq. 20)"
        )
    return v


def objective_terms(
    e_theta_fle_deg: float,
    e_varphi_fle: float,
    f_mag_nm: float,
    config: ObjectiveConfig = ObjectiveConfig(),
) -> ObjectiveTerms:
    """The weighted terms gamma_i * E_i of eqs. 27-28 (E = [upsilon_theta, upsilon_varphi, F_mag]).

    Raises InputError for a non-finite input or a negative ``f_mag_nm`` (the ILC magnitude
    is never negative, eq. 20: a negative value means the caller wired the wrong signal).
    """
    e_th = finite_input("aan_objective", "e_theta_fle_deg", e_theta_fle_deg)
    e_ph = finite_input("aan_objective", "e_varphi_fle", e_varphi_fle)
    f = finite_input("aan_objective", "f_mag_nm", f_mag_nm, nonnegative=True)
    g = config.gamma
    return ObjectiveTerms(
        spatial=g[0] * float(activation(e_th, config.e_t_theta_deg)),
        temporal=g[1] * float(activation(e_ph, config.e_t_varphi)),
        assistance=g[2] * f,
    )


def aan_objective(
    e_theta_fle_deg: float,
    e_varphi_fle: float,
    f_mag_nm: float,
    config: ObjectiveConfig = ObjectiveConfig(),
) -> float:
    """O_AAN (eqs. 27-28): minus the gamma-weighted sum of the activated errors and F_mag.

    ``e_theta_fle_deg``: the spatial symmetry error at peak hip flexion (deg);
    ``e_varphi_fle``: the temporal one, a phase fraction (1.5 % = 0.015); ``f_mag_nm``: the
    assistance magnitude F_mag (N m, >= 0); ``config``: the tolerances and weights
    (:class:`ObjectiveConfig`, default: the defaults). Higher is better, at most 0. A
    non-finite input or a negative ``f_mag_nm`` raises InputError (:func:`objective_terms`).
    """
    return objective_terms(e_theta_fle_deg, e_varphi_fle, f_mag_nm, config).objective
