"""A zero-mean Gaussian process (eq. 31 kernel, eq. 33 noise model) in the units it is given.

Squared-exponential ARD kernel in the standard length-scale form
``sigma^2 exp(-1/2 sum_i (x_i - x'_i)^2 / l_i^2)``: eq. 32 puts ``l_1, l_2`` directly in the
quadratic form, which would make them inverse squared length scales although the text calls
them length scales; the standard form is used and reported. The posterior is the standard one
(eqs. 35-36 as printed miss the ``y`` factor in the mean and carry a stray ``sigma^2_{x*}`` in
the variance)::

    mean(x*) = k*^T (K + sigma_noise^2 I)^-1 y
    var_f(x*) = k(x*, x*) - k*^T (K + sigma_noise^2 I)^-1 k*

computed through one Cholesky factor. :meth:`GaussianProcess.predict` returns the std of the
latent objective f by default (what EI needs) and the std of a new noisy observation y with
``include_noise=True`` (what scikit-learn's ``predict`` returns with a WhiteKernel).
Hyperparameters (sigma, sigma_noise, l_1, l_2) are fitted by maximising the log marginal
likelihood with its analytic gradient (L-BFGS-B in log space, within bounds, from a fixed set
of start points: same data, same bytes).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import LinAlgError, cho_solve, cholesky, solve_triangular
from scipy.optimize import minimize

from gaitsym.control._blas import single_threaded_blas
from gaitsym.control._validate import check_int, check_range
from gaitsym.errors import ConfigError, InputError

_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class GPHyperparameters:
    """Kernel amplitude ``sigma`` and noise std ``sigma_noise`` (objective units) and one
    length scale per input dimension (input units)."""

    sigma: float
    sigma_noise: float
    length_scales: tuple[float, ...]

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_range(owner, "sigma", self.sigma, 0.0, math.inf, low_open=True)
        check_range(owner, "sigma_noise", self.sigma_noise, 0.0, math.inf, low_open=True)
        if len(self.length_scales) == 0:
            raise ConfigError(
                f"{owner}.length_scales = () must hold one length scale per input dimension"
            )
        for i, ls in enumerate(self.length_scales):
            check_range(owner, f"length_scales[{i}]", ls, 0.0, math.inf, low_open=True)
        object.__setattr__(self, "sigma", float(self.sigma))
        object.__setattr__(self, "sigma_noise", float(self.sigma_noise))
        object.__setattr__(self, "length_scales", tuple(float(v) for v in self.length_scales))

    @property
    def log_params(self) -> np.ndarray:
        """[log sigma, log sigma_noise, log l_1, ..., log l_d] (the fitting coordinates)."""
        params: np.ndarray = np.log(np.array([self.sigma, self.sigma_noise, *self.length_scales]))
        return params

    @classmethod
    def from_log_params(cls, theta: ArrayLike) -> GPHyperparameters:
        t = np.exp(np.asarray(theta, dtype=float))
        return cls(
            sigma=float(t[0]), sigma_noise=float(t[1]), length_scales=tuple(float(v) for v in t[2:])
        )

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class HyperparameterBounds:
    """(low, high) bounds, both > 0, for each hyperparameter, in the GP's units."""

    sigma: tuple[float, float]
    sigma_noise: tuple[float, float]
    length_scales: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        owner = type(self).__name__
        pairs = [("sigma", self.sigma), ("sigma_noise", self.sigma_noise)]
        pairs += [(f"length_scales[{i}]", b) for i, b in enumerate(self.length_scales)]
        if len(self.length_scales) == 0:
            raise ConfigError(
                f"{owner}.length_scales = () must hold one (low, high) pair per input dimension"
            )
        for name, (lo, hi) in pairs:
            check_range(owner, f"{name}[0]", lo, 0.0, math.inf, low_open=True)
            check_range(owner, f"{name}[1]", hi, float(lo), math.inf)

    def log_bounds(self) -> list[tuple[float, float]]:
        pairs = [self.sigma, self.sigma_noise, *self.length_scales]
        return [(math.log(lo), math.log(hi)) for lo, hi in pairs]


def se_ard_kernel(
    xa: ArrayLike, xb: ArrayLike, sigma: float, length_scales: ArrayLike
) -> np.ndarray:
    """Squared-exponential ARD kernel matrix sigma^2 exp(-1/2 sum_i (a_i - b_i)^2 / l_i^2) (eq. 31)."""
    ls = np.asarray(length_scales, dtype=float)
    a = np.atleast_2d(np.asarray(xa, dtype=float)) / ls
    b = np.atleast_2d(np.asarray(xb, dtype=float)) / ls
    d2 = np.zeros((a.shape[0], b.shape[0]))
    for j in range(a.shape[1]):  # per dimension: exact, no |a|^2 + |b|^2 - 2ab cancellation
        diff = a[:, j, None] - b[None, :, j]
        d2 += diff * diff
    return sigma * sigma * np.exp(-0.5 * d2)


def as_xy(X: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """GP training data as float arrays X (n, d) and y (n,), checked (InputError otherwise)."""
    Xa = np.asarray(X, dtype=float)
    ya = np.asarray(y, dtype=float)
    if Xa.ndim == 1:
        Xa = Xa[:, None]
    if Xa.ndim != 2 or ya.ndim != 1 or Xa.shape[0] != ya.shape[0] or Xa.shape[0] == 0:
        raise InputError(
            f"GP data: expected X of shape (n, d) and y of shape (n,) with n >= 1; "
            f"found X {np.shape(X)} and y {np.shape(y)}"
        )
    if not (np.all(np.isfinite(Xa)) and np.all(np.isfinite(ya))):
        raise InputError(
            "GP data: X and y must be finite; drop episodes whose objective is NaN or inf"
        )
    return Xa, ya


class GaussianProcess:
    """Zero-mean GP regression with an SE-ARD kernel and i.i.d. Gaussian noise (eqs. 31-38).

    ``GaussianProcess(hyperparameters)`` conditions on the data with fixed hyperparameters
    (like scikit-learn with ``optimizer=None``); ``GaussianProcess(bounds=...)`` fits them by
    maximising the log marginal likelihood within ``bounds`` from ``n_starts`` fixed start
    points (the centre of the log-space box, then the unscrambled Halton sequence).
    ``hyperparameters``: the fixed :class:`GPHyperparameters` (ignored by ``fit`` when
    ``bounds`` is given too); without either a ConfigError is raised.
    """

    def __init__(
        self,
        hyperparameters: GPHyperparameters | None = None,
        *,
        bounds: HyperparameterBounds | None = None,
        n_starts: int = 8,
    ) -> None:
        if hyperparameters is None and bounds is None:
            raise ConfigError(
                "GaussianProcess: give fixed hyperparameters or bounds to fit them within"
            )
        check_int("GaussianProcess", "n_starts", n_starts, 1)
        self._hyper = hyperparameters
        self._bounds = bounds
        self._n_starts = n_starts
        self._X: np.ndarray | None = None
        self._y: np.ndarray | None = None
        self._chol: np.ndarray | None = None
        self._alpha: np.ndarray | None = None

    # -- state --------------------------------------------------------------------------
    @property
    def hyperparameters(self) -> GPHyperparameters:
        if self._hyper is None:
            raise InputError("GaussianProcess: hyperparameters are not known before fit(X, y)")
        return self._hyper

    @property
    def is_fitted(self) -> bool:
        return self._alpha is not None

    def reset(self) -> None:
        """Forget the data (and fitted hyperparameters when fitting within bounds)."""
        self._X = self._y = self._chol = self._alpha = None
        if self._bounds is not None:
            self._hyper = None

    # -- likelihood ---------------------------------------------------------------------
    def _lml(
        self, theta: np.ndarray, X: np.ndarray, y: np.ndarray, grad: bool
    ) -> tuple[float, np.ndarray]:
        sigma, noise = math.exp(theta[0]), math.exp(theta[1])
        ls = np.exp(theta[2:])
        n, d = X.shape
        kf = se_ard_kernel(X, X, sigma, ls)
        k = kf.copy()
        k[np.diag_indices(n)] += noise * noise
        try:
            chol = cholesky(k, lower=True, check_finite=False)
        except LinAlgError:
            return -math.inf, np.zeros_like(theta)
        alpha = cho_solve((chol, True), y, check_finite=False)
        lml = -0.5 * float(y @ alpha) - float(np.sum(np.log(np.diag(chol)))) - 0.5 * n * _LOG_2PI
        if not grad:
            return lml, np.zeros_like(theta)
        # d lml / d theta_j = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta_j)
        w = np.outer(alpha, alpha) - cho_solve((chol, True), np.eye(n), check_finite=False)
        g = np.empty_like(theta)
        g[0] = float(np.sum(w * kf))  # dK/dlog sigma = 2 Kf, times 1/2
        g[1] = noise * noise * float(np.trace(w))  # dK/dlog sigma_noise = 2 sigma_noise^2 I
        for j in range(d):
            diff = (X[:, j, None] - X[None, :, j]) / ls[j]
            g[2 + j] = 0.5 * float(np.sum(w * kf * diff * diff))
        return lml, g

    def log_marginal_likelihood(
        self,
        hyperparameters: GPHyperparameters | None = None,
        *,
        eval_gradient: bool = False,
        X: ArrayLike | None = None,
        y: ArrayLike | None = None,
    ) -> float | tuple[float, np.ndarray]:
        """log p(y | X, hyperparameters) of the conditioned data (or of ``X``, ``y`` if given).

        With ``eval_gradient`` also returns the gradient with respect to
        [log sigma, log sigma_noise, log l_1, ..., log l_d].
        """
        if X is None or y is None:
            if self._X is None or self._y is None:
                raise InputError(
                    "GaussianProcess.log_marginal_likelihood: no data; call fit(X, y) or pass X and y"
                )
            Xa, ya = self._X, self._y
        else:
            Xa, ya = as_xy(X, y)
        hp = hyperparameters if hyperparameters is not None else self.hyperparameters
        if len(hp.length_scales) != Xa.shape[1]:
            raise InputError(
                f"GaussianProcess: {len(hp.length_scales)} length scales for {Xa.shape[1]}-dimensional inputs"
            )
        lml, g = self._lml(hp.log_params, Xa, ya, eval_gradient)
        return (lml, g) if eval_gradient else lml

    def _start_points(self, log_bounds: list[tuple[float, float]]) -> np.ndarray:
        dim = len(log_bounds)
        lo = np.array([b[0] for b in log_bounds])
        hi = np.array([b[1] for b in log_bounds])
        fractions = [np.full(dim, 0.5)]
        if self._n_starts > 1:
            from scipy.stats import qmc  # lazy: scipy.stats is slow to import (~0.4 s)

            halton = qmc.Halton(d=dim, scramble=False)
            halton.fast_forward(1)  # skip the all-zero corner
            fractions.extend(halton.random(self._n_starts - 1))
        starts: np.ndarray = lo + np.asarray(fractions) * (hi - lo)
        return starts

    def _optimise(self, X: np.ndarray, y: np.ndarray) -> GPHyperparameters:
        assert self._bounds is not None
        if len(self._bounds.length_scales) != X.shape[1]:
            raise InputError(
                f"GaussianProcess: bounds for {len(self._bounds.length_scales)} length scales, "
                f"inputs are {X.shape[1]}-dimensional"
            )
        log_bounds = self._bounds.log_bounds()

        def neg(theta: np.ndarray) -> tuple[float, np.ndarray]:
            lml, g = self._lml(theta, X, y, True)
            if not math.isfinite(lml):
                return 1e300, np.zeros_like(theta)
            return -lml, -g

        best_theta: np.ndarray | None = None
        best_val = math.inf
        for start in self._start_points(log_bounds):
            res = minimize(neg, start, jac=True, method="L-BFGS-B", bounds=log_bounds)
            theta = np.clip(res.x, [b[0] for b in log_bounds], [b[1] for b in log_bounds])
            val = float(res.fun)
            if val < best_val:  # strict: ties keep the earlier start (deterministic)
                best_val, best_theta = val, theta
        if best_theta is None or not math.isfinite(best_val) or best_val >= 1e300:
            raise InputError(
                "GaussianProcess.fit: the kernel matrix was not positive definite at any start point"
            )
        return GPHyperparameters.from_log_params(best_theta)

    @single_threaded_blas
    def fit(self, X: ArrayLike, y: ArrayLike) -> GPHyperparameters:
        """Condition on (X, y); fit the hyperparameters first if the GP was built with bounds."""
        Xa, ya = as_xy(X, y)
        hp = self._optimise(Xa, ya) if self._bounds is not None else self.hyperparameters
        if len(hp.length_scales) != Xa.shape[1]:
            raise InputError(
                f"GaussianProcess: {len(hp.length_scales)} length scales for {Xa.shape[1]}-dimensional inputs"
            )
        k = se_ard_kernel(Xa, Xa, hp.sigma, hp.length_scales)
        k[np.diag_indices(Xa.shape[0])] += hp.sigma_noise**2
        try:
            chol = cholesky(k, lower=True, check_finite=False)
        except LinAlgError:
            raise InputError(
                "GaussianProcess.fit: K + sigma_noise^2 I is not positive definite; increase sigma_noise"
            ) from None
        self._hyper = hp
        self._X, self._y, self._chol = Xa, ya, chol
        self._alpha = cho_solve((chol, True), ya, check_finite=False)
        return hp

    # -- posterior ----------------------------------------------------------------------
    def _need_fit(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, GPHyperparameters]:
        if self._X is None or self._chol is None or self._alpha is None or self._hyper is None:
            raise InputError("GaussianProcess: call fit(X, y) before predict")
        return self._X, self._chol, self._alpha, self._hyper

    def predict(
        self, Xs: ArrayLike, *, include_noise: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and std at ``Xs`` (shape (m, d)).

        The std is that of the latent objective f; with ``include_noise`` it is that of a new
        noisy observation y (variance + sigma_noise^2).
        """
        X, chol, alpha, hp = self._need_fit()
        xs = np.asarray(Xs, dtype=float)
        if xs.ndim == 1:
            xs = xs.reshape(1, -1) if xs.shape[0] == X.shape[1] else xs[:, None]
        if xs.ndim != 2 or xs.shape[1] != X.shape[1]:
            raise InputError(
                f"GaussianProcess.predict: expected points of shape (m, {X.shape[1]}); found {np.shape(Xs)}"
            )
        ks = se_ard_kernel(xs, X, hp.sigma, hp.length_scales)
        mean = ks @ alpha
        v = solve_triangular(chol, ks.T, lower=True, check_finite=False)
        var = hp.sigma**2 - np.einsum("ij,ij->j", v, v)
        np.maximum(var, 0.0, out=var)
        if include_noise:
            var += hp.sigma_noise**2
        return mean, np.sqrt(var)

    def _predict_grad(self, x: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """Mean, std and their gradients at one point (for the EI polish)."""
        X, chol, alpha, hp = self._need_fit()
        ls2 = np.asarray(hp.length_scales) ** 2
        ks = se_ard_kernel(x[None, :], X, hp.sigma, hp.length_scales)[0]
        dks = -ks[:, None] * (x[None, :] - X) / ls2  # (n, d): d k*_i / d x_j
        mean = float(ks @ alpha)
        dmean = dks.T @ alpha
        kinv_ks = cho_solve((chol, True), ks, check_finite=False)
        var = hp.sigma**2 - float(ks @ kinv_ks)
        if var <= 0.0:
            return mean, 0.0, dmean, np.zeros_like(x)
        std = math.sqrt(var)
        dstd = -(dks.T @ kinv_ks) / std
        return mean, std, dmean, dstd
