"""What ``gaitsym replay`` writes: a per-tick table and an MCAP with the replay beside the log.

Both stream (memory does not grow with the log) and are atomic: they are written to a
temporary file that replaces the target only when the replay finished.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.control.config import to_toml
from gaitsym.control.controller import FLAG_EPISODE_END, ControllerConfig
from gaitsym.control.hil import EpisodeResult
from gaitsym.errors import InputError
from gaitsym.fileio import atomic_path
from gaitsym.hardware.base import NO_SEQ
from gaitsym.hardware.recording import TICK_FIELDS, episode_fields
from gaitsym.logs import topics
from gaitsym.replay.compare import same_rows


class TableWriter:
    """One row per replayed tick into ``.csv`` or ``.parquet``.

    Columns: ``time_s`` (seconds since the first tick), every TickOutput field, in a
    verified replay ``matches_log`` (all compared fields bit-identical to the logged tick),
    then the inputs the tick consumed: ``hip_left_deg``, ``hip_right_deg`` and, when the
    torque loop ran, ``theta_deg``, ``q_deg`` (NaN where the tick had no sample).
    Use as a context manager; call it with each chunk's columns.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in (".csv", ".parquet"):
            raise InputError(f"{self.path}: the table must end in .csv or .parquet")
        self.kind = suffix[1:]
        self._t0: int | None = None
        self._parquet: Any = None  # a pyarrow.parquet.ParquetWriter once the first rows come
        self._atomic = atomic_path(self.path)
        self._tmp: Path | None = None
        self._rows = 0

    def __enter__(self) -> TableWriter:
        self._tmp = self._atomic.__enter__()
        return self

    def __call__(
        self,
        replayed: dict[str, np.ndarray],
        logged: dict[str, np.ndarray] | None,
        inputs: dict[str, np.ndarray] | None = None,
    ) -> None:
        import pandas as pd

        t = replayed["t_ns"]
        if not len(t):
            return
        if self._t0 is None:
            self._t0 = int(t[0])
        frame = pd.DataFrame(
            {"time_s": (t - self._t0) * 1e-9, **{k: replayed[k] for k in TICK_FIELDS}}
        )
        if logged is not None:
            frame["matches_log"] = same_rows(logged, replayed)
        for name, values in (inputs or {}).items():
            frame[name] = values
        if self.kind == "csv":
            frame.to_csv(
                self._tmp, mode="w" if self._rows == 0 else "a", header=self._rows == 0, index=False
            )
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            if self._parquet is None:
                self._parquet = pq.ParquetWriter(self._tmp, table.schema)
            self._parquet.write_table(table)
        self._rows += len(frame)

    def __exit__(self, *exc: Any) -> None:
        if self._parquet is not None:
            self._parquet.close()
        self._atomic.__exit__(*exc)


def consumed_inputs(hw: Any, torque_loop: bool) -> dict[str, np.ndarray]:
    """The samples each tick of a playback consumed, in degrees (the table's input columns)."""
    nan = (0, 0, math.nan, math.nan)
    imu = np.array([nan if s is None else s for s in hw.imu], dtype=float).reshape(-1, 4)
    out = {"hip_left_deg": np.degrees(imu[:, 2]), "hip_right_deg": np.degrees(imu[:, 3])}
    if torque_loop:
        enc = np.array([nan if s is None else s for s in hw.enc], dtype=float).reshape(-1, 4)
        out.update(theta_deg=np.degrees(enc[:, 2]), q_deg=np.degrees(enc[:, 3]))
    return out


def consumed_seqs(hw: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per tick the IMU and encoder sequence numbers consumed (NO_SEQ for none)."""
    imu = np.array([NO_SEQ if s is None else s[0] for s in hw.imu], dtype=np.uint32)
    enc = np.array([NO_SEQ if s is None else s[0] for s in hw.enc], dtype=np.uint32)
    return imu, enc


def episode_batch(
    replayed: dict[str, np.ndarray], episodes: list[EpisodeResult]
) -> dict[str, np.ndarray] | None:
    """BoEpisode columns of the episodes that ended in these replayed ticks (stamped at the
    tick that ended each)."""
    if not episodes:
        return None
    ends = np.flatnonzero(replayed["flags"] & FLAG_EPISODE_END)
    eps = [
        episode_fields(e, int(replayed["t_ns"][i]), int(replayed["gait_cycle"][i]))
        for e, i in zip(episodes, ends)
    ]
    return {k: np.array([d[k] for d in eps]) for k in eps[0]}


def replay_session_info(
    session_info: dict[str, Any] | None, config: ControllerConfig, **extra: Any
) -> dict[str, Any]:
    """The SessionInfo of a file ``gaitsym replay`` writes: the source's session fields,
    mode "replay", the configuration that ran."""
    keep = (
        "stamp_ns",
        "session_id",
        "subject",
        "condition",
        "protocol_phase",
        "impaired_side",
        "body_mass_kg",
        "seed",
        "notes",
    )
    info = {k: v for k, v in (session_info or {}).items() if k in keep}
    for k in ("subject", "condition", "protocol_phase"):
        info.setdefault(k, "")
    info.update(extra)
    info.setdefault("impaired_side", config.impaired_side)
    info.update(mode="replay", controller_config_toml=to_toml(config))
    return info


class ReplayOutputLog:
    """A replay's MCAP output (``log``): sensor messages are held until the ticks after them
    are written (log-time order); the rest is written at a successful exit."""

    log: Any

    def __init__(self) -> None:
        self._held: dict[str, list[dict[str, np.ndarray]]] = {}

    def __exit__(self, *exc: Any) -> None:
        if exc[0] is None:
            rest = self._release(None)
            if rest:
                self.log.write_batch(rest)
        self.log.__exit__(*exc)

    def add_samples(self, topic: str, data: Any, columns: tuple[str, ...]) -> None:
        """Hold a block of sensor messages until the ticks after them are written."""
        self._held.setdefault(topic, []).append({c: np.asarray(data[c]) for c in columns})

    def _release(self, until_ns: int | None) -> dict[str, dict[str, np.ndarray]]:
        batch: dict[str, dict[str, np.ndarray]] = {}
        for topic, blocks in self._held.items():
            if not blocks:
                continue
            cols = {c: np.concatenate([b[c] for b in blocks]) for c in blocks[0]}
            cut = (
                len(cols["stamp_ns"])
                if until_ns is None
                else int(np.searchsorted(cols["stamp_ns"], until_ns, side="right"))
            )
            if cut:
                batch[topic] = {c: v[:cut] for c, v in cols.items()}
            self._held[topic] = (
                [{c: v[cut:] for c, v in cols.items()}] if cut < len(cols["stamp_ns"]) else []
            )
        return batch


class OpenLoopLogWriter(ReplayOutputLog):
    """An open-loop replay as a gaitsym session log: the inputs as the controller saw them
    (HipAngles, SeaState), the replayed ticks on ``/gaitsym/controller_tick`` and episodes on
    ``/gaitsym/bo_episode``, the configuration in SessionInfo. ``gaitsym replay`` of it is a
    verified replay (verdict ``match``): converting a foreign log is a side effect of
    replaying it. Stamps are the source's (a mapped log keeps its real times); SessionInfo's
    ``stamp_ns`` is the first sample's unless given. The file is created at the first write.
    """

    def __init__(self, path: str | Path, session_info: dict[str, Any]) -> None:
        super().__init__()
        self.path = path
        self.info = dict(session_info)
        self.log: Any = None

    def __enter__(self) -> OpenLoopLogWriter:
        return self

    def _open(self, stamp_ns: int) -> None:
        from gaitsym.logs.recorder import Recorder

        if self.log is None:
            self.info.setdefault("stamp_ns", max(stamp_ns, 0))
            self.log = Recorder(self.path, self.info, atomic=True)

    def add_samples(self, topic: str, data: Any, columns: tuple[str, ...]) -> None:
        """Hold a block of sensor messages until the ticks after them are written."""
        if len(data["stamp_ns"]):
            self._open(int(data["stamp_ns"][0]))
        super().add_samples(topic, data, columns)

    def add_ticks(
        self, replayed: dict[str, np.ndarray], hw: Any, episodes: list[EpisodeResult]
    ) -> None:
        """Write the replayed ticks (with the samples they consumed) and the held samples."""
        if not len(replayed["t_ns"]):
            return
        self._open(int(replayed["t_ns"][0]))
        batch = self._release(int(replayed["t_ns"][-1]))
        cols = {("stamp_ns" if k == "t_ns" else k): replayed[k] for k in TICK_FIELDS}
        cols["imu_seq"], cols["enc_seq"] = consumed_seqs(hw)
        batch[topics.TOPIC_CONTROLLER_TICK] = cols
        eps = episode_batch(replayed, episodes)
        if eps is not None:
            batch[topics.TOPIC_BO_EPISODE] = eps
        self.log.write_batch(batch)

    def __exit__(self, *exc: Any) -> None:
        if self.log is None:
            if exc[0] is not None:
                return
            self._open(0)
        super().__exit__(*exc)


class ReplayLogWriter(ReplayOutputLog):
    """An MCAP with the logged streams, ticks and BO episodes, plus the replayed ticks on
    ``/gaitsym/replay/controller_tick`` and replayed episodes on ``/gaitsym/replay/bo_episode``
    (open both side by side in Foxglove). Samples are held until the ticks that follow them
    are written, so the file stays in log-time order."""

    REPLAY_TICKS = "/gaitsym/replay/controller_tick"
    REPLAY_EPISODES = "/gaitsym/replay/bo_episode"

    def __init__(
        self, path: str | Path, session_info: dict[str, Any] | None, config: ControllerConfig
    ) -> None:
        from gaitsym.logs.recorder import Recorder

        super().__init__()
        self.log = Recorder(
            path,
            replay_session_info(session_info, config),
            atomic=True,
            extra_topics={
                self.REPLAY_TICKS: topics.TOPICS[topics.TOPIC_CONTROLLER_TICK],
                self.REPLAY_EPISODES: topics.TOPICS[topics.TOPIC_BO_EPISODE],
            },
        )

    def __enter__(self) -> ReplayLogWriter:
        return self

    def add_ticks(
        self,
        logged_all: dict[str, np.ndarray],
        logged: dict[str, np.ndarray],
        replayed: dict[str, np.ndarray],
        episodes: list[EpisodeResult],
    ) -> None:
        """Write the logged ticks, the replayed ones and the held messages up to them."""
        if not len(logged_all["stamp_ns"]):
            return
        batch = self._release(int(logged_all["stamp_ns"][-1]))
        batch[topics.TOPIC_CONTROLLER_TICK] = logged_all
        if len(replayed["t_ns"]):
            cols = {("stamp_ns" if k == "t_ns" else k): replayed[k] for k in TICK_FIELDS}
            cols.update(imu_seq=logged["imu_seq"], enc_seq=logged["enc_seq"])
            batch[self.REPLAY_TICKS] = cols
        eps = episode_batch(replayed, episodes)
        if eps is not None:
            batch[self.REPLAY_EPISODES] = eps
        self.log.write_batch(batch)
