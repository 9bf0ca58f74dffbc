"""Plausibility checks of a trial's inputs and results (docs/biomechanics.md, "Checks").

Every check returns a per-frame (or per-sample) boolean mask;
:func:`gaitsym.biomech.trial.analyse_trial` turns the flagged frames into gaps (NaN), names
them in a warning, and excludes the strides that touch them from the metrics. The limits are generous: each is
far outside what walking (or running) produces on the reference files, so a clean trial
is never flagged (tested on every shared C3D and the simulated cohort), while the values a
damaged file gives (a flipped byte: 10^3-10^24 N m/kg, ranges of motion of 270-350 deg) are.

================================  =====================================================
check                             limit
================================  =====================================================
marker spike                      > 50 mm from the median of the 5 frames around it, or a
                                  coordinate beyond 100 m
segment length                    thigh (HJC-KJC), shank (KJC-AJC), foot (AJC-TOE) more
                                  than max(80 mm, 25 %) from the trial's median length
                                  (PiG's own shank varies by 52 mm in the stair ascent
                                  of pyCGM/Movement_trial)
hip flexion                       outside -60..140 deg, or faster than 2000 deg/s
hip adduction                     beyond +-60 deg
hip moment                        beyond +-5 N m/kg (walking peaks 0.5-1.5, running ~3)
ground reaction                   not finite; Fz above 5 body weights (10 kN without a
                                  body mass) or below -1 body weight (-1 kN); shear
                                  above 2 body weights; centre of pressure more than
                                  100 mm off the plate while Fz >= 100 N
================================  =====================================================
"""

from __future__ import annotations

import numpy as np

from gaitsym.biomech.c3d import ForcePlate
from gaitsym.biomech.model import SIDES, LowerBodyModel

__all__ = [
    "marker_spikes",
    "kinematic_flags",
    "moment_flags",
    "plate_flags",
    "frames_text",
    "MAX_MARKER_DEVIATION_M",
    "MAX_HIP_MOMENT_NM_PER_KG",
]

MAX_MARKER_DEVIATION_M = 0.05
MAX_COORDINATE_M = 100.0
SEGMENT_TOLERANCE_M = 0.08
SEGMENT_TOLERANCE_FRACTION = 0.25
HIP_FLEXION_RANGE_DEG = (-60.0, 140.0)
MAX_HIP_ADDUCTION_DEG = 60.0
MAX_HIP_SPEED_DEG_S = 2000.0
MAX_HIP_MOMENT_NM_PER_KG = 5.0
MAX_FZ_BODY_WEIGHTS = 5.0
MAX_FZ_NO_MASS_N = 10_000.0
MIN_FZ_BODY_WEIGHTS = -1.0
MIN_FZ_NO_MASS_N = -1000.0
MAX_SHEAR_BODY_WEIGHTS = 2.0
COP_OFF_PLATE_M = 0.10
COP_CHECK_MIN_FZ_N = 100.0  # below it a contact's COP is noise (walking2: 0.1 m off at 50 N)


def marker_spikes(x: np.ndarray) -> np.ndarray:
    """Frames (n,) where a marker trajectory (n, 3) in metres jumps away and back: more
    than :data:`MAX_MARKER_DEVIATION_M` from the median of the 5 frames centred on it, or a
    coordinate beyond :data:`MAX_COORDINATE_M`. Frames near gaps are not judged.

    Several markers at once: ``x`` (n, k, 3) gives (n, k), column ``j`` the frames of
    marker ``j`` (each marker judged on its own; one call is cheaper than k)."""
    n = x.shape[0]
    bad = (np.abs(x) > MAX_COORDINATE_M).any(axis=-1)
    if n < 5:
        return bad
    with np.errstate(invalid="ignore"):
        med = np.median(np.lib.stride_tricks.sliding_window_view(x, 5, axis=0), axis=-1)
        dev = np.linalg.norm(x[2:-2] - med, axis=-1)
    bad[2:-2] |= dev > MAX_MARKER_DEVIATION_M
    return bad


def _length_flags(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(a - b, axis=1)
    if not np.isfinite(length).any():
        return np.zeros(len(length), dtype=bool)
    med = float(np.nanmedian(length))
    tol = max(SEGMENT_TOLERANCE_M, SEGMENT_TOLERANCE_FRACTION * med)
    with np.errstate(invalid="ignore"):
        return np.abs(length - med) > tol


def kinematic_flags(model: LowerBodyModel) -> dict[str, dict[str, np.ndarray]]:
    """Per side, per check (``segment length``, ``hip angle range``, ``hip angular
    speed``), the frames that fail it."""
    out: dict[str, dict[str, np.ndarray]] = {}
    lo, hi = HIP_FLEXION_RANGE_DEG
    for side in SIDES:
        s = model.side(side)
        seg = (
            _length_flags(s.hjc, s.kjc) | _length_flags(s.kjc, s.ajc) | _length_flags(s.ajc, s.toe)
        )
        ang = s.hip_angles_deg
        with np.errstate(invalid="ignore"):
            rng = (ang[:, 0] < lo) | (ang[:, 0] > hi) | (np.abs(ang[:, 1]) > MAX_HIP_ADDUCTION_DEG)
            speed = np.zeros(len(ang), dtype=bool)
            if len(ang) > 1:
                step = np.abs(np.diff(ang[:, 0])) * model.rate_hz > MAX_HIP_SPEED_DEG_S
                speed[1:] |= step
                speed[:-1] |= step
        out[side] = {"segment length": seg, "hip angle range": rng, "hip angular speed": speed}
    return out


def moment_flags(moment_nm_per_kg: np.ndarray) -> np.ndarray:
    """Frames whose hip moment exceeds +-:data:`MAX_HIP_MOMENT_NM_PER_KG`."""
    with np.errstate(invalid="ignore"):
        return np.abs(moment_nm_per_kg) > MAX_HIP_MOMENT_NM_PER_KG


def plate_flags(plate: ForcePlate, body_mass_kg: float | None) -> np.ndarray:
    """Analog samples of one plate whose ground reaction is impossible (see the module
    docstring)."""
    f = plate.force_n
    w = plate.wrench_origin_nm
    bad = ~(np.isfinite(f).all(axis=1) & np.isfinite(w).all(axis=1))
    if body_mass_kg:
        bw = 9.81 * body_mass_kg
        hi, lo, shear = (
            MAX_FZ_BODY_WEIGHTS * bw,
            MIN_FZ_BODY_WEIGHTS * bw,
            MAX_SHEAR_BODY_WEIGHTS * bw,
        )
    else:
        hi, lo, shear = MAX_FZ_NO_MASS_N, MIN_FZ_NO_MASS_N, MAX_FZ_NO_MASS_N
    with np.errstate(invalid="ignore", over="ignore"):
        bad |= (f[:, 2] > hi) | (f[:, 2] < lo) | (np.hypot(f[:, 0], f[:, 1]) > shear)
        loaded = f[:, 2] >= COP_CHECK_MIN_FZ_N
        if loaded.any():
            q = (plate.cop_m[loaded] - plate.centre_m) @ plate.rotation
            half = np.abs((plate.corners_m - plate.centre_m) @ plate.rotation).max(axis=0)
            off = (np.abs(q[:, 0]) > half[0] + COP_OFF_PLATE_M) | (
                np.abs(q[:, 1]) > half[1] + COP_OFF_PLATE_M
            )
            bad[np.flatnonzero(loaded)[off]] = True
    return bad


def frames_text(mask: np.ndarray, first_frame: int, limit: int = 4) -> str:
    """``frames 120-121, 300 (C3D 164-165, 344)``: the runs of a frame mask, 0-based
    indices as in the curves, with the file's frame numbers."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return "no frames"
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])

    def runs(offset: int) -> str:
        parts = [
            f"{s + offset}" if s == e else f"{s + offset}-{e + offset}"
            for s, e in zip(starts[:limit], ends[:limit])
        ]
        more = len(starts) - limit
        return ", ".join(parts) + (f" and {more} more runs" if more > 0 else "")

    word = "frame" if idx.size == 1 else "frames"
    return f"{word} {runs(0)} (C3D {runs(first_frame)})"
