"""Bayesian optimisation of (K_theta, K_varphi) over the feasible region A (paper section III-B).

:class:`BayesianOptimizer` maps the parameters to the unit square of A, refits the GP
(:class:`gaitsym.control.gp.GaussianProcess`) on every call and returns the argmax of the
expected improvement (:func:`gaitsym.control.acquisition.expected_improvement`) over A (dense
grid, then a bounded L-BFGS-B polish of the best grid points) as a :class:`Proposal`. It holds
no state: ``propose(X, y)`` is a pure function of its inputs, so a replay proposes exactly what
ran.

Why the unit square: the length-scale bounds, the start points and the search grid are then
stated once as fractions of A's ranges, whatever the units of K_theta and K_varphi. The
proposal and the reported length scales are mapped back to raw units.

scipy and pandas are imported only when a proposal or a table is computed (inside the
methods), so a controller configuration loads without them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from gaitsym.control._blas import single_threaded_blas
from gaitsym.control._validate import check_choice, check_int, check_range
from gaitsym.errors import ConfigError, InputError

if TYPE_CHECKING:
    import pandas as pd

    from gaitsym.control.gp import GaussianProcess, GPHyperparameters


@dataclass(frozen=True)
class BayesOptConfig:
    """Region A, the acquisition trade-off and the fitting/search settings.

    Region A (the paper gives no numbers, section IV-A) is [``k_theta_min``,
    ``k_theta_max``] x [``k_varphi_min``, ``k_varphi_max``]: K_theta in [0.5, 2.0] N m/deg
    (F_mag's fixed point is K_theta * e_theta_fle, eq. 20: 0.5-2 N m/deg turns a 5-10 deg
    flexion deficit into 2.5-20 N m, i.e. up to the 19.8 N m limit) and K_varphi in
    [0.0, 1.5] (dimensionless gain on a phase error; the start phase is clamped to
    +-0.05 of its initial value in any case).

    ``zeta`` = 0.01: Lizotte's suggested trade-off for objectives of unit scale; O_AAN terms
    are 1 at one tolerance, so 0.01 asks for an improvement of 1 % of one tolerance.

    Hyperparameter bounds are log-space boxes relative to the data: ``length_scale_bounds``,
    the length scales (both) in fractions of A's ranges (0.1-10: below 0.1 the GP would treat
    the five initial points, spaced 0.25-0.5 apart, as unrelated; above 10 the landscape is
    flat over A), ``signal_std_bounds``, the amplitude sigma in multiples of the y scale
    (0.1-10) and ``noise_std_bounds``, the noise std in multiples of it too (0.001-1), the y
    scale being the RMS of y about the prior mean (the zero-mean prior's amplitude must cover
    the offset too), floored at ``y_scale_floor``.

    Search: ``n_starts`` = 8 start points of the GP's hyperparameter fit; EI on a grid of
    ``grid_points`` = 41 points per axis of A (41 x 41, steps of 2.5 % of each range), then
    the best ``n_polish`` = 3 grid points with EI > 0 polished by L-BFGS-B (0: grid only).

    ``prior_mean``: "zero" is the paper's zero-mean GP on raw y; "sample_mean" subtracts the
    mean of the observed y first (a constant prior mean at the data's average).
    """

    k_theta_min: float = 0.5
    k_theta_max: float = 2.0
    k_varphi_min: float = 0.0
    k_varphi_max: float = 1.5
    zeta: float = 0.01
    prior_mean: str = "zero"
    length_scale_bounds: tuple[float, float] = (0.1, 10.0)
    signal_std_bounds: tuple[float, float] = (0.1, 10.0)
    noise_std_bounds: tuple[float, float] = (0.001, 1.0)
    y_scale_floor: float = 1e-3
    n_starts: int = 8
    grid_points: int = 41
    n_polish: int = 3

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("k_theta_min", "k_theta_max", "k_varphi_min", "k_varphi_max"):
            check_range(owner, name, getattr(self, name), 0.0, math.inf)
        for lo_name, hi_name in (("k_theta_min", "k_theta_max"), ("k_varphi_min", "k_varphi_max")):
            lo, hi = float(getattr(self, lo_name)), float(getattr(self, hi_name))
            if not hi > lo:
                raise ConfigError(
                    f"{owner}.{hi_name} = {hi!r} must be greater than {lo_name} = {lo!r}: "
                    "region A is empty or inverted"
                )
        check_range(owner, "zeta", self.zeta, 0.0, math.inf)
        check_choice(owner, "prior_mean", self.prior_mean, ("zero", "sample_mean"))
        for name in ("length_scale_bounds", "signal_std_bounds", "noise_std_bounds"):
            pair = getattr(self, name)
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise ConfigError(
                    f"{owner}.{name} = {pair!r} must be a (low, high) pair of positive numbers"
                )
            check_range(owner, f"{name}[0]", pair[0], 0.0, math.inf, low_open=True)
            check_range(owner, f"{name}[1]", pair[1], float(pair[0]), math.inf)
            object.__setattr__(self, name, (float(pair[0]), float(pair[1])))
        check_range(owner, "y_scale_floor", self.y_scale_floor, 0.0, math.inf, low_open=True)
        check_int(owner, "n_starts", self.n_starts, 1, 256)
        check_int(owner, "grid_points", self.grid_points, 2, 1001)
        check_int(owner, "n_polish", self.n_polish, 0, 64)

    @property
    def lower(self) -> np.ndarray:
        return np.array([self.k_theta_min, self.k_varphi_min], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.k_theta_max, self.k_varphi_max], dtype=float)

    def to_unit(self, x: ArrayLike) -> np.ndarray:
        """Raw (k_theta, k_varphi) -> unit square of A."""
        unit: np.ndarray = (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)
        return unit

    def from_unit(self, u: ArrayLike) -> np.ndarray:
        """Unit square of A -> raw (k_theta, k_varphi)."""
        raw: np.ndarray = self.lower + np.asarray(u, dtype=float) * (self.upper - self.lower)
        return raw

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class Proposal:
    """One BO iteration's outcome, in raw units of A.

    ``x_next``: the EI argmax (the parameters for the next episode); ``ei_max``: EI there;
    ``mean_next``/``std_next``: posterior mean and latent std there; ``y_best``: the best
    observed objective (y+ of eq. 39); ``x_best_mean``/``mean_best``: the grid point of A with
    the highest posterior mean; ``hyperparameters``: the fitted GP, length scales in raw units
    of (K_theta, K_varphi) and sigma, sigma_noise in objective units; ``fallback``: True when
    EI was 0 over the whole grid and x_next is the posterior-mean argmax instead.
    """

    x_next: tuple[float, float]
    ei_max: float
    mean_next: float
    std_next: float
    y_best: float
    x_best_mean: tuple[float, float]
    mean_best: float
    hyperparameters: GPHyperparameters
    n_observations: int
    fallback: bool = False

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["hyperparameters"] = self.hyperparameters.to_dict()
        return d


@dataclass(frozen=True)
class Landscape:
    """Posterior mean, latent std and EI on a grid over A.

    Arrays are indexed ``[i, j]`` at ``(k_theta[i], k_varphi[j])`` (numpy ``indexing="ij"``).
    """

    k_theta: np.ndarray
    k_varphi: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    ei: np.ndarray
    y_best: float
    hyperparameters: GPHyperparameters = field(repr=False)

    def to_pandas(self) -> pd.DataFrame:
        """Long format: one row per grid point with k_theta, k_varphi, mean, std, ei."""
        import pandas as pd

        kt, kv = np.meshgrid(self.k_theta, self.k_varphi, indexing="ij")
        return pd.DataFrame(
            {
                "k_theta": kt.ravel(),
                "k_varphi": kv.ravel(),
                "mean": self.mean.ravel(),
                "std": self.std.ravel(),
                "ei": self.ei.ravel(),
            }
        )


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class BayesianOptimizer:
    """Stateless BO step over region A: ``propose(X, y)`` refits the GP and maximises EI.

    ``config``: the :class:`BayesOptConfig` (region A, ``zeta``, the fitting and search
    settings; default: the defaults)."""

    def __init__(self, config: BayesOptConfig = BayesOptConfig()) -> None:
        self.config = config
        g = np.linspace(0.0, 1.0, config.grid_points)
        u1, u2 = np.meshgrid(g, g, indexing="ij")
        self._grid_axis = g
        self._grid = np.column_stack([u1.ravel(), u2.ravel()])

    def reset(self) -> None:
        """No state to clear (kept for the stage interface)."""

    # -- data handling ------------------------------------------------------------------
    def _check(self, X: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        from gaitsym.control.gp import as_xy

        Xa, ya = as_xy(X, y)
        if Xa.shape[1] != 2:
            raise InputError(
                f"BayesianOptimizer: X must have 2 columns (k_theta, k_varphi); found {Xa.shape[1]}"
            )
        u = self.config.to_unit(Xa)
        tol = 1e-9
        if np.any(u < -tol) or np.any(u > 1.0 + tol):
            bad = int(np.argmax(np.any((u < -tol) | (u > 1.0 + tol), axis=1)))
            raise InputError(
                f"BayesianOptimizer: observation {bad} at (k_theta, k_varphi) = {tuple(Xa[bad])} lies outside "
                f"region A [{self.config.k_theta_min}, {self.config.k_theta_max}] x "
                f"[{self.config.k_varphi_min}, {self.config.k_varphi_max}]"
            )
        return np.clip(u, 0.0, 1.0), ya

    def _fit(self, X: ArrayLike, y: ArrayLike) -> tuple[GaussianProcess, float, float]:
        """Fit the GP in unit coordinates on y minus the prior mean; returns (gp, offset, y_best)."""
        from gaitsym.control.gp import GaussianProcess, HyperparameterBounds

        cfg = self.config
        u, ya = self._check(X, y)
        offset = float(np.mean(ya)) if cfg.prior_mean == "sample_mean" else 0.0
        yc = ya - offset
        y_scale = max(float(np.sqrt(np.mean(yc * yc))), cfg.y_scale_floor)
        bounds = HyperparameterBounds(
            sigma=(cfg.signal_std_bounds[0] * y_scale, cfg.signal_std_bounds[1] * y_scale),
            sigma_noise=(cfg.noise_std_bounds[0] * y_scale, cfg.noise_std_bounds[1] * y_scale),
            length_scales=(cfg.length_scale_bounds, cfg.length_scale_bounds),
        )
        gp = GaussianProcess(bounds=bounds, n_starts=cfg.n_starts)
        gp.fit(u, yc)
        return gp, offset, float(np.max(ya))

    def _raw_hyper(self, gp: GaussianProcess) -> GPHyperparameters:
        from gaitsym.control.gp import GPHyperparameters

        hp = gp.hyperparameters
        span = self.config.upper - self.config.lower
        return GPHyperparameters(
            sigma=hp.sigma,
            sigma_noise=hp.sigma_noise,
            length_scales=tuple(float(v) for v in np.asarray(hp.length_scales) * span),
        )

    # -- acquisition --------------------------------------------------------------------
    def _polish(
        self, gp: GaussianProcess, u0: np.ndarray, y_best_c: float, scale: float
    ) -> tuple[np.ndarray, float]:
        from scipy.optimize import minimize
        from scipy.special import ndtr

        from gaitsym.control.acquisition import INV_SQRT_2PI, ei_tau, expected_improvement

        zeta = self.config.zeta

        def neg_ei(u: np.ndarray) -> tuple[float, np.ndarray]:
            mean, std, dmean, dstd = gp._predict_grad(u)
            if std <= 0.0:
                return 0.0, np.zeros_like(u)
            z = (mean - y_best_c - zeta) / std
            ei = std * float(ei_tau(np.array([z]))[0])
            dei = dmean * float(ndtr(z)) + dstd * (INV_SQRT_2PI * math.exp(-0.5 * z * z))
            return -ei / scale, -dei / scale

        res = minimize(neg_ei, u0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0), (0.0, 1.0)])
        u = np.clip(res.x, 0.0, 1.0)
        mean, std = gp.predict(u[None, :])
        return u, float(np.asarray(expected_improvement(mean, std, y_best_c, zeta))[0])

    @single_threaded_blas
    def propose(self, X: ArrayLike, y: ArrayLike) -> Proposal:
        """Fit the GP to (X, y) (raw units of A, y = observed objectives) and return the EI argmax."""
        from gaitsym.control.acquisition import expected_improvement

        cfg = self.config
        gp, offset, y_best = self._fit(X, y)
        y_best_c = y_best - offset
        mean, std = gp.predict(self._grid)
        ei = np.asarray(expected_improvement(mean, std, y_best_c, cfg.zeta))
        i_mean = int(np.argmax(mean))
        fallback = not bool(np.max(ei) > 0.0)
        if fallback:
            u_next, ei_next = self._grid[i_mean], 0.0
        else:
            i_best = int(np.argmax(ei))
            u_next, ei_next = self._grid[i_best], float(ei[i_best])
            if cfg.n_polish > 0:
                order = np.argsort(-ei, kind="stable")[: cfg.n_polish]
                scale = ei_next
                for i in order:
                    if not ei[i] > 0.0:
                        break
                    u, val = self._polish(gp, self._grid[i], y_best_c, scale)
                    if val > ei_next:  # strict: ties keep the earlier (grid) candidate
                        u_next, ei_next = u, val
        m_next, s_next = gp.predict(np.asarray(u_next)[None, :])
        x_next = cfg.from_unit(u_next)
        x_mean = cfg.from_unit(self._grid[i_mean])
        return Proposal(
            x_next=(float(x_next[0]), float(x_next[1])),
            ei_max=float(ei_next),
            mean_next=float(m_next[0]) + offset,
            std_next=float(s_next[0]),
            y_best=y_best,
            x_best_mean=(float(x_mean[0]), float(x_mean[1])),
            mean_best=float(mean[i_mean]) + offset,
            hyperparameters=self._raw_hyper(gp),
            n_observations=int(np.asarray(y).shape[0]),
            fallback=fallback,
        )

    @single_threaded_blas
    def posterior(
        self, X: ArrayLike, y: ArrayLike, points: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and latent std at ``points`` (raw units, shape (m, 2)) of the GP
        fitted to (X, y) exactly as :meth:`propose` fits it."""
        gp, offset, _ = self._fit(X, y)
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise InputError(
                f"BayesianOptimizer.posterior: points must be finite with 2 columns; found {np.shape(points)}"
            )
        mean, std = gp.predict(self.config.to_unit(pts))
        return mean + offset, std

    @single_threaded_blas
    def landscape(self, X: ArrayLike, y: ArrayLike, grid_points: int | None = None) -> Landscape:
        """Posterior mean, latent std and EI of the GP fitted to (X, y) on a grid over A."""
        from gaitsym.control.acquisition import expected_improvement

        n = self.config.grid_points if grid_points is None else grid_points
        check_int("BayesianOptimizer.landscape", "grid_points", n, 2, 1001)
        gp, offset, y_best = self._fit(X, y)
        g = np.linspace(0.0, 1.0, n)
        u1, u2 = np.meshgrid(g, g, indexing="ij")
        pts = np.column_stack([u1.ravel(), u2.ravel()])
        mean, std = gp.predict(pts)
        ei = expected_improvement(mean, std, y_best - offset, self.config.zeta)
        cfg = self.config
        return Landscape(
            k_theta=_readonly(cfg.k_theta_min + g * (cfg.k_theta_max - cfg.k_theta_min)),
            k_varphi=_readonly(cfg.k_varphi_min + g * (cfg.k_varphi_max - cfg.k_varphi_min)),
            mean=_readonly((mean + offset).reshape(n, n)),
            std=_readonly(std.reshape(n, n)),
            ei=_readonly(np.asarray(ei).reshape(n, n)),
            y_best=y_best,
            hyperparameters=self._raw_hyper(gp),
        )
