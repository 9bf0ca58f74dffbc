"""Configuration: TOML round trip, overrides, and clear errors for bad values."""

from __future__ import annotations

import tomllib

import pytest

from gaitsym.configfile import load_config, save_config
from gaitsym.control.config import from_toml, to_toml, with_overrides
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import ConfigError, InputError


def test_toml_round_trip_is_exact(tmp_path):
    cfg = with_overrides(
        ControllerConfig(), ["oscillator.psi=15.5", "impaired_side=right", "sea.k_f=0.9"]
    )
    path = tmp_path / "c.toml"
    save_config(cfg, path)
    assert load_config(path) == cfg
    assert from_toml(to_toml(cfg)) == cfg
    data = tomllib.loads(path.read_text())
    assert data["oscillator"]["psi"] == 15.5 and data["impaired_side"] == "right"


def test_every_stage_is_in_the_file():
    data = tomllib.loads(to_toml(ControllerConfig()))
    for section in (
        "oscillator",
        "sync",
        "asymmetry",
        "assist",
        "sea",
        "objective",
        "bayesopt",
        "hil",
    ):
        assert isinstance(data[section], dict) and data[section]


def test_override_integer_literal_for_a_float_field():
    cfg = with_overrides(ControllerConfig(), ["oscillator.psi=15"])
    assert cfg.oscillator.psi == 15.0 and isinstance(cfg.oscillator.psi, float)


@pytest.mark.parametrize(
    "override, message",
    [
        ("oscillator.psi=-1", "oscillator.psi = -1"),
        (
            "assist.lambda_theta=1.0",
            r"assist.lambda_theta = 1.0 is outside the valid range \[0, 1\)",
        ),
        ("sea.k_pp=nan", "sea.k_pp"),
        ("oscilator.psi=3", "'oscilator' is not a configuration section"),
        ("oscillator.psy=3", "unknown key oscillator.psy"),
        ("psi", "not of the form"),
    ],
)
def test_bad_overrides_name_the_field_and_the_range(override, message):
    with pytest.raises(ConfigError, match=message):
        with_overrides(ControllerConfig(), [override])


def test_unknown_key_in_a_file_is_an_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[oscillator]\npsi = 10\nn_harmonic = 3\n")
    with pytest.raises(ConfigError, match="oscillator.n_harmonic"):
        load_config(p)
    p.write_text("[oscillator\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(InputError, match="cannot read"):
        load_config(tmp_path / "missing.toml")


def test_overrides_that_the_oscillator_form_does_not_read_are_named():
    from gaitsym.control.config import inert_overrides, with_overrides

    robust = ControllerConfig()  # the default form
    assert robust.oscillator.form == "robust"
    sets = ["oscillator.psi=10", "oscillator.robust.phase_gain=0.4", "asymmetry.n_strides=4"]
    (line,) = inert_overrides(with_overrides(robust, sets), sets)
    assert line.startswith("override oscillator.psi has no effect") and "'paper'" in line
    paper = with_overrides(robust, ["oscillator.form=paper"])
    lines = inert_overrides(with_overrides(paper, sets), sets)
    assert len(lines) == 1 and "oscillator.robust.phase_gain" in lines[0]
    assert inert_overrides(paper, ["oscillator.epsilon=1.5", "sea.k_f=0.9"]) == []
