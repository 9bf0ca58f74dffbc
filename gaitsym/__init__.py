"""gaitsym: replay, measure and test the assist-as-needed hip-exoskeleton controller.

The names a script needs, imported lazily (``import gaitsym`` loads no scipy, pandas or
matplotlib until a name that needs them is used)::

    import gaitsym

    result = gaitsym.replay_log("data/cohort/SIM03/sessions/S2.mcap")     # replay, verify
    trial = gaitsym.analyse_trial("trial.c3d", subject=gaitsym.load_subject("subject.toml"))
    study = gaitsym.load_study("data/cohort")                            # a folder or a manifest
    metrics = gaitsym.compute_metrics(study)                             # per subject x condition
    report = gaitsym.kruskal_posthoc(metrics.values())                   # section IV-E
    print(gaitsym.table_one(report))                                     # Table I

The layers (docs/architecture.md):

- :mod:`gaitsym.control`: the AAN controller, one module per stage of the paper's Fig. 2
  (pure, deterministic, no I/O, no clock).
- :mod:`gaitsym.hardware`: the Hardware protocol and the one control loop every mode runs.
- :mod:`gaitsym.logs`: MCAP session logs: recorder, tolerant reader, decoding, inspect.
- :mod:`gaitsym.replay`: re-run the controller on a log and verify it bit for bit.
- :mod:`gaitsym.biomech`: C3D, joint centres, hip angles, events, inverse dynamics.
- :mod:`gaitsym.analysis`: the paper's metrics, statistics, study folders and figures.
- :mod:`gaitsym.sim`: the simulated subject, exoskeleton and study protocol.
- :mod:`gaitsym.export`: bridges to other tools (OpenSim).

Shared modules: :mod:`gaitsym.vocabulary` (sides, conditions, metrics, the control rate),
:mod:`gaitsym.errors` (the one error family), :mod:`gaitsym.configfile` (loading a controller
configuration), :mod:`gaitsym.fileio` (atomic output files) and :mod:`gaitsym.synthetic`
(signals with known properties for demos and tests).

The top-level names are the public entry points; each is the function of the same job in
its sub-package (``compute_metrics`` is :func:`gaitsym.analysis.study.compute_study`,
``kruskal_posthoc`` is :func:`gaitsym.analysis.stats.analyze`, ``table_one`` is
:func:`gaitsym.analysis.stats.render_table1`, ``read_trial`` is
:func:`gaitsym.biomech.c3d.read_c3d`).
"""

from typing import TYPE_CHECKING

from gaitsym._lazy import lazy_exports
from gaitsym._version import __version__ as __version__
from gaitsym.errors import GaitsymError as GaitsymError

if TYPE_CHECKING:
    from gaitsym.analysis.stats import (
        analyze as kruskal_posthoc,
        render_table1 as table_one,
    )
    from gaitsym.analysis.study import (
        compute_study as compute_metrics,
        load_study as load_study,
    )
    from gaitsym.biomech.c3d import read_c3d as read_trial
    from gaitsym.biomech.subject import load_subject as load_subject
    from gaitsym.biomech.trial import analyse_trial as analyse_trial
    from gaitsym.configfile import load_config as load_config
    from gaitsym.control.controller import (
        AANController as AANController,
        ControllerConfig as ControllerConfig,
    )
    from gaitsym.errors import (
        ConfigError as ConfigError,
        DamagedFileError as DamagedFileError,
        InputError as InputError,
    )
    from gaitsym.logs import read_log as read_log
    from gaitsym.replay import replay_csv as replay_csv, replay_log as replay_log
    from gaitsym.sim.study import simulate_study as simulate_study

__getattr__, __dir__, _lazy_all = lazy_exports(__name__, __file__)
__all__ = sorted([*_lazy_all, "GaitsymError", "__version__"])
