"""Calibration check of a simulated study against the paper's Table I (docs/simulation.md).

Two independent readings of the same study:

* :func:`controller_table` - the controller's own estimates in the session logs: per
  condition episode, the mean symmetry errors over its last 10 gait cycles (SAP/TAP at peak
  flexion and extension, eqs. 15-18 and 43-44);
* :func:`mocap_table` - the lab's reading of the C3D trials through ``gaitsym.biomech``
  (Plug-in Gait hip angles, plate events, stride table, inverse-dynamics hip moments):
  SAP/TAP from per-stride peaks (phase = % of each leg's own stride), SI_ROM (eq. 46),
  SI_TOA (eq. 47, per stride pair on each leg's own stride-normalised curve) and HPI
  (eq. 48, peak hip flexion moment of the impaired side over NORMAL's).

Both return one row per subject and condition; :func:`table_one` gives mean and SD over
subjects next to the paper's values. :func:`objective_landscape` walks one simulated subject
with fixed parameters over a grid of region A and scores each point as the HIL schedule
scores an episode (docs/simulation.md, "Where the optimum lies"). Nothing here is used by
the simulator.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from gaitsym.control.controller import FLAG_GAIT_CYCLE
from gaitsym.vocabulary import CONDITIONS

PAPER_TABLE_I = {
    # metric: {condition: (mean, sd)}  (paper Table I)
    "SAP_fle": {
        "NORMAL": (0.58, 0.94),
        "IMPAIRED": (12.14, 1.15),
        "ASSISTED_PREDEFINED": (3.40, 0.29),
        "ASSISTED_OPTIMAL": (2.58, 0.60),
    },
    "TAP_fle": {
        "NORMAL": (-1.40, 0.52),
        "IMPAIRED": (-2.90, 0.81),
        "ASSISTED_PREDEFINED": (-0.64, 0.40),
        "ASSISTED_OPTIMAL": (0.26, 0.46),
    },
    "SAP_ex": {
        "NORMAL": (0.92, 0.71),
        "IMPAIRED": (8.44, 1.40),
        "ASSISTED_PREDEFINED": (4.74, 1.12),
        "ASSISTED_OPTIMAL": (3.37, 1.09),
    },
    "TAP_ex": {
        "NORMAL": (-0.51, 0.81),
        "IMPAIRED": (-0.27, 1.01),
        "ASSISTED_PREDEFINED": (-3.17, 0.60),
        "ASSISTED_OPTIMAL": (-1.35, 1.28),
    },
    "SI_ROM": {
        "NORMAL": (-1.18, 2.94),
        "IMPAIRED": (9.24, 2.21),
        "ASSISTED_PREDEFINED": (-2.92, 2.77),
        "ASSISTED_OPTIMAL": (-1.60, 2.21),
    },
    "SI_TOA": {
        "NORMAL": (0.985, 0.003),
        "IMPAIRED": (0.754, 0.034),
        "ASSISTED_PREDEFINED": (0.926, 0.018),
        "ASSISTED_OPTIMAL": (0.957, 0.011),
    },
    "HPI": {
        "NORMAL": (1.0, 0.0),
        "IMPAIRED": (1.442, 0.073),
        "ASSISTED_PREDEFINED": (1.612, 0.131),
        "ASSISTED_OPTIMAL": (1.774, 0.138),
    },
}
PAPER_HIL_CYCLES = (312.0, 120.0)


def controller_table(study: str | Path, eval_cycles: int = 10) -> pd.DataFrame:
    """The controller's symmetry-error estimates per subject and condition (session logs):
    each condition episode's errors over its last ``eval_cycles`` gait cycles
    (:func:`gaitsym.analysis.metrics.episode_trace`), then the mean over the subject's
    episodes of that condition."""
    from gaitsym.analysis.study import discover_study, load_session

    rows = []
    for spec in discover_study(study).subjects:
        for sess in spec.sessions:
            if sess.log is None:
                continue
            trace = load_session(spec, sess.session, last_cycles=eval_cycles).trace
            trace = trace[trace["condition"] != ""]
            rows.append(trace.assign(subject=spec.id))
    if not rows:
        return pd.DataFrame(columns=["subject", "condition", *_CONTROLLER_COLUMNS])
    df = pd.concat(rows).rename(columns=_CONTROLLER_COLUMNS)
    return (
        df.groupby(["subject", "condition"], sort=False)[list(_CONTROLLER_COLUMNS.values())]
        .mean()
        .reset_index()
    )


_CONTROLLER_COLUMNS = {
    "e_theta_fle_deg": "SAP_fle",
    "e_varphi_fle_pct": "TAP_fle",
    "e_theta_ex_deg": "SAP_ex",
    "e_varphi_ex_pct": "TAP_ex",
    "f_mag_nm": "F_mag_nm",
}
"""episode_trace column -> the Table I metric it estimates (eqs. 43-44 on the controller's
own peaks and phases)."""


def mocap_table(study: str | Path) -> pd.DataFrame:
    """The lab's metrics per subject and condition from the C3D trials: exactly what
    ``gaitsym stats --subjects`` computes (:func:`gaitsym.analysis.study.compute_study`)."""
    from gaitsym.analysis.study import compute_study, discover_study

    return compute_study(discover_study(study)).table


def table_one(per_subject: pd.DataFrame) -> pd.DataFrame:
    """Mean +- SD over subjects per condition and metric, beside the paper's, and whether the
    simulated mean lies within the paper's mean +- 2 SD."""
    rows = []
    for metric, paper in PAPER_TABLE_I.items():
        if metric not in per_subject:
            continue
        for cond in CONDITIONS:
            v = per_subject.loc[per_subject.condition == cond, metric].dropna()
            if not len(v):
                continue
            pm, ps = paper[cond]
            mean, sd = float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else float("nan")
            rows.append(
                {
                    "metric": metric,
                    "condition": cond,
                    "sim_mean": mean,
                    "sim_sd": sd,
                    "paper_mean": pm,
                    "paper_sd": ps,
                    "within_2sd": bool(abs(mean - pm) <= 2 * ps + 1e-12),
                }
            )
    return pd.DataFrame(rows)


def hil_cycles(study: str | Path) -> pd.DataFrame:
    """Per subject: gait cycles of S2-2 + S2-3 and why the optimisation stopped."""
    from gaitsym.analysis.study import PROTOCOL_FILE, discover_study

    rows = []
    for spec in discover_study(study).subjects:
        p = json.loads((spec.folder / PROTOCOL_FILE).read_text())
        rows.append(
            {
                "subject": p["subject"],
                "cycles": p["hil"]["cycles_s2_2_s2_3"],
                "stop_reason": p["hil"]["stop_reason"],
                "k_theta": p["hil"]["optimum_k_theta"],
                "k_varphi": p["hil"]["optimum_k_varphi"],
            }
        )
    return pd.DataFrame(rows)


def objective_landscape(
    subject, k_theta, k_varphi, *, settle_cycles: int = 20, windows: int = 2, config=None
) -> pd.DataFrame:
    """O_AAN over the grid ``k_theta`` (N m/deg) x ``k_varphi`` (dimensionless) for one
    simulated ``subject`` (:func:`gaitsym.sim.subject.draw_subject`).

    Every grid point is a fresh session-2 walk (rope on, the subject's session-2 random
    stream) in mode ``fixed`` with those parameters: ``settle_cycles`` gait cycles to adapt
    (the ILC and the human), then ``windows`` consecutive HIL episodes, each scored exactly
    as the schedule scores one (O_AAN of the mean errors and F_mag over its last
    ``eval_cycles`` cycles). One row per point: the window means of the errors, F_mag, the
    three cost terms and the objective, and the objective's SD over the windows (its noise).
    ``config``: the controller to walk with, as ``StudyOptions.controller`` (default: the
    defaults); its impaired side and HIL seed are the subject's, as in a study.
    """
    from dataclasses import replace

    from gaitsym.control.controller import AANController
    from gaitsym.control.objective import objective_terms
    from gaitsym.errors import ConfigError
    from gaitsym.hardware.base import run
    from gaitsym.hardware.playback import TickCollector
    from gaitsym.sim.human import TICK_NS
    from gaitsym.sim.protocol import controller_config, session_hardware

    if settle_cycles < 0 or windows < 1:
        raise ConfigError(
            f"objective_landscape: settle_cycles = {settle_cycles}, windows = {windows}; "
            "expected settle_cycles >= 0 and windows >= 1"
        )
    base = controller_config(subject, config)
    hil = base.hil
    cycles = settle_cycles + windows * hil.cycles_per_episode
    # the controller's gait-cycle count starts after its oscillators lock: walk 15 % + 5 cycles more
    n_ticks = int(math.ceil((cycles * 1.15 + 5) * subject.stride_time_s / (TICK_NS * 1e-9)))
    rows = []
    for kt in k_theta:
        for kv in k_varphi:
            cfg = replace(base, mode="fixed", k_theta=float(kt), k_varphi=float(kv))
            rec = TickCollector()
            run(AANController(cfg), session_hardware(subject, 2, cfg, n_ticks), rec)
            # per completed gait cycle: what the HIL schedule scores
            per_cycle = [
                (t.e_theta_fle_deg, t.e_varphi_fle, t.f_mag_nm)
                for t in rec.rows
                if t.flags & FLAG_GAIT_CYCLE
            ]
            done = np.array(per_cycle[-windows * hil.cycles_per_episode :])
            if len(done) < windows * hil.cycles_per_episode:
                raise ConfigError(
                    f"objective_landscape: {subject.subject_id} completed {len(per_cycle)} gait "
                    f"cycles in {n_ticks} ticks; expected {cycles}"
                )
            scores = []
            for w in range(windows):
                ep = done[w * hil.cycles_per_episode : (w + 1) * hil.cycles_per_episode][
                    -hil.eval_cycles :
                ]
                m = ep.mean(axis=0)
                scores.append(
                    (m, objective_terms(float(m[0]), float(m[1]), float(m[2]), cfg.objective))
                )
            means = np.mean([m for m, _ in scores], axis=0)
            objs = [t.objective for _, t in scores]
            rows.append(
                {
                    "k_theta": float(kt),
                    "k_varphi": float(kv),
                    "e_theta_fle_deg": float(means[0]),
                    "e_varphi_fle": float(means[1]),
                    "f_mag_nm": float(means[2]),
                    "cost_spatial": float(np.mean([t.spatial for _, t in scores])),
                    "cost_temporal": float(np.mean([t.temporal for _, t in scores])),
                    "cost_assistance": float(np.mean([t.assistance for _, t in scores])),
                    "objective": float(np.mean(objs)),
                    "objective_sd": float(np.std(objs, ddof=1)) if windows > 1 else float("nan"),
                }
            )
    return pd.DataFrame(rows)
