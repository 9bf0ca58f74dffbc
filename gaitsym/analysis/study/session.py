"""One session log over its episodes (the paper's Fig. 5): the episode trace, the BO
observations and the GP/EI landscapes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from gaitsym.analysis import metrics as _m
from gaitsym.analysis.study.layout import SESSION_KEY, SubjectSpec, _read_protocol
from gaitsym.errors import InputError


@dataclass(frozen=True)
class SessionData:
    """A session log's episode trace, BO observations and BO configuration.

    ``subject``: the subject id; ``session``: the session number; ``log``: the MCAP file;
    ``trace``: one row per episode (:func:`gaitsym.analysis.metrics.episode_trace`, plus
    ``tau_hip_nm_per_kg`` where a trial recorded the episode); ``bo``: the logged BoEpisode
    messages, one row each; ``bayesopt``: the session controller's
    :class:`~gaitsym.control.bayesopt.BayesOptConfig`."""

    subject: str
    session: int
    log: str
    trace: pd.DataFrame  # metrics.episode_trace (+ tau_hip per episode where a trial exists)
    bo: pd.DataFrame  # BoEpisode rows
    bayesopt: Any  # gaitsym.control.bayesopt.BayesOptConfig of the session's controller


def load_session(
    spec: SubjectSpec,
    session: int = 2,
    trials: pd.DataFrame | None = None,
    *,
    last_cycles: int | None = None,
) -> SessionData:
    """Read one session log of ``spec`` into an episode trace; ``session``: which (default 2,
    the session with the optimisation).

    Episode boundaries come from protocol.json's ``episodes`` (ticks) when present, else the
    ticks' HIL episode numbers. ``trials`` (``StudyResult.trials``) adds the participation
    (:func:`with_participation`). ``last_cycles``: average each episode's errors over its last
    that many gait cycles only (:func:`gaitsym.analysis.metrics.episode_trace`).
    """
    from gaitsym.configfile import config_from_session
    from gaitsym.logs import TOPIC_BO_EPISODE, TOPIC_CONTROLLER_TICK, TOPIC_SESSION_INFO, read_log

    log = spec.log_for(session)
    if log is None:
        raise InputError(
            f"{spec.folder}: no log of session {session} (protocol.json 'sessions' "
            f"{SESSION_KEY.format(session=session)})"
        )
    data = read_log(log, topics=[TOPIC_CONTROLLER_TICK, TOPIC_BO_EPISODE, TOPIC_SESSION_INFO])
    if TOPIC_CONTROLLER_TICK not in data.topics:
        raise InputError(f"{log}: no {TOPIC_CONTROLLER_TICK} messages")
    ticks = data.topics[TOPIC_CONTROLLER_TICK].to_pandas()
    bo = (
        data.topics[TOPIC_BO_EPISODE].to_pandas()
        if TOPIC_BO_EPISODE in data.topics
        else pd.DataFrame(columns=["episode", "k_theta", "k_varphi", "objective"])
    )
    episodes = None
    proto = _read_protocol(spec.folder, [])
    if proto and isinstance(proto.get("episodes"), list):
        eps = [e for e in proto["episodes"] if isinstance(e, dict) and e.get("session") == session]
        if eps:
            episodes = pd.DataFrame(eps)
    trace = _m.episode_trace(ticks, episodes, bo, last_cycles=last_cycles)
    trace["tau_hip_nm_per_kg"] = math.nan
    if episodes is not None and "index" in episodes.columns and len(episodes) == len(trace):
        trace["phase_index"] = episodes["index"].to_numpy()
    cfg = config_from_session(data.session_info, str(log))
    out = SessionData(spec.id, session, str(log), trace, bo, None if cfg is None else cfg.bayesopt)
    return with_participation(out, trials) if trials is not None else out


def with_participation(session: SessionData, trials: pd.DataFrame) -> SessionData:
    """The ``session`` (:class:`SessionData`) with ``tau_hip_nm_per_kg`` per episode: the
    impaired side's mean peak hip flexion moment of the trial (in ``trials``,
    :attr:`~gaitsym.analysis.study.compute.StudyResult.trials`) that recorded the episode
    (matched by session, protocol phase and episode index; NaN for episodes without a
    trial)."""
    from dataclasses import replace

    trace = session.trace.copy()
    if len(trials) and "phase_index" in trace.columns:
        mine = trials[(trials.subject == session.subject) & (trials.session == session.session)]
        key = {(r.protocol_phase, r.episode): r.tau_hip_nm_per_kg for r in mine.itertuples()}
        trace["tau_hip_nm_per_kg"] = [
            key.get((p, int(i)), math.nan)
            for p, i in zip(trace["protocol_phase"], trace["phase_index"])
        ]
    return replace(session, trace=trace)


def session_landscapes(
    session: SessionData, hil_episodes: Sequence[int] | None = None, grid_points: int = 41
) -> list[dict[str, Any]]:
    """The GP objective and EI landscapes the optimiser saw at chosen HIL episodes of
    ``session`` (:class:`SessionData`): ``hil_episodes`` (default below), each on a
    ``grid_points`` x ``grid_points`` grid of (K_theta, K_varphi) over the search region
    (default 41).

    At HIL episode j the GP is fitted to the observations of episodes 0..j (exactly as the
    controller refits it, :meth:`gaitsym.control.bayesopt.BayesianOptimizer.landscape`);
    the returned dicts hold ``episode``, ``landscape``, the observations ``X``, ``y`` and the
    ``next`` gains the log recorded. Default episodes: the first one with a GP (5 initial
    points), the middle one and the last one of the optimisation.
    """
    from gaitsym.control.bayesopt import BayesianOptimizer, BayesOptConfig

    bo = session.bo.sort_values("episode")
    if "converged" in bo.columns and bo["converged"].astype(bool).any():
        # the optimisation ends at the first converged episode; later episodes hold the optimum
        last = int(bo.loc[bo["converged"].astype(bool), "episode"].iloc[0])
        bo = bo[bo["episode"] <= last]
    if len(bo) < 2:
        raise InputError(f"{session.log}: fewer than 2 BO episodes; no landscape to draw")
    eps = bo["episode"].astype(int).tolist()
    if hil_episodes is None:
        first = eps[min(4, len(eps) - 1)]
        hil_episodes = sorted({first, eps[(eps.index(first) + len(eps) - 1) // 2], eps[-1]})
    bad = [e for e in hil_episodes if e not in eps or eps.index(e) < 1]
    if bad:
        raise InputError(
            f"{session.log}: no BO landscape at episode(s) {bad}; choose among {eps[1]}..{eps[-1]}"
        )
    opt = BayesianOptimizer(session.bayesopt or BayesOptConfig())
    out = []
    for e in hil_episodes:
        upto = bo[bo["episode"] <= e]
        X = upto[["k_theta", "k_varphi"]].to_numpy(dtype=float)
        y = upto["objective"].to_numpy(dtype=float)
        row = upto.iloc[-1]
        out.append(
            {
                "episode": int(e),
                "landscape": opt.landscape(X, y, grid_points),
                "X": X,
                "y": y,
                "next": (float(row["next_k_theta"]), float(row["next_k_varphi"]))
                if "next_k_theta" in upto.columns
                else None,
            }
        )
    return out
