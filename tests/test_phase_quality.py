"""The oscillator form in the controller: the versioned configuration key, the phase-quality
flags of the robust form, assistance withheld on an untrusted phase, the sign check, and
the paper form untouched (it never sets the new bits)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gaitsym.control.config import (
    FORM_IF_ABSENT,
    config_from_dict,
    declares_form,
    from_toml,
    to_toml,
    with_overrides,
)
from gaitsym.control.controller import (
    FLAG_EVENT_MAX,
    FLAG_GAIT_CYCLE,
    FLAG_INVALID_IMU,
    FLAG_PHASE_FROZEN,
    FLAG_PHASE_LOW_AMPLITUDE,
    FLAG_PHASE_SLIP,
    FLAG_PHASE_UNTRUSTED,
    FLAG_SIGN_INVERTED,
    PHASE_QUALITY_FLAGS,
    AANController,
    ControllerConfig,
    TickOutput,
)
from gaitsym.control.oscillator import (
    AdaptiveOscillator,
    OscillatorConfig,
    RobustConfig,
    RobustOscillator,
    make_oscillator,
)
from gaitsym.errors import ConfigError
from gaitsym.synthetic import stamps_ns, two_legs

QUALITY_BITS = sum(PHASE_QUALITY_FLAGS.values())
PRE_FORM_CONFIG = Path(__file__).resolve().parent / "data" / "pre_form_controller.toml"
"""The SessionInfo configuration text of the SIM01 S1 log that data/cohort shipped until issue
16 (recorded before oscillator.form existed), extracted from that log byte for byte."""


def run(config, left, right, t_ns):
    ctl = AANController(config)
    rows = [
        ctl.step(t, lt, rt, t, 0.0, 0.0, t)
        for t, lt, rt in zip(t_ns.tolist(), left.tolist(), right.tolist())
    ]
    return {k: np.array(v) for k, v in zip(TickOutput._fields, zip(*rows))}


def paper(**kw) -> ControllerConfig:
    cfg = ControllerConfig(**kw)
    return replace(cfg, oscillator=replace(cfg.oscillator, form="paper"))


@pytest.fixture(scope="module")
def walking():
    rng = np.random.default_rng(4)
    t_ns = stamps_ns(250.0, 60.0)
    left, right, _ = two_legs(t_ns * 1e-9, imp_scale=0.8)
    left = left + rng.normal(0.0, 0.003, len(t_ns))
    right = right + rng.normal(0.0, 0.003, len(t_ns))
    return t_ns, left, right


# ------------------------------------------------------------------ the versioned key


def test_code_default_is_robust_but_a_text_without_the_key_is_paper():
    assert ControllerConfig().oscillator.form == "robust"
    assert OscillatorConfig().form == "robust"
    assert FORM_IF_ABSENT == "paper"
    assert from_toml("").oscillator.form == "paper"
    assert from_toml("[oscillator]\npsi = 14.0\n").oscillator == replace(
        OscillatorConfig(), form="paper", psi=14.0
    )
    assert config_from_dict({"mode": "fixed"}).oscillator.form == "paper"
    assert not declares_form({}) and declares_form({"oscillator": {"form": "robust"}})


def test_a_written_configuration_reads_back_as_itself():
    for form in ("paper", "robust"):
        cfg = with_overrides(ControllerConfig(), [f"oscillator.form={form}"])
        text = to_toml(cfg)
        assert tomllib.loads(text)["oscillator"]["form"] == form
        assert from_toml(text) == cfg
    # overrides start from the full dict: the code default stays robust
    assert with_overrides(ControllerConfig(), ["sync.k_phi=12"]).oscillator.form == "robust"


def test_an_old_log_configuration_means_the_paper_form():
    """A log's configuration written before the key existed (tests/data/pre_form_controller.toml)."""
    text = PRE_FORM_CONFIG.read_text(encoding="utf-8")
    assert "form" not in tomllib.loads(text)["oscillator"]
    cfg = from_toml(text)
    assert cfg.oscillator.form == "paper"
    assert isinstance(AANController(cfg).osc_left, AdaptiveOscillator)


@pytest.mark.parametrize(
    "override, message",
    [
        ("oscillator.form=kalman", "oscillator.form = 'kalman' is not one of paper, robust"),
        ("oscillator.robust.phase_gain=0", "oscillator.robust.phase_gain = 0"),
        ("oscillator.robust.frozen_samples=1", "oscillator.robust.frozen_samples = 1"),
        ("oscillator.robust.gain=1", "unknown key oscillator.robust.gain"),
    ],
)
def test_bad_form_settings_name_the_key(override, message):
    with pytest.raises(ConfigError, match=message):
        with_overrides(ControllerConfig(), [override])


def test_make_oscillator_follows_the_form():
    assert isinstance(make_oscillator(), RobustOscillator)
    assert isinstance(
        make_oscillator(replace(OscillatorConfig(), form="paper")), AdaptiveOscillator
    )


# ------------------------------------------------------------------ the paper form is untouched


def test_paper_form_never_sets_a_quality_bit(walking):
    t_ns, left, right = walking
    left = left.copy()
    left[3000:3500] = left[2999]  # frozen
    right = -right  # sign-inverted
    left[8000:] *= 0.01  # standing still
    out = run(paper(mode="fixed"), left, right, t_ns)
    assert not np.any(out["flags"] & QUALITY_BITS)


# ------------------------------------------------------------------ robust form: flags and safety


def test_normal_walking_is_trusted_after_start_up(walking):
    t_ns, left, right = walking
    out = run(ControllerConfig(mode="fixed"), left, right, t_ns)
    t = t_ns * 1e-9
    flags = out["flags"]
    start_up = np.flatnonzero(flags & FLAG_PHASE_LOW_AMPLITUDE)
    assert len(start_up) and t[start_up[-1]] < 1.0  # only while the waveform is first learned
    assert not np.any(flags[t > 1.0] & QUALITY_BITS)
    assert np.all(out["tau_d_nm"][flags & FLAG_PHASE_UNTRUSTED > 0] == 0.0)
    assert np.abs(out["tau_d_nm"][t > 40]).max() > 1.0  # assisting


def test_a_frozen_sensor_is_a_gap_flagged_without_assistance(walking):
    t_ns, left, right = walking
    left = left.copy()
    i0, i1 = 10000, 10500  # 2 s of the left IMU repeating its last value
    left[i0:i1] = left[i0 - 1]
    out = run(ControllerConfig(mode="fixed"), left, right, t_ns)
    flags = out["flags"]
    frozen = (flags & FLAG_PHASE_FROZEN) > 0
    # the 5th identical sample (4 repeats of the last good one) starts the gap
    assert not frozen[: i0 + 3].any() and frozen[i0 + 3 : i1].all() and not frozen[i1:].any()
    assert np.all(out["tau_d_nm"][frozen] == 0.0) and np.all(flags[frozen] & FLAG_PHASE_UNTRUSTED)
    assert not np.any(flags[frozen] & FLAG_GAIT_CYCLE)
    # the phase free-ran at the learned frequency: it continues the stride after the gap
    assert np.ptp(out["omega_left_rad_s"][i0 + 3 : i1]) == 0.0
    assert np.abs(out["tau_d_nm"][i1 + 500 : i1 + 1000]).max() > 1.0  # assisting again


def test_nan_samples_free_run_and_give_no_torque(walking):
    t_ns, left, right = walking
    right = right.copy()
    right[10000:10500] = np.nan
    out = run(ControllerConfig(mode="fixed"), left, right, t_ns)
    bad = slice(10000, 10500)
    assert np.all(out["flags"][bad] & FLAG_INVALID_IMU) and np.all(out["tau_d_nm"][bad] == 0.0)
    # the right phase keeps advancing through the gap (the paper form would hold it)
    advance = np.diff(np.unwrap(2 * np.pi * out["phi_right"][bad])) / (2 * np.pi)
    assert np.allclose(advance, out["omega_right_rad_s"][10000] / (2 * np.pi) * 0.004, rtol=1e-9)


def test_standing_still_flags_low_amplitude_and_counts_no_gait_cycles(walking):
    t_ns, left, right = walking
    t = t_ns * 1e-9
    rng = np.random.default_rng(2)
    still = t > 30.0
    left = np.where(still, 0.1 + rng.normal(0, 0.003, len(t)), left)
    right = np.where(still, -0.05 + rng.normal(0, 0.003, len(t)), right)
    out = run(ControllerConfig(mode="fixed"), left, right, t_ns)
    late = t > 36.0  # the amplitude estimate (2 s window) has decayed below 2 deg
    assert np.all(out["flags"][late] & FLAG_PHASE_LOW_AMPLITUDE)
    assert np.all(out["tau_d_nm"][late] == 0.0)
    assert not np.any(out["flags"][late] & FLAG_GAIT_CYCLE)


def test_sign_inverted_channel_is_flagged_and_gets_no_assistance(walking):
    t_ns, left, right = walking
    t = t_ns * 1e-9
    normal = run(ControllerConfig(mode="fixed"), left, right, t_ns)
    assert not np.any(normal["flags"] & FLAG_SIGN_INVERTED)
    out = run(ControllerConfig(mode="fixed"), left, -right, t_ns)
    flagged = (out["flags"] & FLAG_SIGN_INVERTED) > 0
    first = t[np.argmax(flagged)]
    assert 4.0 <= first <= 8.0 and flagged[t > first].all()
    assert np.all(out["tau_d_nm"][t > first] == 0.0)
    assert not np.any(out["flags"][t > first] & FLAG_GAIT_CYCLE)


@pytest.mark.needs_shared
def test_sign_check_on_the_real_recordings(real_data):
    from tests.phase_suite import tum_sagittal

    for walk in ("walk_4", "walk_5"):
        t_ns, left = tum_sagittal(real_data, walk, "left")
        _, right = tum_sagittal(real_data, walk, "right")
        out = run(ControllerConfig(mode="zero-impedance"), left, right, t_ns)
        assert not np.any(out["flags"] & FLAG_SIGN_INVERTED), walk
        out = run(ControllerConfig(mode="zero-impedance"), left, -right, t_ns)
        t = t_ns * 1e-9
        flagged = (out["flags"] & FLAG_SIGN_INVERTED) > 0
        assert flagged[t > 10.0].all(), walk


def _slow_weak_fundamental(t_s: np.ndarray, lag: float = 0.0) -> np.ndarray:
    """A slow gait (0.5 Hz strides) whose fundamental (5 deg) is half its 2nd harmonic (10 deg):
    an oscillator starting at 0.885 Hz first locks onto the harmonic (1 Hz)."""
    w = 2 * np.pi * (0.5 * t_s - lag)
    noise = np.radians(0.3) * np.random.default_rng(1).standard_normal(len(t_s))
    return np.radians(5.0 * np.cos(w) + 10.0 * np.cos(2 * w)) + noise


def test_a_harmonic_lock_is_corrected_from_the_peak_intervals():
    t_ns = stamps_ns(100.0, 40.0)
    x = _slow_weak_fundamental(t_ns * 1e-9)
    osc = RobustOscillator()
    freq, slips = [], []
    for i, (t, v) in enumerate(zip(t_ns.tolist(), x.tolist())):
        osc.step(t, v)
        freq.append(osc.frequency_hz)
        if osc.slip:
            slips.append(i)
    freq = np.array(freq)
    assert abs(freq[slips[0] - 1] / 1.0 - 1) < 0.1  # locked onto the harmonic before
    assert len(slips) == 1 and osc.slips == 1
    assert abs(np.median(freq[slips[0] + 1000 :]) / 0.5 - 1) < 0.01  # the stride frequency after


def test_a_slip_correction_is_flagged_and_holds_assistance_until_the_next_landmark():
    t_ns = stamps_ns(250.0, 40.0)
    t = t_ns * 1e-9
    impaired = 0.8 * _slow_weak_fundamental(t)  # a weaker left leg: something to assist
    out = run(ControllerConfig(mode="fixed"), impaired, _slow_weak_fundamental(t, 0.5), t_ns)
    flags, tau = out["flags"], out["tau_d_nm"]
    slips = np.flatnonzero(flags & FLAG_PHASE_SLIP)
    assert 1 <= len(slips) <= 2  # each leg's guard fires once (possibly at the same tick)
    for i in slips:
        landmark = i + int(np.argmax(flags[i:] & FLAG_EVENT_MAX > 0))
        assert landmark > i
        assert np.all(flags[i:landmark] & FLAG_PHASE_UNTRUSTED) and np.all(tau[i:landmark] == 0)
    # while the oscillators were on the harmonic their fundamentals were the harmonic's, which
    # does not flip sign between antiphase legs: the sign check flagged it, and then cleared
    assert not np.any(flags[t > 30.0] & QUALITY_BITS)
    assert np.abs(tau[t > 30.0]).max() > 0.5  # assisting again


def test_robust_settings_validate_themselves():
    with pytest.raises(ConfigError, match="oscillator.robust.sign_inverted_correlation"):
        RobustConfig(sign_inverted_correlation=1.0)
    with pytest.raises(ConfigError, match="oscillator.robust must be a table"):
        OscillatorConfig(robust=3)  # type: ignore[arg-type]
    assert math.isclose(RobustConfig().min_amplitude_rad, math.radians(2.0))
