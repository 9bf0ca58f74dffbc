"""The stride table: one row per stride (strike to next strike of the same side).

Columns (a contract, see docs/biomechanics.md):
``stride, side, start_frame, end_frame, start_s, end_s, duration_s, foot_off_pct,
event_source, plate, crossover, usable, kinetics_usable, peak_flexion_deg,
peak_flexion_pct, peak_extension_deg, peak_extension_pct, rom_deg,
peak_flexion_moment_nm_per_kg, peak_flexion_moment_pct``.

Percentages are of the gait cycle: ``100 * (frame - start_frame) / (end_frame -
start_frame)``. ``peak_extension_deg`` is the minimum of the hip flexion angle (negative
when the hip is extended). ``usable``: both strikes and the foot off found, the duration
within 0.6-1.6x the side's median and no missing hip angle in the stride.
``kinetics_usable``: also the strike and foot off of this stance seen by the same plate, no
crossover, the other foot not on that plate during the stance, and moments computed.
``excluded``: why a stride is not usable although its events were found ("" when it is, or
when only its events fall short): ``implausible kinematics`` (a frame of the stride failed
the plausibility checks of :mod:`gaitsym.biomech.plausibility`, or its range of motion
exceeds 120 deg) or ``implausible kinetics`` (its moment or ground reaction failed them;
the angles stay usable).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from gaitsym.biomech.c3d import C3DTrial, ForcePlate
from gaitsym.biomech.events import EventTable, foot_over_plate
from gaitsym.biomech.model import SIDES, LowerBodyModel

__all__ = ["stride_table", "STRIDE_COLUMNS", "stance_mask", "contact_mask"]

STRIDE_COLUMNS = [
    "stride",
    "side",
    "start_frame",
    "end_frame",
    "start_s",
    "end_s",
    "duration_s",
    "foot_off_pct",
    "event_source",
    "plate",
    "crossover",
    "usable",
    "kinetics_usable",
    "peak_flexion_deg",
    "peak_flexion_pct",
    "peak_extension_deg",
    "peak_extension_pct",
    "rom_deg",
    "peak_flexion_moment_nm_per_kg",
    "peak_flexion_moment_pct",
    "excluded",
]

# A walking stride's hip range of motion is 30-70 deg (running ~60-80); above this limit
# the angles are not a hip's (a flipped frame axis, a wrapped angle).
MAX_STRIDE_ROM_DEG = 120.0


def _loaded(trial: C3DTrial, plate: ForcePlate, frame: int, low_n: float) -> bool:
    ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz))
    fz = plate.force_n[:, 2]
    k = min(frame * ratio, fz.size - 1)
    return bool(fz[k] > low_n)


@dataclass(frozen=True)
class _Event:
    frame: int
    source: str
    plate: int


def _side_events(events: EventTable, side: str) -> dict[str, list[_Event]]:
    """The side's strikes and foot offs, each in frame order (ties in row order).

    Selected on the table's numpy columns (:attr:`EventTable.columns`), not the
    DataFrame: this runs eight times per trial, and boolean indexing of the string columns
    cost more than the rest of the stride table."""
    c = events.columns
    frame, source, plate = c["frame"], c["source"], c["plate"]
    out = {}
    for kind in ("strike", "off"):
        idx = np.flatnonzero((c["side"] == side) & (c["event"] == kind))
        idx = idx[np.argsort(frame[idx], kind="stable")]
        out[kind] = [_Event(int(frame[i]), str(source[i]), int(plate[i])) for i in idx]
    return out


def _stances(events: EventTable, side: str) -> list[tuple[_Event, _Event]]:
    """(strike, foot off) pairs: each strike with the first foot off before the next one."""
    ev = _side_events(events, side)
    offs = np.array([e.frame for e in ev["off"]], dtype=int)
    strikes = ev["strike"]
    out = []
    for i, hs in enumerate(strikes):
        j = int(np.searchsorted(offs, hs.frame, side="right"))
        if j >= offs.size:
            continue
        if i + 1 < len(strikes) and offs[j] >= strikes[i + 1].frame:
            continue
        out.append((hs, ev["off"][j]))
    return out


def stance_mask(events: EventTable, n_frames: int, side: str) -> np.ndarray:
    """Per frame, the plate whose force belongs to this foot (-1: none).

    A stance whose strike and foot off were both seen by the same plate gets that plate's
    whole contact: from the strike to the last sample above the low threshold (past the
    foot-off event, which is where the force falls through the high threshold)."""
    plate = np.full(n_frames, -1, dtype=int)
    run_end = {(c.plate, c.start_frame): c.run_end_sample // events.ratio for c in events.contacts}
    for hs, to in _stances(events, side):
        if not (hs.source == "force" and to.source == "force" and hs.plate == to.plate):
            continue
        end = max(to.frame, run_end.get((hs.plate, hs.frame), to.frame))
        plate[hs.frame : min(end, n_frames - 1) + 1] = hs.plate
    return plate


def contact_mask(events: EventTable, n_frames: int, side: str) -> np.ndarray:
    """Per frame, whether the foot may be on the ground: strike to the next foot off, the
    frames before a first foot off that follows no strike, and every frame of a side with
    no event at all (standing, or events not found: the foot's load is unknown)."""
    mask = np.zeros(n_frames, dtype=bool)
    ev = _side_events(events, side)
    offs = np.array([e.frame for e in ev["off"]], dtype=int)
    strikes = np.array([e.frame for e in ev["strike"]], dtype=int)
    if not offs.size and not strikes.size:
        mask[:] = True
        return mask
    if offs.size and (not strikes.size or offs[0] < strikes[0]):
        mask[: offs[0] + 1] = True
    for hs in ev["strike"]:
        j = int(np.searchsorted(offs, hs.frame, side="right"))
        end = int(offs[j]) if j < offs.size else n_frames - 1
        mask[hs.frame : end + 1] = True
    return mask


def stride_table(
    trial: C3DTrial,
    model: LowerBodyModel,
    events: EventTable,
    hip_moment_nm_per_kg: dict[str, np.ndarray] | None = None,
    *,
    low_n: float = 20.0,
    implausible_kinematics: dict[str, np.ndarray] | None = None,
    implausible_kinetics: dict[str, np.ndarray] | None = None,
) -> pd.DataFrame:
    """The stride table of one trial (see the module docstring for the columns).
    ``implausible_*``: per side, frames that failed the plausibility checks; a stride
    touching one is excluded (kinematics: not usable; kinetics: not kinetics-usable)."""
    rows: list[dict] = []
    rate = trial.point_rate_hz
    stances = {s: _stances(events, s) for s in SIDES}
    for side in SIDES:
        other = "right" if side == "left" else "left"
        ev = _side_events(events, side)
        strikes = ev["strike"]
        offs = np.array([e.frame for e in ev["off"]], dtype=int)
        o_start = np.array([hs.frame for hs, _ in stances[other]], dtype=int)
        o_end = np.array([to.frame for _, to in stances[other]], dtype=int)
        for i in range(len(strikes) - 1):
            hs, hs2 = strikes[i], strikes[i + 1]
            a, b = hs.frame, hs2.frame
            j0 = int(np.searchsorted(offs, a, side="right"))
            j1 = int(np.searchsorted(offs, b, side="left"))
            to = ev["off"][j0] if j1 - j0 == 1 else None
            srcs = {hs.source, hs2.source} | ({to.source} if to is not None else set())
            source = srcs.pop() if len(srcs) == 1 else "mixed"
            crossover = False
            for e in (hs, to):
                if e is None or e.source != "kinematic" or not trial.plates:
                    continue
                # a kinematic event while a plate under this foot is loaded: a crossover
                if any(
                    _loaded(trial, p, e.frame, low_n) and foot_over_plate(model, side, p, e.frame)
                    for p in trial.plates
                ):
                    crossover = True
            plate = (
                hs.plate
                if (
                    to is not None
                    and hs.source == "force"
                    and to.source == "force"
                    and hs.plate == to.plate
                )
                else -1
            )
            if plate >= 0 and to is not None and o_start.size:
                overlap = np.flatnonzero((o_end >= a) & (o_start <= to.frame))
                for k in overlap:
                    ohs, oto = stances[other][k]
                    if (ohs.plate == plate and ohs.source == "force") or (
                        oto.plate == plate and oto.source == "force"
                    ):
                        crossover = True
            flex = model.side(side).hip_angles_deg[a : b + 1, 0]
            rows.append(
                dict(
                    side=side,
                    start_frame=a,
                    end_frame=b,
                    start_s=a / rate,
                    end_s=b / rate,
                    duration_s=(b - a) / rate,
                    foot_off_pct=100.0 * (to.frame - a) / (b - a) if to is not None else np.nan,
                    event_source=source,
                    plate=plate,
                    crossover=crossover,
                    _complete=to is not None and not np.isnan(flex).any(),
                    _flex=flex,
                    _mom=(
                        hip_moment_nm_per_kg[side][a : b + 1]
                        if hip_moment_nm_per_kg is not None
                        else None
                    ),
                )
            )
    out = []
    for side in SIDES:
        side_rows = [x for x in rows if x["side"] == side]
        if not side_rows:
            continue
        med = float(np.median([x["duration_s"] for x in side_rows]))
        bad_kin = implausible_kinematics.get(side) if implausible_kinematics else None
        bad_dyn = implausible_kinetics.get(side) if implausible_kinetics else None
        for x in side_rows:
            a, b = x["start_frame"], x["end_frame"] + 1
            ok_len = 0.6 * med <= x["duration_s"] <= 1.6 * med
            excluded = ""
            flex = x["_flex"]
            rom = float(np.nanmax(flex) - np.nanmin(flex)) if np.isfinite(flex).any() else np.nan
            if (bad_kin is not None and bad_kin[a:b].any()) or rom > MAX_STRIDE_ROM_DEG:
                excluded = "implausible kinematics"
            usable = bool(x["_complete"] and ok_len and not excluded)
            kin_ok = bool(
                usable and x["plate"] >= 0 and not x["crossover"] and x["_mom"] is not None
            )
            if kin_ok and bad_dyn is not None and bad_dyn[a:b].any():
                kin_ok = False
                excluded = "implausible kinetics"
            n = len(flex) - 1
            pct = lambda j, n=n: 100.0 * j / n
            if np.isnan(flex).all():
                pf = pe = pfp = pep = np.nan
            else:
                jf, je = int(np.nanargmax(flex)), int(np.nanargmin(flex))
                pf, pe, pfp, pep = flex[jf], flex[je], pct(jf), pct(je)
            pm = pmp = np.nan
            mom = x["_mom"]
            if kin_ok and mom is not None and not np.isnan(mom).all():
                jm = int(np.nanargmax(mom))
                pm, pmp = float(mom[jm]), pct(jm)
            out.append(
                dict(
                    side=side,
                    start_frame=x["start_frame"],
                    end_frame=x["end_frame"],
                    start_s=x["start_s"],
                    end_s=x["end_s"],
                    duration_s=x["duration_s"],
                    foot_off_pct=x["foot_off_pct"],
                    event_source=x["event_source"],
                    plate=x["plate"],
                    crossover=x["crossover"],
                    usable=usable,
                    kinetics_usable=kin_ok,
                    peak_flexion_deg=float(pf),
                    peak_flexion_pct=float(pfp),
                    peak_extension_deg=float(pe),
                    peak_extension_pct=float(pep),
                    rom_deg=float(pf - pe),
                    peak_flexion_moment_nm_per_kg=pm,
                    peak_flexion_moment_pct=pmp,
                    excluded=excluded,
                )
            )
    # in (start_frame, side) order, ties in row order (a stable sort of a few dozen rows
    # here rather than the DataFrame's sort_values: the same order, a fraction of the cost)
    out.sort(key=lambda x: (x["start_frame"], x["side"]))
    df = pd.DataFrame(out, columns=[c for c in STRIDE_COLUMNS if c != "stride"])
    if df.empty:  # typed even when empty (a static trial), so boolean selection works
        df = df.astype(
            {"crossover": bool, "usable": bool, "kinetics_usable": bool, "plate": int}
            | {c: int for c in ("start_frame", "end_frame")}
            | {c: str for c in ("side", "event_source", "excluded")}
            | {c: float for c in STRIDE_COLUMNS[4:8] + STRIDE_COLUMNS[13:20]}
        )
    df.insert(0, "stride", np.arange(len(df), dtype=int))
    return df
