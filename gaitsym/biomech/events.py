"""Gait events: foot strike / foot off per side, from force plates with a kinematic fallback.

1. Kinematic events (Zeni et al. 2008): foot strike at the maxima of the heel's position
   relative to the sacrum along the direction of progression, foot off at the minima of
   the toe's. The direction of progression is the pelvis' anterior axis (so it works on a
   treadmill, where the pelvis hardly moves, and overground alike).
2. Force events: every plate's vertical force at the analog rate is cut into contacts by a
   hysteresis threshold: a contact is a run above ``low_n`` (20 N) that reaches ``high_n``
   (50 N); its strike is the first sample above ``low_n``, its foot off the last sample
   above ``high_n`` (rising through 20 N, falling through 50 N: the pair with which the
   Vicon events of the gaitalytics treadmill file agree best). A kinematic event is
   replaced by the nearest plate onset (strike) or end (foot off) within
   ``search_s`` (0.1 s) when that foot is over that plate at that time.
   Plate events found within ``search_s`` calibrate Zeni's bias (median lag per side
   and event kind, trial by trial); a plate event is then kept only if it lies within
   ``agree_s`` (0.025 s: 2 frames at 100 Hz, 3 at 120 Hz) of the calibrated kinematic event, and only if the force passes
   between the two thresholds within ``max_transition_s`` (a foot landing on or leaving a
   belt the other foot also loads makes a slow ramp instead).
3. A strike or foot off with no agreeing plate event is the calibrated kinematic event
   (``source = "kinematic"``): on a treadmill that happens when a foot lands on, or
   leaves, a belt the other foot still loads (a crossover step).

Event frames are point-frame indices (0-based); frame = analog sample / (analog rate /
point rate), the onset rounded up and the end rounded down to whole frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
from scipy.signal import find_peaks

from gaitsym.biomech.c3d import C3DTrial, ForcePlate
from gaitsym.biomech.model import SIDES, LowerBodyModel
from gaitsym.errors import InputError

__all__ = [
    "Contact",
    "plate_contacts",
    "kinematic_events",
    "detect_events",
    "EventTable",
    "DEFAULT_LOW_N",
    "DEFAULT_HIGH_N",
    "foot_over_plate",
    "foot_excursion_m",
    "MIN_EXCURSION_M",
]

DEFAULT_LOW_N = 20.0
DEFAULT_HIGH_N = 50.0
# A side whose heel and toe move less than this along the direction of progression,
# relative to the sacrum (1st-99th percentile range), does not walk: standing or a static
# trial. Walking moves them 0.4-0.8 m; quiet standing a few millimetres.
MIN_EXCURSION_M = 0.10


@dataclass(frozen=True)
class Contact:
    """One loaded interval of one plate: strike and foot-off frames (point frames) and
    analog samples."""

    plate: int
    start_frame: int
    end_frame: int
    start_sample: int
    end_sample: int
    rise_samples: int  # from the strike to the first sample above high_n
    fall_samples: int  # from the foot off to the last sample above low_n

    @property
    def run_end_sample(self) -> int:
        """The last sample above low_n: where the plate stops carrying this foot."""
        return self.end_sample + self.fall_samples


def plate_contacts(
    plate: ForcePlate, ratio: int, *, low_n: float = DEFAULT_LOW_N, high_n: float = DEFAULT_HIGH_N
) -> list[Contact]:
    """Contacts of one plate by the hysteresis rule (runs above ``low_n`` reaching
    ``high_n``)."""
    if not 0 < low_n < high_n:
        raise InputError(f"event thresholds need 0 < low_n < high_n, found {low_n}, {high_n}")
    fz = np.nan_to_num(plate.force_n[:, 2], nan=0.0)
    lo = fz > low_n
    edges = np.diff(np.concatenate([[0], lo.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    if starts.size == 0:
        return []
    hi = fz > high_n
    hi_cum = np.concatenate([[0], np.cumsum(hi)])
    keep = hi_cum[ends + 1] - hi_cum[starts] > 0
    hi_idx = np.flatnonzero(hi)
    out = []
    for s, e in zip(starts[keep], ends[keep]):
        # foot off: the last sample above high_n inside this run
        last_hi = int(hi_idx[np.searchsorted(hi_idx, e, side="right") - 1])
        first_hi = int(hi_idx[np.searchsorted(hi_idx, s, side="left")])
        out.append(
            Contact(
                plate.index,
                int(-(-s // ratio)),
                last_hi // ratio,
                int(s),
                last_hi,
                first_hi - int(s),
                int(e) - last_hi,
            )
        )
    return out


def progression_axis(model: LowerBodyModel) -> np.ndarray:
    """Unit horizontal direction of progression: the median pelvis anterior axis."""
    x = np.nanmedian(model.pelvis[:, :, 0], axis=0)
    x[2] = 0.0
    n = np.linalg.norm(x)
    if not np.isfinite(n) or n == 0:
        raise InputError(
            "cannot find the direction of progression: the pelvis frame is "
            "undefined in every frame (ASIS/PSIS markers missing)"
        )
    return x / n


def _heel_toe(model: LowerBodyModel, side: str, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heel (or AJC) and toe relative to the sacrum along the direction of progression
    ``axis``."""
    s = model.side(side)
    heel = s.heel if s.heel is not None else s.ajc
    h = (heel - model.sacrum) @ axis
    t = (s.toe - model.sacrum) @ axis
    if np.all(np.isnan(h)) or np.all(np.isnan(t)):
        raise InputError(
            f"no kinematic events for the {side} side: heel/toe markers missing in every frame"
        )
    return h, t


_Feet = dict[str, tuple[np.ndarray, np.ndarray]]


def _feet(model: LowerBodyModel) -> _Feet:
    """Per side, :func:`_heel_toe` (the progression axis, a median over every frame, found
    once per trial)."""
    axis = progression_axis(model)
    return {side: _heel_toe(model, side, axis) for side in SIDES}


def _excursion(feet: _Feet) -> dict[str, float]:
    return {
        side: float(
            min(np.diff(np.nanpercentile(h, [1, 99]))[0], np.diff(np.nanpercentile(t, [1, 99]))[0])
        )
        for side, (h, t) in feet.items()
    }


def foot_excursion_m(model: LowerBodyModel) -> dict[str, float]:
    """Per side, the smaller of the heel's and the toe's excursion (m, 1st-99th percentile
    range) along the direction of progression relative to the sacrum."""
    return _excursion(_feet(model))


def kinematic_events(
    model: LowerBodyModel, *, min_step_s: float = 0.4, min_excursion_m: float = MIN_EXCURSION_M
) -> dict[str, dict[str, np.ndarray]]:
    """Zeni et al. (2008) strikes and foot offs per side (frame indices); none for a side
    whose foot excursion is below ``min_excursion_m`` (not walking)."""
    feet = _feet(model)
    return _kinematic_events(model, feet, _excursion(feet), min_step_s, min_excursion_m)


def _kinematic_events(
    model: LowerBodyModel,
    feet: _Feet,
    excursion: dict[str, float],
    min_step_s: float,
    min_excursion_m: float,
) -> dict[str, dict[str, np.ndarray]]:
    dist = max(1, int(round(min_step_s * model.rate_hz)))
    out: dict[str, dict[str, np.ndarray]] = {}
    for side in SIDES:
        h, t = feet[side]
        if not excursion[side] >= min_excursion_m:
            out[side] = {"strike": np.zeros(0, dtype=int), "off": np.zeros(0, dtype=int)}
            continue
        hs, _ = find_peaks(
            np.nan_to_num(h, nan=-np.inf), distance=dist, height=float(np.nanmedian(h))
        )
        to, _ = find_peaks(
            np.nan_to_num(-t, nan=-np.inf), distance=dist, height=float(np.nanmedian(-t))
        )
        out[side] = {"strike": hs, "off": to}
    return out


@dataclass(frozen=True)
class EventTable:
    """Events of one trial: one row per event (side, kind, frame, source, plate)."""

    rows: pd.DataFrame  # columns: side, event, frame, time_s, source, plate
    contacts: tuple[Contact, ...] = ()
    ratio: int = 1
    excursion_m: dict[str, float] | None = None  # per side, see foot_excursion_m

    def walking(self, side: str, min_excursion_m: float = MIN_EXCURSION_M) -> bool:
        """Whether the side's foot moves enough to walk (see :data:`MIN_EXCURSION_M`)."""
        return self.excursion_m is None or self.excursion_m.get(side, 0.0) >= min_excursion_m

    def to_pandas(self) -> pd.DataFrame:
        return self.rows.copy()

    @cached_property
    def columns(self) -> dict[str, np.ndarray]:
        """The rows' columns as numpy arrays (made once): the stride table and the stance
        masks select a side's events several times per trial, and comparing and indexing
        the DataFrame's string columns costs far more than the same on a few dozen array
        elements. (Computed from ``rows``, which is never modified.)"""
        return {c: self.rows[c].to_numpy() for c in self.rows.columns}

    def frames(self, side: str, event: str) -> np.ndarray:
        c = self.columns
        return c["frame"][(c["side"] == side) & (c["event"] == event)]


def foot_over_plate(
    model: LowerBodyModel, side: str, plate: ForcePlate, frame: int, margin_m: float = 0.05
) -> bool:
    """Whether the toe, ankle centre or heel is over the plate (within ``margin_m``)."""
    s = model.side(side)
    pts = [s.toe[frame], s.ajc[frame]] + ([s.heel[frame]] if s.heel is not None else [])
    rot = plate.rotation
    lo = (plate.corners_m - plate.centre_m) @ rot
    for p in pts:
        if np.any(np.isnan(p)):
            continue
        q = (p - plate.centre_m) @ rot
        if (
            lo[:, 0].min() - margin_m <= q[0] <= lo[:, 0].max() + margin_m
            and lo[:, 1].min() - margin_m <= q[1] <= lo[:, 1].max() + margin_m
        ):
            return True
    return False


def detect_events(
    trial: C3DTrial,
    model: LowerBodyModel,
    *,
    use_plates: bool = True,
    low_n: float = DEFAULT_LOW_N,
    high_n: float = DEFAULT_HIGH_N,
    search_s: float = 0.10,
    agree_s: float = 0.025,
    max_transition_s: float = 0.04,
) -> EventTable:
    """Strikes and foot offs per side: plate events where a foot is on a plate, Zeni
    kinematic events elsewhere (see the module docstring)."""
    feet = _feet(model)
    excursion = _excursion(feet)
    kin = _kinematic_events(model, feet, excursion, 0.4, MIN_EXCURSION_M)
    contacts: list[Contact] = []
    if use_plates and trial.plates and trial.analog_rate_hz > 0:
        ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz))
        for plate in trial.plates:
            contacts += plate_contacts(plate, ratio, low_n=low_n, high_n=high_n)
    starts = np.array([c.start_frame for c in contacts], dtype=int)
    ends = np.array([c.end_frame for c in contacts], dtype=int)
    n = trial.n_frames
    search_frames = max(1, int(round(search_s * trial.point_rate_hz)))
    agree_frames = max(1, int(round(agree_s * trial.point_rate_hz)))
    max_transition = int(round(max_transition_s * trial.analog_rate_hz))

    def match(side: str, kind: str, k: int, window: tuple[int, int]):
        cand = starts if kind == "strike" else ends
        if not cand.size:
            return None
        for j in np.argsort(np.abs(cand - k), kind="stable"):
            d = int(cand[j] - k)
            if abs(d) > max(abs(window[0]), abs(window[1])):
                break
            if not window[0] <= d <= window[1]:
                continue
            f = int(cand[j])
            c = contacts[j]
            sharp = (c.rise_samples if kind == "strike" else c.fall_samples) <= max_transition
            if sharp and 0 <= f < n and foot_over_plate(model, side, trial.plate(c.plate), f):
                return f, c.plate
        return None

    # pass 1: plate events near the kinematic ones; their median lag calibrates Zeni's bias
    offsets: dict[tuple[str, str], int] = {}
    for side in SIDES:
        for kind in ("strike", "off"):
            lags = [
                m[0] - k
                for k in kin[side][kind]
                if (m := match(side, kind, int(k), (-search_frames, search_frames)))
            ]
            offsets[(side, kind)] = int(round(float(np.median(lags)))) if lags else 0
    # pass 2: a plate event is kept only if it agrees with the calibrated kinematic event
    rows: list[tuple[str, str, int, str, int]] = []
    for side in SIDES:
        for kind in ("strike", "off"):
            off = offsets[(side, kind)]
            for k in kin[side][kind]:
                kc = int(np.clip(k + off, 0, n - 1))
                m = match(side, kind, kc, (-agree_frames, agree_frames))
                if m is None:
                    rows.append((side, kind, kc, "kinematic", -1))
                else:
                    rows.append((side, kind, m[0], "force", m[1]))
    # one row per (side, event, frame), the first one kept; then in (frame, side, event)
    # order, ties in row order (Python's sort is stable; on a few dozen rows it is far
    # cheaper than the DataFrame's drop_duplicates and sort_values)
    first: dict[tuple[str, str, int], tuple[str, str, int, str, int]] = {}
    for r in rows:
        first.setdefault((r[0], r[1], r[2]), r)
    unique = sorted(first.values(), key=lambda r: (r[2], r[0], r[1]))
    df = pd.DataFrame(unique, columns=["side", "event", "frame", "source", "plate"])
    df["time_s"] = df["frame"] / trial.point_rate_hz
    ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz)) if trial.plates else 1
    return EventTable(
        df[["side", "event", "frame", "time_s", "source", "plate"]],
        tuple(contacts),
        ratio,
        excursion,
    )
