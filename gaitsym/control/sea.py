"""Torque control of the nonlinear series-elastic actuator (paper eqs. 25-26).

The output torque is set by the deflection of the series spring (eq. 25)

    alpha = theta - q        (theta: motor side, q: output side, rad)

and a cascade PI loop on the deflection with velocity feedback and torque feedforward
(eq. 26)

    tau_m = (k_vp + k_vi/s) [ (k_pp + k_pi/s)(alpha_d - alpha) - theta_dot ] + k_f tau_d

where alpha_d is the deflection at which the spring delivers tau_d (the inverse of the
spring's torque-deflection curve). Discretisation: backward-rectangle integrators updated
with the measured dt; the fed-back velocity is an encoder difference quotient through a
first-order low-pass (the encoders are quantised).

Which velocity is fed back (``velocity_feedback``): the paper's eq. 26 writes the motor
velocity theta_dot (``"motor"``). On a wearer whose hip swings at ~2 rad/s that term makes
the loop a damper that resists the human: on the reference plant of tests/test_sea.py the
torque error while the output moves is 2.6 N m RMS. Feeding back the deflection rate
alpha_dot = theta_dot - q_dot instead (``"deflection"``, the default) leaves the step
response unchanged (the output is still when it is measured) and cuts that error to
0.22 N m RMS. docs/controller.md records this deviation. Anti-windup by conditional integration: an
integrator does not grow while the motor command is saturated in the direction it would
push. Torques are output-referred (after the gearbox) and limited to
``motor_torque_limit_nm``.

The spring is nonlinear (a nSEA): its torque-deflection map is a monotone, odd,
piecewise-linear curve given by points for alpha >= 0 in the config.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gaitsym.control._validate import check_choice, check_range, interpreted_class
from gaitsym.errors import ConfigError


def _default_spring_alpha() -> tuple[float, ...]:
    return tuple(round(0.01 * i, 10) for i in range(26))  # 0 .. 0.25 rad


def _default_spring_torque() -> tuple[float, ...]:
    # A hardening spring: 100 N m/rad at rest, 475 N m/rad at 0.25 rad deflection
    # (tau = 100 alpha + 2000 alpha^3), the shape of a cam-based nonlinear SEA.
    return tuple(round(100.0 * a + 2000.0 * a**3, 10) for a in _default_spring_alpha())


@interpreted_class
@dataclass(frozen=True)
class SeaConfig:
    """Gains, limits and spring curve of the torque loop."""

    k_pp: float = 40.0
    """Deflection-loop proportional gain, 1/s (deflection error -> velocity reference)."""
    k_pi: float = 20.0
    """Deflection-loop integral gain, 1/s^2."""
    k_vp: float = 4.0
    """Velocity-loop proportional gain, N m s/rad."""
    k_vi: float = 20.0
    """Velocity-loop integral gain, N m/rad."""
    k_f: float = 1.0
    """Torque feedforward gain (1: the motor supplies the spring torque statically)."""
    motor_torque_limit_nm: float = 25.0
    """Output-referred motor torque limit."""
    velocity_cutoff_hz: float = 40.0
    """Cut-off of the low-pass on the velocity estimate."""
    velocity_feedback: str = "deflection"
    """Velocity fed back in eq. 26: "deflection" (alpha_dot, default) or "motor" (theta_dot, literal)."""
    # Quoted for mypyc (docs/performance.md): the compiled class then keeps the generic hint
    # that typing.get_type_hints (gaitsym.control.config) reads, not the bare ``tuple``.
    spring_alpha_rad: tuple[float, ...] = _default_spring_alpha()
    """Deflection points (alpha >= 0, increasing, starting at 0) of the spring curve."""
    spring_torque_nm: tuple[float, ...] = _default_spring_torque()
    """Spring torque at those deflections (increasing, starting at 0); odd extension below 0."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        owner = "sea"
        for name in ("k_pp", "k_pi", "k_vp", "k_vi", "k_f"):
            check_range(owner, name, getattr(c, name), 0.0, 1e6)
        check_range(
            owner, "motor_torque_limit_nm", c.motor_torque_limit_nm, 0.0, 200.0, low_open=True
        )
        check_range(owner, "velocity_cutoff_hz", c.velocity_cutoff_hz, 0.0, 1e4, low_open=True)
        check_choice(owner, "velocity_feedback", c.velocity_feedback, ("deflection", "motor"))
        a, t = c.spring_alpha_rad, c.spring_torque_nm
        if len(a) != len(t) or len(a) < 2:
            raise ConfigError(
                f"sea.spring_alpha_rad and sea.spring_torque_nm must have the same length >= 2 "
                f"(got {len(a)} and {len(t)})"
            )
        for name, seq in (("spring_alpha_rad", a), ("spring_torque_nm", t)):
            for i, v in enumerate(seq):
                check_range(owner, f"{name}[{i}]", v, 0.0, 1e4)
            if seq[0] != 0.0 or any(y <= x for x, y in zip(seq, seq[1:])):
                raise ConfigError(f"sea.{name} = {list(seq)} must start at 0 and strictly increase")


class SpringCurve:
    """The odd, monotone, piecewise-linear torque-deflection map of the nSEA spring.

    ``alpha_rad``, ``torque_nm``: the curve's points for alpha >= 0, deflections (rad) and
    the spring torques there (N m), both of the same length >= 2, starting at 0 and
    increasing (as :class:`SeaConfig` checks; not checked here). Below 0 the map is the odd
    extension; beyond the last point the last segment extends linearly.
    """

    __slots__ = ("alpha", "torque")

    def __init__(self, alpha_rad: Sequence[float], torque_nm: Sequence[float]) -> None:
        self.alpha = list(alpha_rad)
        self.torque = list(torque_nm)

    @staticmethod
    def _interp(x: float, xs: list[float], ys: list[float]) -> float:
        ax = abs(x)
        i = bisect.bisect_right(xs, ax) - 1
        i = min(max(i, 0), len(xs) - 2)  # the last segment extends linearly
        x0, x1 = xs[i], xs[i + 1]
        y = ys[i] + (ys[i + 1] - ys[i]) * (ax - x0) / (x1 - x0)
        return math.copysign(y, x) if x != 0.0 else 0.0

    def torque_nm(self, alpha_rad: float) -> float:
        """Spring torque at deflection ``alpha_rad``."""
        return self._interp(alpha_rad, self.alpha, self.torque)

    def deflection_rad(self, torque_nm: float) -> float:
        """The deflection at which the spring delivers ``torque_nm`` (the inverse map)."""
        return self._interp(torque_nm, self.torque, self.alpha)


class SeaTorqueLoop:
    """The discrete cascade PI torque loop of eq. 26.

    ``config``: the :class:`SeaConfig` (gains, limits, spring curve; default: the defaults)."""

    __slots__ = (
        "config",
        "spring",
        "i_pos",
        "i_vel",
        "velocity",
        "_fb_prev",
        "_use_motor",
        "alpha",
        "saturated",
        "_g",
        "_g_dt",
        "_k_pp",
        "_k_pi",
        "_k_vp",
        "_k_vi",
        "_k_f",
        "_limit",
    )

    def __init__(self, config: SeaConfig | None = None) -> None:
        self.config = config or SeaConfig()
        points: Any = self.config  # untyped read (mypyc): spring points given as lists work too
        self.spring = SpringCurve(points.spring_alpha_rad, points.spring_torque_nm)
        self._use_motor = self.config.velocity_feedback == "motor"
        c = self.config
        self._k_pp, self._k_pi, self._k_vp, self._k_vi, self._k_f = (
            c.k_pp,
            c.k_pi,
            c.k_vp,
            c.k_vi,
            c.k_f,
        )
        self._limit = c.motor_torque_limit_nm
        self.reset()

    def reset(self) -> None:
        self.i_pos = 0.0
        self.i_vel = 0.0
        self.velocity = 0.0
        """The filtered fed-back velocity (alpha_dot or theta_dot), rad/s."""
        self._fb_prev: float | None = None
        self._g = 0.0
        self._g_dt = -1.0
        self.alpha = 0.0
        self.saturated = False

    def step(self, tau_d_nm: float, theta_rad: float, q_rad: float, dt_s: float) -> float:
        """One control period: return the motor torque command tau_m (N m, output-referred)."""
        cfg = self.config
        alpha = theta_rad - q_rad
        self.alpha = alpha
        fb = theta_rad if self._use_motor else alpha
        prev = self._fb_prev
        self._fb_prev = fb
        if prev is not None and dt_s > 0.0:
            raw = (fb - prev) / dt_s
            if dt_s != self._g_dt:  # the low-pass gain changes only when dt does
                self._g_dt = dt_s
                self._g = 1.0 - math.exp(-2.0 * math.pi * cfg.velocity_cutoff_hz * dt_s)
            self.velocity += self._g * (raw - self.velocity)
        err = self.spring.deflection_rad(tau_d_nm) - alpha
        vel_ref = self._k_pp * err + self.i_pos
        vel_err = vel_ref - self.velocity
        tau = self._k_vp * vel_err + self.i_vel + self._k_f * tau_d_nm
        limit = self._limit
        tau_m = min(max(tau, -limit), limit)
        self.saturated = tau_m != tau
        if dt_s > 0.0:
            # Conditional integration (anti-windup): freeze while saturated the same way.
            if not (self.saturated and (tau > 0.0) == (err > 0.0)):
                self.i_pos += self._k_pi * err * dt_s
            if not (self.saturated and (tau > 0.0) == (vel_err > 0.0)):
                self.i_vel += self._k_vi * vel_err * dt_s
        return tau_m
