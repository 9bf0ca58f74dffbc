"""The human-in-the-loop schedule (paper section III-C, with sections III-A and III-B).

:class:`HilSchedule` is called once per completed gait cycle with that cycle's symmetry
errors and assistance magnitude. Every ``cycles_per_episode`` (20) cycles an episode ends:

1. **Evaluation.** The objective of the episode is O_AAN (eqs. 27-29) of the *mean* signed
   errors and the mean F_mag over the last ``eval_cycles`` (10) cycles. Averaging the errors
   before the activation (rather than averaging per-cycle objectives) keeps stride-to-stride
   variability out of the score: the errors are systematic asymmetries (eqs. 15-18 are
   themselves stride averages) and the tolerances e_t exist to disregard natural variability,
   which a mean of per-cycle ``|e|`` would count as asymmetry.
2. **Initialisation** (episodes 0-4). Five parameter sets from a 2-D design over region A,
   in unit coordinates of A: the four points at ``init_margin`` and 1 - ``init_margin``
   (25 % / 75 %) of each range and the centre. They are explored one episode each in the order
   ``numpy.random.default_rng(seed).permutation(5)``. No GP is fitted before all five are in.
3. **Bayesian optimisation** (episode 5 on). After each episode the GP is refitted on all
   (parameters, objective) pairs and the EI argmax is *selected* as the next episode's
   parameters (:meth:`gaitsym.control.bayesopt.BayesianOptimizer.propose`).
4. **Stopping.** "Selected parameters" are the BO proposals (the parameters chosen for the
   next episode); the change between two consecutive proposals is the max-norm of their
   difference in unit coordinates of A (so 0.03 is 3 % of each range). When
   ``stop_consecutive`` (3) consecutive changes are all below ``stop_tolerance`` (0.03) the
   optimisation is converged and the last proposal is held: it is where BO has settled, has
   been evaluated in the episodes that settled it, and holding it causes no jump. If
   ``max_episodes`` episodes pass without convergence, the schedule stops anyway and holds the
   evaluated parameter set with the highest posterior mean (a point actually walked with,
   chosen by the model that smooths the noise out of single episodes).
5. **Hold.** Afterwards the parameters stay fixed; episodes keep being counted and scored
   (for monitoring) without calling BO.

All state is explicit (see :meth:`HilSchedule.state`); no clock, no global random state.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike

from gaitsym.control._validate import check_int, check_range
from gaitsym.control.bayesopt import BayesianOptimizer, BayesOptConfig, Proposal
from gaitsym.control.objective import ObjectiveConfig, finite_input, objective_terms
from gaitsym.errors import ConfigError, InputError

if TYPE_CHECKING:
    from gaitsym.control.gp import GPHyperparameters

__all__ = ["EpisodeResult", "HilConfig", "HilSchedule", "Proposer", "initial_design"]


class Proposer(Protocol):
    """What the schedule needs from the optimiser (a :class:`BayesianOptimizer` by default)."""

    def propose(self, X: ArrayLike, y: ArrayLike) -> Proposal: ...


PHASE_INIT = "init"
PHASE_BO = "bo"
PHASE_HOLD = "hold"


@dataclass(frozen=True)
class HilConfig:
    """Episode length, evaluation window, stopping rule and the seed of the initial order.

    ``cycles_per_episode`` = 20 and ``eval_cycles`` = 10 and the stopping rule are the paper's
    (section III-C): converged after ``stop_consecutive`` = 3 consecutive changes of the BO
    proposal below ``stop_tolerance`` = 0.03 (max-norm in unit coordinates of A, see the module
    docstring). ``seed`` = 0 seeds the permutation that orders the five initial points
    (``numpy.random.default_rng(seed)``). ``max_episodes`` = 40 (800 cycles): the paper's
    optimisation finished in 312 +- 120 cycles (section V), i.e. 16 +- 6 episodes; 40 is more
    than the mean + 3 SD (34 episodes) and caps a session at about 15 minutes of walking.
    ``init_margin`` = 0.25 places the four outer initial points at 25 % / 75 % of each range.
    """

    cycles_per_episode: int = 20
    eval_cycles: int = 10
    stop_tolerance: float = 0.03
    stop_consecutive: int = 3
    seed: int = 0
    max_episodes: int = 40
    init_margin: float = 0.25

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_int(owner, "cycles_per_episode", self.cycles_per_episode, 1)
        check_int(owner, "eval_cycles", self.eval_cycles, 1, self.cycles_per_episode)
        check_range(owner, "stop_tolerance", self.stop_tolerance, 0.0, 1.0, low_open=True)
        check_int(owner, "stop_consecutive", self.stop_consecutive, 1)
        check_int(owner, "seed", self.seed, 0)
        check_int(owner, "max_episodes", self.max_episodes, 6)
        check_range(owner, "init_margin", self.init_margin, 0.0, 0.5, high_open=True)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def initial_design(bo: BayesOptConfig, margin: float = 0.25) -> np.ndarray:
    """The five initial parameter sets, raw units, in design order (before the seeded shuffle).

    Unit coordinates (m, m), (1-m, m), (m, 1-m), (1-m, 1-m), (0.5, 0.5): a 2^2 factorial
    with a centre point. For margin in [0, 0.5) the outer four span a square of side
    1 - 2m > 0, so the five are never collinear.
    """
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 0.5):
        raise ConfigError(
            f"initial_design: margin = {margin!r} is outside the valid range [0, 0.5)"
        )
    lo, hi = margin, 1.0 - margin
    unit = np.array([[lo, lo], [hi, lo], [lo, hi], [hi, hi], [0.5, 0.5]])
    return bo.from_unit(unit)


@dataclass(frozen=True)
class EpisodeResult:
    """One finished episode.

    ``index``: 0-based episode number; ``phase``: "init", "bo" or "hold" (how the evaluated
    parameters had been chosen: "hold" once stopped); ``k_theta``/``k_varphi``: the parameters
    evaluated; ``e_theta_fle_deg``, ``e_varphi_fle``, ``f_mag_nm``: means over the
    evaluation window; ``objective`` = O_AAN of those means, with its three weighted terms
    ``cost_spatial``, ``cost_temporal``, ``cost_assistance``; ``next_k_theta``/
    ``next_k_varphi``: the parameters of the next episode; ``change``: unit-square max-norm
    change between this and the previous BO proposal (NaN when there is none);
    ``stable_count``: consecutive changes below tolerance; ``converged``: the schedule has
    stopped (``stop_reason`` "converged" or "max_episodes"); ``proposal``: the BO step that
    chose the next parameters (None outside BO).
    """

    index: int
    phase: str
    k_theta: float
    k_varphi: float
    e_theta_fle_deg: float
    e_varphi_fle: float
    f_mag_nm: float
    objective: float
    cost_spatial: float
    cost_temporal: float
    cost_assistance: float
    next_k_theta: float
    next_k_varphi: float
    change: float
    stable_count: int
    converged: bool
    stop_reason: str
    proposal: Proposal | None

    @property
    def ei_max(self) -> float:
        return self.proposal.ei_max if self.proposal is not None else math.nan

    @property
    def y_best(self) -> float:
        return self.proposal.y_best if self.proposal is not None else math.nan

    @property
    def hyperparameters(self) -> GPHyperparameters | None:
        return self.proposal.hyperparameters if self.proposal is not None else None

    def to_dict(self) -> dict[str, object]:
        """Flat dict (one row of a BO trace): the proposal's fields prefixed ``bo_``."""
        d = asdict(self)
        del d["proposal"]
        p = self.proposal
        hp = p.hyperparameters if p is not None else None
        keys = (
            "bo_ei_max",
            "bo_y_best",
            "bo_mean_next",
            "bo_std_next",
            "bo_sigma",
            "bo_sigma_noise",
            "bo_length_scale_k_theta",
            "bo_length_scale_k_varphi",
        )
        if p is None or hp is None:
            values: tuple[float, ...] = (math.nan,) * len(keys)
        else:
            values = (
                p.ei_max,
                p.y_best,
                p.mean_next,
                p.std_next,
                hp.sigma,
                hp.sigma_noise,
                *hp.length_scales,
            )
        d.update(zip(keys, (float(v) for v in values)))
        d["bo_fallback"] = bool(p.fallback) if p is not None else False
        return d


class HilSchedule:
    """Episode bookkeeping, initial design, BO calls, stopping and hold (section III-C).

    ``step_cycle`` is the only mutating call besides ``reset``; it returns an
    :class:`EpisodeResult` on the cycle that ends an episode and None otherwise. The
    parameters to use for the next cycle are :attr:`params`.

    ``config``: the :class:`HilConfig`; ``bayesopt``: the
    :class:`~gaitsym.control.bayesopt.BayesOptConfig` of region A (the initial design, the
    default optimiser and the posterior of the ``max_episodes`` stop); ``objective``: the
    :class:`~gaitsym.control.objective.ObjectiveConfig` that scores each episode (all three
    default to the defaults); ``optimizer`` (keyword only): a :class:`Proposer` to use instead
    of the :class:`~gaitsym.control.bayesopt.BayesianOptimizer` built from ``bayesopt``; its
    proposals must lie in region A (InputError otherwise).
    """

    def __init__(
        self,
        config: HilConfig = HilConfig(),
        bayesopt: BayesOptConfig = BayesOptConfig(),
        objective: ObjectiveConfig = ObjectiveConfig(),
        *,
        optimizer: Proposer | None = None,
    ) -> None:
        self.config = config
        self.bayesopt_config = bayesopt
        self.objective_config = objective
        self._bo = BayesianOptimizer(bayesopt)
        # the proposer may be replaced (tests script proposals; users may plug another
        # acquisition); its proposals must lie in region A of ``bayesopt``
        self._proposer: Proposer = self._bo if optimizer is None else optimizer
        self._design = initial_design(bayesopt, config.init_margin)
        self.reset()

    def reset(self) -> None:
        """Back to episode 0, cycle 0, the first initial point; forget all observations."""
        rng = np.random.default_rng(self.config.seed)
        self._order = tuple(int(i) for i in rng.permutation(len(self._design)))
        self._episode = 0
        self._cycle = 0
        n = self.config.eval_cycles
        self._win = np.zeros((n, 3))  # (e_theta, e_varphi, f_mag) of the episode's last cycles
        self._win_count = 0
        self._X: list[tuple[float, float]] = []
        self._y: list[float] = []
        self._params = self._init_point(0)
        self._phase = PHASE_INIT
        self._last_proposal_unit: np.ndarray | None = None
        self._stable = 0
        self._converged = False
        self._stop_reason = ""
        self._history: list[EpisodeResult] = []

    # -- read-only views ----------------------------------------------------------------
    @property
    def params(self) -> tuple[float, float]:
        """(k_theta, k_varphi) for the current episode."""
        return self._params

    @property
    def episode(self) -> int:
        """Index of the episode in progress."""
        return self._episode

    @property
    def cycle_in_episode(self) -> int:
        """Completed cycles of the episode in progress."""
        return self._cycle

    @property
    def converged(self) -> bool:
        return self._converged

    @property
    def initial_order(self) -> tuple[int, ...]:
        """Permutation of :func:`initial_design`'s rows used for episodes 0-4."""
        return self._order

    @property
    def initial_points(self) -> np.ndarray:
        """The five initial parameter sets in the order they are explored."""
        out = self._design[list(self._order)].copy()
        out.setflags(write=False)
        return out

    @property
    def history(self) -> tuple[EpisodeResult, ...]:
        return tuple(self._history)

    @property
    def observations(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, y) handed to BO: evaluated parameters (n, 2) and objectives (n,), hold excluded."""
        X = np.array(self._X, dtype=float).reshape(-1, 2)
        return X, np.array(self._y, dtype=float)

    def state(self) -> dict[str, object]:
        """Every piece of state, for logging and for determinism checks."""
        X, y = self.observations
        return {
            "episode": self._episode,
            "cycle_in_episode": self._cycle,
            "phase": self._phase,
            "params": self._params,
            "window": self._win.copy(),
            "window_count": self._win_count,
            "initial_order": self._order,
            "X": X,
            "y": y,
            "stable_count": self._stable,
            "converged": self._converged,
            "stop_reason": self._stop_reason,
        }

    # -- stepping -----------------------------------------------------------------------
    def _init_point(self, k: int) -> tuple[float, float]:
        p = self._design[self._order[k]]
        return (float(p[0]), float(p[1]))

    def step_cycle(
        self, e_theta_fle_deg: float, e_varphi_fle: float, f_mag_nm: float
    ) -> EpisodeResult | None:
        """Record one completed gait cycle; on the episode's last cycle score it and choose the
        next parameters.

        ``e_theta_fle_deg``: spatial error at peak flexion (deg); ``e_varphi_fle``: temporal
        error (phase fraction); ``f_mag_nm``: the cycle's assistance magnitude (N m, >= 0).
        Non-finite values raise InputError: pass only cycles whose errors are valid.
        """
        where = "HilSchedule.step_cycle"
        row = (
            finite_input(where, "e_theta_fle_deg", e_theta_fle_deg),
            finite_input(where, "e_varphi_fle", e_varphi_fle),
            finite_input(where, "f_mag_nm", f_mag_nm, nonnegative=True),
        )
        cfg = self.config
        self._cycle += 1
        # only the last eval_cycles cycles of the episode enter the window
        if self._cycle > cfg.cycles_per_episode - cfg.eval_cycles:
            self._win[self._win_count] = row
            self._win_count += 1
        if self._cycle < cfg.cycles_per_episode:
            return None
        return self._end_episode()

    def _end_episode(self) -> EpisodeResult:
        cfg = self.config
        means = self._win[: self._win_count].mean(axis=0)
        terms = objective_terms(
            float(means[0]), float(means[1]), float(means[2]), self.objective_config
        )
        y = terms.objective
        evaluated = self._params
        phase = self._phase
        proposal: Proposal | None = None
        change = math.nan
        if phase != PHASE_HOLD:
            self._X.append(evaluated)
            self._y.append(y)
        n_obs = len(self._y)
        if phase == PHASE_HOLD:
            nxt = evaluated
        elif n_obs < len(self._design):
            nxt = self._init_point(n_obs)
        else:
            X, Y = self.observations
            proposal = self._proposer.propose(X, Y)
            nxt = proposal.x_next
            u = self.bayesopt_config.to_unit(np.array(nxt, dtype=float))
            if not (np.all(np.isfinite(u)) and np.all(u >= -1e-9) and np.all(u <= 1.0 + 1e-9)):
                raise InputError(
                    f"HilSchedule: the optimiser proposed {tuple(nxt)!r}, outside region A"
                )
            if self._last_proposal_unit is not None:
                change = float(np.max(np.abs(u - self._last_proposal_unit)))
                self._stable = self._stable + 1 if change < cfg.stop_tolerance else 0
            self._last_proposal_unit = u
            if self._stable >= cfg.stop_consecutive:
                self._converged, self._stop_reason = True, "converged"
            elif self._episode + 1 >= cfg.max_episodes:
                self._converged, self._stop_reason = True, "max_episodes"
                nxt = self._best_evaluated(X, Y)
            self._phase = PHASE_HOLD if self._converged else PHASE_BO
        result = EpisodeResult(
            index=self._episode,
            phase=phase,
            k_theta=evaluated[0],
            k_varphi=evaluated[1],
            e_theta_fle_deg=float(means[0]),
            e_varphi_fle=float(means[1]),
            f_mag_nm=float(means[2]),
            objective=y,
            cost_spatial=terms.spatial,
            cost_temporal=terms.temporal,
            cost_assistance=terms.assistance,
            next_k_theta=float(nxt[0]),
            next_k_varphi=float(nxt[1]),
            change=change,
            stable_count=self._stable,
            converged=self._converged,
            stop_reason=self._stop_reason,
            proposal=proposal,
        )
        self._history.append(result)
        self._params = (float(nxt[0]), float(nxt[1]))
        self._episode += 1
        self._cycle = 0
        self._win_count = 0
        return result

    def _best_evaluated(self, X: np.ndarray, Y: np.ndarray) -> tuple[float, float]:
        """The evaluated parameter set with the highest posterior mean (max_episodes stop)."""
        mean, _ = self._bo.posterior(X, Y, X)
        i = int(np.argmax(mean))
        return (float(X[i, 0]), float(X[i, 1]))
