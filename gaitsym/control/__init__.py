"""The assist-as-needed controller: one module per stage of the paper's Fig. 2.

Pure computation on the samples it is handed: nothing in this package reads files,
clocks or logs, and nothing imports :mod:`gaitsym.hardware`, :mod:`gaitsym.logs` or
:mod:`gaitsym.sim` (a meta-test enforces it).

- :class:`AANController` runs one control tick (``step``) through the stages below;
  :class:`ControllerConfig` holds every stage's configuration (loaded from TOML by
  :func:`gaitsym.load_config`);
- gait phase, eqs. 1-7 (:mod:`~gaitsym.control.oscillator`): :class:`AdaptiveOscillator`,
  :class:`RobustOscillator` (the amplitude-independent form), :func:`make_oscillator`;
- landmark detection and phase synchronisation, eqs. 8-14 (:mod:`~gaitsym.control.sync`):
  :class:`PhaseSync`;
- asymmetry detection, eqs. 15-18 (:mod:`~gaitsym.control.asymmetry`):
  :class:`AsymmetryAnalyzer`;
- the assistive torque and its iterative learning, eqs. 19-24
  (:mod:`~gaitsym.control.assist`): :class:`AssistiveTorque`;
- the series-elastic torque loop, eqs. 25-26 (:mod:`~gaitsym.control.sea`):
  :class:`SeaTorqueLoop`, :class:`SpringCurve`;
- human-in-the-loop optimisation, section III: the objective, eqs. 27-30 and 42
  (:mod:`~gaitsym.control.objective`, :func:`aan_objective`), the Gaussian process, eqs. 31-38
  (:mod:`~gaitsym.control.gp`), the expected improvement, eqs. 39-40
  (:mod:`~gaitsym.control.acquisition`), the optimiser, eq. 41 (:mod:`~gaitsym.control.bayesopt`,
  :class:`BayesianOptimizer`) and the episode schedule (:mod:`~gaitsym.control.hil`,
  :class:`HilSchedule`).

The names are imported lazily: the per-tick stages do not load scipy; the Bayesian
optimiser and the Gaussian process do, when first used.
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports

if TYPE_CHECKING:
    from gaitsym.control.acquisition import expected_improvement as expected_improvement
    from gaitsym.control.assist import (
        AssistConfig as AssistConfig,
        AssistiveTorque as AssistiveTorque,
    )
    from gaitsym.control.asymmetry import (
        AsymmetryAnalyzer as AsymmetryAnalyzer,
        AsymmetryConfig as AsymmetryConfig,
    )
    from gaitsym.control.bayesopt import (
        BayesianOptimizer as BayesianOptimizer,
        BayesOptConfig as BayesOptConfig,
    )
    from gaitsym.control.controller import (
        AANController as AANController,
        ControllerConfig as ControllerConfig,
        TickOutput as TickOutput,
    )
    from gaitsym.control.gp import GaussianProcess as GaussianProcess
    from gaitsym.control.hil import HilConfig as HilConfig, HilSchedule as HilSchedule
    from gaitsym.control.objective import (
        ObjectiveConfig as ObjectiveConfig,
        aan_objective as aan_objective,
    )
    from gaitsym.control.oscillator import (
        AdaptiveOscillator as AdaptiveOscillator,
        OscillatorConfig as OscillatorConfig,
        RobustConfig as RobustConfig,
        RobustOscillator as RobustOscillator,
        make_oscillator as make_oscillator,
    )
    from gaitsym.control.sea import (
        SeaConfig as SeaConfig,
        SeaTorqueLoop as SeaTorqueLoop,
        SpringCurve as SpringCurve,
    )
    from gaitsym.control.sync import PhaseSync as PhaseSync, SyncConfig as SyncConfig

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
