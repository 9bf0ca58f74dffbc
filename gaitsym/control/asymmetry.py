"""Gait asymmetry analysis (paper eqs. 15-18).

Per stride and leg, the peak hip flexion (PHF: the maximum of the hip angle) and peak hip
extension (PHE: the minimum) are recorded with the corrected gait phase at which they occur,
[theta_p(i), varphi_p(i)]. The last N_s strides are averaged (eqs. 15-16) and the spatial
and temporal symmetry errors are healthy minus impaired (eqs. 17-18).

Where a stride's peak is searched: with the synchronisation of :mod:`gaitsym.control.sync`
each leg's corrected phase is 0 at its own landmark (the extremum of delta_theta), which
for a near-sinusoidal gait is that leg's PHF; its PHE falls near 0.5. Searching between
phase wraps would cut the PHF search window in two, so each peak is searched in a window
of half a cycle centred on its expected phase (PHF: [-0.25, 0.25), PHE: [0.25, 0.75)) and
is final when the phase leaves the window forwards. Peak phases are reported relative to
the window, unwrapped around its centre (a PHF at varphi = 0.98 is reported as -0.02), so
averages and differences do not jump at the wrap. A window that was entered part-way (the
first stride, or after a phase jump) or left backwards is discarded.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from gaitsym.control._validate import check_int, check_range, interpreted_class

PHF = 0
PHE = 1


@interpreted_class
@dataclass(frozen=True)
class AsymmetryConfig:
    """Stride averaging and peak search windows."""

    n_strides: int = 5
    """N_s: strides averaged in eqs. 15-16."""
    phf_window_centre: float = 0.0
    """Corrected phase around which the peak hip flexion is searched."""
    phe_window_centre: float = 0.5
    """Corrected phase around which the peak hip extension is searched."""
    window_half_width: float = 0.25
    """Half width of each search window (phase fraction)."""
    min_coverage: float = 0.8
    """A window counts only if it was entered within this fraction of its start."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        owner = "asymmetry"
        check_int(owner, "n_strides", c.n_strides, 1, 100)
        check_range(owner, "phf_window_centre", c.phf_window_centre, -0.5, 1.0)
        check_range(owner, "phe_window_centre", c.phe_window_centre, -0.5, 1.0)
        check_range(owner, "window_half_width", c.window_half_width, 0.05, 0.25)
        check_range(owner, "min_coverage", c.min_coverage, 0.0, 1.0)


class PeakWindow:
    """Finds one kind of peak (max for PHF, min for PHE) once per stride of one leg."""

    __slots__ = (
        "centre",
        "half",
        "sign",
        "entry_limit",
        "_inside",
        "_valid",
        "_best",
        "_best_phase",
        "_last_d",
        "theta_rad",
        "phase",
    )

    def __init__(self, centre: float, half_width: float, is_max: bool, min_coverage: float) -> None:
        self.centre = centre
        self.half = half_width
        self.sign = 1.0 if is_max else -1.0
        # entered at d <= entry_limit counts as covering the window from its start
        self.entry_limit = -half_width + (1.0 - min_coverage) * 2.0 * half_width
        self.reset()

    def reset(self) -> None:
        self._inside = False
        self._valid = False
        self._best = -math.inf
        self._best_phase = 0.0
        self._last_d = 0.0
        self.theta_rad = math.nan
        self.phase = math.nan

    def step(self, theta_rad: float, varphi: float) -> bool:
        """Feed one sample; True when a stride's peak was just finalised."""
        d = (varphi - self.centre + 0.5) % 1.0 - 0.5  # wrap_half, inlined: runs 4x per tick
        half = self.half
        inside = -half <= d < half
        done = False
        if inside:
            if not self._inside:
                self._valid = d <= self.entry_limit
                self._best = -math.inf
            value = self.sign * theta_rad
            if value > self._best:
                self._best = value
                self._best_phase = self.centre + d
        elif self._inside:
            # left the window: forwards (d just past +half) finalises, backwards discards
            if self._valid and d >= self.half and self._last_d > 0.0:
                self.theta_rad = self.sign * self._best
                self.phase = self._best_phase
                done = True
        self._inside = inside
        self._last_d = d
        return done


class LegPeaks:
    """The last N_s PHF and PHE peaks of one leg."""

    __slots__ = ("windows", "history")

    def __init__(self, config: AsymmetryConfig) -> None:
        self.windows = (
            PeakWindow(
                config.phf_window_centre, config.window_half_width, True, config.min_coverage
            ),
            PeakWindow(
                config.phe_window_centre, config.window_half_width, False, config.min_coverage
            ),
        )
        n = config.n_strides
        self.history: tuple[deque[tuple[float, float]], deque[tuple[float, float]]] = (
            deque(maxlen=n),
            deque(maxlen=n),
        )  # (theta, phase) per kind

    def reset(self) -> None:
        for w in self.windows:
            w.reset()
        for h in self.history:
            h.clear()

    def step(self, theta_rad: float, varphi: float) -> tuple[bool, bool]:
        """Feed one sample; (PHF finalised, PHE finalised)."""
        out = []
        for kind in (PHF, PHE):
            w = self.windows[kind]
            done = w.step(theta_rad, varphi)
            if done:
                self.history[kind].append((w.theta_rad, w.phase))
            out.append(done)
        return out[0], out[1]

    def estimate(self, kind: int, n: int) -> tuple[float, float]:
        """(theta_p,est in rad, varphi_p,est) over the last N_s strides (eqs. 15-16), NaN if fewer."""
        h = self.history[kind]
        if len(h) < n:
            return math.nan, math.nan
        return sum(v[0] for v in h) / n, sum(v[1] for v in h) / n


@dataclass(frozen=True)
class SymmetryErrors:
    """Healthy minus impaired errors at PHF ("fle") and PHE ("ex") (eqs. 17-18)."""

    e_theta_fle_deg: float
    e_varphi_fle: float
    e_theta_ex_deg: float
    e_varphi_ex: float

    @property
    def valid(self) -> bool:
        return not math.isnan(self.e_theta_fle_deg)


class AsymmetryAnalyzer:
    """Per-stride peaks of both legs and the averaged symmetry errors.

    ``config``: the :class:`AsymmetryConfig` to run (default: the defaults)."""

    __slots__ = ("config", "imp", "hlth", "errors")

    def __init__(self, config: AsymmetryConfig | None = None) -> None:
        self.config = config or AsymmetryConfig()
        self.imp = LegPeaks(self.config)
        self.hlth = LegPeaks(self.config)
        self.reset()

    def reset(self) -> None:
        self.imp.reset()
        self.hlth.reset()
        nan = math.nan
        self.errors = SymmetryErrors(nan, nan, nan, nan)

    def step(
        self, theta_imp_rad: float, varphi_imp: float, theta_hlth_rad: float, varphi_hlth: float
    ) -> bool:
        """Feed one sample of both legs; True when a gait cycle completed.

        A gait cycle completes when the impaired leg's PHF of a stride is final; the errors
        are then recomputed from the latest N_s peaks of each leg.
        """
        imp_fle, _ = self.imp.step(theta_imp_rad, varphi_imp)
        self.hlth.step(theta_hlth_rad, varphi_hlth)
        if imp_fle:
            self.errors = self._errors()
        return imp_fle

    def _errors(self) -> SymmetryErrors:
        n = self.config.n_strides
        deg = 180.0 / math.pi
        th_hf, ph_hf = self.hlth.estimate(PHF, n)
        th_if, ph_if = self.imp.estimate(PHF, n)
        th_he, ph_he = self.hlth.estimate(PHE, n)
        th_ie, ph_ie = self.imp.estimate(PHE, n)
        return SymmetryErrors(
            e_theta_fle_deg=(th_hf - th_if) * deg,
            e_varphi_fle=ph_hf - ph_if,
            e_theta_ex_deg=(th_he - th_ie) * deg,
            e_varphi_ex=ph_he - ph_ie,
        )
