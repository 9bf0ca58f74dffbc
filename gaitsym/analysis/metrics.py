"""The paper's evaluation metrics (section IV-D, eqs. 43-48) from analysed trials.

Stateless: DataFrames and arrays in, DataFrames and floats out. The chain for one subject
and condition is::

    analyse_trial(...)  ->  TrialResult (curves, strides)        [gaitsym.biomech]
    stride_peaks(trial, phase)   -> one row per usable stride and side: peak hip
                                    flexion/extension angle and gait phase, ROM, peak hip
                                    flexion moment (net and human-only)
    phase_curves(trial, phase)   -> each gait cycle's hip angle on a common phase grid
    condition_metrics(peaks, curves, impaired_side)
                                 -> SAP_fle, TAP_fle, SAP_ex, TAP_ex, SI_ROM, SI_TOA and the
                                    condition's mean peak hip flexion moment tau_hip
    hpi(tau_hip, tau_hip_normal) -> HPI (eq. 48)

Two sources of the gait phase (``phase_source``), see docs/metrics.md:

* ``"mocap"``: each leg's own strides from the motion-capture gait events, phase =
  (frame - heel strike) / (next heel strike - heel strike) in [0, 1): heel strike = 0.
* ``"controller"``: the controller's corrected phase varphi of each leg (eq. 14) from the
  session log's ControllerTick, put on the C3D's time base by :func:`controller_phase_frame`
  (``t_c3d = (stamp_ns - offset_ns) / 1e9``; the offset is the log time of the trial's first
  frame). Its 0 is each leg's own landmark (~ peak hip flexion), not heel strike.

Peaks are the maximum / minimum of the hip flexion angle in each usable mocap stride (the
stride table's), whichever phase source labels them, so SAP and SI_ROM do not depend on the
phase source; TAP and SI_TOA do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from gaitsym.errors import InputError
from gaitsym.vocabulary import AVERAGING, PHASE_SOURCES

__all__ = [
    "PHASE_SOURCES",
    "AVERAGING",
    "PHASE_GRID_POINTS",
    "PEAK_COLUMNS",
    "CURVE_COLUMNS",
    "DETAIL_COLUMNS",
    "sap",
    "tap",
    "si_rom",
    "si_toa",
    "hpi",
    "wrap_phase",
    "circular_mean_phase",
    "side_average",
    "controller_phase_frame",
    "stride_peaks",
    "phase_curves",
    "condition_metrics",
    "phase_grid",
    "mean_cycle",
    "metrics_table",
    "hpi_gaps",
    "spring_torque",
    "episode_trace",
    "TRACE_COLUMNS",
    "STRIDE_RATIO_LIMITS",
]


STRIDE_RATIO_LIMITS = (0.8, 1.25)
"""In steady walking both legs take the same time per stride. A condition whose median
healthy / impaired stride duration falls outside these limits has strides cut at spurious
(or missed) gait events, and its phase-based metrics (TAP, SI_TOA) are not trustworthy:
gaitsym.analysis.study reports it as a warning."""

PHASE_GRID_POINTS = 100
"""Samples per gait cycle of the common phase grid (phase k / 100, k = 0..99)."""

PEAK_COLUMNS: tuple[str, ...] = (
    "trial",
    "side",
    "stride",
    "start_s",
    "duration_s",
    "peak_flexion_deg",
    "peak_flexion_phase",
    "peak_extension_deg",
    "peak_extension_phase",
    "rom_deg",
    "kinetics_usable",
    "peak_flexion_moment_nm_per_kg",
    "peak_flexion_moment_human_nm_per_kg",
)
"""Columns of :func:`stride_peaks` (phases are fractions of the cycle in [0, 1))."""

CURVE_COLUMNS: tuple[str, ...] = ("trial", "side", "cycle", "phase", "hip_flexion_deg")
"""Columns of :func:`phase_curves` (long format, ``PHASE_GRID_POINTS`` rows per cycle)."""

DETAIL_COLUMNS: tuple[str, ...] = (
    "SAP_fle",
    "TAP_fle",
    "SAP_ex",
    "TAP_ex",
    "SI_ROM",
    "SI_TOA",
    "tau_hip_nm_per_kg",
    "tau_hip_human_nm_per_kg",
    "peak_flexion_hlth_deg",
    "peak_flexion_imp_deg",
    "peak_extension_hlth_deg",
    "peak_extension_imp_deg",
    "peak_flexion_phase_hlth",
    "peak_flexion_phase_imp",
    "peak_extension_phase_hlth",
    "peak_extension_phase_imp",
    "rom_hlth_deg",
    "rom_imp_deg",
    "strides_hlth",
    "strides_imp",
    "kinetic_strides_imp",
    "cycles_hlth",
    "cycles_imp",
    "stride_s_hlth",
    "stride_s_imp",
)
"""Keys of :func:`condition_metrics` (the six symmetry metrics, tau_hip and what they are
made of)."""


# --------------------------------------------------------------------------------------------
# The metrics in closed form (eqs. 43-48)
# --------------------------------------------------------------------------------------------


def sap(theta_hlth_deg: float, theta_imp_deg: float) -> float:
    """Eq. 43: SAP = theta_p,est^hlth - theta_p,est^imp (deg), from the averaged peaks."""
    return float(theta_hlth_deg) - float(theta_imp_deg)


def unit_phase(x: Any) -> Any:
    """A phase (fraction of a cycle) in [0, 1), vectorised (:func:`gaitsym.control.sync.unit_phase`
    is the per-tick scalar form). ``np.mod`` alone can return 1.0 for a value a
    hair below 0 (np.mod(-1e-17, 1.0) == 1.0); that is 0 here."""
    p = np.mod(np.asarray(x, dtype=float), 1.0)
    return np.where(p >= 1.0, 0.0, p) if np.ndim(p) else (0.0 if p >= 1.0 else float(p))


def wrap_phase(x: Any) -> Any:
    """Wrap a phase difference (fraction of a cycle) to [-0.5, 0.5)."""
    return unit_phase(np.asarray(x, dtype=float) + 0.5) - 0.5


def tap(phase_hlth: float, phase_imp: float) -> float:
    """Eq. 44: TAP = 100 (varphi_p,est^hlth - varphi_p,est^imp) in % of the gait cycle.

    Phases are fractions of the cycle; the difference is wrapped to [-50, 50) % so that a peak
    at 0.99 on one side and 0.01 on the other is 2 % apart, not 98 %.
    """
    return float(100.0 * wrap_phase(float(phase_hlth) - float(phase_imp)))


def si_rom(rom_hlth_deg: float, rom_imp_deg: float) -> float:
    """Eqs. 45-46: SI_ROM = (ROM^hlth - ROM^imp) / avg(ROM^hlth, ROM^imp) * 100 (%)."""
    h, i = float(rom_hlth_deg), float(rom_imp_deg)
    mean = 0.5 * (h + i)
    if not mean > 0.0:
        raise InputError(
            f"SI_ROM: the mean range of motion must be > 0 deg, found "
            f"ROM_hlth = {h:g}, ROM_imp = {i:g}"
        )
    return 100.0 * (h - i) / mean


def si_toa(theta_hlth_deg: ArrayLike, theta_imp_deg: ArrayLike) -> float:
    """Eq. 47: SI_TOA = 1 - var(theta^hlth - theta^imp) / var(theta^hlth).

    Both trajectories must be sampled on the same gait-phase grid (each side indexed to its
    own phase). Population variances (the ratio does not depend on ddof).
    """
    h = np.asarray(theta_hlth_deg, dtype=float)
    i = np.asarray(theta_imp_deg, dtype=float)
    if h.shape != i.shape or h.ndim != 1 or h.size < 2:
        raise InputError(
            f"SI_TOA: expected two 1-D trajectories of the same length >= 2, "
            f"found shapes {h.shape} and {i.shape}"
        )
    ok = np.isfinite(h) & np.isfinite(i)
    if ok.sum() < 2:
        raise InputError("SI_TOA: fewer than 2 phase samples where both trajectories exist")
    vh = float(np.var(h[ok]))
    if not vh > 0.0:
        raise InputError("SI_TOA: the healthy trajectory has zero variance")
    return 1.0 - float(np.var(h[ok] - i[ok])) / vh


def hpi(tau_hip_nm_per_kg: float, tau_hip_normal_nm_per_kg: float) -> float:
    """Eq. 48: HPI = tau_hip / tau_hip,NORMAL (the subject's own value in the reference
    condition, NORMAL in the paper; NaN when that is not a positive number).

    Normalising by body weight (m g) or body mass (m) gives the same ratio.
    """
    t, n = float(tau_hip_nm_per_kg), float(tau_hip_normal_nm_per_kg)
    if not (math.isfinite(n) and n > 0.0):
        return float("nan")
    return t / n


# --------------------------------------------------------------------------------------------
# Averaging over strides (eqs. 15-16)
# --------------------------------------------------------------------------------------------


def circular_mean_phase(phases: Sequence[float]) -> float:
    """The circular mean of phases (fractions of a cycle), in [0, 1)."""
    p = np.asarray(phases, dtype=float)
    p = p[np.isfinite(p)]
    if p.size == 0:
        return float("nan")
    ang = 2.0 * np.pi * p
    return float(unit_phase(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) / (2.0 * np.pi)))


def _unwrap_around(phases: np.ndarray, centre: float) -> np.ndarray:
    """Each phase moved by whole cycles to within [centre - 0.5, centre + 0.5)."""
    return centre + wrap_phase(phases - centre)


def side_average(
    values: Sequence[float],
    groups: Sequence[Any] | None = None,
    *,
    averaging: str = "strides",
    n_s: int = 3,
    phase: bool = False,
) -> float:
    """The condition's average of one side's per-stride values (eqs. 15-16).

    ``averaging="strides"``: the mean over every stride. ``"rolling"``: within each group
    (trial; strides in order) the running means over ``n_s`` consecutive strides (eq. 15 or
    16 at every stride i >= n_s), then the mean of all running means. With ``phase=True``
    the values are phases in [0, 1): they are first unwrapped around their circular mean so
    that 0.98 and 0.02 average to 0.0; the result is returned in [0, 1).
    """
    if averaging not in AVERAGING:
        raise InputError(f"averaging {averaging!r}: expected one of {', '.join(AVERAGING)}")
    v = np.asarray(values, dtype=float)
    g = np.zeros(v.size, dtype=int) if groups is None else pd.factorize(pd.Series(groups))[0]
    keep = np.isfinite(v)
    v, g = v[keep], g[keep]
    if v.size == 0:
        return float("nan")
    if phase:
        v = _unwrap_around(v, circular_mean_phase(v))
    if averaging == "strides":
        out = float(v.mean())
    else:
        if not (isinstance(n_s, int) and n_s >= 1):
            raise InputError(f"n_s = {n_s!r}: expected an integer >= 1")
        means = []
        for k in np.unique(g):
            x = v[g == k]
            if x.size >= n_s:
                c = np.cumsum(np.concatenate([[0.0], x]))
                means.append((c[n_s:] - c[:-n_s]) / n_s)
        if not means:
            return float("nan")
        out = float(np.concatenate(means).mean())
    return float(unit_phase(out)) if phase else out


# --------------------------------------------------------------------------------------------
# The controller's phase on the motion-capture time base
# --------------------------------------------------------------------------------------------


def controller_phase_frame(
    ticks: pd.DataFrame,
    offset_ns: int,
    spring_torque_nm: Callable[[np.ndarray], np.ndarray] | None = None,
) -> pd.DataFrame:
    """The logged controller phase (and exo torque) on the C3D time base.

    ``ticks``: ControllerTick rows (columns ``stamp_ns``, ``varphi_left``, ``varphi_right``
    and, for the torque, ``alpha_rad``). ``offset_ns``: the log time of the C3D's first
    frame (frame 0), so ``time_s = (stamp_ns - offset_ns) / 1e9``. ``spring_torque_nm``: the
    spring's torque-deflection map on arrays (:func:`spring_torque` of the session's
    controller configuration): the exo torque actually delivered is the spring
    torque at the deflection the controller measured, alpha = theta - q (eq. 25), flexion
    positive (what the exoskeleton adds to the wearer's hip flexion moment).

    Returns columns ``time_s``, ``varphi_left_unwrapped``, ``varphi_right_unwrapped``
    (cycles, continuous; mod 1 is varphi) and ``exo_torque_nm`` (NaN without a spring map).
    """
    for col in ("stamp_ns", "varphi_left", "varphi_right"):
        if col not in ticks.columns:
            raise InputError(f"controller ticks: column {col!r} missing")
    stamp = ticks["stamp_ns"].to_numpy(dtype=np.int64)
    if stamp.size < 2 or np.any(np.diff(stamp) <= 0):
        raise InputError("controller ticks: need >= 2 ticks with increasing stamp_ns")
    t = (stamp - np.int64(offset_ns)).astype(float) * 1e-9
    out = {"time_s": t}
    for side in ("left", "right"):
        vp = ticks[f"varphi_{side}"].to_numpy(dtype=float)
        out[f"varphi_{side}_unwrapped"] = _unwrap_cycles(vp)
    exo = np.full(t.size, np.nan)
    if spring_torque_nm is not None and "alpha_rad" in ticks.columns:
        exo = spring_torque_nm(ticks["alpha_rad"].to_numpy(dtype=float))
    out["exo_torque_nm"] = exo
    return pd.DataFrame(out)


def spring_torque(curve: Any) -> Callable[[np.ndarray], np.ndarray]:
    """A vectorised torque-deflection map of a :class:`gaitsym.control.sea.SpringCurve`.

    Same map as ``curve.torque_nm`` (odd, piecewise linear, the last segment extended
    linearly; tests compare the two), evaluated on whole arrays.
    """
    xs = np.asarray(curve.alpha, dtype=float)
    ys = np.asarray(curve.torque, dtype=float)
    slope_end = (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])
    slope_start = (ys[1] - ys[0]) / (xs[1] - xs[0])

    def torque(alpha_rad: np.ndarray) -> np.ndarray:
        a = np.asarray(alpha_rad, dtype=float)
        ax = np.abs(a)
        y = np.interp(ax, xs, ys)
        y = np.where(ax > xs[-1], ys[-1] + slope_end * (ax - xs[-1]), y)
        y = np.where(ax < xs[0], ys[0] + slope_start * (ax - xs[0]), y)
        return np.where(a == 0.0, 0.0, np.copysign(y, a))

    return torque


def _unwrap_cycles(varphi: np.ndarray) -> np.ndarray:
    """A phase in [0, 1) made continuous (cycles); NaN samples stay NaN."""
    out = np.full(varphi.shape, np.nan)
    ok = np.isfinite(varphi)
    if ok.any():
        out[ok] = np.unwrap(varphi[ok], period=1.0)
    return out


def _frame_phase(trial_curves: pd.DataFrame, control: pd.DataFrame, side: str) -> np.ndarray:
    """The controller's unwrapped phase of ``side`` at every C3D frame (NaN outside the log)."""
    t = trial_curves.loc[trial_curves.side == side, "time_s"].to_numpy(dtype=float)
    ok = np.isfinite(control[f"varphi_{side}_unwrapped"].to_numpy())
    tc = control["time_s"].to_numpy()[ok]
    u = control[f"varphi_{side}_unwrapped"].to_numpy()[ok]
    if tc.size < 2:
        return np.full(t.size, np.nan)
    return np.interp(t, tc, u, left=np.nan, right=np.nan)


def _check_source(phase_source: str, control: pd.DataFrame | None) -> None:
    if phase_source not in PHASE_SOURCES:
        raise InputError(
            f"phase source {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}",
            option="phase_source",
        )
    if phase_source == "controller" and control is None:
        raise InputError(
            "phase source 'controller' needs the session log's controller phase "
            "(controller_phase_frame); use the mocap phase source for trials without a log",
            option="phase_source",
        )


# --------------------------------------------------------------------------------------------
# Per trial: stride peaks and phase-normalised cycles
# --------------------------------------------------------------------------------------------


def stride_peaks(
    trial: Any,
    phase_source: str = "mocap",
    control: pd.DataFrame | None = None,
    *,
    trial_id: str = "",
    body_mass_kg: float | None = None,
) -> pd.DataFrame:
    """One row per usable stride and side (:data:`PEAK_COLUMNS`).

    ``trial``: a :class:`gaitsym.biomech.trial.TrialResult`. Peak angles, ROM and the peak
    net hip flexion moment are the stride table's. The peak phases are the stride table's
    percent of cycle / 100 (``mocap``) or the controller's varphi of that leg at the peak's
    frame (``controller``, needs ``control`` from :func:`controller_phase_frame`).
    ``peak_flexion_moment_human_nm_per_kg``: the peak over the same stride of the net moment
    minus the logged exo torque / body mass (NaN without a logged exo torque).
    """
    _check_source(phase_source, control)
    st = trial.strides
    # the stride table's columns as arrays, once: selecting a side by boolean indexing of the
    # DataFrame, and a DataFrame per side, cost more than the rest of this function
    usable = st["usable"].astype(bool).to_numpy()
    sides = st["side"].to_numpy()
    col = {c: st[c].to_numpy() for c in ("stride", "start_s")}
    col |= {c: st[c].to_numpy(dtype=int) for c in ("start_frame", "end_frame")}
    col |= {c: st[c].to_numpy(dtype=bool) for c in ("kinetics_usable",)}
    col |= {
        c: st[c].to_numpy(dtype=float)
        for c in (
            "peak_flexion_pct",
            "peak_extension_pct",
            "duration_s",
            "peak_flexion_deg",
            "peak_extension_deg",
            "rom_deg",
            "peak_flexion_moment_nm_per_kg",
        )
    }
    mass = body_mass_kg if body_mass_kg is not None else trial.body_mass_kg
    blocks = []
    curves = trial.curves
    for side in ("left", "right"):
        sel = usable & (sides == side)
        if not sel.any():
            continue
        s = {c: v[sel] for c, v in col.items()}
        start, end = s["start_frame"], s["end_frame"]
        n = end - start
        jf = start + np.rint(s["peak_flexion_pct"] / 100.0 * n).astype(int)
        je = start + np.rint(s["peak_extension_pct"] / 100.0 * n).astype(int)
        if phase_source == "mocap":
            pf = s["peak_flexion_pct"] / 100.0
            pe = s["peak_extension_pct"] / 100.0
        else:
            u = _frame_phase(curves, control, side)
            pf, pe = unit_phase(u[jf]), unit_phase(u[je])
        k_side = int(sel.sum())
        human = np.full(k_side, np.nan)
        exo_col = None if control is None else control["exo_torque_nm"].to_numpy()
        if control is not None and exo_col is not None and np.isfinite(exo_col).any() and mass:
            c = curves[curves.side == side]
            t = c["time_s"].to_numpy(dtype=float)
            ok = np.isfinite(exo_col)
            exo = np.interp(
                t, control["time_s"].to_numpy()[ok], exo_col[ok], left=np.nan, right=np.nan
            )
            m_h = c["hip_flexion_moment_nm_per_kg"].to_numpy(dtype=float) - exo / mass
            kin = s["kinetics_usable"]
            for k in range(k_side):
                seg = m_h[start[k] : end[k] + 1]
                if kin[k] and np.isfinite(seg).any():
                    human[k] = float(np.nanmax(seg))
        blocks.append(
            {
                "trial": [trial_id] * k_side,
                "side": [side] * k_side,
                "stride": s["stride"],
                "start_s": s["start_s"],
                "duration_s": s["duration_s"],
                "peak_flexion_deg": s["peak_flexion_deg"],
                "peak_flexion_phase": pf.astype(float),
                "peak_extension_deg": s["peak_extension_deg"],
                "peak_extension_phase": pe.astype(float),
                "rom_deg": s["rom_deg"],
                "kinetics_usable": s["kinetics_usable"],
                "peak_flexion_moment_nm_per_kg": s["peak_flexion_moment_nm_per_kg"],
                "peak_flexion_moment_human_nm_per_kg": human,
            }
        )
    return _frame_of_blocks(blocks, PEAK_COLUMNS)


def _frame_of_blocks(blocks: list[dict[str, Any]], columns: tuple[str, ...]) -> pd.DataFrame:
    """One DataFrame of the blocks (one per side) stacked, ``columns`` in order: what
    ``pd.concat`` of a DataFrame per block gave, without making those DataFrames. A block's
    value is a list (the text columns) or an array."""
    if not blocks:
        return pd.DataFrame({c: [] for c in columns})
    data: dict[str, Any] = {}
    for c in columns:
        parts = [b[c] for b in blocks]
        data[c] = sum(parts, []) if isinstance(parts[0], list) else np.concatenate(parts)
    return pd.DataFrame(data)


def phase_grid(points: int = PHASE_GRID_POINTS) -> np.ndarray:
    """The common phase grid: k / points, k = 0 .. points - 1 (fractions of the cycle)."""
    return np.arange(points, dtype=float) / points


def phase_curves(
    trial: Any,
    phase_source: str = "mocap",
    control: pd.DataFrame | None = None,
    *,
    trial_id: str = "",
    points: int = PHASE_GRID_POINTS,
) -> pd.DataFrame:
    """Each complete gait cycle's hip flexion angle on the common phase grid.

    ``mocap``: the usable strides of each leg, heel strike to heel strike, phase = (frame -
    start) / (end - start). ``controller``: each whole cycle [k, k + 1) of the leg's unwrapped
    varphi inside the trial (phase 0 = the leg's own landmark); where the synchronisation
    makes varphi step back, the running maximum is used so that phase is monotone. Linear
    interpolation onto :func:`phase_grid`. Long format, :data:`CURVE_COLUMNS`.
    """
    _check_source(phase_source, control)
    g = phase_grid(points)
    blocks = []
    curves = trial.curves
    curve_side = curves["side"].to_numpy()
    flexion = curves["hip_flexion_deg"].to_numpy(dtype=float)
    st = trial.strides
    st_side = st["side"].to_numpy()
    st_usable = st["usable"].astype(bool).to_numpy()
    st_start = st["start_frame"].to_numpy(dtype=int)
    st_end = st["end_frame"].to_numpy(dtype=int)
    for side in ("left", "right"):
        theta = flexion[curve_side == side]
        cycles: list[np.ndarray] = []
        if phase_source == "mocap":
            sel = (st_side == side) & st_usable
            for a, b in zip(st_start[sel], st_end[sel]):
                x = np.arange(b - a + 1, dtype=float) / (b - a)
                cycles.append(np.interp(g, x, theta[a : b + 1]))
        else:
            u = _frame_phase(curves, control, side)
            ok = np.isfinite(u) & np.isfinite(theta)
            if ok.sum() >= 2:
                idx = np.flatnonzero(ok)
                # contiguous run of valid frames only
                uu = np.maximum.accumulate(u[idx])
                th = theta[idx]
                k0, k1 = int(math.ceil(uu[0])), int(math.floor(uu[-1]))
                for k in range(k0, k1):
                    sel = (uu >= k - 0.02) & (uu <= k + 1.02)
                    if sel.sum() < 4:
                        continue
                    x, y = uu[sel], th[sel]
                    x, first = np.unique(x, return_index=True)
                    cycles.append(np.interp(k + g, x, y[first]))
        if cycles:
            k = len(cycles)
            blocks.append(
                {
                    "trial": [trial_id] * (k * points),
                    "side": [side] * (k * points),
                    "cycle": np.repeat(np.arange(k), points),
                    "phase": np.tile(g, k),
                    "hip_flexion_deg": np.concatenate(cycles),
                }
            )
    return _frame_of_blocks(blocks, CURVE_COLUMNS)


# --------------------------------------------------------------------------------------------
# Per condition
# --------------------------------------------------------------------------------------------


def mean_cycle(curves: pd.DataFrame, side: str) -> np.ndarray:
    """The ensemble mean of one side's cycles on the phase grid (NaN-free cycles)."""
    c = curves[curves.side == side]
    if c.empty:
        return np.array([])
    n = int(c.groupby(["trial", "cycle"]).size().iloc[0])
    y = c["hip_flexion_deg"].to_numpy(dtype=float).reshape(-1, n)
    return np.nanmean(y, axis=0)


def condition_metrics(
    peaks: pd.DataFrame,
    curves: pd.DataFrame,
    impaired_side: str,
    *,
    averaging: str = "strides",
    n_s: int = 3,
) -> dict[str, float]:
    """SAP, TAP, SI_ROM, SI_TOA and tau_hip of one subject in one condition.

    ``peaks``: :func:`stride_peaks` rows of every trial of the condition; ``curves``:
    :func:`phase_curves` rows. Per side the peak angles and peak phases are averaged
    (:func:`side_average`, eqs. 15-16); SAP = healthy - impaired (eq. 43), TAP = 100 x
    (healthy - impaired) phase (eq. 44), ROM = averaged peak flexion - averaged peak
    extension per side (eq. 45), SI_ROM (eq. 46); SI_TOA (eq. 47) between the two sides'
    mean cycles on the phase grid. tau_hip is the mean peak hip flexion moment (N m/kg) of
    the impaired side over its kinetics-usable strides (the numerator of eq. 48), and
    tau_hip_human the same after subtracting the exo torque; ``stride_s_*`` the median stride
    durations of each side (equal on average in steady walking: see
    :data:`STRIDE_RATIO_LIMITS`). Returns :data:`DETAIL_COLUMNS`.
    """
    if impaired_side not in ("left", "right"):
        raise InputError(f"impaired side {impaired_side!r}: expected left or right")
    healthy = "right" if impaired_side == "left" else "left"
    out: dict[str, float] = {}
    avg: dict[tuple[str, str], float] = {}
    for role, side in (("hlth", healthy), ("imp", impaired_side)):
        p = peaks[peaks.side == side]
        for q in ("peak_flexion", "peak_extension"):
            avg[(role, f"{q}_deg")] = side_average(
                p[f"{q}_deg"], p["trial"], averaging=averaging, n_s=n_s
            )
            avg[(role, f"{q}_phase")] = side_average(
                p[f"{q}_phase"], p["trial"], averaging=averaging, n_s=n_s, phase=True
            )
        out[f"strides_{role}"] = float(len(p))
        out[f"stride_s_{role}"] = float(np.median(p["duration_s"])) if len(p) else math.nan
        out[f"cycles_{role}"] = float(
            curves[curves.side == side].groupby(["trial", "cycle"]).ngroups
        )
    out["SAP_fle"] = sap(avg[("hlth", "peak_flexion_deg")], avg[("imp", "peak_flexion_deg")])
    out["TAP_fle"] = tap(avg[("hlth", "peak_flexion_phase")], avg[("imp", "peak_flexion_phase")])
    out["SAP_ex"] = sap(avg[("hlth", "peak_extension_deg")], avg[("imp", "peak_extension_deg")])
    out["TAP_ex"] = tap(avg[("hlth", "peak_extension_phase")], avg[("imp", "peak_extension_phase")])
    rom = {
        r: avg[(r, "peak_flexion_deg")] - avg[(r, "peak_extension_deg")] for r in ("hlth", "imp")
    }
    out["SI_ROM"] = (
        si_rom(rom["hlth"], rom["imp"]) if all(map(math.isfinite, rom.values())) else float("nan")
    )
    mh, mi = mean_cycle(curves, healthy), mean_cycle(curves, impaired_side)
    out["SI_TOA"] = si_toa(mh, mi) if mh.size and mi.size else float("nan")
    imp = peaks[(peaks.side == impaired_side) & peaks["kinetics_usable"].astype(bool)]
    out["kinetic_strides_imp"] = float(imp["peak_flexion_moment_nm_per_kg"].notna().sum())
    out["tau_hip_nm_per_kg"] = side_average(
        imp["peak_flexion_moment_nm_per_kg"], imp["trial"], averaging=averaging, n_s=n_s
    )
    out["tau_hip_human_nm_per_kg"] = side_average(
        imp["peak_flexion_moment_human_nm_per_kg"], imp["trial"], averaging=averaging, n_s=n_s
    )
    for role in ("hlth", "imp"):
        for q in ("peak_flexion", "peak_extension"):
            out[f"{q}_{role}_deg"] = avg[(role, f"{q}_deg")]
            out[f"{q}_phase_{role}"] = avg[(role, f"{q}_phase")]
        out[f"rom_{role}_deg"] = rom[role]
    return {k: float(out[k]) for k in DETAIL_COLUMNS}


def metrics_table(
    details: Mapping[tuple[str, str], Mapping[str, float]],
    reference: str | None = None,
    *,
    reference_skipped: bool = False,
) -> pd.DataFrame:
    """Per (subject, condition) details -> one row each with HPI and HPI_human added.

    HPI = tau_hip / tau_hip of the subject's ``reference`` condition (eq. 48; default the
    paper's NORMAL, :data:`gaitsym.analysis.conditions.DEFAULT_CONDITIONS`); HPI_human the
    same with the human-only moments (NaN where a logged exo torque is missing). A subject
    without the reference condition has HPI NaN in every row (:func:`hpi_gaps` lists them);
    when no subject has it, the reference is probably misnamed and an InputError says so,
    unless ``reference_skipped`` (the reference condition's trials exist but were left out,
    e.g. ``skip_bad_trials``): then every HPI is NaN.
    """
    if reference is None:
        from gaitsym.analysis.conditions import DEFAULT_CONDITIONS

        reference = DEFAULT_CONDITIONS.reference
    if details and not reference_skipped and not any(c == reference for _, c in details):
        found = ", ".join(dict.fromkeys(c for _, c in details))
        raise InputError(
            f"no subject has the reference condition {reference!r} that HPI is normalised by "
            f"(eq. 48; conditions found: {found}); name the study's reference condition"
        )
    rows = []
    for (subject, condition), d in details.items():
        norm = details.get((subject, reference), {})
        row = {"subject": subject, "condition": condition, **d}
        row["HPI"] = hpi(d["tau_hip_nm_per_kg"], norm.get("tau_hip_nm_per_kg", float("nan")))
        row["HPI_human"] = hpi(
            d["tau_hip_human_nm_per_kg"], norm.get("tau_hip_human_nm_per_kg", float("nan"))
        )
        rows.append(row)
    return pd.DataFrame(rows)


def hpi_gaps(table: pd.DataFrame, reference: str) -> list[str]:
    """One line per subject of a :func:`metrics_table` whose HPI is undefined because it has
    no ``reference`` condition or no finite tau_hip there."""
    out = []
    for subject, rows in table.groupby("subject", sort=False):
        ref = rows[rows["condition"] == reference]
        if ref.empty:
            why = f"has no {reference} (reference) condition"
        elif not np.isfinite(ref["tau_hip_nm_per_kg"].to_numpy(dtype=float)).all():
            why = f"has no hip flexion moment in its {reference} (reference) condition"
        else:
            continue
        out.append(
            f"subject {subject} {why}: its HPI (eq. 48, relative to the subject's own "
            f"reference) is undefined and left out of HPI in every condition"
        )
    return out


# --------------------------------------------------------------------------------------------
# A session over its episodes (the paper's Fig. 5a)
# --------------------------------------------------------------------------------------------

TRACE_COLUMNS: tuple[str, ...] = (
    "episode",
    "protocol_phase",
    "condition",
    "hil_episode",
    "start_s",
    "end_s",
    "k_theta",
    "k_varphi",
    "e_theta_fle_deg",
    "e_varphi_fle_pct",
    "e_theta_ex_deg",
    "e_varphi_ex_pct",
    "f_mag_nm",
    "objective",
    "gait_cycles",
    "mode",
)
"""Columns of :func:`episode_trace` (``mode``: the controller mode of most of its ticks)."""

_FLAG_GAIT_CYCLE = 1 << 4  # gaitsym.control.controller.FLAG_GAIT_CYCLE
_FLAG_ERRORS_VALID = 1 << 7  # gaitsym.control.controller.FLAG_ERRORS_VALID


def episode_trace(
    ticks: pd.DataFrame,
    episodes: pd.DataFrame | None = None,
    bo: pd.DataFrame | None = None,
    *,
    last_cycles: int | None = None,
) -> pd.DataFrame:
    """One row per episode of a session log (:data:`TRACE_COLUMNS`).

    ``ticks``: ControllerTick rows in log order. ``episodes``: the protocol's episodes
    (columns ``start_tick``, ``end_tick`` = positions of the episode's first and one-past-last
    ControllerTick message in the log, docs/study-layout.md; ``protocol_phase``,
    ``condition``, ``hil_episode``); without it, one episode per HIL episode number of the
    ticks in mode hil. Per episode: the gains K_theta, K_varphi (median over its ticks); the
    symmetry errors (eqs. 17-18; phase errors in % of the cycle) and the assistance F_mag
    (eq. 20) averaged over the gait cycles completed in it with valid errors (only its last
    ``last_cycles`` of them when given: the HIL schedule's evaluation window, section III-C);
    the objective the BO trace (``bo``: BoEpisode rows) recorded for its HIL episode.
    """
    if last_cycles is not None and not (isinstance(last_cycles, int) and last_cycles >= 1):
        raise InputError(f"last_cycles = {last_cycles!r}: expected an integer >= 1 or None")
    tick = ticks["tick"].to_numpy(dtype=np.int64)
    flags = ticks["flags"].to_numpy(dtype=np.int64)
    t_s = ticks["stamp_ns"].to_numpy(dtype=np.int64) * 1e-9
    from gaitsym.control.controller import MODES

    modes = ticks["mode"].to_numpy(dtype=np.int64) if "mode" in ticks.columns else None
    if episodes is None:
        hil = ticks["mode"].to_numpy() == MODES.index("hil")
        ep = ticks["episode"].to_numpy()
        rows = []
        for k in np.unique(ep[hil]):
            sel = np.flatnonzero(hil & (ep == k))
            rows.append(
                {
                    "start_tick": sel[0],
                    "end_tick": sel[-1] + 1,
                    "protocol_phase": "hil",
                    "condition": "",
                    "hil_episode": int(k),
                }
            )
        episodes = pd.DataFrame(
            rows, columns=["start_tick", "end_tick", "protocol_phase", "condition", "hil_episode"]
        )
    objective = {}
    if bo is not None and len(bo):
        objective = dict(zip(bo["episode"].astype(int), bo["objective"].astype(float)))
    out = []
    for n, e in enumerate(episodes.itertuples(index=False), start=1):
        i0, i1 = max(int(e.start_tick), 0), min(int(e.end_tick), tick.size)
        if i1 <= i0:
            continue
        sl = slice(i0, i1)
        cyc = ((flags[sl] & _FLAG_GAIT_CYCLE) != 0) & ((flags[sl] & _FLAG_ERRORS_VALID) != 0)
        if last_cycles is not None:
            kept = np.flatnonzero(cyc)[-last_cycles:]
            cyc[: kept[0] if kept.size else cyc.size] = False

        def at_cycles(col: str, scale: float = 1.0, sl: slice = sl, cyc: np.ndarray = cyc) -> float:
            v = ticks[col].to_numpy(dtype=float)[sl][cyc]
            v = v[np.isfinite(v)]
            return float(v.mean() * scale) if v.size else math.nan

        hil_ep = int(e.hil_episode) if e.hil_episode is not None else -1
        out.append(
            {
                "episode": n,
                "protocol_phase": str(e.protocol_phase),
                "condition": str(e.condition or ""),
                "hil_episode": hil_ep,
                "start_s": float(t_s[i0]),
                "end_s": float(t_s[i1 - 1]),
                "k_theta": float(np.median(ticks["k_theta"].to_numpy(dtype=float)[sl])),
                "k_varphi": float(np.median(ticks["k_varphi"].to_numpy(dtype=float)[sl])),
                "e_theta_fle_deg": at_cycles("e_theta_fle_deg"),
                "e_varphi_fle_pct": at_cycles("e_varphi_fle", 100.0),
                "e_theta_ex_deg": at_cycles("e_theta_ex_deg"),
                "e_varphi_ex_pct": at_cycles("e_varphi_ex", 100.0),
                "f_mag_nm": at_cycles("f_mag_nm"),
                "objective": objective.get(hil_ep, math.nan) if hil_ep >= 0 else math.nan,
                "gait_cycles": int(((flags[sl] & _FLAG_GAIT_CYCLE) != 0).sum()),
                "mode": MODES[int(np.bincount(modes[sl]).argmax())] if modes is not None else "",
            }
        )
    return pd.DataFrame(out, columns=list(TRACE_COLUMNS))
