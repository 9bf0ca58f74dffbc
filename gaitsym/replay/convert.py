"""From a mapped foreign log to the controller's inputs: orientations to hip angles, numbers
to radians, several topics merged by stamp as the live loop would see them.

**Orientation to angle** (never through Euler angles): with the thigh orientation
``R_thigh(t)`` and, when ``relative_to`` is given, the parent's ``R_parent(t)`` (the newest
sample at or before ``t``), ``R(t) = R_parent^T R_thigh``; the neutral ``R_ref`` is the
quaternion mean (the eigenvector method, Markley 2007) of ``R`` over the first seconds of the
log (``reference = "first:5.0"``) or the identity (``"none"``); the hip angle is the twist of
``R_ref^T R(t)`` about the flexion axis ``a`` (in the thigh sensor's frame): with
``R_ref^T R(t)`` as the unit quaternion ``(w, v)``, ``w >= 0``, the angle is
``2 atan2(v . a, w)``. A motion that is a flexion about ``a`` combined with rotations about
axes perpendicular to ``a`` applied outside it (abduction, rotation of the whole body, the
sensor's mounting when ``a`` is given in the sensor's frame) leaves exactly the flexion
angle; an Euler angle folds the sagittal motion into the other two near its singularity.

Quaternions are normalised; samples that are not finite or whose norm is off 1 by more than
:data:`QUAT_NORM_TOLERANCE` are counted and skipped. ``axis = "auto"`` estimates the axis as
the principal axis of the relative angular velocity over the first :data:`AUTO_AXIS_S`
seconds, its sign such that flexing (the swing, about a third of a stride) is the shorter
part of the stride; the replay reports what it found.

**Merging** follows the live rule: a merged sample exists at every stamp of any of its
sources and holds each source's newest sample at or before it (a source whose newest sample
is older than the controller's ``max_sample_age_s`` gives NaN, as a dead sensor would); the
tick then consumes the newest merged sample at or before it. Streams are processed as the log
is read: a sample is final once any stream has passed it by :data:`SLACK_NS`; a sample
arriving later (stamped before that) is counted as late and dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs.foreign import TopicSamples
from gaitsym.replay.mapping import InputMap, SourceSpec

QUAT_NORM_TOLERANCE = 0.1
"""A quaternion whose norm differs from 1 by more than this is skipped (after normalising
the others): all-zero orientations (an IMU that publishes none) and garbage."""

SLACK_NS = 2_000_000_000
"""How far behind the most advanced stream a sample may arrive and still be used."""

AUTO_AXIS_S = 60.0
"""Seconds of data (from the first valid sample) that ``axis = "auto"`` estimates from."""

NO_OVERLAP_S = 60.0
"""Seconds of thigh data without any parent sample at or before it, after which
``relative_to`` is reported as not overlapping in time."""

_I64_MAX = np.iinfo(np.int64).max


# ---------------------------------------------------------------------- quaternion maths
def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) arrays in (x, y, z, w) order."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """The conjugate (the inverse of a unit quaternion), (x, y, z, w) order."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def normalise_quats(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit quaternions, ok) where ok marks the finite rows whose norm is within
    :data:`QUAT_NORM_TOLERANCE` of 1."""
    norm = np.linalg.norm(q, axis=-1)
    ok = np.isfinite(norm) & (np.abs(norm - 1.0) <= QUAT_NORM_TOLERANCE)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = q / norm[..., None]
    return unit, ok


def twist_angle(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The twist angle (rad, in [-pi, pi]) of unit quaternions (x, y, z, w) about ``axis``
    (a unit vector in the rotated body's frame)."""
    along = q[..., :3] @ axis
    w = q[..., 3]
    sign = np.where(w < 0, -1.0, 1.0)
    return 2.0 * np.arctan2(sign * along, sign * w)


def quat_mean(q: np.ndarray) -> np.ndarray:
    """The chordal L2 mean of unit quaternions (the eigenvector of the largest eigenvalue of
    sum q q^T; sign-invariant), as a unit quaternion with w >= 0."""
    m = q.T @ q
    _, vectors = np.linalg.eigh(m)
    mean = vectors[:, -1]
    return mean if mean[3] >= 0 else -mean


def body_rates(q: np.ndarray, t_ns: np.ndarray) -> np.ndarray:
    """Angular velocity (rad/s) in the body frame between consecutive unit quaternions."""
    if len(q) < 2:
        return np.zeros((0, 3))
    d = quat_mul(quat_conj(q[:-1]), q[1:])
    d = np.where(d[:, 3:4] < 0, -d, d)
    s = np.linalg.norm(d[:, :3], axis=1)
    angle = 2.0 * np.arctan2(s, d[:, 3])
    dt = np.diff(t_ns) * 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = d[:, :3] * (angle / np.where(s > 0, s, 1.0) / np.where(dt > 0, dt, np.nan))[:, None]
    return rate[np.isfinite(rate).all(axis=1)]


def principal_axis(q: np.ndarray, t_ns: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(axis, share of the angular-velocity variance about it, flexing fraction) of a stream
    of relative orientations: the principal axis of the body-frame angular velocity, signed
    so that the rotation about it is positive (flexing) for less than half of the time."""
    rates = body_rates(q, t_ns)
    if len(rates) < 10:
        raise ValueError("too few samples to estimate an axis")
    values, vectors = np.linalg.eigh(rates.T @ rates)
    axis = vectors[:, -1]
    share = float(values[-1] / values.sum()) if values.sum() > 0 else 0.0
    about = rates @ axis
    moving = np.abs(about) > 0.1 * np.percentile(np.abs(about), 95)  # robust to a jump
    positive = float(np.mean(about[moving] > 0)) if moving.any() else 0.5
    if positive > 0.5:
        axis, positive = -axis, 1.0 - positive
    return axis, share, positive


# ---------------------------------------------------------------------- buffers
class Signal:
    """One time series (stamps in ns, values) kept sorted; samples stamped at or before
    ``frontier`` (already used) are late and dropped."""

    def __init__(self, name: str, width: int = 0) -> None:
        self.name = name
        self.width = width
        self.t = np.zeros(0, dtype=np.int64)
        self.v = np.zeros((0, width) if width else 0)
        self.frontier: int | None = None
        self.count = 0
        self.late = 0
        self.skipped = 0
        self.first: int | None = None
        self.last: int | None = None

    def add(self, t: np.ndarray, v: np.ndarray) -> None:
        """Append samples (any order)."""
        if not len(t):
            return
        if self.frontier is not None:
            late = t <= self.frontier
            if late.any():
                self.late += int(late.sum())
                t, v = t[~late], v[~late]
                if not len(t):
                    return
        self.count += len(t)
        lo, hi = int(t.min()), int(t.max())
        self.first = lo if self.first is None else min(self.first, lo)
        self.last = hi if self.last is None else max(self.last, hi)
        t = np.concatenate([self.t, t])
        v = np.concatenate([self.v, v])
        if len(t) > 1 and np.any(t[1:] < t[:-1]):
            order = np.argsort(t, kind="stable")
            t, v = t[order], v[order]
        self.t, self.v = t, v

    def trim(self, upto: int) -> None:
        """Keep the samples after ``upto`` and the newest one at or before it."""
        keep = max(int(np.searchsorted(self.t, upto, side="right")) - 1, 0)
        self.t, self.v = self.t[keep:], self.v[keep:]
        self.frontier = upto if self.frontier is None else max(self.frontier, upto)


def zoh_merge(
    signals: list[Signal], after: int | None, upto: int, max_age_ns: int
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """At every stamp of any signal in (after, upto]: each signal's newest sample at or
    before it; returns (stamps, values per signal, valid per signal). Trims the signals."""
    lo = -1 if after is None else after
    parts = [s.t[(s.t > lo) & (s.t <= upto)] for s in signals]
    u = np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)
    values, valid = [], []
    for s in signals:
        idx = np.searchsorted(s.t, u, side="right") - 1
        ok = idx >= 0
        safe = np.where(ok, idx, 0)
        if len(s.t):
            ok &= (u - s.t[safe]) <= max_age_ns
            values.append(s.v[safe])
        else:
            values.append(np.full((len(u), s.width) if s.width else len(u), np.nan))
        valid.append(ok)
    for s in signals:
        s.trim(upto)
    return u, values, valid


# ---------------------------------------------------------------------- one input
@dataclass
class InputReport:
    """What the replay says about one mapped input (JSON ``inputs``)."""

    spec: SourceSpec
    type_name: str = ""
    stamp: str = ""
    samples: int = 0
    skipped: int = 0
    late: int = 0
    used: int = 0
    axis: tuple[float, float, float] | None = None
    axis_share: float | None = None
    flexing_fraction: float | None = None
    reference: list[float] | None = None
    parent_samples: int = 0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        out = self.spec.describe()
        out.update(
            type=self.type_name,
            stamp=self.stamp,
            samples=self.samples,
            skipped_samples=self.skipped,
            late_samples=self.late,
            used_samples=self.used,
        )
        if self.spec.kind == "orientation":
            out["axis"] = None if self.axis is None else [round(x, 6) for x in self.axis]
            out["axis_source"] = "map" if self.spec.axis is not None else "auto"
            if self.spec.axis is None:
                out["axis_share"] = self.axis_share
                out["flexing_fraction"] = self.flexing_fraction
            out["reference_quaternion_xyzw"] = self.reference
            if self.spec.relative_to is not None:
                out["relative_to_samples"] = self.parent_samples
        return out


class AngleInput:
    """One hip angle or encoder angle, streamed: the source signal(s) in, radians out."""

    def __init__(self, spec: SourceSpec, max_age_ns: int) -> None:
        self.spec = spec
        self.max_age_ns = max_age_ns
        self.report = InputReport(spec)
        width = 4 if spec.kind == "orientation" else 0
        self.main = Signal(spec.section, width)
        self.parent = Signal(f"{spec.section}.relative_to", width) if spec.relative_to else None
        self.out = Signal(spec.section + ".angle")
        self._after: int | None = None
        # orientation state
        self._pending_t: list[np.ndarray] = []
        self._pending_q: list[np.ndarray] = []
        self._ref: np.ndarray | None = (
            None if spec.reference_s is not None else np.array([0, 0, 0, 1.0])
        )
        self._axis: np.ndarray | None = None if spec.axis is None else np.array(spec.axis)
        self._first_valid: int | None = None
        self._seen_main: int | None = None
        self.ready: int | None = None
        """Stamps up to which this input's angle stream is final."""

    @property
    def signals(self) -> list[Signal]:
        return [self.main] + ([self.parent] if self.parent is not None else [])

    def add(self, key: str, samples: TopicSamples) -> None:
        """Route decoded values into the thigh (or number) signal or the parent signal."""
        target = self.parent if key.endswith(".relative_to") else self.main
        assert target is not None
        v = samples.values[key]
        t = samples.stamp_ns
        if self.spec.kind == "orientation":
            v, ok = normalise_quats(v)
        else:
            ok = np.isfinite(v)
        bad = int((~ok).sum())
        if bad:
            target.skipped += bad
            t, v = t[ok], v[ok]
        target.add(t, v)

    def emit(self, upto: int, final: bool) -> None:
        """Convert what is final up to ``upto`` into the angle stream ``out``."""
        if self.spec.kind == "numeric":
            s = self.main
            pick = (s.t <= upto) & (s.t > (-1 if self._after is None else self._after))
            t, v = s.t[pick], s.v[pick]
            s.trim(upto)
            rad = np.radians(v) if self.spec.units == "deg" else v.astype(float)
            self.out.add(t, self.spec.scale * rad + math.radians(self.spec.offset_deg))
            self._after = upto
            self.ready = upto
            return
        if self.parent is None:
            s = self.main
            pick = (s.t <= upto) & (s.t > (-1 if self._after is None else self._after))
            t, q = s.t[pick], s.v[pick]
            s.trim(upto)
        else:
            u, (qt, qp), (vt, vp) = zoh_merge(
                [self.main, self.parent], self._after, upto, self.max_age_ns
            )
            ok = vt & vp
            if len(u) and self._seen_main is None and vt.any():
                self._seen_main = int(u[np.flatnonzero(vt)[0]])
            t, q = u[ok], quat_mul(quat_conj(qp[ok]), qt[ok])
            if (
                self._first_valid is None
                and not len(t)
                and self._seen_main is not None
                and (upto - self._seen_main > NO_OVERLAP_S * 1e9 or final)
            ):
                self._no_overlap()
        self._after = upto
        if len(t):
            self._pending_t.append(t)
            self._pending_q.append(q)
            if self._first_valid is None:
                self._first_valid = int(t[0])
        if not self._pending_t:
            if final and self._first_valid is None and self.parent is not None and self.main.count:
                self._no_overlap()
            if self._first_valid is None or (self._ref is not None and self._axis is not None):
                self.ready = upto  # nothing to wait for: the others need not hold their data
            return
        if self._ref is None or self._axis is None:
            span = (upto - (self._first_valid or upto)) * 1e-9
            need = max(self.spec.reference_s or 0.0, AUTO_AXIS_S if self._axis is None else 0.0)
            if span < need and not final:
                return  # still collecting the reference / axis window
            self._fix_reference_and_axis()
        t = np.concatenate(self._pending_t)
        q = np.concatenate(self._pending_q)
        self._pending_t, self._pending_q = [], []
        assert self._ref is not None and self._axis is not None
        d = quat_mul(quat_conj(self._ref), q)
        angle = self.spec.scale * twist_angle(d, self._axis) + math.radians(self.spec.offset_deg)
        self.out.add(t, angle)
        self.ready = upto

    def _no_overlap(self) -> None:
        spec = self.spec
        m, p = self.main, self.parent
        assert p is not None
        span = lambda s: "no samples" if s.first is None else f"{s.first}..{s.last} ns"
        raise InputError(
            f"[{spec.section}] relative_to = {spec.relative_to!r}: no overlap in time with "
            f"{spec.topic} ({spec.topic}: {span(m)}; {spec.relative_to}: {span(p)}; a sample "
            f"pairs with the parent's newest within {self.max_age_ns / 1e9:g} s); check that "
            'both topics are stamped on one clock (stamp = "log_time" uses the log times)'
        )

    def _fix_reference_and_axis(self) -> None:
        t = np.concatenate(self._pending_t)
        q = np.concatenate(self._pending_q)
        self._pending_t, self._pending_q = [t], [q]
        t0 = int(t[0])
        if self._ref is None:
            window = t <= t0 + int(round((self.spec.reference_s or 0.0) * 1e9))
            self._ref = quat_mean(q[window])
            self.report.reference = [round(float(x), 9) for x in self._ref]
        if self._axis is None:
            window = t <= t0 + int(round(AUTO_AXIS_S * 1e9))
            try:
                axis, share, flexing = principal_axis(q[window], t[window])
            except ValueError:
                raise InputError(
                    f'[{self.spec.section}] axis = "auto": too few samples to estimate the '
                    "flexion axis; give it as a vector"
                ) from None
            self._axis = axis
            self.report.axis_share = round(share, 4)
            self.report.flexing_fraction = round(flexing, 4)
            self.report.notes.append(
                f'[{self.spec.section}] axis = "auto" found [{", ".join(f"{x:.3f}" for x in axis)}] '
                f"in the thigh sensor's frame (principal axis of the angular velocity"
                f"{' relative to ' + self.spec.relative_to if self.spec.relative_to else ''} over "
                f"the first {min(AUTO_AXIS_S, (t[window][-1] - t0) / 1e9):.0f} s, "
                f"{share * 100:.0f} % of its variance; signed so that flexing is the shorter part "
                f"of the stride, {flexing * 100:.0f} % of the time): check it, and put it in the "
                "map to fix it"
            )
        self.report.axis = tuple(float(x) for x in self._axis)  # type: ignore[assignment]


# ---------------------------------------------------------------------- the whole map
class MappedStreams:
    """The mapped inputs of one replay, streamed: decoded topic samples in, the controller's
    merged hip-angle and encoder streams out (as gaitsym's HipAngles / SeaState columns)."""

    def __init__(self, input_map: InputMap, max_age_ns: int) -> None:
        self.map = input_map
        self.max_age_ns = max_age_ns
        self.left = AngleInput(input_map.hip_left, max_age_ns)
        self.right = AngleInput(input_map.hip_right, max_age_ns)
        self.theta = AngleInput(input_map.theta, max_age_ns) if input_map.theta else None
        self.q = AngleInput(input_map.q, max_age_ns) if input_map.q else None
        self.inputs = [i for i in (self.left, self.right, self.theta, self.q) if i is not None]
        self._routes: dict[tuple[str, str], AngleInput] = {}
        for inp in self.inputs:
            for topic, request in inp.spec.requests():
                self._routes[(topic, request.key)] = inp
        self._imu_after: int | None = None
        self._enc_after: int | None = None
        self._imu_seq = 0
        self._enc_seq = 0
        self._max_seen: int | None = None

    @property
    def has_encoders(self) -> bool:
        return self.theta is not None

    def add(self, samples: TopicSamples) -> None:
        """Take one decoded block of a mapped topic."""
        for key in samples.values:
            inp = self._routes.get((samples.topic, key))
            if inp is not None:
                inp.add(key, samples)
        if len(samples.stamp_ns):
            hi = int(samples.stamp_ns.max())
            self._max_seen = hi if self._max_seen is None else max(self._max_seen, hi)

    def emit(
        self, final: bool = False
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None, int | None]:
        """(HipAngles columns, SeaState columns or None, stamps up to which both are final)."""
        if self._max_seen is None:
            return _empty_imu(), (_empty_enc() if self.has_encoders else None), None
        upto = _I64_MAX - 1 if final else self._max_seen - SLACK_NS
        for inp in self.inputs:
            inp.emit(upto, final)
        ready = [inp.ready for inp in self.inputs]
        if any(r is None for r in ready):
            return _empty_imu(), (_empty_enc() if self.has_encoders else None), None
        until = min(r for r in ready if r is not None)
        u, (a, b), (va, vb) = zoh_merge(
            [self.left.out, self.right.out], self._imu_after, until, self.max_age_ns
        )
        self._imu_after = until
        imu = {
            "stamp_ns": u,
            "seq": np.arange(self._imu_seq, self._imu_seq + len(u), dtype=np.int64),
            "left_rad": np.where(va, a, np.nan),
            "right_rad": np.where(vb, b, np.nan),
        }
        self._imu_seq += len(u)
        enc = None
        if self.theta is not None and self.q is not None:
            u, (th, qq), (vt, vq) = zoh_merge(
                [self.theta.out, self.q.out], self._enc_after, until, self.max_age_ns
            )
            self._enc_after = until
            enc = {
                "stamp_ns": u,
                "seq": np.arange(self._enc_seq, self._enc_seq + len(u), dtype=np.int64),
                "theta_rad": np.where(vt, th, np.nan),
                "q_rad": np.where(vq, qq, np.nan),
            }
            self._enc_seq += len(u)
        return imu, enc, until

    def reports(self) -> list[InputReport]:
        """Per input, what was read and found (after the end)."""
        out = []
        for inp in self.inputs:
            r = inp.report
            r.samples = inp.main.count + inp.main.skipped + inp.main.late
            r.skipped = inp.main.skipped + (inp.parent.skipped if inp.parent else 0)
            r.late = inp.main.late + (inp.parent.late if inp.parent else 0)
            r.used = inp.out.count
            if inp.parent is not None:
                r.parent_samples = inp.parent.count + inp.parent.skipped + inp.parent.late
            out.append(r)
        return out


def _empty_imu() -> dict[str, np.ndarray]:
    z = np.zeros(0)
    return {
        "stamp_ns": np.zeros(0, np.int64),
        "seq": np.zeros(0, np.int64),
        "left_rad": z,
        "right_rad": z,
    }


def _empty_enc() -> dict[str, np.ndarray]:
    z = np.zeros(0)
    return {
        "stamp_ns": np.zeros(0, np.int64),
        "seq": np.zeros(0, np.int64),
        "theta_rad": z,
        "q_rad": z,
    }
