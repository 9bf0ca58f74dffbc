"""The Plug-in Gait lower-body model applied to a trial: joint centres and segment frames.

:func:`lower_body_model` takes a :class:`~gaitsym.biomech.c3d.C3DTrial`, the subject's
anthropometrics and a marker set, and returns a :class:`LowerBodyModel` with, per side,
the hip/knee/ankle joint centres (metres, global frame) and the pelvis, thigh, shank and
foot frames, all (n_frames, ...) arrays computed without per-frame loops.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gaitsym.biomech import joint_centres as jc, kinematics as km
from gaitsym.biomech.c3d import C3DTrial
from gaitsym.biomech.filtering import lowpass
from gaitsym.biomech.markersets import PLUG_IN_GAIT, MarkerSet
from gaitsym.biomech.subject import DEFAULT_MARKER_DIAMETER_MM, Subject
from gaitsym.errors import InputError
from gaitsym.vocabulary import SIDES

__all__ = ["SideModel", "LowerBodyModel", "lower_body_model", "model_markers", "SIDES"]

_PREFIX = {"left": "L", "right": "R"}


@dataclass(frozen=True)
class SideModel:
    """One leg: joint centres and markers (n, 3) in metres, frames (n, 3, 3)."""

    hjc: np.ndarray
    kjc: np.ndarray
    ajc: np.ndarray
    toe: np.ndarray
    heel: np.ndarray | None
    thigh: np.ndarray
    shank: np.ndarray
    foot: np.ndarray
    hip_angles_deg: np.ndarray  # (n, 3): flexion, adduction, internal rotation


@dataclass(frozen=True)
class LowerBodyModel:
    """Pelvis and both legs of one trial."""

    rate_hz: float
    pelvis_origin: np.ndarray
    pelvis: np.ndarray
    sacrum: np.ndarray
    left: SideModel
    right: SideModel
    hip_centre_method: str
    joint_centre_source: str
    inter_asis_mm: float

    def side(self, side: str) -> SideModel:
        return self.left if side == "left" else self.right


def _need(subject: Subject, side: str, key: str, trial: C3DTrial) -> float:
    val = getattr(subject.side(side), key)
    if val is None:
        raise InputError(
            f"{trial.path}: the {side} {key.replace('_mm', '').replace('_', ' ')} (mm) is "
            f"unknown; give it in the subject file ([{side}] {key}) or the C3D PROCESSING "
            "parameters"
        )
    return float(val)


def _stored(trial: C3DTrial, mset: MarkerSet, name: str, length_to_m: float) -> np.ndarray:
    for cand in mset.joint_centres.get(name, (name,)):
        if trial.has(cand):
            return trial.point(cand) * length_to_m
    raise InputError(
        f"{trial.path}: joint centres from the file need {name} (tried "
        f"{', '.join(mset.joint_centres.get(name, (name,)))}) but the file lacks it; compute "
        "the joint centres instead",
        option="joint_centres",
    )


_LEG = ("THI", "KNE", "TIB", "ANK", "TOE")


def _pelvis_names(trial: C3DTrial, marker_set: MarkerSet) -> list[str]:
    lab = marker_set.label
    use_sacr = trial.has(lab("SACR")) and not (trial.has(lab("LPSI")) and trial.has(lab("RPSI")))
    return ["LASI", "RASI"] + (["SACR"] if use_sacr else ["LPSI", "RPSI"])


def model_markers(trial: C3DTrial, marker_set: MarkerSet = PLUG_IN_GAIT) -> list[tuple[str, str]]:
    """(Plug-in Gait name, file label) of the markers :func:`lower_body_model` reads that
    the file has: the pelvis, leg and heel markers."""
    names = _pelvis_names(trial, marker_set) + [p + m for p in "LR" for m in (*_LEG, "HEE")]
    return [(n, marker_set.label(n)) for n in names if trial.has(marker_set.label(n))]


def _markers_m(trial: C3DTrial, names: list[str], marker_set: MarkerSet) -> dict[str, np.ndarray]:
    """The markers ``names`` (Plug-in Gait names) in metres, (n_frames, 3) each."""
    return {n: trial.point(marker_set.label(n)) * trial.length_to_m for n in names}


def _lowpass_together(
    markers: dict[str, np.ndarray], rate_hz: float, cutoff_hz: float, order: int
) -> dict[str, np.ndarray]:
    """:func:`lowpass` of every marker, in one call on the markers side by side: each column
    is filtered on its own either way (the same numbers), and one call instead of one per
    marker saves scipy's per-call overhead, which was most of the cost of 3 columns."""
    if not markers:
        return markers
    both = lowpass(np.stack(list(markers.values()), axis=1), rate_hz, cutoff_hz, order)
    return {n: np.ascontiguousarray(both[:, i]) for i, n in enumerate(markers)}


def lower_body_model(
    trial: C3DTrial,
    subject: Subject,
    *,
    marker_set: MarkerSet = PLUG_IN_GAIT,
    hip_centre: Literal["davis", "harrington"] = "davis",
    joint_centres: Literal["computed", "file"] = "computed",
    cutoff_hz: float | None = None,
    filter_order: int = 4,
) -> LowerBodyModel:
    """Joint centres, segment frames and hip angles of one trial.

    ``cutoff_hz`` low-pass filters the markers (zero lag) before anything is computed;
    ``None`` uses them as stored (Plug-in Gait's outputs are computed from the stored,
    already filtered markers)."""
    if hip_centre not in ("davis", "harrington"):
        raise InputError(f"hip centre method must be davis or harrington, found {hip_centre!r}")
    if joint_centres not in ("computed", "file"):
        raise InputError(f"joint centres must be computed or file, found {joint_centres!r}")
    lab = marker_set.label
    pelvis_names = _pelvis_names(trial, marker_set)
    use_sacr = "SACR" in pelvis_names
    leg = list(_LEG)
    needed = pelvis_names + [p + m for p in "LR" for m in leg]
    trial.require([lab(n) for n in needed], f"the {marker_set.name} marker set")

    markers = _markers_m(trial, [n for n, _ in model_markers(trial, marker_set)], marker_set)
    if cutoff_hz is not None:
        markers = _lowpass_together(markers, trial.point_rate_hz, cutoff_hz, filter_order)

    def mk(name: str) -> np.ndarray:
        return markers[name]

    if use_sacr:
        sacrum = mk("SACR")
    else:
        sacrum = 0.5 * (mk("LPSI") + mk("RPSI"))
    lasi, rasi = mk("LASI"), mk("RASI")
    origin, pelvis = jc.pelvis_frame(lasi, rasi, sacrum)
    up = float(np.nanmedian(pelvis[:, 2, 2])) if np.isfinite(pelvis[:, 2, 2]).any() else np.nan
    if not up > 0.5:
        raise InputError(
            f"{trial.path}: the pelvis' superior axis is not along the lab's +z (median z "
            f"component {up:.2f}); gaitsym needs a z-up global frame (C3D/Vicon default) "
            "and the ASIS/PSIS markers present; re-export the trial z-up"
        )
    radius = (subject.marker_diameter_mm or DEFAULT_MARKER_DIAMETER_MM) / 2.0
    inter_asis = subject.inter_asis_distance_mm
    if inter_asis is None:
        inter_asis = float(np.nanmedian(np.linalg.norm(lasi - rasi, axis=1)) * 1000.0)
    if joint_centres == "file":
        hips = {s: _stored(trial, marker_set, _PREFIX[s] + "HJC", trial.length_to_m) for s in SIDES}
        if cutoff_hz is not None:
            hips = {
                s: lowpass(h, trial.point_rate_hz, cutoff_hz, filter_order) for s, h in hips.items()
            }
    else:
        ll_l = _need(subject, "left", "leg_length_mm", trial)
        ll_r = _need(subject, "right", "leg_length_mm", trial)
        if hip_centre == "davis":
            at_l = subject.left.asis_trochanter_distance_mm or jc.asis_trochanter_distance_mm(ll_l)
            at_r = subject.right.asis_trochanter_distance_mm or jc.asis_trochanter_distance_mm(ll_r)
            lh, rh = jc.davis_hip_centres(
                origin,
                pelvis,
                mean_leg_length_mm=0.5 * (ll_l + ll_r),
                asis_trochanter_left_mm=at_l,
                asis_trochanter_right_mm=at_r,
                inter_asis_mm=inter_asis,
                marker_radius_mm=radius,
            )
        else:
            depth = float(np.nanmedian(np.linalg.norm(origin - sacrum, axis=1)) * 1000.0)
            lh, rh = jc.harrington_hip_centres(
                origin,
                pelvis,
                pelvis_width_mm=inter_asis,
                pelvis_depth_mm=depth,
                leg_length_mm=0.5 * (ll_l + ll_r),
            )
        hips = {"left": lh, "right": rh}
    sides = {}
    for s in SIDES:
        p = _PREFIX[s]
        thi, kne, tib, ank, toe = (mk(p + m) for m in leg)
        heel = mk(p + "HEE") if trial.has(lab(p + "HEE")) else None
        if joint_centres == "file":
            kjc = _stored(trial, marker_set, p + "KJC", trial.length_to_m)
            ajc = _stored(trial, marker_set, p + "AJC", trial.length_to_m)
            if cutoff_hz is not None:
                kjc = lowpass(kjc, trial.point_rate_hz, cutoff_hz, filter_order)
                ajc = lowpass(ajc, trial.point_rate_hz, cutoff_hz, filter_order)
        else:
            kw = _need(subject, s, "knee_width_mm", trial)
            aw = _need(subject, s, "ankle_width_mm", trial)
            kjc = jc.chord(thi, hips[s], kne, (kw / 2.0 + radius) * 1e-3)
            ajc = jc.chord(tib, kjc, ank, (aw / 2.0 + radius) * 1e-3)
        thigh = km.thigh_frame(hips[s], kjc, kne, s)
        shank = km.shank_frame(kjc, ajc, ank, s)
        foot = km.foot_frame(ajc, toe, shank)
        sides[s] = SideModel(
            hips[s], kjc, ajc, toe, heel, thigh, shank, foot, km.hip_angles_deg(pelvis, thigh, s)
        )
    return LowerBodyModel(
        trial.point_rate_hz,
        origin,
        pelvis,
        sacrum,
        sides["left"],
        sides["right"],
        hip_centre if joint_centres == "computed" else "file",
        joint_centres,
        inter_asis,
    )
