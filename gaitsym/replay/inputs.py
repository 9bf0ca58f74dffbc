"""One input, replayed with the options every replay verb shares.

:class:`ReplayOptions` are the options of ``gaitsym replay`` that say how an input is
replayed (configuration, overrides, impaired side, a map file); ``gaitsym batch replay`` and
``gaitsym sweep`` apply the same options to every input. :func:`replay_file` replays one input
of any kind the replay verbs accept: an MCAP log (:func:`~gaitsym.replay.verified.replay_log`),
a CSV of hip angles (:func:`~gaitsym.replay.open_loop.replay_csv`), a rosbag2 folder
(``metadata.yaml`` beside its MCAP files) or, with a map, any ROS 2 / ROS 1 recording
(:func:`~gaitsym.replay.mapped.replay_mapped`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gaitsym.control.config import with_overrides
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import InputError
from gaitsym.replay.open_loop import replay_csv
from gaitsym.replay.result import ReplayResult
from gaitsym.replay.verified import replay_log
from gaitsym.vocabulary import SIDES, ProgressFn

ROSBAG2_METADATA = "metadata.yaml"
"""The file that makes a folder a rosbag2 bag."""


@dataclass(frozen=True)
class ReplayOptions:
    """How an input is replayed (the same for every input of a batch).

    ``config`` replaces the log's controller configuration; ``overrides`` (``section.key=value``)
    apply on top; ``impaired_side`` is the side to assume (an open-loop replay needs it when
    the input does not say it; an explicit override still wins). Any of them makes a verified
    replay counterfactual. ``map_path`` is the map file that says where the controller's
    inputs come from in a log of standard ROS messages (docs/your-logs.md).
    """

    config: ControllerConfig | None = None
    overrides: tuple[str, ...] = ()
    impaired_side: str | None = None
    map_path: str | Path | None = None

    def __post_init__(self) -> None:
        if self.impaired_side is not None and self.impaired_side not in SIDES:
            raise InputError(f"impaired side {self.impaired_side!r}: expected 'left' or 'right'")
        object.__setattr__(self, "overrides", tuple(self.overrides))

    def override_list(self, extra: Sequence[str] = ()) -> list[str]:
        """The overrides a replay applies, in order: ``overrides``, then ``extra`` (a sweep's
        combination), each later one winning."""
        return list(self.overrides) + list(extra)

    def check(self, extra: Sequence[str] = ()) -> ControllerConfig:
        """Apply the overrides to the configuration (or the defaults) once, so a bad key or
        value is one error before any input is read (ConfigError)."""
        side = [f"impaired_side={self.impaired_side}"] if self.impaired_side else []
        return with_overrides(self.config or ControllerConfig(), side + self.override_list(extra))


def is_rosbag2(path: Path) -> bool:
    """Whether ``path`` is a rosbag2 folder (it holds ``metadata.yaml``)."""
    return path.is_dir() and (path / ROSBAG2_METADATA).is_file()


def _bag_file(folder: Path) -> Path:
    """The MCAP file of a rosbag2 folder recorded in one file, uncompressed."""
    from gaitsym.logs.foreign import rosbag2_folder

    bag = rosbag2_folder(folder)
    files = bag.files if bag.storage == "mcap" else []
    if files and bag.compression is not None:
        raise InputError(
            f"{folder}: compressed by rosbag2 (zstd per {bag.compression}); the verified replay "
            "reads a gaitsym session log as gaitsym wrote it: replay the folder through a map "
            "file, or write an uncompressed copy first with rosbags-convert or `ros2 bag "
            "convert` (docs/your-logs.md)",
            option="map_path",
        )
    if not files:
        raise InputError(
            f"{folder}: a rosbag2 folder without an .mcap file holds no gaitsym session log; "
            "a recording of standard ROS messages (sqlite3 storage too) replays through a map "
            "file (docs/your-logs.md: how to get a starter map from the recording)",
            option="map_path",
        )
    if len(files) > 1:
        raise InputError(
            f"{folder}: a rosbag2 bag split over {len(files)} files; reading split bags as one "
            "log is not supported yet: replay each split file on its own"
        )
    return files[0]


def replay_file(
    path: str | Path,
    options: ReplayOptions | None = None,
    *,
    extra_overrides: Sequence[str] = (),
    table_path: str | Path | None = None,
    out_path: str | Path | None = None,
    progress: ProgressFn | None = None,
    keep_ticks: bool = True,
) -> ReplayResult:
    """Replay one input at ``path``: an MCAP log, a CSV of hip angles (``.csv``), a rosbag2 folder or,
    with ``options.map_path``, any ROS 2 / ROS 1 recording.

    Parameters
    ----------
    path
        The input.
    options
        How it is replayed (:class:`ReplayOptions`; default: the log's configuration).
    extra_overrides
        Overrides applied after the options' (a sweep's combination).
    table_path, out_path, progress, keep_ticks
        Those of :func:`~gaitsym.replay.verified.replay_log` (``progress`` is not called
        for a CSV, which is read at once).
    """
    options = options or ReplayOptions()
    p = Path(path)
    if not (p.is_file() or p.is_dir()):
        raise InputError(
            f"{p}: no such file; give an MCAP session log, a CSV of hip angles, or a ROS log "
            "with a map file"
        )
    overrides = options.override_list(extra_overrides)
    if p.suffix.lower() == ".csv":
        if options.map_path is not None:
            raise InputError(
                f"{p}: a map file applies to MCAP files, rosbag2 folders and ROS 1 bags, not a "
                "CSV (its columns are the hip angles)",
                option="map_path",
            )
        return replay_csv(
            p,
            config=options.config,
            overrides=overrides,
            table_path=table_path,
            out_path=out_path,
            impaired_side=options.impaired_side,
            keep_ticks=keep_ticks,
        )
    if options.map_path is None and p.is_dir():
        if not is_rosbag2(p):
            raise InputError(
                f"{p}: is a folder, not a rosbag2 bag; give an MCAP session log or a CSV of hip "
                "angles"
            )
        p = _bag_file(p)
    return replay_log(
        p,
        config=options.config,
        overrides=overrides,
        table_path=table_path,
        out_path=out_path,
        progress=progress,
        map_path=options.map_path,
        impaired_side=options.impaired_side,
        keep_ticks=keep_ticks,
    )
