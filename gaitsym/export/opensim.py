"""The OpenSim bridge: one analysed trial written as OpenSim's tools read it.

:func:`export_opensim` writes, into one folder,

* ``markers.trc``: every marker of the C3D (model outputs such as PiG angles and moments
  left out), as recorded (not filtered), in millimetres, in OpenSim's frame;
* ``grf.mot``: the force plates at the analog rate in OpenSim's frame and SI units, in
  OpenSim's ``ground_force_v*`` / ``ground_force_p*`` / ``ground_torque_*`` column
  convention: one group per plate (prefix ``1_``, ``2_``, ... in C3D order) and one group
  per plate and foot that gaitsym routed that plate to (prefix ``1_r_``, ``2_l_``, ...);
* ``external_loads.xml``: an ExternalLoads with one ExternalForce per routed plate and foot,
  applied to the foot's body (``calcn_r`` / ``calcn_l`` by default, the gait2392 /
  Rajagopal names);
* ``id_setup.xml``: an InverseDynamicsTool setup with the trial's time range, the external
  loads and the cutoff gaitsym filtered with.

The frame: OpenSim's ground is y-up, gaitsym's lab is z-up (refused otherwise), so every
position and vector is rotated by :data:`LAB_TO_OPENSIM`, ``(X, Y, Z) = (x, z, -y)`` (-90
degrees about the lab x axis). Nothing here imports ``opensim``: the files are plain text
(see docs/opensim.md for the conventions and how they were checked against OpenSim 4.6).
"""

from __future__ import annotations

import functools
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from gaitsym._version import __version__
from gaitsym.biomech.c3d import C3DTrial, ForcePlate, plate_with_wrench, read_c3d
from gaitsym.biomech.filtering import DEFAULT_ORDER, lowpass
from gaitsym.biomech.trial import TrialResult
from gaitsym.errors import ConfigError, InputError
from gaitsym.fileio import write_text_atomic
from gaitsym.vocabulary import SIDES

__all__ = [
    "LAB_TO_OPENSIM",
    "DEFAULT_FOOT_BODIES",
    "MARKERS_FILE",
    "GRF_FILE",
    "EXTERNAL_LOADS_FILE",
    "ID_SETUP_FILE",
    "FootLoad",
    "ExoTorque",
    "exo_torque",
    "DEFAULT_EXO_BODIES",
    "GroundReactions",
    "OpenSimExport",
    "export_opensim",
    "analysed_time_range",
    "marker_table",
    "ground_reactions",
    "trc_text",
    "mot_text",
    "external_loads_xml",
    "id_setup_xml",
]

LAB_TO_OPENSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""Rotation from the lab frame (z up) to OpenSim's (Y up): OpenSim (X, Y, Z) = lab (x, z, -y)."""
FRAME_NOTE = (
    "OpenSim (X, Y, Z) is lab (x, z, -y): -90 deg about the lab x axis, Y up "
    "(lab x forward, y left, z up gives X forward, Y up, Z right)"
)
# The feet of OpenSim's gait models (gait2392, gait2354, Rajagopal 2015): the calcaneus.
DEFAULT_FOOT_BODIES: Mapping[str, str] = {"left": "calcn_l", "right": "calcn_r"}
# The bodies the exoskeleton's hip torque acts between (gait2392 names).
DEFAULT_EXO_BODIES: Mapping[str, str] = {"pelvis": "pelvis", "left": "femur_l", "right": "femur_r"}
MARKERS_FILE = "markers.trc"
GRF_FILE = "grf.mot"
EXTERNAL_LOADS_FILE = "external_loads.xml"
ID_SETUP_FILE = "id_setup.xml"
EXO_TORQUE_FILE = "exo_torque.mot"
EXTERNAL_LOADS_EXO_FILE = "external_loads_exo.xml"
ID_SETUP_EXO_FILE = "id_setup_exo.xml"
# POINT groups that hold model outputs, not positions (PiG angles, moments, ...)
_NOT_MARKERS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS")
_SIDE_CODE = {"left": "l", "right": "r"}
_BODY_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True)
class FootLoad:
    """One ExternalForce: plate ``plate`` (0-based) applied to the ``side`` foot's ``body``
    over ``n_samples`` analog samples; its columns in grf.mot start with ``prefix``."""

    plate: int
    side: str
    body: str
    prefix: str
    n_samples: int

    @property
    def name(self) -> str:
        return f"plate{self.plate + 1}_{self.side}"


@dataclass(frozen=True)
class ExoTorque:
    """The exoskeleton's hip torque on the trial's clock: ``time_s`` (the controller ticks
    inside the trial) and ``torque_nm`` (flexion positive: what the exoskeleton adds to the
    wearer's hip flexion moment) at the ``side`` hip, from the session log ``log_path``."""

    time_s: np.ndarray
    torque_nm: np.ndarray
    side: str
    log_path: str

    def columns(self, time_s: np.ndarray) -> dict[str, np.ndarray]:
        """The torque pair in the pelvis frame at ``time_s`` (linear interpolation, zero
        outside the log): ``exo_{l|r}_femur_torque_*`` (+tau) and ``..._pelvis_...`` (-tau)."""
        tau = np.interp(time_s, self.time_s, self.torque_nm, left=0.0, right=0.0)
        zero = np.zeros_like(tau)
        c = _SIDE_CODE[self.side]
        out = {}
        for part, sign in (("femur", 1.0), ("pelvis", -1.0)):
            for axis, v in zip("xyz", (zero, zero, sign * tau)):
                out[f"exo_{c}_{part}_torque_{axis}"] = v
        return out


@dataclass(frozen=True)
class GroundReactions:
    """The contents of grf.mot: ``time_s`` (n,) at the analog rate and ``columns`` (label ->
    (n,) values) in OpenSim's frame and SI units, with the routed loads they carry."""

    time_s: np.ndarray
    columns: dict[str, np.ndarray]
    loads: tuple[FootLoad, ...]
    rate_hz: float


@dataclass(frozen=True)
class OpenSimExport:
    """What :func:`export_opensim` wrote."""

    folder: str
    files: tuple[str, ...]
    time_range_s: tuple[float, float]
    markers: tuple[str, ...]
    loads: tuple[FootLoad, ...]
    cutoff_hz: float | None
    model_file: str
    coordinates_file: str
    exo_side: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "folder": self.folder,
            "files": list(self.files),
            "time_range_s": list(self.time_range_s),
            "n_markers": len(self.markers),
            "frame": FRAME_NOTE,
            "cutoff_hz": self.cutoff_hz,
            "model_file": self.model_file,
            "coordinates_file": self.coordinates_file,
            "exo_side": self.exo_side,
            "loads": [
                {
                    "name": ld.name,
                    "plate": ld.plate,
                    "side": ld.side,
                    "body": ld.body,
                    "columns_prefix": ld.prefix,
                    "n_samples": ld.n_samples,
                }
                for ld in self.loads
            ],
        }


def _to_opensim(v: np.ndarray) -> np.ndarray:
    return v @ LAB_TO_OPENSIM.T


def marker_table(trial: C3DTrial) -> tuple[tuple[str, ...], np.ndarray]:
    """Marker labels and positions (n_frames, n_markers, 3) in mm in OpenSim's frame, NaN in
    gaps. Points of the ANGLES/FORCES/MOMENTS/POWERS/SCALARS groups are left out; a repeated
    label gets a ``_2``, ``_3``... suffix (TRC labels must be unique)."""
    skip = {lab for g in _NOT_MARKERS for lab in trial.point_groups.get(g, ())}
    keep = [j for j, lab in enumerate(trial.point_labels) if lab not in skip]
    labels: list[str] = []
    seen: dict[str, int] = {}
    for j in keep:
        lab = re.sub(r"\s+", "_", trial.point_labels[j].strip()) or f"POINT{j + 1}"
        seen[lab] = seen.get(lab, 0) + 1
        labels.append(lab if seen[lab] == 1 else f"{lab}_{seen[lab]}")
    mm = trial.points[:, keep, :] * (trial.length_to_m * 1e3)
    return tuple(labels), _to_opensim(mm)


def _frame_plates(result: TrialResult) -> dict[str, np.ndarray]:
    """Per side, the plate gaitsym routed to the foot in each frame (-1: none)."""
    out = {}
    for side in SIDES:
        rows = result.curves[result.curves.side == side].sort_values("frame")
        plate = np.full(result.n_frames, -1, dtype=int)
        plate[rows.frame.to_numpy(dtype=int)] = rows.plate.to_numpy(dtype=int)
        out[side] = plate
    return out


def _filtered(plate: ForcePlate, rate_hz: float, cutoff_hz: float | None, order: int):
    """The plate with its force and wrench about the origin low-passed as gaitsym's inverse
    dynamics does (at the analog rate), COP and free moment recomputed from them."""
    if cutoff_hz is None:
        return plate
    both = lowpass(np.hstack([plate.force_n, plate.wrench_origin_nm]), rate_hz, cutoff_hz, order)
    return plate_with_wrench(plate, both[:, :3], both[:, 3:])


def _group(prefix: str, force: np.ndarray, point: np.ndarray, torque: np.ndarray):
    cols = {}
    for name, arr in (("ground_force_v", force), ("ground_force_p", point)):
        for k, axis in enumerate("xyz"):
            cols[f"{prefix}{name}{axis}"] = arr[:, k]
    for k, axis in enumerate("xyz"):
        cols[f"{prefix}ground_torque_{axis}"] = torque[:, k]
    return cols


def ground_reactions(
    trial: C3DTrial,
    result: TrialResult,
    *,
    foot_bodies: Mapping[str, str] = DEFAULT_FOOT_BODIES,
) -> GroundReactions:
    """The columns of grf.mot (see the module docstring and docs/opensim.md).

    Per plate ``k`` (prefix ``{k}_``, 1-based): the plate's ground reaction where it is
    loaded (finite and ``|Fz| >= cop_threshold_n``): force, COP and free moment; elsewhere
    masked as force 0, torque 0 and the COP at the plate's centre (OpenSim's readers do not
    parse NaN). Per plate and foot gaitsym routed it to (prefix ``{k}_r_`` / ``{k}_l_``):
    the load gaitsym applied to that foot, zero outside the routed samples; the COP where
    loaded, else the plate centre with the torque that keeps the wrench exact. The signals
    are filtered as ``result`` was (its ``cutoff_hz`` and ``filter_order``).
    """
    if not trial.plates:
        raise InputError(f"{trial.path}: the trial has no force plates; there is no grf.mot")
    opts = result.options
    if not opts.get("kinetics", True):
        raise InputError(
            f"{trial.path}: the analysis ran without kinetics, so no plate was routed to a "
            "foot; analyse the trial with kinetics"
        )
    cutoff = opts.get("cutoff_hz")
    order = int(opts.get("filter_order", DEFAULT_ORDER))
    rate = trial.analog_rate_hz
    ratio = int(round(rate / trial.point_rate_hz))
    n = min(p.force_n.shape[0] for p in trial.plates)
    # analog sample j belongs to the nearest point frame (frame i is sample i * ratio)
    frame_of = np.minimum((np.arange(n) + ratio // 2) // ratio, result.n_frames - 1)
    routed = {s: p[frame_of] for s, p in _frame_plates(result).items()}
    columns: dict[str, np.ndarray] = {}
    loads = []
    applied: dict[str, dict[str, np.ndarray]] = {}
    for plate in trial.plates:
        fp = _filtered(plate, rate, cutoff, order)
        force, w_origin = fp.force_n[:n], fp.wrench_origin_nm[:n]
        loaded = np.isfinite(force).all(axis=1) & np.isfinite(fp.cop_m[:n]).all(axis=1)
        centre = np.broadcast_to(plate.centre_m, (n, 3))
        f_plate = np.where(loaded[:, None], force, 0.0)
        cop = np.where(loaded[:, None], fp.cop_m[:n], centre)
        free = np.where(loaded[:, None], fp.free_moment_nm[:n], 0.0)
        columns.update(
            _group(f"{plate.index + 1}_", _to_opensim(f_plate), _to_opensim(cop), _to_opensim(free))
        )
        for side in SIDES:
            on = routed[side] == plate.index
            if not on.any():
                continue
            on_f = on & np.isfinite(force).all(axis=1) & np.isfinite(w_origin).all(axis=1)
            f = np.where(on_f[:, None], force, 0.0)
            p = np.where((on_f & loaded)[:, None], fp.cop_m[:n], centre)
            t = np.where(on_f[:, None], w_origin - np.cross(p, f), 0.0)
            prefix = f"{plate.index + 1}_{_SIDE_CODE[side]}_"
            applied[prefix] = _group(prefix, _to_opensim(f), _to_opensim(p), _to_opensim(t))
            loads.append(FootLoad(plate.index, side, foot_bodies[side], prefix, int(on_f.sum())))
    for group in applied.values():
        columns.update(group)
    return GroundReactions(np.arange(n) / rate, columns, tuple(loads), rate)


def _fmt_rows(data: np.ndarray, formats: list[str]) -> str:
    """Tab-separated rows, one %-format per column; NaN written as ``NaN`` (OpenSim's TRC
    reader takes it; its storage reader does not, so grf.mot never holds one)."""
    line = "\t".join(formats) + "\n"
    text = "".join(line % tuple(row) for row in data.tolist())
    return text.replace("nan", "NaN")


def trc_text(trial: C3DTrial, file_name: str = MARKERS_FILE) -> str:
    """markers.trc: OpenSim's TRC layout (TRCFileAdapter's 8 header keys), mm, y-up."""
    labels, mm = marker_table(trial)
    n = trial.n_frames
    rate = trial.point_rate_hz
    source = os.path.basename(trial.path)
    note = (
        f"gaitsym {__version__} export of {source}: {FRAME_NOTE}; "
        "markers as recorded (not filtered), gaps NaN"
    )
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{file_name}\t{note}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{rate:.6f}\t{rate:.6f}\t{n}\t{len(labels)}\tmm\t{rate:.6f}\t{trial.first_frame}\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in labels),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(labels) + 1)),
        "",
    ]
    frames = np.arange(n)
    data = np.column_stack([frames + 1, frames / rate, mm.reshape(n, -1)])
    formats = ["%d", "%.10g"] + ["%.6f"] * (data.shape[1] - 2)
    return "\n".join(head) + "\n" + _fmt_rows(data, formats)


def mot_text(
    name: str, time_s: np.ndarray, columns: Mapping[str, np.ndarray], notes: Mapping[str, str]
) -> str:
    """An OpenSim storage file (.mot, version 1) with ``notes`` as ``key=value`` header lines
    (values must not contain ``=`` or a newline)."""
    for key, value in notes.items():
        if "=" in key or "=" in value or "\n" in value:
            raise ValueError(f"header note {key!r}: no '=' or newline allowed")
    labels = list(columns)
    head = [
        name,
        "version=1",
        f"nRows={time_s.size}",
        f"nColumns={len(labels) + 1}",
        "inDegrees=no",
        *(f"{k}={v}" for k, v in notes.items()),
        "endheader",
        "\t".join(["time", *labels]),
    ]
    data = np.column_stack([time_s, *(columns[lab] for lab in labels)])
    return "\n".join(head) + "\n" + _fmt_rows(data, ["%.10g"] * data.shape[1])


def _xml_doc(body: str, comments: list[str]) -> str:
    notes = "".join(f"<!-- {escape(c).replace('--', '- -')} -->\n" for c in comments)
    return (
        '<?xml version="1.0" encoding="UTF-8" ?>\n'
        + notes
        + '<OpenSimDocument Version="40000">\n'
        + body
        + "</OpenSimDocument>\n"
    )


@dataclass(frozen=True)
class _Force:
    """One ExternalForce of an ExternalLoads file (identifiers may be empty: torque only)."""

    name: str
    body: str
    expressed_in: str
    force_id: str
    point_id: str
    torque_id: str


def _foot_forces(loads: tuple[FootLoad, ...]) -> list[_Force]:
    return [
        _Force(
            ld.name,
            ld.body,
            "ground",
            f"{ld.prefix}ground_force_v",
            f"{ld.prefix}ground_force_p",
            f"{ld.prefix}ground_torque_",
        )
        for ld in loads
    ]


def _exo_forces(exo: ExoTorque, bodies: Mapping[str, str]) -> list[_Force]:
    c = _SIDE_CODE[exo.side]
    return [
        _Force(f"exo_hip_{c}_{part}", body, bodies["pelvis"], "", "", f"exo_{c}_{part}_torque_")
        for part, body in (("femur", bodies[exo.side]), ("pelvis", bodies["pelvis"]))
    ]


def external_loads_xml(
    loads: tuple[FootLoad, ...],
    datafile: str,
    source: str,
    exo: ExoTorque | None = None,
    exo_bodies: Mapping[str, str] | None = None,
) -> str:
    """external_loads.xml: one ExternalForce per routed plate and foot, all in ground; with
    ``exo``, also the exoskeleton's hip torque pair (+tau on the femur, -tau on the pelvis,
    about the pelvis z axis)."""
    forces = _foot_forces(loads)
    if exo is not None:
        forces += _exo_forces(exo, exo_bodies or DEFAULT_EXO_BODIES)
    items = []
    for f in forces:
        items.append(
            f'\t\t\t<ExternalForce name="{f.name}">\n'
            "\t\t\t\t<appliesForce>true</appliesForce>\n"
            f"\t\t\t\t<applied_to_body>{escape(f.body)}</applied_to_body>\n"
            f"\t\t\t\t<force_expressed_in_body>{escape(f.expressed_in)}</force_expressed_in_body>\n"
            "\t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>\n"
            f"\t\t\t\t<force_identifier>{f.force_id}</force_identifier>\n"
            f"\t\t\t\t<point_identifier>{f.point_id}</point_identifier>\n"
            f"\t\t\t\t<torque_identifier>{f.torque_id}</torque_identifier>\n"
            "\t\t\t</ExternalForce>\n"
        )
    body = (
        '\t<ExternalLoads name="externalloads">\n'
        "\t\t<objects>\n" + "".join(items) + "\t\t</objects>\n"
        "\t\t<groups />\n"
        f"\t\t<datafile>{escape(datafile)}</datafile>\n"
        "\t</ExternalLoads>\n"
    )
    comments = [
        f"gaitsym {__version__} export of {source}. {FRAME_NOTE}.",
        "Each plateN_side ExternalForce applies one force plate to the foot gaitsym routed it "
        "to, in the samples of the stances it routed (zero elsewhere); columns "
        "PREFIX_ground_force_v*, _p*, _ground_torque_* of the datafile (N, m, N m, ground).",
        "applied_to_body names the bodies of OpenSim's gait models (calcn_r / calcn_l, "
        "femur_r / femur_l, pelvis in gait2392, gait2354, Rajagopal 2015); rename them to "
        "your model's bodies.",
    ]
    if exo is not None:
        comments.append(
            f"exo_hip_* apply the exoskeleton's logged SEA torque at the {exo.side} hip "
            f"({os.path.basename(exo.log_path)}): +tau on the femur and -tau on the pelvis "
            "about the pelvis z axis (the hip_flexion axis of gait2392; flexion positive), so "
            "inverse dynamics gives the human's share of the hip moment."
        )
    return _xml_doc(body, comments)


def id_setup_xml(
    *,
    name: str,
    model_file: str,
    coordinates_file: str,
    external_loads_file: str | None,
    time_range_s: tuple[float, float],
    cutoff_hz: float | None,
    source: str,
    results_directory: str = ".",
    output_file: str = "inverse_dynamics.sto",
) -> str:
    """id_setup.xml: an InverseDynamicsTool over the trial's time range; the coordinates are
    low-passed at gaitsym's cutoff (-1: none) and muscles excluded."""
    cut = -1.0 if cutoff_hz is None else float(cutoff_hz)
    body = (
        f"\t<InverseDynamicsTool name={quoteattr(name)}>\n"
        f"\t\t<results_directory>{escape(results_directory)}</results_directory>\n"
        f"\t\t<model_file>{escape(model_file)}</model_file>\n"
        f"\t\t<time_range> {time_range_s[0]:.10g} {time_range_s[1]:.10g}</time_range>\n"
        "\t\t<forces_to_exclude> Muscles</forces_to_exclude>\n"
        f"\t\t<external_loads_file>{escape(external_loads_file or 'Unassigned')}"
        "</external_loads_file>\n"
        f"\t\t<coordinates_file>{escape(coordinates_file)}</coordinates_file>\n"
        "\t\t<lowpass_cutoff_frequency_for_coordinates>"
        f"{cut:g}</lowpass_cutoff_frequency_for_coordinates>\n"
        f"\t\t<output_gen_force_file>{escape(output_file)}</output_gen_force_file>\n"
        "\t</InverseDynamicsTool>\n"
    )
    comments = [
        f"gaitsym {__version__} export of {source}. {FRAME_NOTE}.",
        f"model_file ({model_file}): your scaled model; coordinates_file ({coordinates_file}): "
        f"its inverse kinematics of {MARKERS_FILE}. Paths are relative to this file.",
        "time_range: the first to last frame where gaitsym tracked both hips (s from the "
        "trial's first frame); keep it inside coordinates_file. The cutoff is "
        f"gaitsym's ({'none' if cutoff_hz is None else f'{cut:g} Hz'}); OpenSim filters the "
        "coordinates with its own IIR Butterworth, gaitsym filtered the markers and plates.",
    ]
    return _xml_doc(body, comments)


def analysed_time_range(result: TrialResult) -> tuple[float, float]:
    """First and last time (s) where gaitsym has both hip angles; the whole trial if none."""
    ok = np.ones(result.n_frames, dtype=bool)
    for side in SIDES:
        rows = result.curves[result.curves.side == side].sort_values("frame")
        ok &= rows.hip_flexion_deg.notna().to_numpy()
    frames = np.flatnonzero(ok)
    if frames.size < 2:
        frames = np.array([0, result.n_frames - 1])
    return float(frames[0] / result.point_rate_hz), float(frames[-1] / result.point_rate_hz)


def _check_bodies(
    bodies: Mapping[str, str], keys: tuple[str, ...] = SIDES, what: str = "foot_bodies"
) -> None:
    for key in keys:
        body = bodies.get(key)
        if not isinstance(body, str) or not _BODY_NAME.match(body):
            raise ConfigError(
                f"{what}[{key!r}] must be an OpenSim body name (letters, digits, _ . -), "
                f"found {body!r}"
            )


def _prepare_folder(folder: Path) -> None:
    if folder.is_dir():
        return
    if folder.exists():
        raise InputError(f"{folder}: exists and is not a folder; choose a folder for the export")
    if not folder.parent.is_dir():
        raise InputError(f"{folder}: its parent folder does not exist; create it first")
    try:
        folder.mkdir()
    except OSError as exc:
        raise InputError(f"{folder}: cannot create the folder ({exc.strerror})") from None


def exo_torque(
    log_path: str | os.PathLike[str],
    log_start_ns: int,
    duration_s: float,
    *,
    cover_s: tuple[float, float] | None = None,
    max_gap_s: float = 0.05,
) -> ExoTorque:
    """The exoskeleton's hip torque during a trial, from its session log.

    The torque delivered is the spring torque of the session's controller configuration at
    the deflection the controller measured (``alpha_rad`` of each ControllerTick, eq. 25),
    as :func:`gaitsym.analysis.metrics.controller_phase_frame` computes it; the hip is the session's
    ``impaired_side``. ``log_start_ns`` is the log time of the trial's first frame (a
    study's ``protocol.json`` trial ``start_ns``, or the lab's trigger). The ticks must cover
    ``cover_s`` (default the whole trial) without a gap longer than ``max_gap_s``.
    """
    from gaitsym.analysis.study.compute import _load_control, trial_control
    from gaitsym.logs import LogReader

    path = str(log_path)
    ticks, spring = _load_control(Path(path))
    with LogReader(path) as reader:
        info = reader.read_session_info() or {}
    side = str(info.get("impaired_side", ""))
    if side not in SIDES:
        raise InputError(
            f"{path}: the session info names no impaired side ({side!r}): the exoskeleton's "
            "hip is unknown"
        )
    if spring is None:
        raise InputError(
            f"{path}: no controller configuration in the session info: the spring curve that "
            "turns the logged deflection into torque is unknown"
        )
    frame = trial_control(ticks, spring, int(log_start_ns), duration_s, margin_s=0.0)
    t = frame["time_s"].to_numpy(dtype=float)
    tau = frame["exo_torque_nm"].to_numpy(dtype=float)
    lo, hi = cover_s if cover_s is not None else (0.0, duration_s)
    keep = (t >= lo - max_gap_s) & (t <= hi + max_gap_s)
    t, tau = t[keep], tau[keep]
    if t.size < 2 or t[0] > lo + max_gap_s or t[-1] < hi - max_gap_s:
        span = f"{t[0]:.3f} to {t[-1]:.3f} s" if t.size else "none of it"
        raise InputError(
            f"{path}: the log's controller ticks cover {span} of the trial (log time "
            f"{log_start_ns} ns = its first frame) but {lo:.3f} to {hi:.3f} s is needed; "
            "check the log and its start time"
        )
    gaps = np.diff(t)
    if gaps.max() > max_gap_s:
        k = int(np.argmax(gaps))
        raise InputError(
            f"{path}: the controller ticks stop for {gaps[k]:.3f} s at {t[k]:.3f} s of the "
            "trial (a damaged or interrupted log); the exoskeleton torque there is unknown"
        )
    return ExoTorque(t, tau, side, path)


def export_opensim(
    result: TrialResult,
    folder: str | os.PathLike[str],
    *,
    trial: C3DTrial | None = None,
    model_file: str = "model.osim",
    coordinates_file: str = "ik.mot",
    foot_bodies: Mapping[str, str] = DEFAULT_FOOT_BODIES,
    time_range_s: tuple[float, float] | None = None,
    exo_log: str | os.PathLike[str] | None = None,
    exo_log_start_ns: int | None = None,
    exo_bodies: Mapping[str, str] = DEFAULT_EXO_BODIES,
) -> OpenSimExport:
    """Write markers.trc, grf.mot, external_loads.xml and id_setup.xml into ``folder``.

    ``result`` is :func:`~gaitsym.biomech.trial.analyse_trial`'s result (it supplies the
    plate-to-foot routing and the filter); ``trial`` the C3DTrial it analysed (read again
    from ``result.path`` when not given). ``folder`` is created if its parent exists. A trial
    without force plates gets markers.trc and id_setup.xml only. Every file is built before
    any is written, and each is written atomically.

    The ID setup's time range is ``time_range_s`` or else :func:`analysed_time_range`: the
    first to the last frame where gaitsym has both hip angles (markers tracked).

    With ``exo_log`` (a session log) and ``exo_log_start_ns`` (its time of the trial's first
    frame), also exo_torque.mot (the exoskeleton's hip torque, :func:`exo_torque`),
    external_loads_exo.xml (the plates plus that torque as a femur/pelvis pair) and
    id_setup_exo.xml (inverse dynamics of the human's share); the torque columns are added to
    grf.mot too, since the InverseDynamicsTool reads one loads datafile.

    ``model_file`` and ``coordinates_file`` (default ``model.osim`` and ``ik.mot``) are the
    names id_setup.xml refers to: your scaled model and its inverse-kinematics result.
    ``foot_bodies``: side -> the model body each foot's plate loads are applied to (default
    gait2392's ``calcn_l``/``calcn_r``); ``exo_bodies``: the bodies the exoskeleton torque acts
    between (``pelvis``, ``left``, ``right``; default ``pelvis``, ``femur_l``, ``femur_r``).
    """
    _check_bodies(foot_bodies)
    if trial is None:
        trial = read_c3d(result.path, cop_threshold_n=result.options.get("cop_threshold_n", 20.0))
    if trial.n_frames != result.n_frames or trial.point_rate_hz != result.point_rate_hz:
        raise InputError(
            f"{trial.path}: the trial ({trial.n_frames} frames at {trial.point_rate_hz:g} Hz) "
            f"is not the one analysed ({result.n_frames} frames at {result.point_rate_hz:g} Hz)"
        )
    out = Path(folder)
    source = os.path.basename(trial.path)
    time_range = analysed_time_range(result) if time_range_s is None else time_range_s
    t_end = (trial.n_frames - 1) / trial.point_rate_hz
    if not 0.0 <= time_range[0] < time_range[1] <= t_end + 1e-9:
        raise ConfigError(
            f"time_range_s must be inside the trial (0 to {t_end:g} s) with start < end, "
            f"found {time_range}"
        )
    exo = None
    if exo_log is not None:
        _check_bodies(exo_bodies, ("pelvis", *SIDES), "exo_bodies")
        if exo_log_start_ns is None:
            raise ConfigError(
                "exo_log_start_ns is needed with exo_log: the log time of the trial's first "
                "frame (protocol.json's trial start_ns, or the lab's trigger)"
            )
        exo = exo_torque(exo_log, exo_log_start_ns, t_end, cover_s=time_range)
    cutoff = result.options.get("cutoff_hz")
    texts = {MARKERS_FILE: trc_text(trial)}
    loads: tuple[FootLoad, ...] = ()
    exo_datafile = EXO_TORQUE_FILE
    if trial.plates:
        grf = ground_reactions(trial, result, foot_bodies=foot_bodies)
        loads = grf.loads
        notes = {
            "source": f"gaitsym {__version__} export of {source}",
            "frame": FRAME_NOTE,
            "units": "time s, force N, point m, torque N m (ground frame)",
            "filter": (
                "none"
                if cutoff is None
                else f"{cutoff:g} Hz zero-lag Butterworth order "
                f"{result.options.get('filter_order', DEFAULT_ORDER)} on force and moment"
            ),
            "cop_threshold_n": f"{trial.plates[0].cop_threshold_n:g}",
            "columns": "N_ plate N as measured (zero where unloaded, COP at its centre); "
            "N_r_ / N_l_ plate N as gaitsym applied it to the right / left foot",
        }
        columns = dict(grf.columns)
        if exo is not None:
            columns.update(exo.columns(grf.time_s))
            notes["exo"] = (
                f"exo_{_SIDE_CODE[exo.side]}_femur/pelvis_torque_* the exoskeleton's hip "
                "torque pair in the pelvis frame (see exo_torque.mot)"
            )
            exo_datafile = GRF_FILE
        texts[GRF_FILE] = mot_text(GRF_FILE, grf.time_s, columns, notes)
        texts[EXTERNAL_LOADS_FILE] = external_loads_xml(loads, GRF_FILE, source)
    setup = functools.partial(
        id_setup_xml,
        name=Path(source).stem,
        model_file=model_file,
        coordinates_file=coordinates_file,
        time_range_s=time_range,
        cutoff_hz=cutoff,
        source=source,
    )
    texts[ID_SETUP_FILE] = setup(external_loads_file=EXTERNAL_LOADS_FILE if trial.plates else None)
    if exo is not None:
        exo_notes = {
            "source": f"gaitsym {__version__}: {os.path.basename(exo.log_path)} "
            f"during {source} (log time {exo_log_start_ns} ns is the trial's first frame)",
            "torque": f"spring torque at the logged SEA deflection, {exo.side} hip, flexion "
            "positive, N m; the columns below are that torque on the femur (+) and the pelvis "
            "(-) about the pelvis z axis, in the pelvis frame",
        }
        c = _SIDE_CODE[exo.side]
        exo_cols = {f"hip_flexion_{c}_exo_nm": exo.torque_nm, **exo.columns(exo.time_s)}
        texts[EXO_TORQUE_FILE] = mot_text(EXO_TORQUE_FILE, exo.time_s, exo_cols, exo_notes)
        texts[EXTERNAL_LOADS_EXO_FILE] = external_loads_xml(
            loads, exo_datafile, source, exo=exo, exo_bodies=exo_bodies
        )
        texts[ID_SETUP_EXO_FILE] = setup(
            external_loads_file=EXTERNAL_LOADS_EXO_FILE, output_file="inverse_dynamics_human.sto"
        )
    _prepare_folder(out)
    for name, text in texts.items():
        write_text_atomic(out / name, text)
    labels, _ = marker_table(trial)
    return OpenSimExport(
        folder=str(out),
        files=tuple(str(out / name) for name in texts),
        time_range_s=time_range,
        markers=labels,
        loads=loads,
        cutoff_hz=cutoff,
        model_file=model_file,
        coordinates_file=coordinates_file,
        exo_side=None if exo is None else exo.side,
    )
