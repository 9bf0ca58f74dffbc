"""The controller configuration as TOML text, and ``section.field=value`` overrides.

Text in, text out: reading and writing files is :mod:`gaitsym.configfile`'s job, so this
package stays free of I/O. The TOML mirrors :class:`ControllerConfig`: top-level scalars,
then one table per stage (``[oscillator]``, ``[sync]``, ...). Unknown keys are errors (a
typo must not silently fall back to a default). Every value is checked by the stage's own
config class.

**Versioned key.** ``oscillator.form`` (the phase estimator, ``"paper"`` or ``"robust"``)
did not exist when the first logs were recorded, and every log carries its configuration
as TOML (SessionInfo.controller_config_toml). So the rule is: a configuration *text or
dict* without ``oscillator.form`` means ``"paper"`` (:data:`FORM_IF_ABSENT`), which replays
those logs bit for bit, while a configuration built in code (``ControllerConfig()``) gets
the current default, ``"robust"``. :func:`to_toml` always writes the key, so a saved or
logged configuration reads back as itself.
"""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from typing import Any, cast

import tomli_w

from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import ConfigError


def config_to_dict(config: Any) -> dict[str, Any]:
    """A nested dict of plain TOML values (tuples become lists) in field order."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = config_to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def _as_float(value: Any, key: str) -> Any:
    """An integer as the float a float field holds (other values unchanged: the stage configs
    check them); ConfigError when it is beyond the float range."""
    if not isinstance(value, int) or isinstance(value, bool):
        return value
    try:
        return float(value)
    except OverflowError:
        raise ConfigError(
            f"configuration key {key} = {value}: beyond the range of a float (|x| < 1.8e308)"
        ) from None


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(
            f"unknown configuration key(s) {', '.join(prefix + k for k in unknown)}; "
            f"valid keys{' in [' + where + ']' if where else ''}: {', '.join(sorted(names))}"
        )
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        hint = hints[name]
        key = f"{where}.{name}" if where else name
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise ConfigError(f"configuration key {key} must be a table, got {value!r}")
            kwargs[name] = _build(cast(type, hint), value, key)
        elif typing.get_origin(hint) is tuple:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"configuration key {key} must be an array, got {value!r}")
            kwargs[name] = tuple(_as_float(v, f"{key}[{i}]") for i, v in enumerate(value))
        elif hint is float and isinstance(value, int) and not isinstance(value, bool):
            kwargs[name] = _as_float(value, key)  # TOML writes 15 for 15.0: keep it a float
        else:
            kwargs[name] = value
    return cls(**kwargs)


FORM_IF_ABSENT = "paper"
"""What a configuration text without ``oscillator.form`` means (see the module docstring)."""


def declares_form(data: dict[str, Any]) -> bool:
    """True when ``data`` (a parsed configuration) sets ``oscillator.form`` itself."""
    osc = data.get("oscillator")
    return isinstance(osc, dict) and "form" in osc


def config_from_dict(data: dict[str, Any]) -> ControllerConfig:
    """Build a validated ControllerConfig; missing keys take their defaults, except a missing
    ``oscillator.form``, which means :data:`FORM_IF_ABSENT` (the versioned key)."""
    osc = data.get("oscillator", {})
    if isinstance(osc, dict) and "form" not in osc:
        data = {**data, "oscillator": {**osc, "form": FORM_IF_ABSENT}}
    config: ControllerConfig = _build(ControllerConfig, data, "")
    return config


def to_toml(config: ControllerConfig) -> str:
    """The full configuration as TOML text (every field, defaults included)."""
    return tomli_w.dumps(config_to_dict(config))


def from_toml(text: str, source: str = "<config>") -> ControllerConfig:
    """Parse TOML text into a validated ControllerConfig."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc}); fix the syntax") from None
    return config_from_dict(data)


def parse_override(item: str) -> tuple[list[str], Any]:
    """``"oscillator.psi=15"`` -> (["oscillator", "psi"], 15). Values are TOML literals;
    anything that is not one is taken as a string (``impaired_side=right``)."""
    if "=" not in item:
        raise ConfigError(
            f"override {item!r} is not of the form section.key=value (e.g. oscillator.psi=15)"
        )
    key, raw = item.split("=", 1)
    path = [p.strip() for p in key.strip().split(".")]
    if not all(path):
        raise ConfigError(f"override {item!r} has an empty key part")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


_FORM_KEYS = {
    "paper": ("oscillator.psi", "oscillator.epsilon"),
    "robust": ("oscillator.robust.",),
}
"""Override keys that only one oscillator form reads (a key ending in "." is a section)."""


def inert_overrides(config: ControllerConfig, overrides: list[str]) -> list[str]:
    """One line per override in ``overrides`` that ``config`` (the configuration they were
    applied to) does not read, so the override changes nothing it computes: a paper-form key
    (``oscillator.psi``, ``oscillator.epsilon``) under the robust form, or an
    ``oscillator.robust.*`` key under the paper form (docs/parameters.md)."""
    form = config.oscillator.form
    lines = []
    for item in overrides:
        key = ".".join(parse_override(item)[0])
        for other, keys in _FORM_KEYS.items():
            if other != form and any(
                key == k or (k.endswith(".") and key.startswith(k)) for k in keys
            ):
                lines.append(
                    f"override {key} has no effect: the oscillator form is {form!r} and only the "
                    f"{other!r} form reads it (docs/parameters.md)"
                )
    return lines


def with_overrides(config: ControllerConfig, overrides: list[str]) -> ControllerConfig:
    """A copy of ``config`` with ``section.key=value`` overrides applied and validated."""
    data = config_to_dict(config)
    for item in overrides:
        path, value = parse_override(item)
        node = data
        for part in path[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                raise ConfigError(f"override {item!r}: {part!r} is not a configuration section")
            node = child
        if path[-1] not in node:
            raise ConfigError(
                f"override {item!r}: unknown key {'.'.join(path)}; valid keys here: {', '.join(node)}"
            )
        node[path[-1]] = value
    return config_from_dict(data)
