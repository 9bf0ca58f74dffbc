"""gaitsym.sim: the simulated subject, exoskeleton and study protocol (docs/simulation.md).

- :func:`simulate_study` writes a whole simulated study (``gaitsym simulate``) with the
  :class:`StudyOptions` it is given;
- :func:`draw_subject`: one simulated subject of a seeded study;
- :func:`objective_landscape`: the HIL objective O_AAN over a grid of assistance parameters
  for one simulated subject (:mod:`~gaitsym.sim.calibration`).
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports

if TYPE_CHECKING:
    from gaitsym.sim.calibration import objective_landscape as objective_landscape
    from gaitsym.sim.study import StudyOptions as StudyOptions, simulate_study as simulate_study
    from gaitsym.sim.subject import draw_subject as draw_subject

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
