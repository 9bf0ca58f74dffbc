"""Assistive torque: ILC magnitude, start-phase adaptation and the unimodal curve (eqs. 19-24).

::

    tau_d = F_mag(e_theta_fle) * F_curve(varphi_imp, e_varphi_fle)                 (eq. 19)
    F_mag(i) = lambda_theta F_mag(i-1) + (1 - lambda_theta) K_theta e_theta_fle    (eq. 20)
    h = 1/2 {tanh[a (kappa - 1/2)] - tanh[a (kappa - 3/2)]}                        (eq. 21)
    kappa = (varphi - varphi_start) / delta_varphi_rise                            (eq. 22)
    varphi_start(i) = lambda_varphi varphi_start(i-1)
                      + (1 - lambda_varphi) (varphi_start_init - K_varphi e_varphi_fle) (eq. 23)
    F_curve = h(varphi_imp, varphi_start)                                          (eq. 24)

Slip in eq. 21: the paper prints "+" between the two tanh terms, which gives a step
(-1, 0, +1), not the unimodal curve of its Fig. 3; the difference is the bump that rises
around kappa = 1/2, peaks at kappa = 1 (varphi_peak = varphi_start + delta_varphi_rise,
so the start phase sets the peak timing as the paper says) with height tanh(a/2), and
falls around kappa = 3/2. varphi - varphi_start is taken modulo 1 so that the curve is
continuous across the phase wrap.

F_mag and varphi_start are updated once per gait cycle i (the ILC iteration). When
e_theta_fle < 0 (the impaired side flexes more than the healthy one) no assistance is
applied: F_mag(i) = 0. The torque is clamped to the exoskeleton's 19.8 N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gaitsym.control._validate import check_range, interpreted_class
from gaitsym.control.sync import unit_phase

TORQUE_LIMIT_NM = 19.8
"""Peak assistive torque of the nSEA hip exoskeleton (paper section II-B.3)."""


@interpreted_class
@dataclass(frozen=True)
class AssistConfig:
    """ILC and torque-curve parameters (docs/parameters.md gives the sources)."""

    lambda_theta: float = 0.7
    """Forgetting factor of F_mag (eq. 20): 0.7^10 < 3 %, settled within an episode's first half."""
    lambda_varphi: float = 0.7
    """Forgetting factor of varphi_start (eq. 23)."""
    varphi_start_init: float = 0.58
    """Start phase of the torque curve in the landmark-synchronised phase (0 = impaired PHF)."""
    start_clamp: float = 0.05
    """varphi_start stays within varphi_start_init +- this (the paper's safety limit)."""
    rise: float = 0.15
    """delta_varphi_rise of eq. 22: the peak comes this much phase after the start."""
    a: float = 8.0
    """Steepness of the tanh flanks (eq. 21); the peak height is tanh(a/2)."""
    torque_limit_nm: float = TORQUE_LIMIT_NM
    """Hard limit of tau_d and of F_mag."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        owner = "assist"
        check_range(owner, "lambda_theta", c.lambda_theta, 0.0, 1.0, high_open=True)
        check_range(owner, "lambda_varphi", c.lambda_varphi, 0.0, 1.0, high_open=True)
        check_range(owner, "varphi_start_init", c.varphi_start_init, 0.0, 1.0, high_open=True)
        check_range(owner, "start_clamp", c.start_clamp, 0.0, 0.25)
        check_range(owner, "rise", c.rise, 0.01, 0.5)
        check_range(owner, "a", c.a, 0.0, 100.0, low_open=True)
        check_range(
            owner, "torque_limit_nm", c.torque_limit_nm, 0.0, TORQUE_LIMIT_NM, low_open=True
        )


def torque_curve(varphi: float, varphi_start: float, rise: float, a: float) -> float:
    """h(varphi, varphi_start) of eqs. 21-22 (with the sign slip fixed)."""
    kappa = unit_phase(varphi - varphi_start) / rise
    return 0.5 * (math.tanh(a * (kappa - 0.5)) - math.tanh(a * (kappa - 1.5)))


class AssistiveTorque:
    """Iterative learning control of the assistive torque of the impaired leg.

    ``config``: the :class:`AssistConfig` to run (default: the defaults)."""

    __slots__ = ("config", "f_mag_nm", "varphi_start", "_rise", "_a", "_limit")

    def __init__(self, config: AssistConfig | None = None) -> None:
        self.config = config or AssistConfig()
        self._rise = self.config.rise
        self._a = self.config.a
        self._limit = self.config.torque_limit_nm
        self.reset()

    def reset(self) -> None:
        self.f_mag_nm = 0.0
        self.varphi_start = self.config.varphi_start_init

    def update_cycle(
        self, e_theta_fle_deg: float, e_varphi_fle: float, k_theta: float, k_varphi: float
    ) -> None:
        """One ILC iteration at the end of gait cycle i (eqs. 20 and 23).

        NaN errors (not enough strides yet) leave the state unchanged.
        """
        cfg = self.config
        if not math.isnan(e_theta_fle_deg):
            if e_theta_fle_deg < 0.0:
                self.f_mag_nm = 0.0
            else:
                f = (
                    cfg.lambda_theta * self.f_mag_nm
                    + (1.0 - cfg.lambda_theta) * k_theta * e_theta_fle_deg
                )
                self.f_mag_nm = min(max(f, 0.0), cfg.torque_limit_nm)
        if not math.isnan(e_varphi_fle):
            target = cfg.varphi_start_init - k_varphi * e_varphi_fle
            s = cfg.lambda_varphi * self.varphi_start + (1.0 - cfg.lambda_varphi) * target
            lo = cfg.varphi_start_init - cfg.start_clamp
            hi = cfg.varphi_start_init + cfg.start_clamp
            self.varphi_start = min(max(s, lo), hi)

    def torque(self, varphi_imp: float) -> float:
        """tau_d at the impaired leg's corrected phase (eqs. 19, 24), clamped."""
        tau = self.f_mag_nm * torque_curve(varphi_imp, self.varphi_start, self._rise, self._a)
        return min(max(tau, -self._limit), self._limit)
