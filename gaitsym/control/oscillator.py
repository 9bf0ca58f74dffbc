"""Adaptive oscillator gait-phase estimators: the paper's (eqs. 1-7) and a robust form.

``OscillatorConfig.form`` chooses the estimator (:func:`make_oscillator`):

- ``"paper"``: :class:`AdaptiveOscillator`, eqs. 1-7 as below, bit for bit what every
  gaitsym before the choice existed ran (and what a configuration without the key means,
  see :mod:`gaitsym.control.config`);
- ``"robust"`` (the default of a new configuration): :class:`RobustOscillator`, the same
  waveform learning with an amplitude-independent, quality-gated coupling, the offset
  removed by a causal high-pass, frozen or missing samples treated as gaps and a cycle-slip
  guard from the signal's own peak intervals (docs/phase-estimation.md has the equations,
  the measurements that motivate each part and the literature).

The paper form: one oscillator per leg learns the hip-angle waveform as a Fourier series in the oscillator
phase rho and tracks the gait frequency omega:

    e        = theta_m - theta_rec                                   (eq. 1)
    rho'     = omega - psi e sin(rho)                                (eq. 2)
    omega'   = -psi e sin(rho)                                       (eq. 3, see below)
    alpha_j' = epsilon cos(j rho) e,  beta_j' = epsilon sin(j rho) e (eqs. 4-5, j = 0..N_f)
    theta_rec = sum_j alpha_j cos(j rho) + beta_j sin(j rho)         (eq. 6)
    phi      = mod(rho, 2 pi) / (2 pi)                               (eq. 7)

The paper prints sin(phi) in eq. 3; with phi in [0, 1) the frequency cannot learn, so the
oscillator literature's sin(rho) is used (docs/controller.md). Everything is in radians and
radians per second. The state is integrated with explicit Euler using the dt between the
time stamps of the samples it is fed (integer nanoseconds), never a nominal rate.

This runs at every control tick for both legs, so it is written in plain float arithmetic
(the ``math`` module) rather than numpy: at this size numpy's per-call overhead dominates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from gaitsym.control._validate import check_choice, check_int, check_range, interpreted_class
from gaitsym.errors import ConfigError

TWO_PI = 2.0 * math.pi

FORMS = ("paper", "robust")
"""The phase estimators ``OscillatorConfig.form`` chooses between."""


@interpreted_class
@dataclass(frozen=True)
class RobustConfig:
    """Parameters of the robust form only (``[oscillator.robust]``; docs/parameters.md)."""

    phase_gain: float = 0.5
    """k_rho: the phase rate gets K_rho u with K_rho = k_rho omega (per radian of gait phase)."""
    frequency_gain: float = 0.08
    """k_omega: the frequency gets K_omega u with K_omega = k_omega omega^2. With k_rho: loop
    natural frequency sqrt(k_omega) omega = 0.28 omega, damping k_rho / (2 sqrt(k_omega)) =
    0.88, at every cadence."""
    learning_rate: float = 2.0
    """epsilon of the waveform learning (eqs. 4-5 on the high-passed angle), 1/s."""
    offset_cutoff_hz: float = 0.1
    """Corner of the causal first-order high-pass that removes the offset, Hz."""
    amplitude_window_s: float = 2.0
    """Time constant of the running mean square of the high-passed angle, s."""
    residual_window_s: float = 1.0
    """Time constant of the running mean square of the reconstruction error, s."""
    min_amplitude_rad: float = math.radians(2.0)
    """Below this amplitude (sqrt(2) x RMS of the high-passed angle, or the learned
    fundamental below half of it) the oscillator free-runs and flags low amplitude."""
    frozen_samples: int = 5
    """This many bit-identical consecutive samples are a frozen sensor: a gap."""
    peak_hysteresis: float = 2.0
    """A peak of the high-passed angle is confirmed when it has fallen this many RMS below."""
    slip_intervals: int = 3
    """Peak intervals (within ``interval_spread`` of their median) the slip guard compares."""
    interval_spread: float = 0.15
    """Relative spread of those intervals beyond which they are not compared (a cadence change)."""
    slip_tolerance: float = 0.1
    """Relative mismatch between the oscillator's and the peaks' period that is corrected."""
    sign_window_s: float = 4.0
    """Time constant of the running correlation of the two legs' learned fundamentals, s."""
    sign_inverted_correlation: float = 0.3
    """Correlation above which one channel is taken as sign-inverted (walking: about -1)."""

    def __post_init__(self) -> None:
        c: Any = self
        owner = "oscillator.robust"
        check_range(owner, "phase_gain", c.phase_gain, 0.0, 10.0, low_open=True)
        check_range(owner, "frequency_gain", c.frequency_gain, 0.0, 10.0, low_open=True)
        check_range(owner, "learning_rate", c.learning_rate, 0.0, 100.0, low_open=True)
        check_range(owner, "offset_cutoff_hz", c.offset_cutoff_hz, 0.0, 1.0, low_open=True)
        check_range(owner, "amplitude_window_s", c.amplitude_window_s, 0.0, 60.0, low_open=True)
        check_range(owner, "residual_window_s", c.residual_window_s, 0.0, 60.0, low_open=True)
        check_range(owner, "min_amplitude_rad", c.min_amplitude_rad, 0.0, 1.0, low_open=True)
        check_int(owner, "frozen_samples", c.frozen_samples, 2, 1000)
        check_range(owner, "peak_hysteresis", c.peak_hysteresis, 0.0, 10.0, low_open=True)
        check_int(owner, "slip_intervals", c.slip_intervals, 2, 20)
        check_range(owner, "interval_spread", c.interval_spread, 0.0, 1.0, low_open=True)
        check_range(owner, "slip_tolerance", c.slip_tolerance, 0.0, 1.0, low_open=True)
        check_range(owner, "sign_window_s", c.sign_window_s, 0.0, 600.0, low_open=True)
        check_range(
            owner,
            "sign_inverted_correlation",
            c.sign_inverted_correlation,
            0.0,
            1.0,
            high_open=True,
        )


@interpreted_class
@dataclass(frozen=True)
class OscillatorConfig:
    """Parameters of one adaptive oscillator (docs/parameters.md lists the rationale)."""

    form: str = "robust"
    """Which estimator: ``"paper"`` (eqs. 1-7) or ``"robust"``. A configuration *text* without
    this key means ``"paper"`` (:func:`gaitsym.control.config.config_from_dict`)."""
    n_harmonics: int = 4
    """N_f: harmonics of the learned hip-angle waveform (eqs. 4-6)."""
    psi: float = 15.0
    """Coupling gain of the phase and frequency updates (eqs. 2-3), 1/(rad s)."""
    epsilon: float = 2.0
    """Learning rate of the Fourier coefficients (eqs. 4-5), 1/s."""
    omega_init_rad_s: float = TWO_PI / 1.13
    """Initial frequency: a 1.13 s stride (treadmill walking at 0.8 m/s)."""
    omega_min_rad_s: float = TWO_PI * 0.3
    """Lower bound of the learned frequency (0.3 Hz: slower is not walking)."""
    omega_max_rad_s: float = TWO_PI * 2.0
    """Upper bound of the learned frequency (2 Hz strides: running cadence)."""
    max_dt_s: float = 0.05
    """Longer gaps between samples only advance the phase; learning pauses."""
    robust: RobustConfig = field(default_factory=RobustConfig)
    """Parameters of the robust form (unused by the paper form)."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        owner = "oscillator"
        check_choice(owner, "form", c.form, FORMS)
        check_int(owner, "n_harmonics", c.n_harmonics, 1, 20)
        check_range(owner, "psi", c.psi, 0.0, low_open=True)
        check_range(owner, "epsilon", c.epsilon, 0.0, low_open=True)
        check_range(owner, "omega_min_rad_s", c.omega_min_rad_s, 0.0, low_open=True)
        check_range(owner, "omega_max_rad_s", c.omega_max_rad_s, c.omega_min_rad_s, low_open=True)
        check_range(
            owner, "omega_init_rad_s", c.omega_init_rad_s, c.omega_min_rad_s, c.omega_max_rad_s
        )
        check_range(owner, "max_dt_s", c.max_dt_s, 0.0, 1.0, low_open=True)
        if not isinstance(c.robust, RobustConfig):
            raise ConfigError(
                f"oscillator.robust must be a table of robust-form settings, got {c.robust!r}"
            )


class AdaptiveOscillator:
    """The paper's adaptive oscillator (eqs. 1-7) of one leg. ``step`` consumes one sample.

    This class is the paper form whatever ``config.form`` says (its behaviour is frozen:
    every log recorded with it must replay bit for bit); :func:`make_oscillator` picks the
    class that ``config.form`` names.
    """

    __slots__ = (
        "config",
        "rho",
        "omega",
        "alpha",
        "beta",
        "theta_rec",
        "_last_t_ns",
        "_cos",
        "_sin",
        "_psi",
        "_epsilon",
        "_max_dt_s",
        "_omega_min",
        "_omega_max",
    )

    def __init__(self, config: OscillatorConfig | None = None) -> None:
        self.config = config or OscillatorConfig()
        cfg = self.config
        self._psi = cfg.psi
        self._epsilon = cfg.epsilon
        self._max_dt_s = cfg.max_dt_s
        self._omega_min = cfg.omega_min_rad_s
        self._omega_max = cfg.omega_max_rad_s
        self.reset()

    def reset(self) -> None:
        """Back to the initial state: rho = 0, omega = omega_init, zero waveform."""
        n = self.config.n_harmonics + 1
        self.rho = 0.0
        self.omega = self.config.omega_init_rad_s
        self.alpha = [0.0] * n
        self.beta = [0.0] * n
        self._cos = [1.0] + [0.0] * (n - 1)
        self._sin = [0.0] * n
        self.theta_rec = 0.0
        self._last_t_ns: int | None = None

    @property
    def phase(self) -> float:
        """phi in [0, 1) (eq. 7)."""
        phi = (self.rho % TWO_PI) / TWO_PI
        return 0.0 if phi >= 1.0 else phi

    def step(self, t_ns: int, theta_rad: float) -> float:
        """Integrate up to sample time ``t_ns`` with measured angle ``theta_rad``; return phi.

        The first sample only starts the clock. A repeated or older stamp changes nothing.
        """
        last = self._last_t_ns
        self._last_t_ns = t_ns if last is None or t_ns > last else last
        if last is None or t_ns <= last:
            return self.phase
        dt = (t_ns - last) * 1e-9
        if dt > self._max_dt_s:
            # A gap (lost samples): keep going at the learned frequency, learn nothing
            # from a sample that no longer continues the waveform.
            self.rho = (self.rho + self.omega * dt) % TWO_PI
            return self.phase

        rho = self.rho
        alpha = self.alpha
        beta = self.beta
        c1 = math.cos(rho)
        s1 = math.sin(rho)
        basis_c = self._cos
        basis_s = self._sin
        # theta_rec and the harmonic basis cos(j rho), sin(j rho) by angle addition
        cj, sj = 1.0, 0.0
        rec = alpha[0]
        for j in range(1, len(alpha)):
            cj, sj = cj * c1 - sj * s1, sj * c1 + cj * s1
            basis_c[j] = cj
            basis_s[j] = sj
            rec += alpha[j] * cj + beta[j] * sj
        e = theta_rad - rec
        coupling = self._psi * e * s1
        ge = self._epsilon * e * dt
        alpha[0] += ge  # cos(0) = 1, sin(0) = 0: beta_0 never moves
        for j in range(1, len(alpha)):
            alpha[j] += ge * basis_c[j]
            beta[j] += ge * basis_s[j]
        self.rho = (rho + (self.omega - coupling) * dt) % TWO_PI
        omega = self.omega - coupling * dt
        self.omega = min(max(omega, self._omega_min), self._omega_max)
        self.theta_rec = rec
        return self.phase

    @property
    def frequency_hz(self) -> float:
        """The tracked stride frequency omega / (2 pi)."""
        return self.omega / TWO_PI


class RobustOscillator:
    """The robust-form phase estimator of one leg (docs/phase-estimation.md).

    Per sample (explicit Euler with the measured dt, radians):

    - *gaps*: a NaN sample, ``frozen_samples`` bit-identical samples in a row (a frozen
      wireless IMU repeats its last value) or a dt above ``max_dt_s`` advance the phase at the
      learned frequency and learn nothing (``gap`` is set);
    - *offset*: y = theta - m with m' = (theta - m) / tau, tau = 1 / (2 pi f_c) (a causal
      first-order high-pass started at the first sample); the waveform is learned on y;
    - *waveform*: eqs. 4-6 on y with rate ``learning_rate``;
    - *coupling*: the phase error is read through the learned fundamental
      theta_1 = a_1 cos(rho) + b_1 sin(rho), normalised like a Kalman measurement update:
      u = e theta_1'(rho) / (A_1^2 / 2 + s_e^2) (A_1^2 = a_1^2 + b_1^2, s_e^2 the running
      mean square of e), which averages to minus the phase error in radians whatever the
      amplitude; rho' = omega + k_rho omega u, omega' = k_omega omega^2 u (gains per radian
      of gait phase), omega clamped to [omega_min, omega_max]. The coupling is gated: below
      ``min_amplitude_rad`` (input or learned fundamental) the phase free-runs
      (``low_amplitude``);
    - *slip guard*: maxima of y confirmed with a hysteresis of ``peak_hysteresis`` RMS give
      an independent period; when ``slip_intervals`` consecutive peak intervals agree and the
      oscillator advanced, on average, a number of cycles per interval that the peaks-per-cycle
      of its own learned waveform does not explain (off by more than ``slip_tolerance``),
      omega is set from the peak intervals (``slip`` is set for that sample); when that
      changes omega by 50 % or more (a lock onto a harmonic) the waveform is relearned too,
      the phase free-running at the new frequency for two peak intervals meanwhile.

    State read by the controller after each step: ``y`` (the high-passed angle, NaN in a
    gap), ``fundamental`` (the learned fundamental a_1 cos(rho) + b_1 sin(rho) at the sample,
    NaN in a gap), ``gap`` (the sample was NaN, frozen or after a dt above ``max_dt_s``:
    free-run, nothing learned), ``frozen`` (it was a gap because the input is frozen),
    ``low_amplitude`` (the coupling was off), ``slip`` (the guard corrected omega at this
    sample) and ``slips`` (corrections since the reset).

    ``config``: the :class:`OscillatorConfig` (default: the defaults); this form uses its
    ``robust`` settings, ``n_harmonics``, ``omega_init_rad_s``, the frequency bounds and
    ``max_dt_s`` (not ``psi`` or ``epsilon``), whatever ``config.form`` says.
    """

    __slots__ = (
        "config",
        "rho",
        "omega",
        "alpha",
        "beta",
        "theta_rec",
        "y",
        "fundamental",
        "gap",
        "frozen",
        "low_amplitude",
        "slip",
        "slips",
        "_last_t_ns",
        "_cos",
        "_sin",
        "_offset",
        "_ms",
        "_ms_e",
        "_last_x",
        "_repeats",
        "_turns",
        "_seek_max",
        "_ext",
        "_ext_t_ns",
        "_ext_turns",
        "_pk_valid",
        "_pk_t_ns",
        "_pk_turns",
        "_intervals",
        "_advances",
        "_omegas",
        "_tops",
        "_bottoms",
        "_n_ext",
        "_hold_s",
        "_k_rho",
        "_k_omega",
        "_epsilon",
        "_tau_hp",
        "_tau_ms",
        "_tau_e",
        "_min_amp_sq",
        "_frozen_n",
        "_hyst_sq",
        "_n_check",
        "_spread",
        "_log_tol",
        "_max_dt_s",
        "_omega_min",
        "_omega_max",
    )

    def __init__(self, config: OscillatorConfig | None = None) -> None:
        self.config = config or OscillatorConfig()
        cfg = self.config
        r = cfg.robust
        self._k_rho = r.phase_gain
        self._k_omega = r.frequency_gain
        self._epsilon = r.learning_rate
        self._tau_hp = 1.0 / (TWO_PI * r.offset_cutoff_hz)
        self._tau_ms = r.amplitude_window_s
        self._tau_e = r.residual_window_s
        # amplitude sqrt(2 ms) >= A_min  <=>  ms >= A_min^2 / 2
        self._min_amp_sq = r.min_amplitude_rad * r.min_amplitude_rad
        self._frozen_n = r.frozen_samples
        self._hyst_sq = r.peak_hysteresis * r.peak_hysteresis
        self._n_check = r.slip_intervals
        self._spread = r.interval_spread
        self._log_tol = math.log(1.0 + r.slip_tolerance)
        self._max_dt_s = cfg.max_dt_s
        self._omega_min = cfg.omega_min_rad_s
        self._omega_max = cfg.omega_max_rad_s
        self.reset()

    def reset(self) -> None:
        """Back to the initial state: rho = 0, omega = omega_init, zero waveform."""
        n = self.config.n_harmonics + 1
        self.rho = 0.0
        self.omega = self.config.omega_init_rad_s
        self.alpha = [0.0] * n
        self.beta = [0.0] * n
        self._cos = [1.0] + [0.0] * (n - 1)
        self._sin = [0.0] * n
        self.theta_rec = 0.0
        self.y = math.nan
        self.fundamental = math.nan
        self.gap = False
        self.frozen = False
        self.low_amplitude = True
        self.slip = False
        self.slips = 0
        self._last_t_ns: int | None = None
        self._offset = 0.0
        self._ms = 0.0
        self._ms_e = 0.0
        self._last_x = math.nan
        self._repeats = 0
        self._turns = 0.0
        self._hold_s = 0.0
        self._forget_peaks()

    def _forget_peaks(self) -> None:
        """Restart the peak-interval record (start, a gap): intervals must not span it."""
        self._seek_max = True
        self._ext = -math.inf
        self._ext_t_ns = 0
        self._ext_turns = 0.0
        self._pk_valid = False
        self._pk_t_ns = 0
        self._pk_turns = 0.0
        self._intervals: list[float] = []
        self._advances: list[float] = []
        self._omegas: list[float] = []
        self._tops = [0.0, 0.0, 0.0]
        self._bottoms = [0.0, 0.0, 0.0]
        self._n_ext = 0

    @property
    def phase(self) -> float:
        """phi in [0, 1) (eq. 7)."""
        phi = (self.rho % TWO_PI) / TWO_PI
        return 0.0 if phi >= 1.0 else phi

    @property
    def frequency_hz(self) -> float:
        """The tracked stride frequency omega / (2 pi)."""
        return self.omega / TWO_PI

    def _free_run(self, dt: float) -> float:
        self.gap = True
        self.y = math.nan
        self.fundamental = math.nan
        d = self.omega * dt
        self.rho = (self.rho + d) % TWO_PI
        self._turns += d
        self._forget_peaks()
        return self.phase

    def step(self, t_ns: int, theta_rad: float) -> float:
        """Integrate up to sample time ``t_ns`` with measured angle ``theta_rad``; return phi.

        NaN means "no sample": the phase free-runs. The first valid sample starts the clock
        and the high-pass. A repeated or older stamp changes nothing.
        """
        self.slip = False
        last = self._last_t_ns
        if last is not None and t_ns <= last:
            return self.phase
        x = theta_rad
        if last is None:
            # nothing seen yet: the first valid sample starts the clock and the high-pass
            if x == x:
                self._last_t_ns = t_ns
                self._offset = x
                self._last_x = x
                self.y = 0.0
            return self.phase
        self._last_t_ns = t_ns
        dt = (t_ns - last) * 1e-9
        if x != x:  # NaN: a missing sample
            self._repeats = 0
            self.frozen = False
            return self._free_run(dt)
        if x == self._last_x:
            self._repeats += 1
        else:
            self._repeats = 0
            self._last_x = x
        frozen = self._repeats >= self._frozen_n - 1
        self.frozen = frozen
        if frozen or dt > self._max_dt_s:
            return self._free_run(dt)
        self.gap = False

        # offset: causal first-order high-pass (the complement of a low-pass of the angle)
        self._offset += dt / (self._tau_hp + dt) * (x - self._offset)
        y = x - self._offset
        self.y = y
        ms = self._ms + dt / (self._tau_ms + dt) * (y * y - self._ms)
        self._ms = ms

        rho = self.rho
        alpha = self.alpha
        beta = self.beta
        c1 = math.cos(rho)
        s1 = math.sin(rho)
        basis_c = self._cos
        basis_s = self._sin
        cj, sj = 1.0, 0.0
        rec = alpha[0]
        for j in range(1, len(alpha)):
            cj, sj = cj * c1 - sj * s1, sj * c1 + cj * s1
            basis_c[j] = cj
            basis_s[j] = sj
            rec += alpha[j] * cj + beta[j] * sj
        e = y - rec
        ms_e = self._ms_e + dt / (self._tau_e + dt) * (e * e - self._ms_e)
        self._ms_e = ms_e
        a1 = alpha[1]
        b1 = beta[1]
        self.fundamental = a1 * c1 + b1 * s1
        a1_sq = a1 * a1 + b1 * b1
        min_sq = self._min_amp_sq
        engaged = 2.0 * ms >= min_sq and 4.0 * a1_sq >= min_sq
        self.low_amplitude = not engaged
        omega = self.omega
        if self._hold_s > 0.0:
            # relearning after a slip correction: free-run at the peaks' frequency for two
            # periods so that the waveform is learned at the right rate before it is coupled
            self._hold_s -= dt
            d_rho = omega * dt
        elif engaged:
            # d theta_1 / d rho, and the normalised phase error (about minus it in radians)
            u = e * (b1 * c1 - a1 * s1) / (0.5 * a1_sq + ms_e)
            u = 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
            # gains per radian of gait phase: the loop settles in the same number of strides
            # at every cadence (K_rho = k_rho omega, K_omega = k_omega omega^2)
            ku = self._k_rho * omega * u
            d_rho = (omega + ku) * dt
            w = omega + self._k_omega * omega * omega * u * dt
            self.omega = self._omega_min if w < self._omega_min else min(w, self._omega_max)
        else:
            d_rho = omega * dt
        ge = self._epsilon * e * dt
        alpha[0] += ge
        for j in range(1, len(alpha)):
            alpha[j] += ge * basis_c[j]
            beta[j] += ge * basis_s[j]
        self.rho = (rho + d_rho) % TWO_PI
        self._turns += d_rho
        self.theta_rec = rec

        # peaks of y (maxima confirmed by a fall of peak_hysteresis RMS): the period guard
        if self._seek_max:
            if y > self._ext:
                self._ext = y
                self._ext_t_ns = t_ns
                self._ext_turns = self._turns
            else:
                drop = self._ext - y
                if drop * drop > self._hyst_sq * ms:
                    self._seek_max = False
                    top = self._ext
                    self._tops[self._n_ext % 3] = top
                    self._n_ext += 1
                    self._ext = y
                    if 2.0 * ms >= min_sq and self._dominant(top):
                        self._on_peak(self._ext_t_ns, self._ext_turns)
        elif y < self._ext:
            self._ext = y
        else:
            rise = y - self._ext
            if rise * rise > self._hyst_sq * ms:
                self._bottoms[self._n_ext % 3] = self._ext
                self._seek_max = True
                self._ext = y
                self._ext_t_ns = t_ns
                self._ext_turns = self._turns
        return self.phase

    def _dominant(self, top: float) -> bool:
        """A confirmed maximum is a stride peak unless it is a secondary hump: lower than the
        highest of the last three maxima by more than 30 % of their range to the lowest of the
        last three minima."""
        n = min(self._n_ext, 3)
        high = self._tops[0]
        low = self._bottoms[0]
        for i in range(1, n):
            high = max(high, self._tops[i])
            low = min(low, self._bottoms[i])
        return n < 2 or top >= high - 0.3 * (high - low)

    def _on_peak(self, t_ns: int, turns: float) -> None:
        """A confirmed maximum: record the interval, run the slip guard on the last ones."""
        last_t = self._pk_t_ns
        last_turns = self._pk_turns
        had_peak = self._pk_valid
        self._pk_valid = True
        self._pk_t_ns = t_ns
        self._pk_turns = turns
        if not had_peak:
            return
        intervals = self._intervals
        advances = self._advances
        omegas = self._omegas
        intervals.append((t_ns - last_t) * 1e-9)
        advances.append((turns - last_turns) / TWO_PI)
        omegas.append(self.omega)
        n = self._n_check
        if len(intervals) > n:
            del intervals[0]
            del advances[0]
            del omegas[0]
        if len(intervals) < n:
            return
        if abs(math.log(omegas[-1] / omegas[0])) > 0.5 * self._log_tol:
            return  # the oscillator is still adapting (acquisition, a cadence change)
        ordered = sorted(intervals)
        t_med = ordered[n // 2]
        if ordered[0] < (1.0 - self._spread) * t_med or ordered[-1] > (1.0 + self._spread) * t_med:
            return  # a cadence change or a missed peak: nothing to compare yet
        advance = sum(advances) / n  # oscillator cycles per peak interval
        if advance <= 0.0:
            return
        if abs(math.log(advance)) <= self._log_tol:
            return  # one cycle per peak: consistent
        # k peaks per cycle (as many as the learned waveform may show) explain an advance of
        # 1/k cycles per peak; the nearest k is the hypothesis the correction follows
        best_k = 1
        best = abs(math.log(advance))
        for k in range(2, self._peaks_per_cycle() + 1):
            miss = abs(math.log(advance * k))
            if miss < best:
                best_k = k
                best = miss
        if best <= self._log_tol:
            return  # the learned waveform has best_k peaks per cycle: consistent
        target = TWO_PI / (best_k * t_med)
        target = min(max(target, self._omega_min), self._omega_max)
        if abs(math.log(target / self.omega)) >= math.log(1.5):
            # a lock onto a harmonic: the learned waveform belongs to the wrong period. It is
            # relearned while the phase free-runs at the peaks' frequency for two periods, so
            # that the old harmonic cannot pull the frequency back meanwhile.
            for j in range(len(self.alpha)):
                self.alpha[j] = 0.0
                self.beta[j] = 0.0
            self._hold_s = 2.0 * t_med
        self.omega = target
        self.slip = True
        self.slips += 1
        intervals.clear()
        advances.clear()
        omegas.clear()

    def _peaks_per_cycle(self) -> int:
        """Stride peaks per cycle that the learned waveform could show the peak detector: its
        maxima found with looser thresholds than the detector's (hysteresis x 0.8, secondary
        humps within 40 % of the range), so that a hump the detector may count on a noisy
        signal is counted here too. 0 when the learned fundamental is under a tenth of the
        waveform's power
        (1/50: the oscillator then runs at a fraction of the signal's frequency)."""
        alpha = self.alpha
        beta = self.beta
        n = len(alpha)
        power = 0.0
        for j in range(1, n):
            power += alpha[j] * alpha[j] + beta[j] * beta[j]
        if power <= 0.0 or alpha[1] * alpha[1] + beta[1] * beta[1] < 0.02 * power:
            return 0
        grid = 12 * n
        values = [0.0] * grid
        for i in range(grid):
            x = TWO_PI * i / grid
            v = 0.0
            for j in range(1, n):
                v += alpha[j] * math.cos(j * x) + beta[j] * math.sin(j * x)
            values[i] = v
        high = max(values)
        low = min(values)
        h_sq = 0.64 * self._hyst_sq * 0.5 * power  # (0.8 x hysteresis)^2 x mean square
        seek_max = True
        ext = -math.inf
        count = 0
        for i in range(2 * grid):  # two turns: the second counts, the first sets the state
            v = values[i % grid]
            if seek_max:
                if v > ext:
                    ext = v
                elif (ext - v) * (ext - v) > h_sq:
                    seek_max = False
                    if i >= grid and ext >= high - 0.4 * (high - low):
                        count += 1
                    ext = v
            elif v < ext:
                ext = v
            elif (v - ext) * (v - ext) > h_sq:
                seek_max = True
                ext = v
        return count


def make_oscillator(
    config: OscillatorConfig | None = None,
) -> AdaptiveOscillator | RobustOscillator:
    """The estimator that ``config.form`` names (the default configuration: robust)."""
    cfg = config or OscillatorConfig()
    if cfg.form == "paper":
        return AdaptiveOscillator(cfg)
    return RobustOscillator(cfg)


class SignCheck:
    """Running correlation of the two legs' learned fundamentals (robust form).

    The landmark signal theta_imp - theta_hlth (eq. 8) assumes both hips are flexion
    positive. Walking legs move in antiphase: the fundamentals of their hip angles correlate
    at about -1 (-0.95 for legs 0.45 instead of 0.5 of a cycle apart); a sign-inverted channel
    turns that to about +1. The fundamentals (each oscillator's learned a_1 cos(rho) +
    b_1 sin(rho)) are used rather than the angles because the harmonics do not flip sign
    with the half-cycle lag: a hip angle with a second harmonic twice its fundamental
    correlates at +0.6 with its antiphase partner. The correlation is a ratio of exponentially
    weighted sums (time constant ``sign_window_s``) over samples where both legs are valid
    and above the minimum amplitude; ``inverted`` is set above ``sign_inverted_correlation``
    once a full window has been seen, and cleared again below a third of it.
    """

    __slots__ = (
        "config",
        "inverted",
        "correlation",
        "_sxy",
        "_sxx",
        "_syy",
        "_seen_s",
        "_tau",
        "_on",
        "_off",
    )

    def __init__(self, config: RobustConfig | None = None) -> None:
        self.config = config or RobustConfig()
        self._tau = self.config.sign_window_s
        self._on = self.config.sign_inverted_correlation
        self._off = self._on / 3.0
        self.reset()

    def reset(self) -> None:
        self.inverted = False
        self.correlation = 0.0
        self._sxy = 0.0
        self._sxx = 0.0
        self._syy = 0.0
        self._seen_s = 0.0

    def step(self, dt_s: float, y_left: float, y_right: float) -> bool:
        """Feed one pair of learned fundamentals (both legs valid); return ``inverted``."""
        k = dt_s / (self._tau + dt_s)
        self._sxy += k * (y_left * y_right - self._sxy)
        self._sxx += k * (y_left * y_left - self._sxx)
        self._syy += k * (y_right * y_right - self._syy)
        self._seen_s += dt_s
        den = self._sxx * self._syy
        r = self._sxy / math.sqrt(den) if den > 0.0 else 0.0
        self.correlation = r
        if self._seen_s >= self._tau:
            if r > self._on:
                self.inverted = True
            elif r < self._off:
                self.inverted = False
        return self.inverted
