"""C3D in and out: the only module of gaitsym that imports ezc3d.

:func:`read_c3d` returns a :class:`C3DTrial`: markers in metres (gaps and negative
residuals as NaN), every point with its label (``POINT:LABELS``, ``LABELS2``, ...), analogs,
events converted to frame indices, subject parameters (``PROCESSING`` / ``SUBJECTS``) and
force platforms in the global frame (SI units, COP masked below a vertical-force threshold).

Conventions (checked on the files in ``shared/data/real/c3d``):

* frame *index* ``i`` is 0-based into the arrays; the file's first frame has the C3D frame
  number ``first_frame`` (1-based, ``TRIAL:ACTUAL_START_FIELD`` or header word 4).
* an event at absolute time ``t`` (``EVENT:TIMES``, minutes*60 + seconds) lies at C3D frame
  ``round(t * rate) + 1`` and therefore at index ``round(t * rate) + 1 - first_frame``.
* force platform TYPE 2 and 4 are computed here, vectorised, with ezc3d's conventions
  (TYPE 2 ignores CAL_MATRIX, TYPE 4 applies it; the plate frame comes from CORNERS, the
  transducer origin is ``centre + R @ ORIGIN``); a test checks them against ezc3d's own
  ``extract_forceplat_data=True``. TYPE 1 and 3 use ezc3d's extraction directly.
* a plate that cannot be used (TYPE 0/5-7/99, damaged CORNERS/ORIGIN/CHANNEL/CAL_MATRIX,
  NaN scales, unknown units, no analog data, ...) is left out with a warning in
  ``C3DTrial.warnings``; the markers are still read. TYPE 2/4 channels labelled ``V`` are
  read as N and N mm when the centre of pressure then lies on the plate (``volt_channels``).
* EVENT:TIMES is read in its 2 x N, N x 2, flat-pair and seconds-only layouts.

:func:`write_c3d` writes markers, TYPE-2 force platforms, subject parameters and events
(the simulator's motion capture), atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym._display import html_summary, short_repr
from gaitsym.errors import ConfigError, InputError

__all__ = [
    "C3DTrial",
    "ForcePlate",
    "GaitEvent",
    "read_c3d",
    "write_c3d",
    "PlateChannels",
    "plate_rotation",
    "plate_with_wrench",
    "DEFAULT_COP_THRESHOLD_N",
]

DEFAULT_COP_THRESHOLD_N = 20.0

_LENGTH_TO_M = {
    "mm": 1e-3,
    "cm": 1e-2,
    "dm": 1e-1,
    "m": 1.0,
    "mete": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "in": 0.0254,
    "inch": 0.0254,
}
_FORCE_TO_N = {"n": 1.0, "kn": 1e3, "lbf": 4.4482216152605}
_MOMENT_TO_NM = {
    "nmm": 1e-3,
    "n.mm": 1e-3,
    "nm": 1.0,
    "n.m": 1.0,
    "ncm": 1e-2,
    "nmete": 1.0,
    "nmeter": 1.0,
    "nmetre": 1.0,
}


@dataclass(frozen=True)
class GaitEvent:
    """One event stored in the file (e.g. Vicon ``Foot Strike`` / ``Foot Off``)."""

    label: str
    context: str
    time_s: float
    frame_index: int


@dataclass(frozen=True)
class ForcePlate:
    """One force platform at the analog rate, global frame, SI units.

    ``wrench_origin_nm`` is the moment of the plate's reaction about the global origin
    (``COP x F + free moment``); it is continuous through unloading, so it is what gets
    filtered. ``cop_m`` and ``free_moment_nm`` are NaN where ``Fz < cop_threshold_n``.
    """

    index: int
    type: int  # C3D FORCE_PLATFORM:TYPE
    force_n: np.ndarray  # (n_analog, 3)
    wrench_origin_nm: np.ndarray  # (n_analog, 3)
    cop_m: np.ndarray  # (n_analog, 3), NaN below threshold
    free_moment_nm: np.ndarray  # (n_analog, 3), NaN below threshold
    corners_m: np.ndarray  # (4, 3)
    rotation: np.ndarray  # (3, 3) plate axes (columns) in the global frame
    cop_threshold_n: float

    @property
    def centre_m(self) -> np.ndarray:
        return self.corners_m.mean(axis=0)


@dataclass(frozen=True)
class C3DTrial:
    """Everything gaitsym uses from one C3D file."""

    path: str
    """The file read."""
    point_rate_hz: float
    """POINT:RATE: frames per second of the markers and model outputs."""
    analog_rate_hz: float
    """ANALOG:RATE: samples per second of the analog channels (force plates)."""
    first_frame: int
    """The number (1-based) of the file's first frame (the header's; see the module
    docstring)."""
    point_labels: tuple[str, ...]
    """The POINT labels, in the order of ``points``' second axis."""
    points: np.ndarray
    """(n_frames, n_points, 3) raw values in the file's units, NaN in gaps."""
    point_unit: str
    """POINT:UNITS of the markers (``mm`` or ``m``)."""
    length_to_m: float
    """The factor from ``point_unit`` to metres."""
    point_groups: dict[str, tuple[str, ...]]
    """ANGLES / FORCES / MOMENTS / POWERS / ... -> their point labels (the model outputs a file
    carries, e.g. Plug-in Gait's)."""
    point_group_units: dict[str, str]
    """Each point group's unit as the file states it (e.g. ``MOMENTS`` -> ``Nmm``)."""
    analog_labels: tuple[str, ...]
    """The ANALOG labels, in the order of ``analogs``' second axis."""
    analogs: np.ndarray
    """(n_analog_samples, n_channels): the analog channels as ezc3d returns them."""
    events: tuple[GaitEvent, ...]
    """The stored gait events (EVENT group), in time order."""
    subject: dict[str, Any]
    """Subject parameters the file carries (PROCESSING / SUBJECTS: mass, height, leg lengths,
    marker diameter, ...)."""
    plates: tuple[ForcePlate, ...]
    """The usable force plates (FORCE_PLATFORM): :class:`ForcePlate`, at the analog rate, in
    the global frame, SI units."""
    warnings: tuple[str, ...] = ()
    """Damage that was worked around (plates left out, events dropped)."""
    notes: tuple[str, ...] = ()
    """How something unusual was read (V-labelled plate channels, ...)."""
    _index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    """Internal: point label -> column of ``points`` (built by the reader)."""

    def point_group(self, label: str) -> str:
        """The POINT group ``label`` belongs to (``ANGLES``, ``MOMENTS``, ...), or
        ``markers`` for a point in none of them."""
        for group, labels in self.point_groups.items():
            if label in labels:
                return group
        return "markers"

    def to_pandas(self) -> Any:
        """The points in long format: one row per frame and point, columns ``frame``
        (0-based), ``time_s`` (since the first frame), ``point`` (its label), ``group``
        (:meth:`point_group`), ``x``, ``y``, ``z`` (raw values in the file's units, NaN
        where the point is missing) and ``unit`` (the point unit for markers, else the
        group's unit). docs/metrics.md ("Results as tables") lists the columns."""
        import pandas as pd

        n, k = self.points.shape[:2]
        groups = [self.point_group(label) for label in self.point_labels]
        units = [
            self.point_unit if g == "markers" else self.point_group_units.get(g, "") for g in groups
        ]
        xyz = self.points.reshape(n * k, 3).astype(float)
        return pd.DataFrame(
            {
                "frame": np.repeat(np.arange(n), k),
                "time_s": np.repeat(self.time_s, k),
                "point": np.tile(np.asarray(self.point_labels, dtype=object), n),
                "group": np.tile(np.asarray(groups, dtype=object), n),
                "x": xyz[:, 0],
                "y": xyz[:, 1],
                "z": xyz[:, 2],
                "unit": np.tile(np.asarray(units, dtype=object), n),
            }
        )

    def _summary(self) -> list[tuple[str, Any]]:
        return [
            ("path", self.path),
            ("frames", self.n_frames),
            ("point_rate_hz", self.point_rate_hz),
            ("analog_rate_hz", self.analog_rate_hz),
            ("points", len(self.point_labels)),
            ("analog_channels", len(self.analog_labels)),
            ("plates", len(self.plates)),
            ("events", len(self.events)),
            ("warnings", len(self.warnings)),
        ]

    def __repr__(self) -> str:
        return short_repr("C3DTrial", self._summary())

    def _repr_html_(self) -> str:
        return html_summary("C3DTrial", self._summary(), notes=[*self.warnings, *self.notes])

    def plate(self, index: int) -> ForcePlate:
        """The usable plate whose file index (0-based) is ``index``."""
        for p in self.plates:
            if p.index == index:
                return p
        raise KeyError(index)

    @property
    def n_frames(self) -> int:
        return int(self.points.shape[0])

    @property
    def time_s(self) -> np.ndarray:
        """Seconds since the file's first frame (frame index / point rate)."""
        return np.arange(self.n_frames) / self.point_rate_hz

    def has(self, label: str) -> bool:
        return label in self._index

    def point(self, label: str) -> np.ndarray:
        """Raw values of one point (file units: mm for markers, deg, N mm/kg ...)."""
        try:
            return self.points[:, self._index[label], :]
        except KeyError:
            raise InputError(
                f"{self.path}: point {label!r} is not in the file; labels present: "
                f"{', '.join(self.point_labels)}"
            ) from None

    def marker_m(self, label: str) -> np.ndarray:
        """A marker trajectory in metres, (n_frames, 3), NaN in gaps."""
        return self.point(label) * self.length_to_m

    def require(self, labels: list[str] | tuple[str, ...], why: str) -> None:
        """Raise one InputError naming every missing label and listing those present."""
        missing = [lab for lab in labels if lab not in self._index]
        if missing:
            raise InputError(
                f"{self.path}: {why} needs marker(s) {', '.join(missing)} which the file "
                f"lacks; labels present: {', '.join(self.point_labels)} "
                "(a marker-set file maps other names: docs/biomechanics.md)",
                option="marker_set",
            )


def _fail(path: str, what: str) -> InputError:
    return InputError(f"{path}: {what}")


def _check_bytes(path: str) -> int:
    """Validate the header and the parameter section length before ezc3d sees the file
    (ezc3d crashes the interpreter on a file cut inside its parameter section)."""
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror}); check the path") from None
    if size < 512:
        raise _fail(path, f"not a C3D file: {size} bytes, a C3D header alone is 512 bytes")
    with open(path, "rb") as fh:
        head = fh.read(512)
        param_block = head[0]
        if head[1] != 0x50 or param_block < 2:
            raise _fail(path, "not a C3D file: header byte 2 is not the C3D key 0x50")
        start = (param_block - 1) * 512
        if size < start + 4:
            raise _fail(
                path,
                f"truncated C3D file: {size} bytes, the parameter section "
                f"starts at byte {start}; recover the original file",
            )
        fh.seek(start)
        pblock = fh.read(4)
    n_blocks, processor = pblock[2], pblock[3]
    if processor not in (84, 85, 86):
        raise _fail(path, f"not a C3D file: processor type {processor} (expected 84, 85 or 86)")
    if size < start + n_blocks * 512:
        raise _fail(
            path,
            f"truncated C3D file: {size} bytes, but the parameter section "
            f"alone needs {start + n_blocks * 512}; recover the original file",
        )
    order = ">" if processor == 86 else "<"
    first, last = (
        int.from_bytes(head[k : k + 2], "big" if order == ">" else "little") for k in (6, 8)
    )
    return last - first + 1


def _value(params: dict, group: str, name: str, default: Any = None) -> Any:
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return default


def _strings(values: Any) -> list[str]:
    if values is None:
        return []
    return [str(v).strip() for v in values]


def _scalar(values: Any, default: float | None = None) -> float | None:
    arr = np.asarray(values if values is not None else [], dtype=float).ravel()
    return float(arr[0]) if arr.size else default


def _unit_factor(path: str, unit: str, table: dict[str, float], what: str) -> float:
    key = unit.strip().lower().replace(" ", "")
    if key in table:
        return table[key]
    raise _fail(path, f"unknown {what} unit {unit!r}; expected one of {sorted(table)}")


def _subject_parameters(params: dict) -> dict[str, Any]:
    subject: dict[str, Any] = {}
    for group in ("SUBJECTS", "PROCESSING"):
        grp = params.get(group)
        if not isinstance(grp, dict):
            continue
        for name, entry in grp.items():
            if name.startswith("__") or not isinstance(entry, dict) or "value" not in entry:
                continue
            val = entry["value"]
            if isinstance(val, list):
                subject[name] = val[0] if len(val) == 1 else list(val)
            else:
                arr = np.asarray(val)
                if arr.dtype.kind in "fiu":
                    subject[name] = float(arr.ravel()[0]) if arr.size == 1 else arr.tolist()
    return subject


def plate_rotation(corners: np.ndarray) -> np.ndarray:
    """Plate axes (columns) from CORNERS (4, 3): x = c1 - c2, y = c1 - c4, z = x cross y."""
    x = corners[0] - corners[1]
    y = corners[0] - corners[3]
    x = x / np.linalg.norm(x)
    z = np.cross(x, y)
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _finish_plate(
    index: int,
    ptype: int,
    force: np.ndarray,
    w_origin: np.ndarray,
    corners: np.ndarray,
    threshold_n: float,
) -> ForcePlate:
    """COP on the plate surface and free moment from F and the wrench about the origin."""
    rot = plate_rotation(corners)
    centre = corners.mean(axis=0)
    m_centre = w_origin - np.cross(centre, force)
    fl = force @ rot
    ml = m_centre @ rot
    low = ~(np.abs(force[:, 2]) >= threshold_n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x = np.where(low, 0.0, -ml[:, 1] / fl[:, 2])
        y = np.where(low, 0.0, ml[:, 0] / fl[:, 2])
    tz = ml[:, 2] - (x * fl[:, 1] - y * fl[:, 0])
    cop = centre + np.column_stack([x, y, np.zeros_like(x)]) @ rot.T
    free = np.outer(tz, rot[:, 2])
    cop[low] = np.nan
    free[low] = np.nan
    for arr in (force, w_origin, cop, free):
        arr.flags.writeable = False
    return ForcePlate(index, ptype, force, w_origin, cop, free, corners, rot, threshold_n)


_PLATE_ERRORS = (ValueError, TypeError, IndexError, KeyError, OverflowError, np.linalg.LinAlgError)
VOLT_CHANNELS = ("auto", "newton", "refuse")
# a plate outline side between 5 cm and 5 m (treadmill belts are ~1.7 m)
_PLATE_SIDE_M = (0.05, 5.0)
_VOLT_MIN_LOAD_N = 50.0  # below this peak Fz (read as N) a V-labelled plate is "never loaded"
_VOLT_COP_MARGIN_M = 0.05
_VOLT_COP_INSIDE = 0.95  # share of loaded samples whose COP must lie on the plate
_VOLT_COP_SPREAD_M = 0.005


def _int_array(values: Any) -> np.ndarray:
    """Integers of a parameter; non-finite entries become -1 (an impossible index/type)."""
    arr = np.asarray(values if values is not None else [], dtype=float).ravel()
    return np.where(np.isfinite(arr) & (np.abs(arr) < 2**31), arr, -1).astype(np.int64)


def _plate_columns(values: Any, rows: int) -> np.ndarray:
    """A FORCE_PLATFORM array (ORIGIN, CHANNEL) as (rows, n_plates); no plates when it does
    not fit (a flat array is in the file's order: one plate's ``rows`` values after another)."""
    arr = np.asarray(values if values is not None else [], dtype=float)
    if arr.size == 0 or arr.size % rows:
        return np.zeros((rows, 0))
    if arr.ndim == 2 and arr.shape[0] == rows:
        return arr
    return arr.reshape(-1, rows).T


def _corners(values: Any) -> np.ndarray:
    """FORCE_PLATFORM:CORNERS as (n_plates, 4, 3) in the file's length unit."""
    arr = np.asarray(values if values is not None else [], dtype=float)
    if arr.ndim == 3 and arr.shape[:2] == (3, 4):
        return arr.transpose(2, 1, 0)
    if arr.ndim == 2 and arr.shape[0] == 3 and arr.shape[1] % 4 == 0:
        return arr.reshape(3, 4, -1).transpose(2, 1, 0)
    if arr.size and arr.size % 12 == 0:
        return arr.reshape(-1, 4, 3)
    return np.zeros((0, 4, 3))


def _outline(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, str | None]:
    """The plate frame from CORNERS (4, 3) in metres, or a reason it is not a plate."""
    if not np.isfinite(corners).all():
        return np.eye(3), corners, "FORCE_PLATFORM:CORNERS holds NaN or infinite values"
    sides = np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1)
    lo, hi = _PLATE_SIDE_M
    if sides.min() < lo or sides.max() > hi:
        return (
            np.eye(3),
            corners,
            f"FORCE_PLATFORM:CORNERS give sides of {sides.min() * 1000:.0f}-"
            f"{sides.max() * 1000:.0f} mm (a plate is {lo * 1000:.0f}-{hi * 1000:.0f} mm a side)",
        )
    with np.errstate(all="ignore"):
        rot = plate_rotation(corners)
    if not (np.isfinite(rot).all() and abs(np.linalg.det(rot) - 1.0) < 1e-6):
        return np.eye(3), corners, "FORCE_PLATFORM:CORNERS do not span a plane"
    return rot, corners, None


def _cop_check(plate: ForcePlate) -> tuple[float, float, float]:
    """Peak Fz (N), share of loaded samples with the COP on the plate (+ margin) and the COP
    spread (m) of one plate read in physical units."""
    fz = np.abs(plate.force_n[:, 2])
    peak = float(np.nanmax(fz)) if np.isfinite(fz).any() else 0.0
    cop = plate.cop_m[np.isfinite(plate.cop_m[:, 0])]
    if not len(cop):
        return peak, 0.0, 0.0
    q = (cop - plate.centre_m) @ plate.rotation
    half = np.abs((plate.corners_m - plate.centre_m) @ plate.rotation).max(axis=0)
    inside = (np.abs(q[:, 0]) <= half[0] + _VOLT_COP_MARGIN_M) & (
        np.abs(q[:, 1]) <= half[1] + _VOLT_COP_MARGIN_M
    )
    spread = float(np.max(np.percentile(q[:, :2], 99, axis=0) - np.percentile(q[:, :2], 1, axis=0)))
    return peak, float(inside.mean()), spread


def _one_plate(
    i: int,
    ptype: int,
    corners_mm: np.ndarray,
    origin: np.ndarray,
    channels: np.ndarray,
    *,
    path: str,
    params: dict,
    analogs: np.ndarray,
    analog_labels: list[str],
    units: list[str],
    plen: float,
    ez_plate: Any,
    threshold_n: float,
    volt_channels: str,
) -> tuple[ForcePlate | None, str | None, str | None]:
    """(plate, reason it is not usable, note) for force platform ``i`` (0-based)."""
    if ptype not in (1, 2, 3, 4):
        return (
            None,
            f"TYPE {ptype}; gaitsym reads TYPE 1-4 only (5-7 are unsupported by ezc3d); "
            "export the plate as TYPE 2 or 4",
            None,
        )
    rot, corners, why = _outline(corners_mm * plen)
    if why:
        return None, why, None
    if not np.isfinite(origin).all():
        return None, "FORCE_PLATFORM:ORIGIN holds NaN or infinite values", None
    if ptype == 3 and not np.any(origin[:2]):
        return (
            None,
            "TYPE 3 with FORCE_PLATFORM:ORIGIN a = b = 0: the sensor offsets are missing, so "
            "moments and COP cannot be computed; enter the plate's sensor offsets in ORIGIN",
            None,
        )
    if ptype in (1, 3):
        if ez_plate is None:
            return None, "ezc3d cannot extract this plate (damaged FORCE_PLATFORM parameters)", None
        uf, um = str(ez_plate["unit_force"]), str(ez_plate["unit_moment"])
        f_scale = _FORCE_TO_N.get(uf.strip().lower().replace(" ", ""))
        m_scale = _MOMENT_TO_NM.get(um.strip().lower().replace(" ", ""))
        if f_scale is None or m_scale is None:
            return None, f"unknown force/moment units {uf!r} / {um!r}", None
        force = np.ascontiguousarray(ez_plate["force"].T) * f_scale
        # ezc3d's moment is about the plate centre, in the global frame
        centre = np.asarray(ez_plate["corners"], dtype=float).T.mean(axis=0) * plen
        w_origin = np.ascontiguousarray(ez_plate["moment"].T) * m_scale + np.cross(centre, force)
        if not np.isfinite(force).any():
            return None, "its force is NaN in every sample (ANALOG:SCALE or OFFSET damaged)", None
        return _finish_plate(i, ptype, force, w_origin, corners, threshold_n), None, None
    if channels.size < 6 or channels[:6].min() < 1 or channels[:6].max() > analogs.shape[1]:
        return (
            None,
            f"FORCE_PLATFORM:CHANNEL {channels[:6].tolist()} outside the "
            f"{analogs.shape[1]} analog channels",
            None,
        )
    ch = channels[:6] - 1
    raw = analogs[:, ch]
    names = ", ".join(
        analog_labels[c] if c < len(analog_labels) and analog_labels[c] else f"#{c + 1}" for c in ch
    )
    if not np.isfinite(raw).any(axis=0).all():
        dead = [int(c) + 1 for c, ok in zip(ch, np.isfinite(raw).any(axis=0)) if not ok]
        return (
            None,
            f"analog channel(s) {dead} are NaN in every sample (ANALOG:SCALE, OFFSET or "
            "GEN_SCALE damaged)",
            None,
        )
    if ptype == 4:
        cal = np.asarray(_value(params, "FORCE_PLATFORM", "CAL_MATRIX", []), dtype=float)
        if cal.size < 36 * (i + 1):
            return None, "TYPE 4 but FORCE_PLATFORM:CAL_MATRIX is missing", None
        # ezc3d gives CAL_MATRIX as (6, 6, n_plates); outputs = CAL @ channels
        mat = cal[:, :, i] if cal.ndim == 3 else cal.ravel()[36 * i : 36 * (i + 1)].reshape(6, 6)
        if not np.isfinite(mat).all():
            return None, "FORCE_PLATFORM:CAL_MATRIX holds NaN or infinite values", None
        raw = raw @ mat.T
    labelled = [units[c] if c < len(units) else "N" for c in ch]
    volts = [k for k, u in enumerate(labelled) if u.strip().lower() in ("v", "volt", "volts")]
    scales = []
    for k, u in enumerate(labelled):
        table = _FORCE_TO_N if k < 3 else _MOMENT_TO_NM
        if k in volts:
            scales.append(1.0 if k < 3 else 1e-3)  # read as N and N mm (Vicon's convention)
            continue
        key = u.strip().lower().replace(" ", "")
        if key not in table:
            return (
                None,
                f"unknown {'force' if k < 3 else 'moment'} unit {u!r} on channel {ch[k] + 1} "
                f"({names.split(', ')[k]}); expected one of {sorted(table)} (or V)",
                None,
            )
        scales.append(table[key])
    if volts and volt_channels == "refuse":
        return (
            None,
            f"channel(s) {names} labelled V (volts): the amplifier calibration is not in the "
            "file (reading V-labelled plate channels as N and N mm is an option)",
            None,
        )
    sensor = corners.mean(axis=0) + rot @ (origin * plen)
    scaled = raw * np.asarray(scales)
    force = scaled[:, :3] @ rot.T
    w_origin = scaled[:, 3:6] @ rot.T + np.cross(sensor, force)
    plate = _finish_plate(i, ptype, force, w_origin, corners, threshold_n)
    note = None
    if volts:
        peak, inside, spread = _cop_check(plate)
        ok = (
            peak >= _VOLT_MIN_LOAD_N and inside >= _VOLT_COP_INSIDE and spread >= _VOLT_COP_SPREAD_M
        )
        if volt_channels == "auto" and not ok:
            if peak < _VOLT_MIN_LOAD_N:
                return (
                    None,
                    f"channels {names} labelled V and, read as N, never loaded (peak Fz "
                    f"{peak:.2g}): volts without the amplifier calibration, not used (reading "
                    "them as N and N mm anyway is an option)",
                    None,
                )
            return (
                None,
                f"channels {names} labelled V; read as N and N mm the centre of pressure "
                f"lies on the plate in only {100 * inside:.0f}% of the loaded samples, so "
                "they are volts: not used (reading them as N and N mm anyway is an option)",
                None,
            )
        note = (
            f"force platform {i + 1}: channels {names} are labelled V but their ANALOG:SCALE "
            f"gives physical units (peak Fz {peak:.0f} N, centre of pressure on the plate in "
            f"{100 * inside:.0f}% of loaded samples): read as N and N mm"
            + (" (as asked)" if volt_channels == "newton" else "")
        )
    return plate, None, note


def _plates(
    path: str,
    params: dict,
    analogs: np.ndarray,
    analog_labels: list[str],
    rates: tuple[float, float],
    reread,
    threshold_n: float,
    volt_channels: str,
) -> tuple[tuple[ForcePlate, ...], list[str], list[str]]:
    """The usable force platforms, the warnings about the others and notes."""
    warnings: list[str] = []
    notes: list[str] = []
    used = _scalar(_value(params, "FORCE_PLATFORM", "USED"), 0.0)
    if used is None or not np.isfinite(used) or used == 0:
        return (), warnings, notes
    n_used = int(used) if abs(used) < 2**31 else -1
    if n_used < 0 or n_used != used:
        warnings.append(
            f"FORCE_PLATFORM:USED is {used:g} (not a plate count): no force platform read, "
            "moments not computed"
        )
        return (), warnings, notes
    types = _int_array(_value(params, "FORCE_PLATFORM", "TYPE"))
    corners_all = _corners(_value(params, "FORCE_PLATFORM", "CORNERS"))
    origin_all = _plate_columns(_value(params, "FORCE_PLATFORM", "ORIGIN"), 3)
    ch_raw = np.asarray(_value(params, "FORCE_PLATFORM", "CHANNEL", []))
    rows = ch_raw.shape[0] if ch_raw.ndim == 2 and ch_raw.shape[0] >= 6 else 6
    channels = _int_array(_plate_columns(ch_raw, rows)).reshape(rows, -1)
    present = min(types.size, corners_all.shape[0], origin_all.shape[1], channels.shape[1])
    if n_used > present:
        warnings.append(
            f"FORCE_PLATFORM:USED is {n_used} but TYPE/CORNERS/ORIGIN/CHANNEL describe "
            f"{present} plate(s): plate(s) {present + 1}-{n_used} ignored"
        )
        n_used = present
    if n_used == 0:
        return (), warnings, notes
    rate, a_rate = rates
    if analogs.shape[0] == 0 or not a_rate > 0:
        warnings.append(
            f"{n_used} force platform(s) declared but the file holds no analog samples "
            f"(ANALOG:RATE {a_rate:g} Hz, {analogs.shape[1]} channels): no ground reaction, "
            "moments not computed"
        )
        return (), warnings, notes
    if rate > 0 and abs(a_rate / rate - round(a_rate / rate)) > 1e-6:
        warnings.append(
            f"analog rate {a_rate:g} Hz is not an integer multiple of the point rate "
            f"{rate:g} Hz: force platforms not used, moments not computed"
        )
        return (), warnings, notes
    units = _strings(_value(params, "ANALOG", "UNITS"))
    point_units = _strings(_value(params, "POINT", "UNITS"))
    plen = _LENGTH_TO_M.get((point_units[0] if point_units else "mm").strip().lower(), 1e-3)
    ez_plates = None
    if any(t in (1, 3) for t in types[:n_used]):
        try:
            ez_plates = reread()
        except InputError:
            ez_plates = None
    out = []
    for i in range(n_used):
        try:
            ez = ez_plates[i] if ez_plates is not None and i < len(ez_plates) else None
            plate, why, note = _one_plate(
                i,
                int(types[i]),
                corners_all[i],
                origin_all[:, i],
                channels[:, i],
                path=path,
                params=params,
                analogs=analogs,
                analog_labels=analog_labels,
                units=units,
                plen=plen,
                ez_plate=ez,
                threshold_n=threshold_n,
                volt_channels=volt_channels,
            )
        except _PLATE_ERRORS:
            plate, why, note = None, "its FORCE_PLATFORM parameters are damaged", None
        if why:
            warnings.append(f"force platform {i + 1} not used: {why}")
        if note:
            notes.append(note)
        if plate is not None:
            out.append(plate)
    return tuple(out), warnings, notes


def _declared_data_bytes(header: dict, params: dict, n_frames: int) -> int:
    scale = _scalar(_value(params, "POINT", "SCALE"), -1.0)
    word = 4 if scale is not None and scale < 0 else 2
    n_points = int(_scalar(_value(params, "POINT", "USED"), 0) or 0)
    n_analog = int(header["analogs"]["size"])
    ratio = (
        int(round(header["analogs"]["frame_rate"] / header["points"]["frame_rate"]))
        if header["points"]["frame_rate"] > 0
        else 0
    )
    start = int(_scalar(_value(params, "POINT", "DATA_START"), 0) or 0)
    return (start - 1) * 512 + n_frames * (4 * n_points + n_analog * ratio) * word


def _split_fixed(values: list[str], n: int) -> list[str]:
    """Labels stored as one flat character array (fixed width) split into ``n`` labels."""
    if n > 1 and len(values) == 1 and len(values[0]) >= n:
        text = values[0]  # the last label's padding may have been stripped
        width = -(-len(text) // n)
        if width * n - len(text) < width:
            return [text[k * width : (k + 1) * width].strip() for k in range(n)]
    return values


def _event_times(raw: Any, n_expected: int) -> np.ndarray | None:
    """EVENT:TIMES as (2, n): minutes and seconds. 2 x N (ezc3d's usual), N x 2, flat
    (minutes, seconds) pairs in the file's order, or flat seconds only."""
    try:
        times = np.asarray(raw if raw is not None else [], dtype=float)
    except (TypeError, ValueError):
        return None
    if times.size == 0:
        return np.zeros((2, 0))
    if times.ndim == 2 and times.shape[0] == 2:
        return times
    if times.ndim == 2 and times.shape[1] == 2:
        return times.T
    flat = times.ravel()
    if n_expected and flat.size == n_expected:
        return np.vstack([np.zeros(flat.size), flat])  # seconds only
    if flat.size % 2 == 0:
        return flat.reshape(-1, 2).T
    return np.vstack([np.zeros(flat.size), flat])


def _events(
    params: dict, rate: float, first: int, n_frames: int
) -> tuple[tuple[GaitEvent, ...], list[str]]:
    """The stored events (sorted by time) and warnings about those that cannot be read."""
    warnings: list[str] = []
    used_v = _scalar(_value(params, "EVENT", "USED"), None)
    used = int(used_v) if used_v is not None and np.isfinite(used_v) and 0 <= used_v < 1e6 else None
    labels = _strings(_value(params, "EVENT", "LABELS"))
    n_hint = used if used is not None else len(labels)
    labels = _split_fixed(labels, n_hint)
    contexts = _split_fixed(_strings(_value(params, "EVENT", "CONTEXTS")), n_hint)
    times = _event_times(_value(params, "EVENT", "TIMES", []), n_hint)
    if times is None:
        warnings.append("EVENT:TIMES is not numeric: the stored events are ignored")
        return (), warnings
    n = times.shape[1]
    if n and not labels:
        warnings.append(f"EVENT:TIMES holds {n} event(s) but EVENT:LABELS is empty: ignored")
        return (), warnings
    n = min(n, len(labels)) if used is None else min(n, len(labels), used)
    events: list[GaitEvent] = []
    bad: list[int] = []
    for j in range(n):
        t = 60.0 * times[0, j] + times[1, j]
        if not (np.isfinite(t) and 0.0 <= t < 1e6):
            bad.append(j + 1)
            continue
        idx = int(round(t * rate)) + 1 - first if rate > 0 else -1
        ctx = contexts[j] if j < len(contexts) else ""
        events.append(GaitEvent(labels[j], ctx, float(t), idx))
    if bad:
        warnings.append(
            f"EVENT:TIMES of stored event(s) {_list(bad)} are NaN, infinite or negative: "
            "those events are ignored"
        )
    events.sort(key=lambda e: (e.time_s, e.context, e.label))
    return tuple(events), warnings


def _list(items: list[int], limit: int = 8) -> str:
    shown = ", ".join(str(x) for x in items[:limit])
    return shown + (f" (+{len(items) - limit} more)" if len(items) > limit else "")


MAX_POINT_RATE_HZ = 10_000.0
MAX_ANALOG_RATE_HZ = 1_000_000.0
MIN_FRAMES = 3


def read_c3d(
    path: str | os.PathLike,
    *,
    cop_threshold_n: float = DEFAULT_COP_THRESHOLD_N,
    require_point_rate: bool = True,
    volt_channels: str = "auto",
) -> C3DTrial:
    """Read a C3D file into a :class:`C3DTrial` (raises :class:`InputError` on unusable
    input; force platforms that cannot be used are left out with a warning in
    ``C3DTrial.warnings``). ``volt_channels``: how TYPE 2/4 plate channels labelled ``V``
    are read: ``auto`` as N and N mm when the centre of pressure then lies on the plate
    (else not used), ``newton`` as N and N mm, ``refuse`` not used.

    ``path``: the C3D file. ``cop_threshold_n`` (N, default 20, in [0, 10000)): where a
    plate's vertical force is below it, its centre of pressure and free moment are NaN.
    ``require_point_rate`` (default True): refuse a file whose POINT:RATE is not in
    (0, 10 kHz] or that holds fewer than 3 frames; False reads it anyway (to inspect it)."""
    import ezc3d

    spath = str(path)
    if not (isinstance(cop_threshold_n, (int, float)) and 0 <= cop_threshold_n < 1e4):
        raise ConfigError(f"cop_threshold_n must be in [0, 10000) N, found {cop_threshold_n!r}")
    if volt_channels not in VOLT_CHANNELS:
        raise ConfigError(
            f"volt_channels must be one of {', '.join(VOLT_CHANNELS)}, found {volt_channels!r}"
        )
    if not Path(spath).is_file():
        raise _fail(spath, "no such file; check the path")
    header_frames = _check_bytes(spath)
    try:
        c = ezc3d.c3d(spath)
    except Exception:  # the C++ reader's messages are not for users: say what is damaged
        raise _fail(
            spath,
            "not a readable C3D file: ezc3d cannot parse its parameter or data section "
            "(damaged or not C3D); recover the original file",
        ) from None
    header = c["header"]
    params = c["parameters"]
    rate = float(header["points"]["frame_rate"])
    a_rate = float(header["analogs"]["frame_rate"])
    if require_point_rate and not (np.isfinite(rate) and 0 < rate <= MAX_POINT_RATE_HZ):
        raise _fail(
            spath,
            f"POINT:RATE is {rate:g} Hz; a trial needs a point rate in (0, "
            f"{MAX_POINT_RATE_HZ:g}] Hz (a damaged header, or re-export the file with its "
            "capture rate)",
        )
    warnings: list[str] = []
    if not (np.isfinite(a_rate) and 0 <= a_rate <= MAX_ANALOG_RATE_HZ):
        warnings.append(
            f"ANALOG:RATE is {a_rate:g} Hz (expected 0-{MAX_ANALOG_RATE_HZ:g}): the analog "
            "channels and force platforms are not used"
        )
        a_rate = 0.0
    scale = _scalar(_value(params, "POINT", "SCALE"), None)
    if scale is not None and not (np.isfinite(scale) and scale != 0):
        raise _fail(
            spath,
            f"POINT:SCALE is {scale:g}: the parameter is damaged (its sign tells float from "
            "integer data and its size scales integer data); recover the original file",
        )
    points_raw = np.asarray(c["data"]["points"])
    n_frames = header_frames
    end_field = _int_array(_value(params, "TRIAL", "ACTUAL_END_FIELD", []))
    start_field = _int_array(_value(params, "TRIAL", "ACTUAL_START_FIELD", []))
    if end_field.size == 2 and start_field.size == 2:
        words = lambda w: int(w[0] & 0xFFFF) + 65536 * int(w[1] & 0xFFFF)
        n_frames = max(n_frames, words(end_field) - words(start_field) + 1)
    if rate > 0:
        expected = _declared_data_bytes(header, params, n_frames)
        size = os.path.getsize(spath)
        if size < expected:
            raise _fail(
                spath,
                f"truncated C3D file: {size} bytes but the header declares "
                f"{n_frames} frames needing {expected} bytes "
                f"(only {points_raw.shape[2]} frames readable); "
                "recover the original file",
            )
    if require_point_rate and points_raw.shape[2] < MIN_FRAMES:
        raise _fail(
            spath,
            f"the file holds {points_raw.shape[2]} frame(s) (header frames "
            f"{header['points']['first_frame'] + 1}-{header['points']['last_frame'] + 1}); a "
            f"trial needs at least {MIN_FRAMES}",
        )
    labels: list[str] = []
    key = "LABELS"
    k = 1
    while key in params["POINT"]:
        labels += _strings(params["POINT"][key]["value"])
        k += 1
        key = f"LABELS{k}"
    n_points = points_raw.shape[1]
    labels = labels[:n_points] + [f"POINT{j + 1}" for j in range(len(labels), n_points)]
    points = np.transpose(points_raw[:3], (2, 1, 0)).astype(float)
    residuals = np.asarray(c["data"]["meta_points"]["residuals"])
    if residuals.size:
        gaps = residuals[0].T < 0
        points[gaps] = np.nan
    points[~np.isfinite(points)] = np.nan
    units = _strings(_value(params, "POINT", "UNITS")) or ["mm"]
    unit = units[0] or "mm"
    length_to_m = _unit_factor(spath, unit, _LENGTH_TO_M, "POINT:UNITS length")
    groups: dict[str, tuple[str, ...]] = {}
    group_units: dict[str, str] = {}
    for g in ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "MODELED_MARKERS"):
        vals = _strings(_value(params, "POINT", g))
        if vals:
            groups[g] = tuple(vals)
        u = _strings(_value(params, "POINT", g[:-1] + "_UNITS"))
        if u:
            group_units[g] = u[0]
    analog_raw = np.asarray(c["data"]["analogs"])
    analogs = np.ascontiguousarray(analog_raw[0].T) if analog_raw.size else np.zeros((0, 0))
    if a_rate == 0.0:
        analogs = np.zeros((0, analogs.shape[1] if analogs.ndim == 2 else 0))
    analog_labels = _strings(_value(params, "ANALOG", "LABELS"))
    first = int(header["points"]["first_frame"]) + 1
    events, ev_warnings = _events(params, rate, first, points.shape[0])
    warnings += ev_warnings

    def reread():
        try:
            return ezc3d.c3d(spath, extract_forceplat_data=True)["data"]["platform"]
        except Exception:
            raise _fail(spath, "ezc3d cannot extract the force platforms") from None

    plates, plate_warnings, notes = _plates(
        spath,
        params,
        analogs,
        analog_labels,
        (rate, a_rate),
        reread,
        cop_threshold_n,
        volt_channels,
    )
    warnings += plate_warnings
    points.flags.writeable = False
    analogs.flags.writeable = False
    index: dict[str, int] = {}
    for j, lab in enumerate(labels):
        index.setdefault(lab, j)
    return C3DTrial(
        path=spath,
        point_rate_hz=rate,
        analog_rate_hz=a_rate,
        first_frame=first,
        point_labels=tuple(labels),
        points=points,
        point_unit=unit,
        length_to_m=length_to_m,
        point_groups=groups,
        point_group_units=group_units,
        analog_labels=tuple(analog_labels),
        analogs=analogs,
        events=events,
        subject=_subject_parameters(params),
        plates=plates,
        warnings=tuple(warnings),
        notes=tuple(notes),
        _index=index,
    )


@dataclass(frozen=True)
class PlateChannels:
    """One TYPE-2 force platform to write: its six analog channels (Fx Fy Fz in N, Mx My Mz
    in N mm, in plate axes about the transducer origin), CORNERS (4, 3) and ORIGIN (3,) in mm."""

    channels: np.ndarray
    corners_mm: np.ndarray
    origin_mm: np.ndarray


def write_c3d(
    path: str | os.PathLike,
    *,
    point_rate_hz: float,
    markers_mm: dict[str, np.ndarray],
    analog_rate_hz: float,
    plates: list[PlateChannels],
    subject_name: str,
    processing: dict[str, float],
    events: Sequence[tuple[float, str, str]] = (),
    description: str = "",
) -> None:
    """Write a C3D (markers (frames, 3) in mm with residual 0, TYPE-2 plates, SUBJECTS and
    PROCESSING parameters, events as (time_s, context, label)) through a temporary file."""
    import ezc3d

    from gaitsym.fileio import atomic_path

    names = list(markers_mm)
    nf = len(next(iter(markers_mm.values())))
    c3d = ezc3d.c3d()
    pts = np.zeros((4, len(names), nf))
    for i, name in enumerate(names):
        pts[:3, i, :] = np.asarray(markers_mm[name]).T
    pts[3] = 0.0  # residual 0: a reconstructed marker
    c3d["parameters"]["POINT"]["RATE"]["value"] = [point_rate_hz]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = names
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c3d["data"]["points"] = pts
    n = plates[0].channels.shape[0]
    analog = np.zeros((1, 6 * len(plates), n))
    labels, units, channels = [], [], []
    for k, plate in enumerate(plates):
        analog[0, 6 * k : 6 * k + 6, :] = plate.channels.T
        labels += [f"{q}{k + 1}" for q in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
        units += ["N"] * 3 + ["Nmm"] * 3
        channels.append(list(range(6 * k + 1, 6 * k + 7)))
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate_hz]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = labels
    c3d["parameters"]["ANALOG"]["UNITS"]["value"] = units
    c3d["data"]["analogs"] = analog
    fp = c3d["parameters"]["FORCE_PLATFORM"]
    fp["USED"]["value"] = np.array([len(plates)])
    fp["TYPE"]["value"] = np.array([2] * len(plates))
    fp["ZERO"]["value"] = np.array([1, 0])
    fp["CORNERS"]["value"] = np.stack([p.corners_mm.T for p in plates], axis=-1)  # (3, 4, plates)
    fp["ORIGIN"]["value"] = np.stack([p.origin_mm for p in plates], axis=-1)
    fp["CHANNEL"]["value"] = np.array(channels).T
    fp["CAL_MATRIX"]["value"] = np.zeros((6, 6, len(plates)))
    c3d.add_parameter("SUBJECTS", "NAMES", [subject_name])
    c3d.add_parameter("SUBJECTS", "USED", [1])
    for key, value in processing.items():
        c3d.add_parameter("PROCESSING", key, [float(value)])
    if description:
        c3d.add_parameter("TRIAL", "DESCRIPTION", [description])
    for t, context, label in events:
        c3d.add_event([int(t // 60), float(t - 60 * (t // 60))], context, label)
    with atomic_path(Path(path)) as tmp:
        tmp_c3d = tmp.with_suffix(".c3d")  # ezc3d writes by extension
        try:
            c3d.write(str(tmp_c3d))
            tmp_c3d.replace(tmp)
        finally:
            if tmp_c3d.exists():
                tmp_c3d.unlink()


def plate_with_wrench(
    plate: ForcePlate, force_n: np.ndarray, wrench_origin_nm: np.ndarray
) -> ForcePlate:
    """The same plate carrying another force and wrench about the global origin (e.g. the
    filtered ones): COP and free moment recomputed, masked below the plate's threshold."""
    return _finish_plate(
        plate.index,
        plate.type,
        np.array(force_n, dtype=float),
        np.array(wrench_origin_nm, dtype=float),
        plate.corners_m,
        plate.cop_threshold_n,
    )
