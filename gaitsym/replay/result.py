"""What a replay reports: the result object (its ``to_dict`` is the stable JSON) and the
summaries computed from the replayed ticks and episodes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from gaitsym._display import html_summary, short_repr
from gaitsym.control.controller import (
    FLAG_GAIT_CYCLE,
    FLAG_HIL_CONVERGED,
    MODES,
    PHASE_QUALITY_FLAGS,
    AANController,
    ControllerConfig,
)
from gaitsym.control.hil import EpisodeResult
from gaitsym.errors import GaitsymError
from gaitsym.logs import Damage
from gaitsym.replay.compare import Divergence, json_number

if TYPE_CHECKING:
    import pandas as pd

_SCALARS = (int, float, bool, str, "int", "float", "bool", "str")  # annotations or their text
EPISODE_COLUMNS = tuple(f.name for f in fields(EpisodeResult) if f.type in _SCALARS)
"""Columns of :attr:`ReplayResult.episode_table`: the scalar fields of
:class:`~gaitsym.control.hil.EpisodeResult`, in its order."""


@dataclass(frozen=True)
class Optimization:
    """Where the human-in-the-loop optimisation stopped (from the replayed episodes).

    ``converged``: whether the schedule stopped (else the log ended first); ``episodes`` and
    ``gait_cycles`` up to that point, and ``duration_s`` (s) from the start of the schedule;
    ``k_theta`` (N m/deg) and ``k_varphi`` (K_varphi, dimensionless): the optimum it chose
    (or the gains running when the log ended).
    """

    converged: bool
    episodes: int
    gait_cycles: int
    duration_s: float
    k_theta: float
    k_varphi: float

    def to_dict(self) -> dict[str, Any]:
        """The JSON ``optimization`` block; ``k_phi`` repeats ``k_varphi`` (deprecated alias)."""
        return {**vars(self), "k_phi": self.k_varphi}


@dataclass(frozen=True)
class ReplayResult:
    """Everything ``gaitsym replay`` reports (``to_dict`` is the stable JSON interface).

    - ``source``: the input replayed; ``source_kind``: ``mcap``, ``csv``, ``rosbag2``,
      ``rosbag2-sqlite3``, ``ros1-bag``; ``inputs``: with a map file (``map_path``), what each mapped input held;
    - ``verdict``: ``match`` (every tick bit-identical), ``diverged`` or ``open-loop``
      (nothing to compare); ``first_divergence`` (:class:`Divergence`, None without one) and
      ``max_abs_diff``: per compared field, the largest absolute difference;
    - ``ticks``: the replayed ticks; ``duration_s``: from the first to the last (s);
      ``gap_ticks``: logged ticks skipped because their samples are not in the log;
    - ``episodes``: the HIL episodes (:class:`gaitsym.control.hil.EpisodeResult`) and
      ``optimization`` (:class:`Optimization`, None without episodes);
      ``stride_frequency_hz``: per leg, the oscillators' final frequency;
    - ``damaged``: what was wrong with the input (None if intact); ``session_info``: the
      log's SessionInfo as a dict; ``counterfactual``: the configuration differs from the
      log's; ``torque_loop``: the encoders were there, so tau_m was computed; ``config``: the
      :class:`ControllerConfig` that ran;
    - ``notes``: what a reader should know (one line each); ``mode_reason``,
      ``replay_reason`` and ``side_reason``: where the mode, the kind of replay and the
      impaired side came from.
    """

    source: str
    verdict: str
    ticks: int
    duration_s: float
    first_divergence: Divergence | None
    max_abs_diff: dict[str, float]
    episodes: tuple[EpisodeResult, ...]
    optimization: Optimization | None
    stride_frequency_hz: dict[str, float]
    damaged: Damage | None
    gap_ticks: int
    session_info: dict[str, Any] | None
    counterfactual: bool
    torque_loop: bool
    config: ControllerConfig
    notes: tuple[str, ...] = ()
    mode_reason: str = ""
    replay_reason: str = ""
    source_kind: str = "mcap"
    inputs: tuple[dict[str, Any], ...] = ()
    map_path: str | None = None
    side_reason: str = ""
    asymmetry: dict[str, Any] = field(default_factory=dict)
    """:meth:`AsymmetryErrors.summary`: the mean absolute symmetry error over the replayed gait
    cycles."""

    phase_quality: dict[str, int] = field(default_factory=dict)
    """Replayed ticks per phase-quality bit (``PHASE_QUALITY_FLAGS`` names; the robust
    oscillator form sets them, the paper form never does)."""
    hip_correlation: float = math.nan
    """Correlation of the two hip-angle channels over the replayed samples (walking: about
    -0.9; positive means one channel is probably sign-inverted)."""
    kept_ticks: pd.DataFrame | None = field(default=None, repr=False, compare=False)
    """The per-tick rows (:attr:`tick_table`), None when the replay ran with
    ``keep_ticks=False``."""

    @property
    def tick_table(self) -> pd.DataFrame:
        """One row per replayed tick, the columns the replay's table file gets
        (:class:`~gaitsym.replay.outputs.TableWriter`: ``time_s``, every TickOutput field,
        ``matches_log`` in a verified replay, the consumed inputs ``hip_left_deg``,
        ``hip_right_deg`` and with the torque loop ``theta_deg``, ``q_deg``).

        GaitsymError when the replay ran with ``keep_ticks=False``."""
        if self.kept_ticks is None:
            raise GaitsymError(
                f"{self.source}: the replayed ticks were not kept (keep_ticks=False); replay "
                "with keep_ticks=True, or write them to a table file (table_path)",
                option="keep_ticks",
            )
        return self.kept_ticks

    @property
    def episode_table(self) -> pd.DataFrame:
        """One row per replayed HIL episode, :data:`EPISODE_COLUMNS` (``k_varphi`` is
        K_varphi; ``phase`` init | bo | hold)."""
        import pandas as pd

        return pd.DataFrame(
            [[getattr(e, c) for c in EPISODE_COLUMNS] for e in self.episodes],
            columns=list(EPISODE_COLUMNS),
        )

    def to_pandas(self, table: Literal["ticks", "episodes"] = "ticks") -> pd.DataFrame:
        """:attr:`tick_table` (``table="ticks"``) or :attr:`episode_table` (``"episodes"``).

        Parameters
        ----------
        table
            Which table: ``"ticks"`` (one row per replayed tick) or ``"episodes"``.
        """
        if table == "ticks":
            return self.tick_table
        if table == "episodes":
            return self.episode_table
        raise GaitsymError(f"table {table!r}: expected 'ticks' or 'episodes'", option="table")

    def _summary(self) -> list[tuple[str, Any]]:
        items: list[tuple[str, Any]] = [
            ("source", self.source),
            ("verdict", self.verdict),
            ("ticks", self.ticks),
            ("duration_s", round(self.duration_s, 3)),
            ("mode", self.mode),
            ("episodes", len(self.episodes)),
        ]
        if self.first_divergence is not None:
            d = self.first_divergence
            items.append(("first_divergence", f"tick {d.tick} {d.field}"))
        if self.optimization is not None:
            o = self.optimization
            items += [("converged", o.converged), ("k_theta", o.k_theta), ("k_varphi", o.k_varphi)]
        if self.damaged is not None:
            items.append(("damaged", self.damaged.reason))
        return items

    def __repr__(self) -> str:
        return short_repr("ReplayResult", self._summary())

    def _repr_html_(self) -> str:
        tables = [("episodes", self.episode_table)] if self.episodes else []
        return html_summary("ReplayResult", self._summary(), tables, self.notes)

    @property
    def mode(self) -> str:
        """The controller mode the replay started in (a verified replay follows the logged
        mode changes)."""
        return self.config.mode

    def to_dict(self) -> dict[str, Any]:
        dmg = None
        if self.damaged is not None:
            d = self.damaged
            dmg = {
                "reason": d.reason,
                "recovered_messages": d.recovered_messages,
                "bytes_read": d.bytes_read,
                "file_bytes": d.file_bytes,
                "expected_messages": d.expected_messages,
                "description": d.describe(),
            }
        info = self.session_info or {}
        return {
            "source": self.source,
            "verdict": self.verdict,
            "ticks": self.ticks,
            "duration_s": self.duration_s,
            "first_divergence": None
            if self.first_divergence is None
            else self.first_divergence.to_dict(),
            "max_abs_diff": {k: json_number(v) for k, v in self.max_abs_diff.items()},
            "episodes": [
                {
                    "index": e.index,
                    "k_theta": e.k_theta,
                    "k_varphi": e.k_varphi,
                    "k_phi": e.k_varphi,
                    "objective": json_number(e.objective),
                    "phase": e.phase,
                    "converged": e.converged,
                }
                for e in self.episodes
            ],
            "optimization": None if self.optimization is None else self.optimization.to_dict(),
            "stride_frequency_hz": {k: json_number(v) for k, v in self.stride_frequency_hz.items()},
            "damaged": dmg,
            "gap_ticks": self.gap_ticks,
            "counterfactual": self.counterfactual,
            "torque_loop": self.torque_loop,
            "oscillator_form": self.config.oscillator.form,
            "phase_quality": dict(self.phase_quality),
            "hip_correlation": json_number(self.hip_correlation),
            "session": {
                k: info.get(k)
                for k in (
                    "session_id",
                    "subject",
                    "condition",
                    "protocol_phase",
                    "impaired_side",
                    "mode",
                    "software_version",
                )
                if k in info
            },
            "notes": list(self.notes),
            "mode": self.mode,
            "mode_reason": self.mode_reason,
            "replay_reason": self.replay_reason,
            "source_kind": self.source_kind,
            "map": self.map_path,
            "inputs": list(self.inputs),
            "impaired_side": self.config.impaired_side,
            "impaired_side_reason": self.side_reason or "the configuration",
            "asymmetry": {
                k: v if isinstance(v, int) else json_number(v) for k, v in self.asymmetry.items()
            },
        }


class Milestones:
    """When the HIL schedule started and stopped, from the replayed ticks."""

    def __init__(self) -> None:
        self.hil_start_ns: int | None = None
        self.hil_stop_ns: int | None = None
        self.last_ns: int | None = None

    def update(self, replayed: dict[str, np.ndarray]) -> None:
        t = replayed["t_ns"]
        if not len(t):
            return
        self.last_ns = int(t[-1])
        if self.hil_start_ns is None:
            hil = np.flatnonzero(replayed["mode"] == MODES.index("hil"))
            if len(hil):
                self.hil_start_ns = int(t[hil[0]])
        if self.hil_stop_ns is None:
            done = np.flatnonzero(replayed["flags"] & FLAG_HIL_CONVERGED)
            if len(done):
                self.hil_stop_ns = int(t[done[0]])


ASYMMETRY_FIELDS = ("e_theta_fle_deg", "e_varphi_fle", "e_theta_ex_deg", "e_varphi_ex")
"""The controller's symmetry errors (eqs. 17-18), healthy minus impaired side."""


class AsymmetryErrors:
    """The mean absolute symmetry errors (eqs. 17-18) of a replay, one value per gait cycle.

    The controller updates its errors once per gait cycle (the tick flagged
    ``FLAG_GAIT_CYCLE``); cycles whose errors are not defined yet (fewer than N_s strides of
    both legs, NaN) are left out.
    """

    def __init__(self) -> None:
        self.sums = dict.fromkeys(ASYMMETRY_FIELDS, 0.0)
        self.cycles = 0

    def update(self, replayed: dict[str, np.ndarray]) -> None:
        at = (replayed["flags"] & FLAG_GAIT_CYCLE) != 0
        if not at.any():
            return
        values = {k: replayed[k][at] for k in ASYMMETRY_FIELDS}
        valid = np.logical_and.reduce([np.isfinite(v) for v in values.values()])
        self.cycles += int(valid.sum())
        for k, v in values.items():
            self.sums[k] += float(np.abs(v[valid]).sum())

    def summary(self) -> dict[str, Any]:
        """``gait_cycles`` (cycles averaged) and ``mean_abs_<field>`` (NaN without a cycle)."""
        out: dict[str, Any] = {"gait_cycles": self.cycles}
        for k in ASYMMETRY_FIELDS:
            out[f"mean_abs_{k}"] = self.sums[k] / self.cycles if self.cycles else float("nan")
        return out


class PhaseQuality:
    """Replayed ticks per phase-quality bit, and when the sign check first fired."""

    def __init__(self) -> None:
        self.counts = {name: 0 for name in PHASE_QUALITY_FLAGS}
        self.first_inverted_ns: int | None = None

    def update(self, replayed: dict[str, np.ndarray]) -> None:
        """Count the flags of a block of replayed ticks."""
        flags = np.asarray(replayed["flags"])
        for name, bit in PHASE_QUALITY_FLAGS.items():
            self.counts[name] += int(np.count_nonzero(flags & bit))
        if self.first_inverted_ns is None:
            hit = np.flatnonzero(flags & PHASE_QUALITY_FLAGS["sign_inverted"])
            if len(hit):
                self.first_inverted_ns = int(replayed["t_ns"][hit[0]])


class HipCorrelation:
    """Pearson correlation of the two hip channels, accumulated over sample blocks."""

    def __init__(self) -> None:
        self.sums = np.zeros(6)  # n, sum x, sum y, sum x^2, sum y^2, sum x y

    def add(self, left: np.ndarray, right: np.ndarray) -> None:
        """Add a block of simultaneous left and right samples (NaN pairs are skipped)."""
        ok = np.isfinite(left) & np.isfinite(right)
        x, y = np.asarray(left, dtype=float)[ok], np.asarray(right, dtype=float)[ok]
        self.sums += (len(x), x.sum(), y.sum(), x @ x, y @ y, x @ y)

    @property
    def r(self) -> float:
        """The correlation so far (NaN with fewer than two samples or a constant channel)."""
        n, sx, sy, sxx, syy, sxy = self.sums
        if n < 2:
            return math.nan
        vx, vy = sxx - sx * sx / n, syy - sy * sy / n
        if vx <= 0.0 or vy <= 0.0:
            return math.nan
        return float((sxy - sx * sy / n) / math.sqrt(vx * vy))


def quality_notes(
    quality: PhaseQuality, correlation: float, t0_ns: int | None, ticks: int
) -> list[str]:
    """Warnings about the phase's trustworthiness for the replay summary."""
    notes = []
    if correlation > 0.3:
        notes.append(
            f"WARNING the two hip-angle channels correlate positively (r = {correlation:+.2f}; "
            "walking legs move in antiphase, about -0.9): one channel is probably sign-inverted. "
            "The landmark signal theta_imp - theta_hlth (eq. 8) needs both hips flexion-positive"
        )
    if quality.first_inverted_ns is not None:
        at = (quality.first_inverted_ns - (t0_ns or 0)) * 1e-9
        notes.append(
            f"WARNING the controller's sign check flagged a sign-inverted hip channel from "
            f"t = {at:.1f} s ({quality.counts['sign_inverted']} ticks); no assistance while flagged"
        )
    untrusted = quality.counts["phase_untrusted"]
    if ticks and untrusted > 0.05 * ticks:
        notes.append(
            f"the phase was untrusted (no assistance, no gait cycle counted) in {untrusted} of "
            f"{ticks} ticks ({100.0 * untrusted / ticks:.1f} %): see phase_quality"
        )
    return notes


def stride_frequency(controller: AANController) -> dict[str, float]:
    """The stride frequency each leg's oscillator tracks at the end of the replay."""
    return {"left": controller.osc_left.frequency_hz, "right": controller.osc_right.frequency_hz}


def optimization_summary(
    episodes: list[EpisodeResult], controller: AANController, ms: Milestones
) -> Optimization | None:
    """Episodes, gait cycles and time from the start of the HIL schedule to its stop (or
    to the end of the log when it never stopped)."""
    if not episodes:
        return None
    hil = controller.hil
    done = [e for e in episodes if e.converged]
    last = done[0] if done else episodes[-1]
    stop_ns = ms.hil_stop_ns if done else ms.last_ns
    return Optimization(
        converged=bool(done),
        episodes=last.index + 1,
        gait_cycles=(last.index + 1) * hil.config.cycles_per_episode,
        duration_s=((stop_ns or 0) - (ms.hil_start_ns or 0)) * 1e-9,
        k_theta=float(last.next_k_theta if done else hil.params[0]),
        k_varphi=float(last.next_k_varphi if done else hil.params[1]),
    )
