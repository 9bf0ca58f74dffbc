"""The assist-as-needed controller: stages 1-8 wired into one step per control tick.

Per tick (250 Hz on the exoskeleton) :meth:`AANController.step` takes the latest sensor
samples (both thigh-IMU hip angles with their stamp, the SEA motor-side angle theta and
output-side angle q with theirs) and returns a :class:`TickOutput` with the commands and
every internal quantity worth logging. Data flow per tick:

1. adaptive oscillators (one per leg) on the new IMU sample -> raw phases phi
   (``oscillator.form``: the paper's eqs. 1-7 or the robust form, docs/phase-estimation.md);
2. landmark detector on delta_theta = theta_imp - theta_hlth, phase synchronisation ->
   corrected phases varphi;
3. asymmetry analysis -> at the end of each impaired stride (a gait cycle) the symmetry
   errors over the last N_s strides;
4. per gait cycle: the HIL schedule (mode ``hil``) records the cycle and may start a new
   episode with new (K_theta, K_varphi); then the ILC updates F_mag and varphi_start;
5. tau_d from the torque curve at the impaired phase, then the nSEA torque loop -> tau_m.

Modes: ``zero-impedance`` (tau_d = 0, the torque loop keeps the spring undeflected: the
paper's transparent mode, used for NORMAL and IMPAIRED), ``fixed`` (ILC with the configured
K_theta, K_varphi) and ``hil`` (K_theta, K_varphi from the human-in-the-loop schedule).
Estimation runs in every mode.

Invalid input never produces a torque: a NaN hip angle, or a newest sample older than
``max_sample_age_s`` at the tick (it did not arrive), pauses estimation and sets
tau_d = tau_m = 0; the same for the encoders sets tau_m = 0. Both flag the tick, and the
torque loop restarts from rest when the sensors are back (no integrator wind-up). A tick that sees the same
(recent) sample as the previous one is normal when the sensor is slower than the control
loop: estimation waits for the next sample and the torque follows the current phase.

With the robust oscillator form the phase itself is checked too: low amplitude, a frozen
input, a sign-inverted channel or a slip correction (until the next impaired landmark) set
their flag bits and ``FLAG_PHASE_UNTRUSTED``, which gives tau_d = 0 and pauses the gait-cycle
count. The paper form never sets these bits.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import Any, NamedTuple, SupportsFloat, SupportsIndex, cast

from gaitsym.control._validate import check_choice, check_range, interpreted_class
from gaitsym.control.assist import AssistConfig, AssistiveTorque
from gaitsym.control.asymmetry import AsymmetryAnalyzer, AsymmetryConfig
from gaitsym.control.bayesopt import BayesOptConfig
from gaitsym.control.hil import EpisodeResult, HilConfig, HilSchedule
from gaitsym.control.objective import ObjectiveConfig
from gaitsym.control.oscillator import (
    AdaptiveOscillator,
    OscillatorConfig,
    RobustOscillator,
    SignCheck,
    make_oscillator,
)
from gaitsym.control.sea import SeaConfig, SeaTorqueLoop
from gaitsym.control.sync import EVENT_MAX, LandmarkDetector, PhaseSync, SyncConfig
from gaitsym.vocabulary import SIDES

MODES = ("zero-impedance", "fixed", "hil")
"""The controller modes (their index is the logged ``mode`` field): no assistance, fixed
gains, or the human-in-the-loop optimisation."""

# TickOutput.flags bits
FLAG_INVALID_IMU = 1 << 0
"""A hip angle was NaN or missing: estimation paused, no assistance."""
FLAG_INVALID_ENCODER = 1 << 1
"""theta or q was NaN or missing: no motor torque."""
FLAG_EVENT_MAX = 1 << 2
"""The impaired landmark (max of delta_theta) was confirmed at this tick."""
FLAG_EVENT_MIN = 1 << 3
"""The healthy landmark (min of delta_theta) was confirmed at this tick."""
FLAG_GAIT_CYCLE = 1 << 4
"""A gait cycle completed (the impaired stride's PHF is final)."""
FLAG_EPISODE_END = 1 << 5
"""An HIL episode ended at this tick (new parameters from the next tick on)."""
FLAG_TORQUE_SATURATED = 1 << 6
"""The motor torque command hit its limit."""
FLAG_ERRORS_VALID = 1 << 7
"""The symmetry errors are defined (N_s strides of both legs seen)."""
FLAG_HIL_CONVERGED = 1 << 8
"""The HIL stopping rule has fired; the optimum is held."""
# Phase-quality bits: set by the robust oscillator form only (the paper form never sets them,
# so every log recorded before they existed replays bit for bit).
FLAG_PHASE_LOW_AMPLITUDE = 1 << 9
"""A leg's input (or learned fundamental) is below ``oscillator.robust.min_amplitude_rad``:
its oscillator free-runs."""
FLAG_PHASE_FROZEN = 1 << 10
"""A leg's input repeats bit-identical samples (a frozen sensor): treated as a gap."""
FLAG_PHASE_SLIP = 1 << 11
"""The slip guard corrected a leg's oscillator at this tick (frequency from the peak
intervals; after a harmonic lock the waveform is relearned)."""
FLAG_SIGN_INVERTED = 1 << 12
"""The two hip angles correlate positively: one channel is probably sign-inverted."""
FLAG_PHASE_UNTRUSTED = 1 << 13
"""The phase is not trusted at this tick (low amplitude, frozen input, sign-inverted channel,
or a slip correction not yet followed by an impaired landmark): no assistance, and no gait
cycle is counted."""
PHASE_QUALITY_FLAGS = {
    "low_amplitude": FLAG_PHASE_LOW_AMPLITUDE,
    "frozen_input": FLAG_PHASE_FROZEN,
    "slip_corrected": FLAG_PHASE_SLIP,
    "sign_inverted": FLAG_SIGN_INVERTED,
    "phase_untrusted": FLAG_PHASE_UNTRUSTED,
}
"""The phase-quality bits by name (the replay summary counts ticks per name)."""
_UNTRUSTING = FLAG_PHASE_LOW_AMPLITUDE | FLAG_PHASE_FROZEN | FLAG_SIGN_INVERTED


@interpreted_class
@dataclass(frozen=True)
class ControllerConfig:
    """The whole controller configuration (loads from / saves to TOML, docs/parameters.md).

    One field per stage of the paper's Fig. 2, each a frozen config checked on creation
    (its fields are ``section.key`` in TOML and in overrides)."""

    impaired_side: str = "left"
    """The assisted (impaired) leg, ``"left"`` or ``"right"``; the other is the healthy one."""
    mode: str = "hil"
    """``"zero-impedance"`` (no assistance), ``"fixed"`` (:attr:`k_theta`, :attr:`k_varphi`)
    or ``"hil"`` (the human-in-the-loop schedule chooses them); see the module docstring."""
    k_theta: float = 1.25
    """K_theta (N m/deg) in mode ``fixed`` (the centre of region A)."""
    k_varphi: float = 0.75
    """K_varphi (dimensionless) in mode ``fixed`` (the centre of region A)."""
    max_sample_age_s: float = 0.05
    """A sample older than this at a tick counts as missing (no torque from stale data)."""
    oscillator: OscillatorConfig = field(default_factory=OscillatorConfig)
    """The adaptive oscillators (eqs. 1-7, or the robust form)."""
    sync: SyncConfig = field(default_factory=SyncConfig)
    """The landmark detector and phase synchronisation (eqs. 8-14)."""
    asymmetry: AsymmetryConfig = field(default_factory=AsymmetryConfig)
    """The asymmetry analysis over the last N_s strides (eqs. 15-18)."""
    assist: AssistConfig = field(default_factory=AssistConfig)
    """The assistive torque: ILC of F_mag and varphi_start, the torque curve (eqs. 19-24)."""
    sea: SeaConfig = field(default_factory=SeaConfig)
    """The nSEA torque loop, tau_d -> tau_m (eqs. 25-26)."""
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)
    """The HIL objective O_AAN scored per episode (eqs. 27-29, 42)."""
    bayesopt: BayesOptConfig = field(default_factory=BayesOptConfig)
    """The Bayesian optimiser that proposes (K_theta, K_varphi) over region A (section III-B)."""
    hil: HilConfig = field(default_factory=HilConfig)
    """The human-in-the-loop schedule: episodes, their length, the initial design (III-C)."""

    def __post_init__(self) -> None:
        # mypyc: an untyped view, so a wrongly typed field reaches the checks below
        # (which raise ConfigError) instead of failing a compiled type check first.
        c: Any = self
        check_choice("controller", "impaired_side", c.impaired_side, SIDES)
        check_choice("controller", "mode", c.mode, MODES)
        check_range("controller", "k_theta", c.k_theta, 0.0, 100.0)
        check_range("controller", "k_varphi", c.k_varphi, 0.0, 100.0)
        check_range("controller", "max_sample_age_s", c.max_sample_age_s, 0.0, 1.0, low_open=True)


class TickOutput(NamedTuple):
    """Everything one control tick computes (the fields of the logged ControllerTick).

    - ``t_ns``: the tick time (integer ns); ``tick``: the tick's 0-based index since the reset;
    - ``phi_left``, ``phi_right``: the raw oscillator phases phi in [0, 1) (eq. 7);
    - ``varphi_left``, ``varphi_right``: the synchronised phases varphi in [0, 1) (eq. 14);
    - ``omega_left_rad_s``, ``omega_right_rad_s``: the oscillators' frequencies omega, rad/s;
    - ``delta_phi_left``, ``delta_phi_right``: the phase offsets delta_phi (eq. 13), in
      [-0.5, 0.5);
    - ``e_theta_fle_deg``, ``e_varphi_fle``: the spatial (deg) and temporal (phase fraction)
      symmetry errors at peak hip flexion, healthy minus impaired (eqs. 17-18);
      ``e_theta_ex_deg``, ``e_varphi_ex``: the same at peak hip extension; recomputed at each
      gait cycle, NaN until both legs have N_s peaks of the kind (:data:`FLAG_ERRORS_VALID`
      marks defined flexion errors);
    - ``f_mag_nm``: the ILC torque magnitude F_mag (eq. 20), N m; ``varphi_start``: the start
      phase of the torque curve (eq. 23);
    - ``tau_d_nm``: the desired assistive torque tau_d (eq. 19), N m; ``tau_m_nm``: the motor
      torque command tau_m (eq. 26), N m output-referred; ``alpha_rad``: the spring
      deflection alpha = theta - q (eq. 25), rad;
    - ``k_theta`` (N m/deg), ``k_varphi``: the gains K_theta, K_varphi in effect
      (:attr:`AANController.params`);
    - ``gait_cycle``: gait cycles completed since the reset; ``episode``: the index of the
      HIL episode in progress (it advances in mode ``hil`` only);
    - ``flags``: the ``FLAG_*`` bits of the tick; ``mode``: the index of the mode in
      :data:`MODES`.
    """

    t_ns: int
    tick: int
    phi_left: float
    phi_right: float
    varphi_left: float
    varphi_right: float
    omega_left_rad_s: float
    omega_right_rad_s: float
    delta_phi_left: float
    delta_phi_right: float
    e_theta_fle_deg: float
    e_varphi_fle: float
    e_theta_ex_deg: float
    e_varphi_ex: float
    f_mag_nm: float
    varphi_start: float
    tau_d_nm: float
    tau_m_nm: float
    alpha_rad: float
    k_theta: float
    k_varphi: float
    gait_cycle: int
    episode: int
    flags: int
    mode: int
    """Index of the mode in MODES (0 zero-impedance, 1 fixed, 2 hil)."""


def _check_step_types(**values: object) -> None:
    """Name the argument of :meth:`AANController.step` that has the wrong type (TypeError)."""
    for name, value in values.items():
        try:
            operator.index(value) if name.endswith("_ns") else float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            kind = (
                "an integer number of nanoseconds"
                if name.endswith("_ns")
                else "a real number (radians)"
            )
            raise TypeError(
                f"AANController.step: {name} = {value!r} ({type(value).__name__}) must be {kind}"
            ) from None


class AANController:
    """The complete AAN controller. Deterministic: same samples, same outputs, bit for bit.

    ``config``: the :class:`ControllerConfig` to run (default: the defaults)."""

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config or ControllerConfig()
        cfg = self.config
        self._robust = cfg.oscillator.form == "robust"
        self.osc_left: AdaptiveOscillator | RobustOscillator = make_oscillator(cfg.oscillator)
        self.osc_right: AdaptiveOscillator | RobustOscillator = make_oscillator(cfg.oscillator)
        self.sign_check = SignCheck(cfg.oscillator.robust)
        self.detector = LandmarkDetector(cfg.sync)
        # each leg's corrected phase is 0 at its own landmark, 0.5 at the other's
        self.sync_imp = PhaseSync(0.0, 0.5, cfg.sync)
        self.sync_hlth = PhaseSync(0.5, 0.0, cfg.sync)
        self.asymmetry = AsymmetryAnalyzer(cfg.asymmetry)
        self.assist = AssistiveTorque(cfg.assist)
        self.sea = SeaTorqueLoop(cfg.sea)
        self.hil = HilSchedule(cfg.hil, bayesopt=cfg.bayesopt, objective=cfg.objective)
        self._max_age_ns = int(round(cfg.max_sample_age_s * 1e9))
        self._left_is_imp = cfg.impaired_side == "left"
        self._fixed_params = (cfg.k_theta, cfg.k_varphi)
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first tick (mode back to the configured one)."""
        for stage in (
            self.osc_left,
            self.osc_right,
            self.sign_check,
            self.detector,
            self.sync_imp,
            self.sync_hlth,
            self.asymmetry,
            self.assist,
            self.sea,
            self.hil,
        ):
            stage.reset()
        self.set_mode(self.config.mode)
        self.tick = 0
        self.gait_cycle = 0
        self.last_episode: EpisodeResult | None = None
        self._imu_t_ns: int | None = None
        self._enc_t_ns: int | None = None
        self._varphi_imp = 0.0
        self._varphi_hlth = 0.0
        self._slip_hold = False

    def set_mode(self, mode: str) -> None:
        """Switch mode between ticks (the protocol's sub-sessions). Estimation state is kept."""
        check_choice("controller", "mode", mode, MODES)
        self.mode = mode
        self._mode_index = MODES.index(mode)

    @property
    def params(self) -> tuple[float, float]:
        """(K_theta, K_varphi) in effect."""
        if self.mode == "hil":
            return self.hil.params
        return self._fixed_params

    def step(
        self,
        t_ns: SupportsIndex,
        hip_left_rad: SupportsFloat,
        hip_right_rad: SupportsFloat,
        imu_t_ns: SupportsIndex,
        theta_rad: SupportsFloat = math.nan,
        q_rad: SupportsFloat = math.nan,
        enc_t_ns: SupportsIndex = 0,
    ) -> TickOutput:
        """One control tick at time ``t_ns`` on the latest samples.

        Stamps are integer nanoseconds: Python or numpy integers (a float stamp is a
        TypeError, never silently truncated). Angles are radians, any real number (numpy
        scalars included); NaN means "no valid sample".
        """
        try:
            return self._step(
                operator.index(t_ns),
                float(hip_left_rad),
                float(hip_right_rad),
                operator.index(imu_t_ns),
                float(theta_rad),
                float(q_rad),
                operator.index(enc_t_ns),
            )
        except (TypeError, ValueError):
            _check_step_types(
                t_ns=t_ns,
                imu_t_ns=imu_t_ns,
                enc_t_ns=enc_t_ns,
                hip_left_rad=hip_left_rad,
                hip_right_rad=hip_right_rad,
                theta_rad=theta_rad,
                q_rad=q_rad,
            )
            raise

    def _step(
        self,
        t_ns: int,
        hip_left_rad: float,
        hip_right_rad: float,
        imu_t_ns: int,
        theta_rad: float,
        q_rad: float,
        enc_t_ns: int,
    ) -> TickOutput:
        if self._robust:
            flags, imu_ok = self._estimate_robust(t_ns, hip_left_rad, hip_right_rad, imu_t_ns)
        else:
            flags, imu_ok = self._estimate_paper(t_ns, hip_left_rad, hip_right_rad, imu_t_ns)
        max_age = self._max_age_ns
        osc_l, osc_r = self.osc_left, self.osc_right
        left_is_imp = self._left_is_imp
        errors = self.asymmetry.errors
        if errors.valid:
            flags |= FLAG_ERRORS_VALID
        if self.mode != "zero-impedance" and imu_ok and not flags & FLAG_PHASE_UNTRUSTED:
            tau_d = self.assist.torque(self._varphi_imp)
        else:
            tau_d = 0.0

        enc_ok = not (math.isnan(theta_rad) or math.isnan(q_rad)) and t_ns - enc_t_ns <= max_age
        if not enc_ok:
            flags |= FLAG_INVALID_ENCODER
        if not (enc_ok and imu_ok):
            # no command without valid sensors; the loop restarts clean when they return
            self.sea.reset()
            self._enc_t_ns = None
            tau_m = 0.0
            alpha = theta_rad - q_rad
        else:
            prev_enc = self._enc_t_ns
            dt_enc = (
                0.0 if prev_enc is None or enc_t_ns <= prev_enc else (enc_t_ns - prev_enc) * 1e-9
            )
            if prev_enc is None or enc_t_ns > prev_enc:
                self._enc_t_ns = enc_t_ns
            tau_m = self.sea.step(tau_d, theta_rad, q_rad, dt_enc)
            alpha = self.sea.alpha
            if self.sea.saturated:
                flags |= FLAG_TORQUE_SATURATED
        if self.mode == "hil" and self.hil.converged:
            flags |= FLAG_HIL_CONVERGED

        k_theta, k_varphi = self.params
        if left_is_imp:
            varphi_l, varphi_r = self._varphi_imp, self._varphi_hlth
            d_l, d_r = self.sync_imp.delta, self.sync_hlth.delta
        else:
            varphi_l, varphi_r = self._varphi_hlth, self._varphi_imp
            d_l, d_r = self.sync_hlth.delta, self.sync_imp.delta
        out = TickOutput(
            t_ns,
            self.tick,
            osc_l.phase,
            osc_r.phase,
            varphi_l,
            varphi_r,
            osc_l.omega,
            osc_r.omega,
            d_l,
            d_r,
            errors.e_theta_fle_deg,
            errors.e_varphi_fle,
            errors.e_theta_ex_deg,
            errors.e_varphi_ex,
            self.assist.f_mag_nm,
            self.assist.varphi_start,
            tau_d,
            tau_m,
            alpha,
            k_theta,
            k_varphi,
            self.gait_cycle,
            self.hil.episode,
            flags,
            self._mode_index,
        )
        self.tick += 1
        return out

    def _estimate_paper(
        self, t_ns: int, hip_left_rad: float, hip_right_rad: float, imu_t_ns: int
    ) -> tuple[int, bool]:
        """Stages 1-3 with the paper's oscillators: (flags, IMU valid). Unchanged since the
        logs in data/ were recorded (they replay bit for bit)."""
        flags = 0
        left_is_imp = self._left_is_imp
        max_age = self._max_age_ns
        imu_ok = (
            not (math.isnan(hip_left_rad) or math.isnan(hip_right_rad))
            and t_ns - imu_t_ns <= max_age
        )
        osc_l = cast(AdaptiveOscillator, self.osc_left)
        osc_r = cast(AdaptiveOscillator, self.osc_right)
        if imu_ok and (self._imu_t_ns is None or imu_t_ns > self._imu_t_ns):
            prev = self._imu_t_ns
            self._imu_t_ns = imu_t_ns
            phi_l = osc_l.step(imu_t_ns, hip_left_rad)
            phi_r = osc_r.step(imu_t_ns, hip_right_rad)
            if left_is_imp:
                th_imp, th_hlth, phi_imp, phi_hlth, omega_imp, omega_hlth = (
                    hip_left_rad,
                    hip_right_rad,
                    phi_l,
                    phi_r,
                    osc_l.omega,
                    osc_r.omega,
                )
            else:
                th_imp, th_hlth, phi_imp, phi_hlth, omega_imp, omega_hlth = (
                    hip_right_rad,
                    hip_left_rad,
                    phi_r,
                    phi_l,
                    osc_r.omega,
                    osc_l.omega,
                )
            event = self.detector.step(imu_t_ns, th_imp - th_hlth, phi_imp, phi_hlth)
            if event:
                det = self.detector
                self.sync_imp.on_event(event, det.event_phi_imp, imu_t_ns)
                self.sync_hlth.on_event(event, det.event_phi_hlth, imu_t_ns)
                flags |= FLAG_EVENT_MAX if event == EVENT_MAX else FLAG_EVENT_MIN
            dt = 0.0 if prev is None else (imu_t_ns - prev) * 1e-9
            self._varphi_imp = self.sync_imp.step(imu_t_ns, dt, phi_imp, omega_imp)
            self._varphi_hlth = self.sync_hlth.step(imu_t_ns, dt, phi_hlth, omega_hlth)
            if self.asymmetry.step(th_imp, self._varphi_imp, th_hlth, self._varphi_hlth):
                flags |= FLAG_GAIT_CYCLE
                flags |= self._on_gait_cycle()
        elif not imu_ok:
            flags |= FLAG_INVALID_IMU
        return flags, imu_ok

    def _estimate_robust(
        self, t_ns: int, hip_left_rad: float, hip_right_rad: float, imu_t_ns: int
    ) -> tuple[int, bool]:
        """Stages 1-3 with the robust oscillators: (flags, IMU valid).

        Every new IMU sample is fed to both oscillators, NaN included (a missing or frozen
        sample free-runs that leg's phase). The landmark detector, the sign check and the
        asymmetry analysis see only samples where both legs are valid (no gap); the
        asymmetry analysis (and so the gait-cycle count) also pauses while the phase is
        untrusted. The quality bits describe the state after the latest sample.
        """
        flags = 0
        max_age = self._max_age_ns
        imu_ok = (
            not (math.isnan(hip_left_rad) or math.isnan(hip_right_rad))
            and t_ns - imu_t_ns <= max_age
        )
        osc_l = cast(RobustOscillator, self.osc_left)
        osc_r = cast(RobustOscillator, self.osc_right)
        if self._imu_t_ns is None or imu_t_ns > self._imu_t_ns:
            prev = self._imu_t_ns
            self._imu_t_ns = imu_t_ns
            phi_l = osc_l.step(imu_t_ns, hip_left_rad)
            phi_r = osc_r.step(imu_t_ns, hip_right_rad)
            if self._left_is_imp:
                th_imp, th_hlth, osc_imp, osc_hlth, phi_imp, phi_hlth = (
                    hip_left_rad,
                    hip_right_rad,
                    osc_l,
                    osc_r,
                    phi_l,
                    phi_r,
                )
            else:
                th_imp, th_hlth, osc_imp, osc_hlth, phi_imp, phi_hlth = (
                    hip_right_rad,
                    hip_left_rad,
                    osc_r,
                    osc_l,
                    phi_r,
                    phi_l,
                )
            dt = 0.0 if prev is None else (imu_t_ns - prev) * 1e-9
            valid = imu_ok and not (osc_l.gap or osc_r.gap)
            if valid and not (osc_l.low_amplitude or osc_r.low_amplitude):
                self.sign_check.step(dt, osc_l.fundamental, osc_r.fundamental)
            if osc_l.slip or osc_r.slip:
                flags |= FLAG_PHASE_SLIP
                self._slip_hold = True
            if valid:
                event = self.detector.step(imu_t_ns, th_imp - th_hlth, phi_imp, phi_hlth)
                if event:
                    det = self.detector
                    self.sync_imp.on_event(event, det.event_phi_imp, imu_t_ns)
                    self.sync_hlth.on_event(event, det.event_phi_hlth, imu_t_ns)
                    if event == EVENT_MAX:
                        flags |= FLAG_EVENT_MAX
                        self._slip_hold = False
                    else:
                        flags |= FLAG_EVENT_MIN
            self._varphi_imp = self.sync_imp.step(imu_t_ns, dt, phi_imp, osc_imp.omega)
            self._varphi_hlth = self.sync_hlth.step(imu_t_ns, dt, phi_hlth, osc_hlth.omega)
            if valid and not (self._quality(osc_l, osc_r) & FLAG_PHASE_UNTRUSTED):
                if self.asymmetry.step(th_imp, self._varphi_imp, th_hlth, self._varphi_hlth):
                    flags |= FLAG_GAIT_CYCLE
                    flags |= self._on_gait_cycle()
        if not imu_ok:
            flags |= FLAG_INVALID_IMU
        return flags | self._quality(osc_l, osc_r), imu_ok

    def _quality(self, osc_l: RobustOscillator, osc_r: RobustOscillator) -> int:
        """The state bits of the phase quality (robust form)."""
        q = 0
        if osc_l.low_amplitude or osc_r.low_amplitude:
            q |= FLAG_PHASE_LOW_AMPLITUDE
        if osc_l.frozen or osc_r.frozen:
            q |= FLAG_PHASE_FROZEN
        if self.sign_check.inverted:
            q |= FLAG_SIGN_INVERTED
        if q & _UNTRUSTING or self._slip_hold:
            q |= FLAG_PHASE_UNTRUSTED
        return q

    def _on_gait_cycle(self) -> int:
        """End of gait cycle i: HIL bookkeeping, then the ILC iteration. Returns flags."""
        flags = 0
        self.gait_cycle += 1
        e = self.asymmetry.errors
        if self.mode == "hil" and e.valid:
            result = self.hil.step_cycle(e.e_theta_fle_deg, e.e_varphi_fle, self.assist.f_mag_nm)
            if result is not None:
                self.last_episode = result
                flags |= FLAG_EPISODE_END
        if self.mode != "zero-impedance":
            k_theta, k_varphi = self.params
            self.assist.update_cycle(e.e_theta_fle_deg, e.e_varphi_fle, k_theta, k_varphi)
        return flags
