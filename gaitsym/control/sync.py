"""Landmark gait events and phase synchronisation (paper eqs. 8-14).

The landmark signal is the hip-angle difference (eq. 8)

    delta_theta = theta_imp - theta_hlth,

whose maximum is the impaired side's landmark and whose minimum is the healthy side's.

Causal detection rule (it runs live): the detector alternates between looking for a
maximum and a minimum. While looking for a maximum it keeps the running maximum of
delta_theta and the oscillator phases at that instant; the maximum is *confirmed* when
delta_theta has fallen ``hysteresis_rad`` below it (and vice versa for a minimum). The
event is stamped with the time and phases of the extremum itself, so the phase error is
not biased by the confirmation latency; the latency (time from the extremum to the
confirmation) is reported with every event. For a hip-angle difference of amplitude A
(rad) and stride frequency f it is about acos(1 - h/A) / (2 pi f) for a sinusoid: ~0.07 s
for A = 0.7 rad (40 deg), h = 0.05 rad (3 deg), f = 0.885 Hz.

Synchronisation (eqs. 9-14): at each event the raw AO phase of each leg at the extremum is
compared with its target and the offset delta_phi follows

    delta_phi' = K_phi (e_phi(t_k) - delta_phi) exp(-omega (t - t_k))     (eq. 13)
    varphi     = mod(phi - delta_phi, 1)                                (eq. 14)

with t_k the confirmation time of the last event. For the healthy leg the targets are the
paper's: phase 0.5 at the impaired landmark (eq. 11) and 0 at its own landmark (eq. 12).
The paper leaves the impaired leg's phase implicit ("advances or lags half a gait cycle
compared to the healthy side"); here it is synchronised the same way with the roles
swapped: 0 at its own landmark (the maximum) and 0.5 at the healthy landmark. So each
leg's corrected phase is 0 at its own landmark, and the two phases are half a cycle apart
in a symmetric gait. Phase errors are wrapped to [-0.5, 0.5) so that a phase near 1 and a
target of 0 give a small error, not a jump of a whole cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gaitsym.control._validate import check_range, interpreted_class

EVENT_NONE = 0
EVENT_MAX = 1
"""Maximum of delta_theta confirmed: the impaired side's landmark (t_k1)."""
EVENT_MIN = -1
"""Minimum of delta_theta confirmed: the healthy side's landmark (t_k2)."""


def wrap_half(x: float) -> float:
    """Wrap a phase difference to [-0.5, 0.5] (both ends are the same point on the circle)."""
    return (x + 0.5) % 1.0 - 0.5


def unit_phase(x: float) -> float:
    """mod(x, 1) in [0, 1): Python's % returns 1.0 for tiny negative x, folded to 0."""
    r = x % 1.0
    return 0.0 if r >= 1.0 else r


@interpreted_class
@dataclass(frozen=True)
class SyncConfig:
    """Landmark detection and phase synchronisation parameters."""

    hysteresis_rad: float = math.radians(3.0)
    """Drop (rise) below (above) the running max (min) of delta_theta that confirms it."""
    k_phi: float = 10.0
    """K_phi of eq. 13, 1/s. Per event the offset error shrinks by exp(-K_phi/omega)."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        check_range("sync", "hysteresis_rad", c.hysteresis_rad, 0.0, 1.0, low_open=True)
        check_range("sync", "k_phi", c.k_phi, 0.0, 1000.0)


class LandmarkDetector:
    """Causal alternating max/min detector of delta_theta with hysteresis."""

    __slots__ = (
        "config",
        "_seek",
        "_ext",
        "_ext_t_ns",
        "_ext_phi_imp",
        "_ext_phi_hlth",
        "_max",
        "_max_t_ns",
        "_max_phi",
        "_min",
        "_min_t_ns",
        "_min_phi",
        "event_t_ns",
        "event_phi_imp",
        "event_phi_hlth",
        "latency_ns",
        "_h",
    )

    def __init__(self, config: SyncConfig | None = None) -> None:
        self.config = config or SyncConfig()
        self._h = self.config.hysteresis_rad
        self.reset()

    def reset(self) -> None:
        self._seek = EVENT_NONE  # until the first event, look for both
        self._max = -math.inf
        self._min = math.inf
        self._max_t_ns = self._min_t_ns = 0
        self._max_phi = (0.0, 0.0)
        self._min_phi = (0.0, 0.0)
        self.event_t_ns = 0
        self.event_phi_imp = 0.0
        self.event_phi_hlth = 0.0
        self.latency_ns = 0

    def step(self, t_ns: int, delta_theta: float, phi_imp: float, phi_hlth: float) -> int:
        """Feed one sample; return EVENT_MAX, EVENT_MIN or EVENT_NONE.

        On an event, ``event_t_ns``, ``event_phi_imp``, ``event_phi_hlth`` hold the time and
        raw phases at the extremum and ``latency_ns`` the confirmation delay.
        """
        h = self._h
        seek = self._seek
        if seek != EVENT_MIN and delta_theta > self._max:
            self._max, self._max_t_ns, self._max_phi = delta_theta, t_ns, (phi_imp, phi_hlth)
        if seek != EVENT_MAX and delta_theta < self._min:
            self._min, self._min_t_ns, self._min_phi = delta_theta, t_ns, (phi_imp, phi_hlth)
        if seek != EVENT_MIN and delta_theta < self._max - h:
            self._emit(t_ns, self._max_t_ns, self._max_phi)
            self._seek = EVENT_MIN
            self._min, self._min_t_ns, self._min_phi = delta_theta, t_ns, (phi_imp, phi_hlth)
            return EVENT_MAX
        if seek != EVENT_MAX and delta_theta > self._min + h:
            self._emit(t_ns, self._min_t_ns, self._min_phi)
            self._seek = EVENT_MAX
            self._max, self._max_t_ns, self._max_phi = delta_theta, t_ns, (phi_imp, phi_hlth)
            return EVENT_MIN
        return EVENT_NONE

    def _emit(self, t_ns: int, ext_t_ns: int, phis: tuple[float, float]) -> None:
        self.event_t_ns = ext_t_ns
        self.event_phi_imp, self.event_phi_hlth = phis
        self.latency_ns = t_ns - ext_t_ns


class PhaseSync:
    """The phase offset delta_phi of one leg (eqs. 9-14).

    ``target_at_max`` / ``target_at_min`` are the phases this leg should have at the
    impaired (maximum) and healthy (minimum) landmark; ``config``: the :class:`SyncConfig`
    whose ``k_phi`` it uses (default: the defaults).
    """

    __slots__ = (
        "config",
        "target_at_max",
        "target_at_min",
        "delta",
        "e_k",
        "t_k_ns",
        "_active",
        "_k_phi",
    )

    def __init__(
        self, target_at_max: float, target_at_min: float, config: SyncConfig | None = None
    ) -> None:
        self.config = config or SyncConfig()
        self.target_at_max = target_at_max
        self.target_at_min = target_at_min
        self._k_phi = self.config.k_phi
        self.reset()

    def reset(self) -> None:
        self.delta = 0.0
        self.e_k = 0.0
        self.t_k_ns = 0
        self._active = False

    def on_event(self, event: int, phi_at_extremum: float, t_detect_ns: int) -> float:
        """Record a landmark: the synchronisation error e_phi(t_k) (eqs. 11-12)."""
        target = self.target_at_max if event == EVENT_MAX else self.target_at_min
        self.e_k = wrap_half(phi_at_extremum - target)
        self.t_k_ns = t_detect_ns
        self._active = True
        return self.e_k

    def step(self, t_ns: int, dt_s: float, phi: float, omega_rad_s: float) -> float:
        """Integrate eq. 13 over ``dt_s`` and return the corrected phase varphi (eq. 14)."""
        if self._active and dt_s > 0.0:
            decay = math.exp(-omega_rad_s * (t_ns - self.t_k_ns) * 1e-9)
            # The error is wrapped so delta follows e_k the short way round the circle.
            gap = (self.e_k - self.delta + 0.5) % 1.0 - 0.5
            self.delta = (self.delta + self._k_phi * gap * decay * dt_s + 0.5) % 1.0 - 0.5
        return unit_phase(phi - self.delta)
