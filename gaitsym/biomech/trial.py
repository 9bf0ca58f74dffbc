"""One trial from C3D to hip angles, events, strides and hip moments.

:func:`analyse_trial` is stateless: it checks its options, reads the file (or takes a
:class:`~gaitsym.biomech.c3d.C3DTrial`), applies a named processing model
(:mod:`gaitsym.biomech.processing`), builds the Plug-in Gait lower-body model, checks the
plausibility of markers, kinematics, ground reactions and moments
(:mod:`gaitsym.biomech.plausibility`), detects events, runs the Newton-Euler chain per leg
and returns a frozen :class:`TrialResult` whose ``warnings`` name every frame and stride
that was set aside, and whose ``parameters`` say what ran.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import warnings as _warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pandas as pd

from gaitsym._display import html_summary, long_table, short_repr
from gaitsym.biomech import dynamics as dyn, plausibility as pl
from gaitsym.biomech.c3d import DEFAULT_COP_THRESHOLD_N, C3DTrial, ForcePlate, read_c3d
from gaitsym.biomech.events import (
    DEFAULT_HIGH_N,
    DEFAULT_LOW_N,
    MIN_EXCURSION_M,
    EventTable,
    detect_events,
)
from gaitsym.biomech.filtering import check_filter
from gaitsym.biomech.markersets import PLUG_IN_GAIT, MarkerSet
from gaitsym.biomech.model import SIDES, LowerBodyModel, lower_body_model, model_markers
from gaitsym.biomech.processing import (
    DEFAULT_MODEL,
    USE_MODEL,
    ProcessingModel,
    analog_to_frames,
    processing_model,
    samples_per_frame,
)
from gaitsym.biomech.segments import segment_table
from gaitsym.biomech.strides import STRIDE_COLUMNS, contact_mask, stance_mask, stride_table
from gaitsym.biomech.subject import (
    DEFAULT_MARKER_DIAMETER_MM,
    MARKER_DIAMETER_KEYS,
    RANGES,
    Subject,
    check_subject_ranges,
    merge_subject,
    shadowed,
    subject_from_c3d_parameters,
)
from gaitsym.errors import ConfigError, InputError

__all__ = ["TrialResult", "analyse_trial", "hip_moments", "CURVE_COLUMNS"]

CURVE_COLUMNS = [
    "time_s",
    "frame",
    "side",
    "hip_flexion_deg",
    "hip_adduction_deg",
    "hip_rotation_deg",
    "hip_flexion_moment_nm_per_kg",
    "plate",
]

CURVE_QUANTITIES = (
    "hip_flexion_deg",
    "hip_adduction_deg",
    "hip_rotation_deg",
    "hip_flexion_moment_nm_per_kg",
)
"""The quantities of ``TrialResult.to_pandas("curves")`` (the curves' measured columns)."""

STRIDE_QUANTITIES = tuple(
    c
    for c in STRIDE_COLUMNS
    if c.endswith(("_s", "_pct", "_deg", "_nm_per_kg")) and not c.endswith("_frame")
)
"""The quantities of ``TrialResult.to_pandas("strides")`` (the strides' measured columns)."""


@dataclass(frozen=True)
class TrialResult:
    """Everything :func:`analyse_trial` computed (tidy DataFrames, SI units in names).

    ``model`` names the processing model; ``options`` holds every parameter that ran
    (filter, analog reduction, segment table, marker diameter and its source, ...);
    ``warnings`` name the damage that was worked around (frames set aside, strides
    excluded, plates not used); ``notes`` say how unusual input was read (V-labelled
    plate channels, a default marker diameter, a static trial); ``trial_type`` is
    ``walking`` or ``static`` (no side walks: no events, strides or moments)."""

    path: str
    """The C3D file analysed."""
    point_rate_hz: float
    """The marker frame rate (Hz)."""
    n_frames: int
    """Frames in the trial."""
    body_mass_kg: float | None
    """The body mass (kg) the moments are normalised by (None: no moments are computed, a
    warning says so)."""
    subject: Subject
    """The subject's anthropometrics used (:class:`~gaitsym.biomech.subject.Subject`)."""
    curves: pd.DataFrame
    """One row per frame and side, columns :data:`CURVE_COLUMNS` (hip angles in deg, hip
    moments in N m/kg, ...)."""
    events: pd.DataFrame
    """The gait events used: side, event, frame, time_s, source, plate."""
    strides: pd.DataFrame
    """One row per stride, columns :data:`~gaitsym.biomech.strides.STRIDE_COLUMNS`."""
    options: dict[str, Any] = field(default_factory=dict)
    model: str = DEFAULT_MODEL
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    trial_type: str = "walking"
    stored_events: pd.DataFrame = field(default_factory=pd.DataFrame)
    """The events stored in the file (EVENT group), as a table, for comparison with ``events``."""

    def to_pandas(self, table: Literal["curves", "strides"] = "curves") -> pd.DataFrame:
        """The trial in long format (docs/metrics.md, "Results as tables").

        Parameters
        ----------
        table
            ``"curves"``: one row per frame, side and quantity of :data:`CURVE_QUANTITIES`,
            columns ``time_s, frame, side, quantity, value, unit``. ``"strides"``: one row
            per stride and quantity of :data:`STRIDE_QUANTITIES`, columns ``side, stride,
            usable, kinetics_usable, quantity, value, unit``. ``quantity`` is the name of
            the wide column in :attr:`curves` / :attr:`strides` the value comes from.
        """
        from gaitsym.vocabulary import quantity_unit

        names: tuple[str, ...]
        if table == "curves":
            ids, frame, names = ["time_s", "frame", "side"], self.curves, CURVE_QUANTITIES
        elif table == "strides":
            ids, frame = ["side", "stride", "usable", "kinetics_usable"], self.strides
            names = STRIDE_QUANTITIES
        else:
            raise InputError(f"table {table!r}: expected 'curves' or 'strides'", option="table")
        return long_table(frame, ids, names, quantity_unit)

    def _summary(self) -> list[tuple[str, Any]]:
        items: list[tuple[str, Any]] = [
            ("path", self.path),
            ("trial_type", self.trial_type),
            ("model", self.model),
            ("frames", self.n_frames),
            ("point_rate_hz", self.point_rate_hz),
        ]
        for side in SIDES:
            st = self.strides[self.strides["side"] == side]
            items.append(
                (f"strides_{side}", f"{int(st['usable'].astype(bool).sum())}/{len(st)} usable")
            )
        items.append(("warnings", len(self.warnings)))
        return items

    def __repr__(self) -> str:
        return short_repr("TrialResult", self._summary())

    def _repr_html_(self) -> str:
        return html_summary(
            "TrialResult", self._summary(), [("summary()", self.summary())], self.warnings
        )

    def summary(self) -> pd.DataFrame:
        """Per side: stride counts and the means of the usable strides."""
        rows = []
        for side in SIDES:
            st = self.strides[self.strides["side"] == side]
            ok = st[st["usable"].astype(bool)]
            kin = st[st["kinetics_usable"].astype(bool)]

            def mean(df: pd.DataFrame, col: str) -> float:
                return float(df[col].astype(float).mean()) if len(df) else math.nan

            rows.append(
                dict(
                    side=side,
                    strides=len(st),
                    usable=len(ok),
                    kinetics_usable=len(kin),
                    crossover=int(st["crossover"].astype(bool).sum()),
                    excluded=int((st["excluded"].astype(str) != "").sum()),
                    duration_s=mean(ok, "duration_s"),
                    peak_flexion_deg=mean(ok, "peak_flexion_deg"),
                    peak_flexion_pct=mean(ok, "peak_flexion_pct"),
                    peak_extension_deg=mean(ok, "peak_extension_deg"),
                    peak_extension_pct=mean(ok, "peak_extension_pct"),
                    rom_deg=mean(ok, "rom_deg"),
                    peak_flexion_moment_nm_per_kg=mean(kin, "peak_flexion_moment_nm_per_kg"),
                )
            )
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, Any]:
        def clean(v):
            if isinstance(v, (float, np.floating)):
                return None if not np.isfinite(v) else float(v)
            if isinstance(v, np.integer):
                return int(v)
            if isinstance(v, np.bool_):
                return bool(v)
            return v

        def records(df: pd.DataFrame):
            return [{k: clean(v) for k, v in r.items()} for r in df.to_dict("records")]

        return {
            "file": self.path,
            "point_rate_hz": self.point_rate_hz,
            "n_frames": self.n_frames,
            "body_mass_kg": self.body_mass_kg,
            "subject_id": self.subject.id,
            "model": self.model,
            "trial_type": self.trial_type,
            "options": {k: clean(v) for k, v in self.options.items()},
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "summary": records(self.summary()),
            "strides": records(self.strides),
            "events": records(self.events),
            "stored_events": records(self.stored_events),
        }


@contextlib.contextmanager
def _quiet_numpy() -> Iterator[None]:
    """NaN-aware reductions over all-NaN slices are expected here (gaps): numpy's
    RuntimeWarnings are not messages for users."""
    with np.errstate(all="ignore"), _warnings.catch_warnings():
        _warnings.simplefilter("ignore", RuntimeWarning)
        yield


def hip_moments(
    model: LowerBodyModel,
    events: EventTable,
    plate_signals: list[tuple[int, np.ndarray, np.ndarray]],
    body_mass_kg: float,
    segment_parameters: str = "dempster",
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per side: the sagittal hip moment (N m/kg, flexor positive, about the thigh's
    medio-lateral axis) and the per-frame plate routed to the foot (-1 none).

    ``plate_signals``: per usable plate, (file index, force (n, 3) N, moment about the
    origin (n, 3) N m) at the point rate. NaN where the foot may be on the ground but its
    force is not measured by one plate."""
    table = segment_table(segment_parameters)
    n = model.pelvis.shape[0]
    out = {}
    for side in SIDES:
        s = model.side(side)
        plate = stance_mask(events, n, side)
        f = np.zeros((n, 3))
        w = np.zeros((n, 3))
        for k, fk, wk in plate_signals:
            sel = plate == k
            f[sel] = fk[sel]
            w[sel] = wk[sel]
        segs = [
            dyn.segment_from_endpoints(s.ajc, s.toe, s.foot, table["foot"], body_mass_kg),
            dyn.segment_from_endpoints(s.kjc, s.ajc, s.shank, table["shank"], body_mass_kg),
            dyn.segment_from_endpoints(s.hjc, s.kjc, s.thigh, table["thigh"], body_mass_kg),
        ]
        hip = dyn.newton_euler_chain(segs, model.rate_hz, f, w)[2]
        local = np.einsum("nji,nj->ni", s.thigh, hip.moment_nm)
        flex = -local[:, 1] / body_mass_kg
        # on the ground but not measured: unknown
        contact = contact_mask(events, n, side)
        flex[contact & (plate < 0)] = np.nan
        out[side] = (flex, plate)
    return out


def _check_options(
    body_mass_kg: float | None,
    event_low_n: float,
    event_high_n: float,
    hip_centre: str,
    joint_centres: str,
) -> None:
    """Option ranges, before anything is read (ConfigError / InputError naming the value)."""
    if body_mass_kg is not None:
        lo, hi = RANGES["body_mass_kg"]
        if not (
            isinstance(body_mass_kg, (int, float))
            and math.isfinite(body_mass_kg)
            and lo <= body_mass_kg <= hi
        ):
            raise InputError(
                f"body mass must be > 0 kg and plausible ({lo:g}-{hi:g} kg), found {body_mass_kg}"
            )
    for name, v in (("event_low_n", event_low_n), ("event_high_n", event_high_n)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v < 1e4):
            raise ConfigError(f"{name} must be in (0, 10000) N, found {v!r}")
    if not event_low_n < event_high_n:
        raise ConfigError(
            f"event thresholds need event_low_n < event_high_n, found {event_low_n}, {event_high_n}"
        )
    if hip_centre not in ("davis", "harrington"):
        raise ConfigError(f"hip centre method must be davis or harrington, found {hip_centre!r}")
    if joint_centres not in ("computed", "file"):
        raise ConfigError(f"joint centres must be computed or file, found {joint_centres!r}")


def _marker_diameter(
    trial: C3DTrial, above: list[Subject | None], warnings: list[str], notes: list[str]
) -> tuple[float, str]:
    """The marker diameter (mm) and where it came from."""
    for s in above:
        if s is not None and s.marker_diameter_mm is not None:
            return float(s.marker_diameter_mm), s.source or "subject"
    for key in MARKER_DIAMETER_KEYS:
        v = trial.subject.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0:
            lo, hi = RANGES["marker_diameter_mm"]
            if not lo <= v <= hi:
                raise InputError(
                    f"{trial.path}: PROCESSING:{key} = {v:g} mm is not a marker diameter "
                    f"({lo:g}-{hi:g} mm); give marker_diameter_mm in a subject file"
                )
            return float(v), f"C3D PROCESSING:{key}"
    notes.append(
        f"marker diameter not in the file (PROCESSING:MarkerDiameter or 'Marker Diameter') "
        f"nor the subject: {DEFAULT_MARKER_DIAMETER_MM:g} mm assumed (a 2 mm error moves the "
        "joint centres by 1 mm)"
    )
    return DEFAULT_MARKER_DIAMETER_MM, "default"


def _body_mass(
    trial: C3DTrial, override: Subject | None, subject: Subject | None, warnings: list[str]
) -> Subject:
    """The file's subject values, checked; an implausible file body mass is dropped with a
    warning (kinematics still run), other implausible values are an InputError."""
    from_file = subject_from_c3d_parameters(trial.subject, f"{trial.path} PROCESSING")
    used = shadowed(from_file, override, subject)
    mass = used.body_mass_kg
    if mass is not None and not RANGES["body_mass_kg"][0] <= mass <= RANGES["body_mass_kg"][1]:
        lo, hi = RANGES["body_mass_kg"]
        warnings.append(
            f"PROCESSING:Bodymass is {mass:g} kg, outside {lo:g}-{hi:g} kg (a damaged "
            "parameter): moments not computed; give the body mass explicitly"
        )
        from_file = dataclasses.replace(from_file, body_mass_kg=None)
        used = dataclasses.replace(used, body_mass_kg=None)
    check_subject_ranges(used, trial.path, vicon_names=True, skip=("body_mass_kg", "height_m"))
    return from_file


def _clean_markers(
    trial: C3DTrial, marker_set: MarkerSet, warnings: list[str]
) -> tuple[C3DTrial, dict[str, np.ndarray]]:
    """Spikes of the model's markers become gaps (named in one warning); also, per side,
    the frames with a spike in a marker of that leg or of the pelvis."""
    per_side = {s: np.zeros(trial.n_frames, dtype=bool) for s in SIDES}
    flagged: dict[str, np.ndarray] = {}
    markers = model_markers(trial, marker_set)
    spikes = pl.marker_spikes(
        np.stack([trial.marker_m(lab) for _, lab in markers], axis=1)
        if markers
        else np.zeros((trial.n_frames, 0, 3))
    )
    for j, (name, lab) in enumerate(markers):
        bad = spikes[:, j]
        if not bad.any():
            continue
        flagged[lab] = bad
        for side in SIDES:
            if name[0] not in "LR" or name[0] == side[0].upper() or name in ("LASI", "RASI"):
                per_side[side] |= bad
    if not flagged:
        return trial, per_side
    points = np.array(trial.points, copy=True)
    parts = []
    for lab, bad in flagged.items():
        points[bad, trial.point_labels.index(lab), :] = np.nan
        parts.append(f"{lab} at {pl.frames_text(bad, trial.first_frame, limit=3)}")
    points.flags.writeable = False
    warnings.append(
        "marker spikes (> 50 mm from the neighbouring frames, or beyond 100 m): "
        + "; ".join(parts)
        + ": treated as gaps"
    )
    return dataclasses.replace(trial, points=points), per_side


def _clean_plates(
    trial: C3DTrial, mass: float | None, warnings: list[str]
) -> tuple[C3DTrial, dict[int, np.ndarray]]:
    """Impossible ground-reaction samples become NaN (named in a warning per plate)."""
    if not trial.plates:
        return trial, {}
    ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz))
    plates: list[ForcePlate] = []
    bad_frames: dict[int, np.ndarray] = {}
    changed = False
    for p in trial.plates:
        bad = pl.plate_flags(p, mass)
        if not bad.any():
            plates.append(p)
            continue
        changed = True
        f, w = np.array(p.force_n, copy=True), np.array(p.wrench_origin_nm, copy=True)
        f[bad] = np.nan
        w[bad] = np.nan
        cop, free = np.array(p.cop_m, copy=True), np.array(p.free_moment_nm, copy=True)
        cop[bad] = np.nan
        free[bad] = np.nan
        for arr in (f, w, cop, free):
            arr.flags.writeable = False
        plates.append(
            dataclasses.replace(p, force_n=f, wrench_origin_nm=w, cop_m=cop, free_moment_nm=free)
        )
        frames = np.zeros(trial.n_frames, dtype=bool)
        idx = np.flatnonzero(bad) // ratio
        frames[idx[idx < trial.n_frames]] = True
        bad_frames[p.index] = frames
        limits = "finite, Fz within -1..5 body weights, shear below 2, COP on the plate"
        warnings.append(
            f"force platform {p.index + 1}: impossible ground reaction ({limits}) at "
            f"{pl.frames_text(frames, trial.first_frame)}: not used there"
        )
    return (dataclasses.replace(trial, plates=tuple(plates)) if changed else trial), bad_frames


def _side_with_nan(model: LowerBodyModel, side: str, bad: np.ndarray) -> LowerBodyModel:
    s = model.side(side)
    ang = np.array(s.hip_angles_deg, copy=True)
    ang[bad] = np.nan
    new = dataclasses.replace(s, hip_angles_deg=ang)
    if side == "left":
        return dataclasses.replace(model, left=new)
    return dataclasses.replace(model, right=new)


def analyse_trial(
    source: str | os.PathLike | C3DTrial,
    *,
    model: str | ProcessingModel = DEFAULT_MODEL,
    subject: Subject | None = None,
    body_mass_kg: float | None = None,
    marker_set: MarkerSet = PLUG_IN_GAIT,
    hip_centre: Literal["davis", "harrington"] = "davis",
    joint_centres: Literal["computed", "file"] = "computed",
    cutoff_hz: float | None | str = USE_MODEL,
    filter_order: int | None = None,
    analog_frames: str | None = None,
    cop_threshold_n: float = DEFAULT_COP_THRESHOLD_N,
    event_low_n: float = DEFAULT_LOW_N,
    event_high_n: float = DEFAULT_HIGH_N,
    segment_parameters: str | None = None,
    kinetics: bool = True,
    volt_channels: str = "auto",
) -> TrialResult:
    """Analyse one trial with the processing ``model`` (``"filtered"`` default, or
    ``"pig"``; :mod:`gaitsym.biomech.processing`). ``cutoff_hz`` (None: no filter),
    ``filter_order``, ``analog_frames`` and ``segment_parameters`` override the model's.
    Subject values come from ``body_mass_kg``, then ``subject``, then the file's
    PROCESSING/SUBJECTS parameters. ``volt_channels``: see :func:`read_c3d`.

    ``source``: a C3D path, or a :class:`C3DTrial` already read. ``marker_set``: the marker
    labels (default Plug-in Gait's). ``hip_centre``: the hip-joint-centre regression,
    ``"davis"`` (default) or ``"harrington"``. ``joint_centres``: ``"computed"`` from the
    markers (default) or ``"file"``, the joint centres stored in the C3D. ``cop_threshold_n``
    (N, default 20): below this vertical force a plate has no centre of pressure.
    ``event_low_n`` and ``event_high_n`` (N, default 20 and 50): the hysteresis thresholds of
    the force-plate gait events (:mod:`gaitsym.biomech.events`). ``kinetics``: compute the
    inverse-dynamics hip moments (default True; False: kinematics and events only).

    Unusable input raises :class:`InputError` / :class:`ConfigError`; damage that leaves
    part of the trial usable is named in ``TrialResult.warnings`` (see the class)."""
    proc, overridden = processing_model(
        model,
        cutoff_hz=cutoff_hz,
        filter_order=filter_order,
        analog_frames=analog_frames,
        segment_parameters=segment_parameters,
    )
    _check_options(body_mass_kg, event_low_n, event_high_n, hip_centre, joint_centres)
    settings: dict[str, Any] = dict(
        hip_centre=hip_centre,
        joint_centres=joint_centres,
        cop_threshold_n=cop_threshold_n,
        event_low_n=event_low_n,
        event_high_n=event_high_n,
        kinetics=kinetics,
        volt_channels=volt_channels,
    )
    with _quiet_numpy():
        return _analyse(source, proc, overridden, subject, body_mass_kg, marker_set, settings)


def _analyse(
    source: str | os.PathLike | C3DTrial,
    proc: ProcessingModel,
    overridden: tuple[str, ...],
    subject: Subject | None,
    body_mass_kg: float | None,
    marker_set: MarkerSet,
    settings: dict[str, Any],
) -> TrialResult:
    hip_centre, joint_centres = settings["hip_centre"], settings["joint_centres"]
    event_low_n, event_high_n = settings["event_low_n"], settings["event_high_n"]
    trial = (
        source
        if isinstance(source, C3DTrial)
        else read_c3d(
            source,
            cop_threshold_n=settings["cop_threshold_n"],
            volt_channels=settings["volt_channels"],
        )
    )
    if proc.cutoff_hz is not None:
        check_filter(trial.point_rate_hz, proc.cutoff_hz, proc.filter_order)
        if trial.plates:
            check_filter(trial.analog_rate_hz, proc.cutoff_hz, proc.filter_order)
    warnings: list[str] = list(trial.warnings)
    notes: list[str] = list(trial.notes)
    override = (
        Subject(body_mass_kg=body_mass_kg, source="body mass argument") if body_mass_kg else None
    )
    from_file = _body_mass(trial, override, subject, warnings)
    diameter, diameter_source = _marker_diameter(trial, [override, subject], warnings, notes)
    subj = dataclasses.replace(
        merge_subject(override, subject, from_file), marker_diameter_mm=diameter
    )
    mass = subj.body_mass_kg
    trial, spikes = _clean_markers(trial, marker_set, warnings)
    trial, plate_bad = _clean_plates(trial, mass, warnings)
    model = lower_body_model(
        trial,
        subj,
        marker_set=marker_set,
        hip_centre=hip_centre,
        joint_centres=joint_centres,
        cutoff_hz=proc.cutoff_hz,
        filter_order=proc.filter_order,
    )
    n = trial.n_frames
    kin_bad: dict[str, np.ndarray] = {}
    for side, checks in pl.kinematic_flags(model).items():
        bad = spikes[side].copy()  # a spike's frame is a gap: its strides are excluded, named
        failed = [name for name, mask in checks.items() if mask.any()]
        for name in failed:
            bad |= checks[name]
        kin_bad[side] = bad
        if failed:
            model = _side_with_nan(model, side, bad)
            warnings.append(
                f"{side} leg: implausible kinematics ({', '.join(failed)}) at "
                f"{pl.frames_text(bad, trial.first_frame)}: treated as gaps"
            )
    events = detect_events(trial, model, low_n=event_low_n, high_n=event_high_n)
    excursion = events.excursion_m or {}
    still = [s for s in SIDES if not events.walking(s)]
    trial_type = "static" if len(still) == len(SIDES) else "walking"
    if still:
        moved = ", ".join(f"{s} {1000 * excursion.get(s, 0.0):.0f} mm" for s in still)
        what = (
            "a standing or static trial: no events, strides or moments"
            if trial_type == "static"
            else "no events, strides or moments for that side"
        )
        notes.append(
            f"no gait: the foot moves {moved} along the direction of progression (walking "
            f"moves it 400-800 mm; at least {1000 * MIN_EXCURSION_M:.0f} mm counts): {what}"
        )
    moments: dict[str, np.ndarray] = {s: np.full(n, np.nan) for s in SIDES}
    plates: dict[str, np.ndarray] = {s: np.full(n, -1) for s in SIDES}
    dyn_bad: dict[str, np.ndarray] = {s: kin_bad[s].copy() for s in SIDES}
    computed = False
    if settings["kinetics"] and trial.plates:
        if mass is None and not any(w.startswith("PROCESSING:Bodymass") for w in warnings):
            warnings.append(
                f"{trial.path}: body mass unknown (PROCESSING:Bodymass absent or implausible, "
                "no subject value): moments not computed; give the body mass"
            )
        if mass is not None:
            computed = True
            ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz))
            signals = []
            for p in trial.plates:
                both = analog_to_frames(
                    np.hstack([p.force_n, p.wrench_origin_nm]),
                    ratio,
                    n,
                    proc.analog_frames,
                    rate_hz=trial.analog_rate_hz,
                    cutoff_hz=proc.cutoff_hz,
                    order=proc.filter_order,
                )
                signals.append((p.index, both[:, :3], both[:, 3:]))
            frame_bad = {k: ~np.isfinite(f).all(axis=1) for k, f, _ in signals}
            for k, frames in plate_bad.items():
                frame_bad[k] = frame_bad.get(k, frames) | frames
            result = hip_moments(model, events, signals, mass, proc.segment_parameters)
            for side, (m, routed) in result.items():
                routed_bad = np.zeros(n, dtype=bool)
                for k, fb in frame_bad.items():
                    routed_bad |= (routed == k) & fb
                big = pl.moment_flags(m)
                if big.any():
                    warnings.append(
                        f"{side} hip moment beyond +-{pl.MAX_HIP_MOMENT_NM_PER_KG:g} N m/kg at "
                        f"{pl.frames_text(big, trial.first_frame)}: treated as gaps"
                    )
                bad = dyn_bad[side] | routed_bad | big
                m = np.where(bad, np.nan, m)
                dyn_bad[side] = bad
                moments[side], plates[side] = m, routed
    strides = stride_table(
        trial,
        model,
        events,
        moments if computed else None,
        low_n=event_low_n,
        implausible_kinematics=kin_bad,
        implausible_kinetics=dyn_bad if computed else None,
    )
    # (on the columns as arrays: boolean indexing and a DataFrame per side cost more than
    # the numbers, 90 times per study)
    st_side, st_excluded = strides["side"].to_numpy(), strides["excluded"].to_numpy()
    st_id = strides["stride"].to_numpy()
    for side in SIDES:
        sel = (st_side == side) & (st_excluded != "")
        for reason in sorted(set(st_excluded[sel])):
            ids = st_id[sel & (st_excluded == reason)].tolist()
            warnings.append(
                f"{side} stride(s) {', '.join(str(i) for i in ids)} excluded from the metrics "
                f"({reason})"
            )
    # one row per frame and side: the left side's frames, then the right side's
    frames = np.arange(n)
    angles = {s: model.side(s).hip_angles_deg for s in SIDES}
    curves = pd.DataFrame(
        {
            "time_s": np.concatenate([frames / trial.point_rate_hz for _ in SIDES]),
            "frame": np.concatenate([frames for _ in SIDES]),
            "side": [s for s in SIDES for _ in range(n)],
            "hip_flexion_deg": np.concatenate([angles[s][:, 0] for s in SIDES]),
            "hip_adduction_deg": np.concatenate([angles[s][:, 1] for s in SIDES]),
            "hip_rotation_deg": np.concatenate([angles[s][:, 2] for s in SIDES]),
            "hip_flexion_moment_nm_per_kg": np.concatenate([moments[s] for s in SIDES]),
            "plate": np.concatenate([plates[s] for s in SIDES]),
        }
    )[CURVE_COLUMNS]
    ratio = (
        int(round(trial.analog_rate_hz / trial.point_rate_hz)) if trial.analog_rate_hz > 0 else 0
    )
    options = dict(
        model=proc.name,
        model_description=proc.description,
        overridden=", ".join(overridden),
        cutoff_hz=proc.cutoff_hz,
        filter_order=proc.filter_order,
        analog_frames=proc.analog_frames,
        analog_samples_per_frame=samples_per_frame(ratio, proc.analog_frames) if ratio else None,
        segment_parameters=proc.segment_parameters,
        marker_diameter_mm=diameter,
        marker_diameter_source=diameter_source,
        marker_set=marker_set.name,
        **settings,
        plates_used=len(trial.plates),
    )
    stored = pd.DataFrame(
        [(e.label, e.context, e.time_s, e.frame_index) for e in trial.events],
        columns=["label", "context", "time_s", "frame"],
    )
    return TrialResult(
        trial.path,
        trial.point_rate_hz,
        n,
        mass,
        subj,
        curves,
        events.to_pandas(),
        strides,
        options,
        proc.name,
        tuple(warnings),
        tuple(notes),
        trial_type,
        stored,
    )
