"""Analysis: from analysed trials and session logs to the paper's results.

- :mod:`~gaitsym.analysis.metrics`: SAP, TAP, SI_ROM, SI_TOA and HPI (eqs. 43-48);
- :mod:`~gaitsym.analysis.stats`: Kruskal-Wallis, the post-hoc tests and Table I
  (section IV-E);
- :mod:`~gaitsym.analysis.study`: a study's folders, their metrics, its session logs;
- :mod:`~gaitsym.analysis.plots`: the figures (matplotlib imported lazily); the ones a
  script draws are re-exported here.
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports

if TYPE_CHECKING:
    from gaitsym.analysis.plots import (
        hip_angle_figure as hip_angle_figure,
        objective_landscape_figure as objective_landscape_figure,
        replay_figure as replay_figure,
        table1_bar_figure as table1_bar_figure,
    )

__getattr__, __dir__, __all__ = lazy_exports(__name__, __file__)
