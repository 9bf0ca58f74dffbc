"""The subject file (TOML) and the anthropometrics a marker set needs.

Keys (lengths in millimetres, as labs measure them; see docs/biomechanics.md)::

    id = "S01"                 # required
    body_mass_kg = 72.5        # required for kinetics
    height_m = 1.78
    impaired_side = "left"     # left | right | none
    marker_diameter_mm = 14.0  # optional, default 14
    inter_asis_distance_mm = 250.0   # optional (else measured from the trial)
    [left]                      # and [right]
    leg_length_mm = 900.0
    knee_width_mm = 105.0
    ankle_width_mm = 75.0
    asis_trochanter_distance_mm = 67.4   # optional (else 0.1288 * leg length - 48.56)

The same values can come from a C3D's PROCESSING group (Vicon names ``Bodymass``,
``LLegLength``, ``RKneeWidth``, ...) or a Vicon ``.vsk`` file. :func:`merge_subject` takes
the first source that has a value, in the order given.
"""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from gaitsym.errors import InputError
from gaitsym.vocabulary import NO_IMPAIRED_SIDE, SIDES

__all__ = [
    "SideAnthropometry",
    "Subject",
    "load_subject",
    "subject_from_c3d_parameters",
    "subject_from_vsk",
    "merge_subject",
    "check_subject_ranges",
    "shadowed",
    "DEFAULT_MARKER_DIAMETER_MM",
    "MARKER_DIAMETER_KEYS",
    "RANGES",
]

DEFAULT_MARKER_DIAMETER_MM = 14.0
# PROCESSING spellings of the marker diameter (Nexus writes both, depending on version)
MARKER_DIAMETER_KEYS = ("MarkerDiameter", "Marker Diameter")
_SIDE_KEYS = ("leg_length_mm", "knee_width_mm", "ankle_width_mm", "asis_trochanter_distance_mm")

# Plausible ranges of the subject values (inclusive). Outside them a value is a typo or a
# damaged parameter, not a person: body mass 20-250 kg (issue 14), lengths in mm.
RANGES: dict[str, tuple[float, float]] = {
    "body_mass_kg": (20.0, 250.0),
    "height_m": (0.5, 2.6),
    "marker_diameter_mm": (3.0, 40.0),
    "inter_asis_distance_mm": (80.0, 600.0),
    "leg_length_mm": (300.0, 1500.0),
    "knee_width_mm": (30.0, 250.0),
    "ankle_width_mm": (20.0, 200.0),
    "asis_trochanter_distance_mm": (5.0, 250.0),
}
# the Vicon PROCESSING names of the fields (per side: prefix L / R)
_VICON = {
    "body_mass_kg": "Bodymass",
    "height_m": "Height",
    "marker_diameter_mm": "MarkerDiameter",
    "inter_asis_distance_mm": "InterAsisDistance",
    "leg_length_mm": "LegLength",
    "knee_width_mm": "KneeWidth",
    "ankle_width_mm": "AnkleWidth",
    "asis_trochanter_distance_mm": "AsisTrocanterDistance",
}


def _out_of_range(name: str, value: float) -> bool:
    lo, hi = RANGES[name]
    return not lo <= value <= hi


def check_subject_ranges(
    subject: Subject, where: str, *, vicon_names: bool = False, skip: tuple[str, ...] = ()
) -> None:
    """Raise one InputError naming every value of ``subject`` outside :data:`RANGES`
    (``where``: the file; ``vicon_names``: name the PROCESSING parameters)."""
    bad = []

    def label(name: str, side: str | None) -> str:
        if vicon_names:
            return f"PROCESSING:{(side[0].upper() if side else '') + _VICON[name]}"
        return f"{side}.{name}" if side else name

    for name in ("body_mass_kg", "height_m", "marker_diameter_mm", "inter_asis_distance_mm"):
        v = getattr(subject, name)
        if name in skip or v is None:
            continue
        if name == "height_m" and vicon_names:
            v_shown = v * 1000.0
            if _out_of_range(name, v):
                bad.append(f"{label(name, None)} = {v_shown:g} mm")
            continue
        if _out_of_range(name, v):
            bad.append(f"{label(name, None)} = {v:g}")
    for side in ("left", "right"):
        for name in _SIDE_KEYS:
            v = getattr(subject.side(side), name)
            if v is not None and _out_of_range(name, v):
                bad.append(f"{label(name, side)} = {v:g}")
    if bad:
        ranges = "; ".join(f"{n} {lo:g}-{hi:g}" for n, (lo, hi) in RANGES.items() if n not in skip)
        raise InputError(
            f"{where}: implausible subject value(s) {', '.join(bad)} (plausible: {ranges}); "
            "correct the value (a damaged parameter or a unit mix-up)"
        )


@dataclass(frozen=True)
class SideAnthropometry:
    """Per-side measurements in millimetres (None where unknown)."""

    leg_length_mm: float | None = None
    knee_width_mm: float | None = None
    ankle_width_mm: float | None = None
    asis_trochanter_distance_mm: float | None = None


@dataclass(frozen=True)
class Subject:
    """A subject's identity and anthropometrics (None where unknown)."""

    id: str | None = None
    """The subject's identifier (e.g. ``SIM01``)."""
    body_mass_kg: float | None = None
    """Body mass (kg): normalises the hip moments (N m/kg)."""
    height_m: float | None = None
    """Height (m)."""
    impaired_side: str | None = None
    """``left`` or ``right`` (the side the controller assists), None if not known."""
    marker_diameter_mm: float | None = None
    """The marker diameter (mm) the joint-centre offsets use; None: the file's or the default."""
    inter_asis_distance_mm: float | None = None
    """The distance between the anterior superior iliac spines (mm); None: measured from the
    markers."""
    left: SideAnthropometry = field(default_factory=SideAnthropometry)
    """The left side's measurements (:class:`SideAnthropometry`)."""
    right: SideAnthropometry = field(default_factory=SideAnthropometry)
    """The right side's measurements (:class:`SideAnthropometry`)."""
    source: str = ""
    """Where the values came from (a subject.toml, the C3D's parameters, ...)."""

    def side(self, side: str) -> SideAnthropometry:
        return self.left if side == "left" else self.right

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _positive(value: Any, where: str, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}: {name} must be a number, found {value!r}")
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"{where}: {name} must be > 0, found {value!r}")
    return v


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; a missing file or bad syntax is one InputError line."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found; check the path") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: {what} is not valid TOML ({exc})") from None


def load_subject(path: str | Path) -> Subject:
    """Read and check the subject TOML file at ``path`` (``id``, ``body_mass_kg``,
    ``height_m``, ``impaired_side``, marker and leg measurements; docs/study-layout.md)."""
    where = str(path)
    data = read_toml(path, "subject file")
    known = {
        "id",
        "body_mass_kg",
        "height_m",
        "impaired_side",
        "marker_diameter_mm",
        "inter_asis_distance_mm",
        "left",
        "right",
    }
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(
            f"{where}: unknown key(s) {', '.join(unknown)}; expected {', '.join(sorted(known))}"
        )
    if "id" not in data:
        raise InputError(f"{where}: the subject file needs an 'id'")
    side = data.get("impaired_side")
    if side is not None and side not in (*SIDES, NO_IMPAIRED_SIDE):
        raise InputError(
            f"{where}: impaired_side = {side!r}; expected left, right or {NO_IMPAIRED_SIDE} "
            "(a subject without one: single trials only, a study needs left or right)"
        )
    sides = {}
    for s in SIDES:
        tbl = data.get(s, {})
        if not isinstance(tbl, dict):
            raise InputError(f"{where}: [{s}] must be a table of {', '.join(_SIDE_KEYS)}")
        bad = sorted(set(tbl) - set(_SIDE_KEYS))
        if bad:
            raise InputError(
                f"{where}: unknown key(s) {', '.join(bad)} in [{s}]; expected "
                f"{', '.join(_SIDE_KEYS)}"
            )
        sides[s] = SideAnthropometry(
            **{k: _positive(tbl.get(k), where, f"{s}.{k}") for k in _SIDE_KEYS}
        )
    subject = Subject(
        id=str(data["id"]),
        body_mass_kg=_positive(data.get("body_mass_kg"), where, "body_mass_kg"),
        height_m=_positive(data.get("height_m"), where, "height_m"),
        impaired_side=side,
        marker_diameter_mm=_positive(data.get("marker_diameter_mm"), where, "marker_diameter_mm"),
        inter_asis_distance_mm=_positive(
            data.get("inter_asis_distance_mm"), where, "inter_asis_distance_mm"
        ),
        left=sides["left"],
        right=sides["right"],
        source=where,
    )
    check_subject_ranges(subject, where)
    return subject


def _num(params: dict[str, Any], *names: str) -> float | None:
    for n in names:
        v = params.get(n)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0:
            return float(v)
    return None


def _from_vicon_names(params: dict[str, Any], source: str) -> Subject:
    def side(p: str, long: str) -> SideAnthropometry:
        return SideAnthropometry(
            leg_length_mm=_num(params, f"{p}LegLength", f"{long}LegLength"),
            knee_width_mm=_num(params, f"{p}KneeWidth", f"{long}KneeWidth"),
            ankle_width_mm=_num(params, f"{p}AnkleWidth", f"{long}AnkleWidth"),
            asis_trochanter_distance_mm=_num(
                params, f"{p}AsisTrocanterDistance", f"{long}AsisTrocanterDistance"
            ),
        )

    height = _num(params, "Height")
    names = params.get("NAMES")
    sid = (
        names[0] if isinstance(names, list) and names else names if isinstance(names, str) else None
    )
    return Subject(
        id=sid or None,
        body_mass_kg=_num(params, "Bodymass"),
        height_m=height / 1000.0 if height else None,
        marker_diameter_mm=_num(params, *MARKER_DIAMETER_KEYS),
        inter_asis_distance_mm=_num(params, "InterAsisDistance"),
        left=side("L", "Left"),
        right=side("R", "Right"),
        source=source,
    )


def subject_from_c3d_parameters(params: dict[str, Any], source: str = "C3D") -> Subject:
    """Subject values from a C3D's PROCESSING / SUBJECTS parameters (Vicon names)."""
    return _from_vicon_names(params, source)


def subject_from_vsk(path: str | Path) -> Subject:
    """Subject values from a Vicon .vsk file (its StaticParameter NAME/VALUE pairs)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"{path}: cannot read the .vsk file ({exc})") from None
    params: dict[str, Any] = {}
    for el in root.iter("StaticParameter"):
        name, value = el.get("NAME"), el.get("VALUE")
        if name and value is not None:
            try:
                params[name] = float(value)
            except ValueError:
                continue
    return _from_vicon_names(params, str(path))


def _fieldwise(value: Callable[[Callable[[Subject], Any]], Any], source: str) -> Subject:
    """A Subject whose every field is ``value(getter)`` (getter: Subject -> that field)."""

    def side(name: str) -> SideAnthropometry:
        def getter(key: str) -> Callable[[Subject], Any]:
            return lambda s: getattr(s.side(name), key)

        return SideAnthropometry(**{k: value(getter(k)) for k in _SIDE_KEYS})

    return Subject(
        id=value(lambda s: s.id),
        body_mass_kg=value(lambda s: s.body_mass_kg),
        height_m=value(lambda s: s.height_m),
        impaired_side=value(lambda s: s.impaired_side),
        marker_diameter_mm=value(lambda s: s.marker_diameter_mm),
        inter_asis_distance_mm=value(lambda s: s.inter_asis_distance_mm),
        left=side("left"),
        right=side("right"),
        source=source,
    )


def merge_subject(*subjects: Subject | None) -> Subject:
    """Field by field, the first non-None value among ``subjects`` (earlier wins)."""
    subs = [s for s in subjects if s is not None]
    if not subs:
        return Subject()

    def pick(get: Callable[[Subject], Any]) -> Any:
        for s in subs:
            v = get(s)
            if v is not None:
                return v
        return None

    return _fieldwise(pick, " + ".join(s.source for s in subs if s.source))


def shadowed(subject: Subject, *above: Subject | None) -> Subject:
    """``subject`` with every field that one of ``above`` already gives set to None (what
    :func:`merge_subject` would take from ``subject`` when it comes after ``above``)."""
    ups = [s for s in above if s is not None]

    def keep(get: Callable[[Subject], Any]) -> Any:
        return None if any(get(s) is not None for s in ups) else get(subject)

    return _fieldwise(keep, subject.source)
