"""The words every part of gaitsym shares: sides, conditions, metrics, the control rate.

One definition of each, in a module that imports nothing, so the controller, the simulator,
the analysis, the plots and the command line can all use it without loading pandas.
"""

from __future__ import annotations

from collections.abc import Callable

SIDES: tuple[str, ...] = ("left", "right")
"""The two legs, in the order every per-side table uses."""

NO_IMPAIRED_SIDE = "none"
"""The subject file's ``impaired_side`` for a subject without one (a healthy walker); a single
trial can be analysed, but a study's symmetry metrics need ``left`` or ``right``."""

CONDITIONS: tuple[str, ...] = ("NORMAL", "IMPAIRED", "ASSISTED_PREDEFINED", "ASSISTED_OPTIMAL")
"""The paper's four experimental conditions, in its order (section IV-C)."""

REFERENCE_CONDITION = "NORMAL"
"""The condition HPI is normalised by (eq. 48: tau_hip / tau_hip,NORMAL)."""

CONDITION_LABELS: dict[str, str] = {
    "NORMAL": "NORMAL",
    "IMPAIRED": "IMPAIRED",
    "ASSISTED_PREDEFINED": "ASSISTED (Predefined Paras)",
    "ASSISTED_OPTIMAL": "ASSISTED (Optimal Paras)",
}
"""The row labels of the paper's Table I."""

METRICS: tuple[str, ...] = ("SAP_fle", "TAP_fle", "SAP_ex", "TAP_ex", "SI_ROM", "SI_TOA", "HPI")
"""The evaluation metrics of section IV-D (eqs. 43-48), in Table I's column order."""

METRIC_UNITS: dict[str, str] = {
    "SAP_fle": "deg",
    "TAP_fle": "%",
    "SAP_ex": "deg",
    "TAP_ex": "%",
    "SI_ROM": "%",
    "SI_TOA": "",
    "HPI": "",
}
"""Unit of each metric ("" = dimensionless)."""

UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_nm_per_kg", "N m/kg"),
    ("_deg", "deg"),
    ("_pct", "%"),
    ("_rad_s", "rad/s"),
    ("_rad", "rad"),
    ("_nm", "N m"),
    ("_hz", "Hz"),
    ("_s", "s"),
    ("_m", "m"),
    ("_n", "N"),
)
"""A quantity's name ends in its unit (before a side suffix ``_hlth``, ``_imp``, ``_left``,
``_right``): the suffix and the unit it spells, longest first."""


def quantity_unit(name: str) -> str:
    """The unit of a quantity named the gaitsym way: a Table I metric's
    (:data:`METRIC_UNITS`; ``HPI_human`` is HPI's), else the unit its name ends in
    (:data:`UNIT_SUFFIXES`, e.g. ``rom_imp_deg`` -> ``deg``, ``stride_s_hlth`` -> ``s``),
    else "" (a count, a fraction of the gait cycle or a ratio)."""
    if name in METRIC_UNITS:
        return METRIC_UNITS[name]
    if name.startswith("HPI"):
        return ""
    stem = name
    for side in ("_hlth", "_imp", "_left", "_right"):
        if stem.endswith(side):
            stem = stem[: -len(side)]
            break
    for suffix, unit in UNIT_SUFFIXES:
        if stem.endswith(suffix):
            return unit
    return ""


METRIC_DECIMALS: dict[str, int] = {
    "SAP_fle": 2,
    "TAP_fle": 2,
    "SAP_ex": 2,
    "TAP_ex": 2,
    "SI_ROM": 2,
    "SI_TOA": 3,
    "HPI": 3,
}
"""Decimals Table I prints for each metric."""

PHASE_SOURCES: tuple[str, ...] = ("mocap", "controller")
"""Where the gait phase comes from (docs/metrics.md): the motion-capture strides, or
the controller's phase from the session log."""

AVERAGING: tuple[str, ...] = ("strides", "rolling")
"""How a condition's strides are averaged: ``strides`` = mean over every usable stride of the
condition (default); ``rolling`` = the eq. 15-16 running means over ``n_s`` consecutive
strides of a trial, then the mean of those running means."""

TABLE_FORMATS: tuple[str, ...] = ("markdown", "csv", "latex", "json")
"""The formats Table I is rendered in (``gaitsym stats --format``)."""

CONTROL_RATE_HZ = 250
"""The controller's update rate on the exoskeleton (section IV-B: ROS at 250 Hz)."""

CONTROL_PERIOD_NS = 1_000_000_000 // CONTROL_RATE_HZ
"""One control period in nanoseconds (4 ms)."""


ProgressFn = Callable[[int, "int | None"], None]
"""The one shape of every ``progress`` callback in gaitsym: ``progress(done, total)``.

``done`` is the work finished so far and ``total`` the whole (None when it is not known),
in the unit the function's docstring names: bytes read of the input's bytes for a replay,
finished items (succeeded or failed) of all items for a study, a simulation or a batch.
It is called when ``done`` changes (and once with ``done = 0`` where the total is known
before any work), from the process that called the function, never concurrently. The
command line's progress bar (``gaitsym.cli._progress.Progress``) is one.

Work counted in items (:func:`gaitsym.execution.run_tasks` and what runs on it: batch
replays, sweeps, simulations, studies) tells a callback more when it has an
``item_status(failed, running)`` method (the CLI's bar has one): it is called just before
``progress(done, total)`` with the failed items among ``done`` and the items running now. A
plain function is only ever called as ``progress(done, total)``."""
