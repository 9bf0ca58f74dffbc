"""The OpenSim export against OpenSim itself.

* OpenSim's own C3D adapter output for walking2.c3d (``std_walking2_markers.trc``,
  ``std_walking2_grfs.sto``, ``std_cop_walking2_grfs.sto`` in ../shared, lab frame, mm):
  the export, rotated back to the lab, reproduces them within their printed precision.
* OpenSim's readers (``TimeSeriesTable``, ``TimeSeriesTableVec3``, ``Storage``) parse the
  files back to gaitsym's values; ``ExternalLoads`` and ``InverseDynamicsTool`` load the XML
  and the tool runs with the shared subject01 model and IK coordinates; the pelvis residual
  forces it computes change by exactly the exported loads (a closed-form superposition).

The rotation lab -> OpenSim is the documented convention (X, Y, Z) = (x, z, -y).
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest

from gaitsym.biomech.c3d import read_c3d
from gaitsym.biomech.markersets import load_marker_set
from gaitsym.biomech.processing import analog_to_frames
from gaitsym.biomech.trial import analyse_trial
from gaitsym.cli.main import main
from gaitsym.errors import ConfigError, InputError
from gaitsym.export.opensim import export_opensim
from tests.shared import need

REPO = Path(__file__).resolve().parents[1]
SIM_TRIAL = REPO / "data" / "cohort" / "SIM01" / "trials" / "IMPAIRED" / "SIM01_IMPAIRED_01.c3d"
SIM_SUBJECT = REPO / "data" / "cohort" / "SIM01" / "subject.toml"
# lab (x, y, z) -> OpenSim (X, Y, Z) = (x, z, -y); rows are OpenSim axes in lab coordinates
LAB_TO_OSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _to_lab(v: np.ndarray) -> np.ndarray:
    return v @ LAB_TO_OSIM  # inverse of v_osim = R v_lab for row vectors


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    """A .mot/.sto parsed with numpy (header up to ``endheader``, then labels, then rows)."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    names = lines[start].split()
    data = np.array([[float(v) for v in line.split()] for line in lines[start + 1 :] if line])
    return names, data


def _group(names: list[str], data: np.ndarray, prefix: str, what: str) -> np.ndarray:
    col = {c: i for i, c in enumerate(names)}
    keys = [f"{prefix}{what}{a}" for a in "xyz"]
    return data[:, [col[k] for k in keys]]


def _walking2(cutoff_hz: float | None):
    trial = read_c3d(need("opensim-core/walking2.c3d"))
    result = analyse_trial(
        trial,
        marker_set=load_marker_set("cast_clusters"),
        joint_centres="file",
        body_mass_kg=72.0,
        cutoff_hz=cutoff_hz,
    )
    return trial, result


@pytest.fixture(scope="module")
def raw_export(tmp_path_factory):
    """walking2 exported without filtering (as OpenSim's C3D adapter reads it)."""
    trial, result = _walking2(None)
    out = tmp_path_factory.mktemp("raw")
    return trial, result, export_opensim(result, out, trial=trial), out


@pytest.fixture(scope="module")
def filtered_export(tmp_path_factory):
    """walking2 exported with gaitsym's default 6 Hz filter."""
    trial, result = _walking2(6.0)
    out = tmp_path_factory.mktemp("filtered")
    return trial, result, export_opensim(result, out, trial=trial), out


# ------------------------------------------------------------------ OpenSim's C3D adapter
def _half_unit(text: str) -> float:
    """Half a unit of the last printed digit of a number as written (``1685.9`` -> 0.05)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0**-decimals


@pytest.mark.needs_shared
def test_markers_reproduce_opensim_c3d_adapter(raw_export):
    """std_walking2_markers.trc (Mokka's export that OpenSim's C3DFileAdapter test uses,
    every 10th frame, lab frame, mm) within its printed precision, NaN gaps identical."""
    _, _, _, out = raw_export
    std_lines = need("opensim-core/std_walking2_markers.trc").read_text().splitlines()
    std_labels = [c for c in std_lines[3].split("\t")[2:] if c]
    rows = [line.split("\t") for line in std_lines[6:] if line.strip()]
    ours_lines = (out / "markers.trc").read_text().splitlines()
    labels = [c for c in ours_lines[3].split("\t")[2:] if c]
    assert labels == std_labels
    ours = np.array([[float(v) for v in line.split("\t")] for line in ours_lines[6:]])
    worst = 0.0
    for row in rows:
        values = [v for v in row if v != ""]
        frame = int(round(float(values[1]) * 250.0))
        lab = _to_lab(ours[frame, 2:].reshape(-1, 3)).ravel()
        for ours_v, text in zip(lab, values[2:]):
            if text == "NaN":
                assert np.isnan(ours_v)
                continue
            # the file stores float32: allow one float32 step on top of the rounding
            tol = _half_unit(text) + abs(float(text)) * 2.0**-23
            worst = max(worst, abs(ours_v - float(text)) / tol)
    print(f"markers: worst error {worst:.3f} of the printed precision (<= 0.05 mm)")
    assert worst <= 1.0


@pytest.mark.needs_shared
@pytest.mark.parametrize("plate", [1, 2])
def test_forces_reproduce_opensim_c3d_adapter(raw_export, plate):
    """std_walking2_grfs.sto (force at the plate centre + moment there) and
    std_cop_walking2_grfs.sto (force at the COP + free moment), N and mm, every 100th
    sample. gaitsym deliberately differs where the plate is unloaded (|Fz| < 20 N): it writes
    zero force and torque there (OpenSim's adapter keeps the noise and a COP far off the
    plate); there the test checks that OpenSim's |Fz| is below the threshold too."""
    trial, _, _, out = raw_export
    names, ours = _table(out / "grf.mot")
    pre = f"{plate}_"
    force = _to_lab(_group(names, ours, pre, "ground_force_v"))
    cop_mm = _to_lab(_group(names, ours, pre, "ground_force_p")) * 1e3
    free_nmm = _to_lab(_group(names, ours, pre, "ground_torque_")) * 1e3
    for std_name in ("std_walking2_grfs.sto", "std_cop_walking2_grfs.sto"):
        snames, std = _table(need(f"opensim-core/{std_name}"))
        j = np.round(std[:, 0] * trial.analog_rate_hz).astype(int)
        np.testing.assert_allclose(ours[j, 0], std[:, 0], atol=1e-9)
        col = {c: i for i, c in enumerate(snames)}
        sf, sp, sm = (std[:, [col[f"{q}{plate}_{a}"] for a in (1, 2, 3)]] for q in ("f", "p", "m"))
        loaded = np.abs(force[j, 2]) > 0
        assert loaded.sum() >= 10
        assert np.abs(force[j][loaded] - sf[loaded]).max() <= 0.5
        assert np.all(force[j][~loaded] == 0) and np.all(np.abs(sf[~loaded, 2]) < 20.0)
        if std_name.startswith("std_cop"):
            assert np.abs(cop_mm[j][loaded] - sp[loaded]).max() <= 1.0
            assert np.abs(free_nmm[j][loaded] - sm[loaded]).max() <= 1.0  # N mm
        else:
            # p is the plate centre; the moment there = free moment + (COP - centre) x F
            centre = trial.plates[plate - 1].centre_m * 1e3
            np.testing.assert_allclose(sp, np.broadcast_to(centre, sp.shape), atol=1e-3)
            m_centre = free_nmm[j] + np.cross(cop_mm[j] - centre, force[j])
            assert np.abs(m_centre[loaded] - sm[loaded]).max() <= 1.0  # N mm


# ------------------------------------------------------------------ gaitsym's own values
@pytest.mark.needs_shared
def test_routed_columns_carry_the_loads_gaitsym_applied(filtered_export):
    """At every frame, each N_r_/N_l_ group holds the (filtered) force and moment about the
    origin that gaitsym's inverse dynamics applied to that foot, and zero where gaitsym
    routed the plate elsewhere or nowhere."""
    trial, result, exported, out = filtered_export
    names, data = _table(out / "grf.mot")
    ratio = int(round(trial.analog_rate_hz / trial.point_rate_hz))
    # what analyse_trial (model "filtered": 6 Hz, one sample per frame) feeds the inverse dynamics
    signals = {}
    for plate in trial.plates:
        both = analog_to_frames(
            np.hstack([plate.force_n, plate.wrench_origin_nm]),
            ratio,
            trial.n_frames,
            "sample",
            rate_hz=trial.analog_rate_hz,
            cutoff_hz=6.0,
            order=4,
        )
        signals[plate.index] = (both[:, :3], both[:, 3:])
    assert {(ld.plate, ld.side, ld.body) for ld in exported.loads} == {
        (0, "right", "calcn_r"),
        (1, "left", "calcn_l"),
    }
    for ld in exported.loads:
        rows = result.curves[result.curves.side == ld.side].sort_values("frame")
        routed = rows.plate.to_numpy() == ld.plate
        at = data[rows.frame.to_numpy() * ratio]
        f = _to_lab(_group(names, at, ld.prefix, "ground_force_v"))
        p = _to_lab(_group(names, at, ld.prefix, "ground_force_p"))
        t = _to_lab(_group(names, at, ld.prefix, "ground_torque_"))
        force, wrench = signals[ld.plate]
        np.testing.assert_allclose(f[routed], force[routed], atol=1e-6)
        np.testing.assert_allclose(np.cross(p, f)[routed] + t[routed], wrench[routed], atol=1e-5)
        assert np.all(f[~routed] == 0) and np.all(t[~routed] == 0)


def test_export_without_plates_writes_markers_and_setup_only(tmp_path):
    trial = read_c3d(SIM_TRIAL)
    bare = dataclasses.replace(trial, plates=())
    from gaitsym.biomech.subject import load_subject

    result = analyse_trial(bare, subject=load_subject(SIM_SUBJECT))
    exported = export_opensim(result, tmp_path / "out", trial=bare)
    assert sorted(os.listdir(tmp_path / "out")) == ["id_setup.xml", "markers.trc"]
    assert exported.loads == ()
    assert "<external_loads_file>Unassigned" in (tmp_path / "out" / "id_setup.xml").read_text()


def test_foot_bodies_are_named_in_external_loads(tmp_path):
    from gaitsym.biomech.subject import load_subject

    trial = read_c3d(SIM_TRIAL)
    result = analyse_trial(trial, subject=load_subject(SIM_SUBJECT))
    bodies = {"left": "foot_l", "right": "foot_r"}
    exported = export_opensim(result, tmp_path, trial=trial, foot_bodies=bodies)
    xml = (tmp_path / "external_loads.xml").read_text()
    assert {ld.body for ld in exported.loads} == {"foot_l", "foot_r"}
    assert (
        "<applied_to_body>foot_l</applied_to_body>" in xml
        and "calcn" not in xml.split("<OpenSimDocument")[1]
    )
    with pytest.raises(ConfigError, match="foot_bodies"):
        export_opensim(result, tmp_path, trial=trial, foot_bodies={"left": "a b", "right": "r"})
    other = dataclasses.replace(trial, points=trial.points[:-5])
    with pytest.raises(InputError, match="not the one analysed"):
        export_opensim(result, tmp_path, trial=other)


# ------------------------------------------------------------------ the CLI
def test_cli_export_is_complete_and_deterministic(tmp_path, capsys):
    args = ["trial", str(SIM_TRIAL), "--subject", str(SIM_SUBJECT), "--export-opensim"]
    assert main([*args, str(tmp_path / "a")]) == 0
    assert "OpenSim export: 4 files" in capsys.readouterr().out
    assert main([*args, str(tmp_path / "b"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    names = ["external_loads.xml", "grf.mot", "id_setup.xml", "markers.trc"]
    assert sorted(Path(f).name for f in doc["opensim_export"]["files"]) == names
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert sorted(os.listdir(tmp_path / "a")) == names  # no temporary file left behind
    # the simulator's belts: plate 1 left, plate 2 right (docs/study-layout.md)
    loads = {(ld["plate"], ld["body"]) for ld in doc["opensim_export"]["loads"]}
    assert loads == {(0, "calcn_l"), (1, "calcn_r")}


@pytest.mark.parametrize(
    ("target", "needle"),
    [("missing/parent/out", "parent folder does not exist"), ("file.txt", "is a file")],
)
def test_cli_export_bad_folder_is_one_line_exit_2(tmp_path, capsys, target, needle):
    (tmp_path / "file.txt").write_text("x")
    code = main(["trial", str(SIM_TRIAL), "--export-opensim", str(tmp_path / target)])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------ OpenSim itself
def _opensim():
    osim = pytest.importorskip("opensim", reason="the opensim extra is not installed")
    osim.Logger.removeFileSink()  # else OpenSim writes opensim.log into the working directory
    return osim


def _export_for_subject01(result, trial, out: Path, **options) -> None:
    """Export with the shared gait2392 subject01 model and its IK as model and coordinates."""
    id_dir = need("opensim-core/ID_subject01")
    export_opensim(
        result,
        out,
        trial=trial,
        model_file=str(id_dir / "subject01.osim"),
        coordinates_file=str(id_dir / "subject01_walk1_ik.mot"),
        **options,
    )


@pytest.mark.needs_shared
def test_opensim_readers_parse_the_files_back(raw_export):
    """TimeSeriesTableVec3 (TRC), TimeSeriesTable and Storage (.mot) give gaitsym's values
    (markers in m, plate force, COP where loaded, free moment) to 1e-6."""
    osim = _opensim()
    trial, _, _, out = raw_export
    table = osim.TimeSeriesTableVec3(str(out / "markers.trc"))
    assert table.getTableMetaDataAsString("Units") == "mm"
    labels = list(table.getColumnLabels())
    assert labels == list(trial.point_labels)
    times = np.array(table.getIndependentColumn())
    np.testing.assert_allclose(times, trial.time_s, atol=1e-9)
    for label in labels[::5]:
        col = table.getDependentColumn(label)
        got = np.array([[col[i][k] for k in range(3)] for i in range(col.size())]) * 1e-3
        want = trial.marker_m(label) @ LAB_TO_OSIM.T
        assert np.array_equal(np.isnan(got), np.isnan(want))
        np.testing.assert_allclose(got, want, atol=1e-6)
    grf = osim.TimeSeriesTable(str(out / "grf.mot"))
    storage = osim.Storage(str(out / "grf.mot"))
    assert storage.getSize() == grf.getNumRows() == trial.plates[0].force_n.shape[0]
    for plate in trial.plates:
        pre = f"{plate.index + 1}_"
        loaded = ~np.isnan(plate.cop_m[:, 0])

        def column(name: str) -> np.ndarray:
            return np.array(grf.getDependentColumn(name).to_numpy())

        def stored(name: str) -> np.ndarray:
            arr = osim.ArrayDouble()
            storage.getDataColumn(name, arr)
            return np.array([arr.get(i) for i in range(arr.getSize())])

        for what, ref in (
            ("ground_force_v", plate.force_n),
            ("ground_force_p", plate.cop_m),
            ("ground_torque_", plate.free_moment_nm),
        ):
            want = (ref @ LAB_TO_OSIM.T)[loaded]
            for k, axis in enumerate("xyz"):
                np.testing.assert_allclose(
                    column(f"{pre}{what}{axis}")[loaded], want[:, k], atol=1e-6
                )
                np.testing.assert_allclose(
                    stored(f"{pre}{what}{axis}")[loaded], want[:, k], atol=1e-6
                )
        assert np.all(column(f"{pre}ground_force_vy")[~loaded] == 0)


@pytest.mark.slow
@pytest.mark.needs_shared
def test_inverse_dynamics_tool_runs_on_the_export(tmp_path, monkeypatch):
    """ExternalLoads and InverseDynamicsTool load the files; the tool runs (from another
    working directory: paths are relative to the setup) on the subject01 model and its IK
    coordinates (0.5-4.0 s, around walking2's tracked 1.692-3.344 s); with the loads, the pelvis residual
    forces (translations along ground X, Y, Z) differ from a run without them by minus the
    exported loads' sum, and the loads written about the COP act as the same wrench written
    about the origin (point 0, torque = P x F + T)."""
    osim = _opensim()
    trial, result = _walking2(6.0)
    out = tmp_path / "export"
    _export_for_subject01(result, trial, out)
    loads = osim.ExternalLoads(str(out / "external_loads.xml"), True)
    assert sorted(loads.get(i).getName() for i in range(loads.getSize())) == [
        "plate1_right",
        "plate2_left",
    ]
    monkeypatch.chdir(tmp_path)

    def run(setup: Path, external: str | None, output: str) -> tuple[list[str], np.ndarray]:
        tool = osim.InverseDynamicsTool(str(setup))
        if external is not None:
            tool.setExternalLoadsFileName(external)
        tool.setOutputGenForceFileName(output)
        assert tool.run()
        return _table(out / output)

    names, with_loads = run(out / "id_setup.xml", None, "with.sto")
    # the tool reports the coordinate frames (60 Hz) that span the setup's time range
    assert with_loads[0, 0] == pytest.approx(1.692, abs=1 / 60)
    assert with_loads[-1, 0] == pytest.approx(3.344, abs=1 / 60)
    names0, without = run(out / "id_setup.xml", "Unassigned", "without.sto")
    assert names0 == names
    gnames, grf = _table(out / "grf.mot")
    total = sum(_group(gnames, grf, pre, "ground_force_v") for pre in ("1_r_", "2_l_"))
    t = with_loads[:, 0]
    applied = np.column_stack([np.interp(t, grf[:, 0], total[:, k]) for k in range(3)])
    diff = np.column_stack(
        [
            with_loads[:, names.index(f"pelvis_t{a}_force")]
            - without[:, names.index(f"pelvis_t{a}_force")]
            for a in "xyz"
        ]
    )
    err = np.abs(diff + applied).max(axis=0)
    print(f"pelvis residual change + applied load: max {err} N (peak {np.abs(applied).max():.0f})")
    assert np.abs(applied[:, 1]).max() > 500  # the loads are there
    assert np.all(err < 0.5)
    # the same wrench about the origin: a second grf file and loads file the test writes
    lines = (out / "grf.mot").read_text().splitlines()
    head = lines[: lines.index("endheader") + 1]
    cols = {c: i for i, c in enumerate(gnames)}
    origin = grf.copy()
    for pre in ("1_r_", "2_l_"):
        f = _group(gnames, grf, pre, "ground_force_v")
        p = _group(gnames, grf, pre, "ground_force_p")
        tq = _group(gnames, grf, pre, "ground_torque_")
        for k, a in enumerate("xyz"):
            origin[:, cols[f"{pre}ground_force_p{a}"]] = 0.0
            origin[:, cols[f"{pre}ground_torque_{a}"]] = (np.cross(p, f) + tq)[:, k]
    body = "\n".join("\t".join(f"{v:.12g}" for v in row) for row in origin)
    (out / "origin.mot").write_text("\n".join(head) + "\n" + "\t".join(gnames) + "\n" + body)
    xml = (out / "external_loads.xml").read_text().replace(">grf.mot<", ">origin.mot<")
    (out / "origin.xml").write_text(xml)
    _, about_origin = run(out / "id_setup.xml", "origin.xml", "origin.sto")
    moments = [i for i, n in enumerate(names) if n.endswith("_moment")]
    gap = np.abs(about_origin[:, moments] - with_loads[:, moments]).max()
    print(f"COP + free moment vs the wrench about the origin: max difference {gap:.4f} N m")
    assert gap < 0.5


# ------------------------------------------------------------------ the exoskeleton's torque
COHORT = REPO / "data" / "cohort" / "SIM03"
"""The subject whose session-2 log data/cohort ships (data/README.md)."""


S2_LOG = COHORT / "sessions" / "S2.mcap"


def _s2_trial():
    """The first ASSISTED_OPTIMAL trial of the shipped S2 log, with the log time of frame 0."""
    from gaitsym.biomech.subject import load_subject

    entry = next(
        t
        for t in json.loads((COHORT / "protocol.json").read_text())["trials"]
        if t["condition"] == "ASSISTED_OPTIMAL"
    )
    trial = read_c3d(COHORT / entry["file"])
    subject = load_subject(COHORT / "subject.toml")
    return trial, analyse_trial(trial, subject=subject), int(entry["start_ns"])


def test_exo_torque_is_the_spring_torque_of_the_logged_deflection(tmp_path):
    """exo_torque.mot: per controller tick inside the trial, the spring curve of the logged
    configuration (SpringCurve.torque_nm, the controller's own scalar map) at the tick's
    deflection alpha_rad, at (stamp - start) / 1e9 s, on the session's impaired side; the
    femur/pelvis pair is +-tau about z; grf.mot carries it on the analog clock."""
    from gaitsym.control.config import from_toml
    from gaitsym.control.sea import SpringCurve
    from gaitsym.logs import TOPIC_CONTROLLER_TICK, TOPIC_SESSION_INFO, read_log

    trial, result, start_ns = _s2_trial()
    log = S2_LOG
    exported = export_opensim(result, tmp_path, trial=trial, exo_log=log, exo_log_start_ns=start_ns)
    assert exported.exo_side == "left"
    data = read_log(log, topics=[TOPIC_CONTROLLER_TICK, TOPIC_SESSION_INFO])
    ticks = data.topics[TOPIC_CONTROLLER_TICK].to_pandas()
    cfg = from_toml(data.session_info["controller_config_toml"], "S2")
    assert data.session_info["impaired_side"] == "left"
    spring = SpringCurve(cfg.sea.spring_alpha_rad, cfg.sea.spring_torque_nm)
    t = (ticks.stamp_ns.to_numpy() - start_ns) / 1e9
    inside = (t >= 0) & (t <= (trial.n_frames - 1) / trial.point_rate_hz)
    want = [spring.torque_nm(a) for a in ticks.alpha_rad.to_numpy()[inside]]
    names, exo = _table(tmp_path / "exo_torque.mot")
    np.testing.assert_allclose(exo[:, 0], t[inside], atol=1e-9)
    np.testing.assert_allclose(exo[:, names.index("hip_flexion_l_exo_nm")], want, atol=1e-9)
    assert np.abs(want).max() > 5.0  # ASSISTED_OPTIMAL: the assistance at the optimum (12 N m)
    np.testing.assert_allclose(_group(names, exo, "exo_l_femur_torque_", "")[:, 2], want, atol=1e-9)
    np.testing.assert_allclose(
        _group(names, exo, "exo_l_pelvis_torque_", "")[:, 2], -np.array(want), atol=1e-9
    )
    assert not np.any(_group(names, exo, "exo_l_femur_torque_", "")[:, :2])
    gnames, grf = _table(tmp_path / "grf.mot")
    np.testing.assert_allclose(
        grf[:, gnames.index("exo_l_femur_torque_z")],
        np.interp(grf[:, 0], t[inside], want, left=0.0, right=0.0),
        atol=1e-7,  # the time column is printed to 10 digits
    )
    assert "exo_hip" not in (tmp_path / "external_loads.xml").read_text()
    assert "exo_hip_l_femur" in (tmp_path / "external_loads_exo.xml").read_text()


def test_exo_export_refuses_a_log_that_misses_the_trial(tmp_path, capsys):
    trial, result, start_ns = _s2_trial()
    log = S2_LOG
    with pytest.raises(InputError, match="cover"):
        export_opensim(result, tmp_path, trial=trial, exo_log=log, exo_log_start_ns=0)
    assert not list(tmp_path.iterdir())  # nothing written
    with pytest.raises(ConfigError, match="exo_log_start_ns"):
        export_opensim(result, tmp_path, trial=trial, exo_log=log)
    base = [
        "trial",
        str(COHORT / "trials/ASSISTED_OPTIMAL/SIM03_ASSISTED_OPTIMAL_01.c3d"),
        "--exo-log",
        str(log),
    ]
    assert main(base) == 2
    assert "--exo-log needs" in capsys.readouterr().err
    out = str(tmp_path / "x")
    assert main([*base, "--export-opensim", out, "--exo-log-start-ns", str(start_ns)]) == 0
    assert "exoskeleton torque at the left hip" in capsys.readouterr().out
    assert len(os.listdir(out)) == 7


@pytest.mark.slow
@pytest.mark.needs_shared
def test_inverse_dynamics_human_share_subtracts_the_exo_torque(tmp_path, monkeypatch):
    """id_setup_exo.xml vs id_setup.xml on the subject01 model and IK (0.6-2.6 s inside
    the ASSISTED_OPTIMAL trial): the left hip flexion moment drops by exactly the exo torque (the pair acts
    about the hip flexion axis), the right side, the knees and the pelvis residuals do not
    change (the pair is internal)."""
    osim = _opensim()
    trial, result, start_ns = _s2_trial()
    out = tmp_path / "export"
    _export_for_subject01(
        result,
        trial,
        out,
        time_range_s=(0.6, 2.6),
        exo_log=S2_LOG,
        exo_log_start_ns=start_ns,
    )
    monkeypatch.chdir(tmp_path)
    assert osim.InverseDynamicsTool(str(out / "id_setup.xml")).run()
    assert osim.InverseDynamicsTool(str(out / "id_setup_exo.xml")).run()
    names, total = _table(out / "inverse_dynamics.sto")
    names2, human = _table(out / "inverse_dynamics_human.sto")
    assert names2 == names and human.shape == total.shape
    enames, exo = _table(out / "exo_torque.mot")
    tau = np.interp(total[:, 0], exo[:, 0], exo[:, enames.index("hip_flexion_l_exo_nm")])
    change = human - total
    err = np.abs(change[:, names.index("hip_flexion_l_moment")] + tau).max()
    print(
        f"human - total hip_flexion_l + exo torque: max {err:.2e} N m (|tau| <= {np.abs(tau).max():.2f})"
    )
    assert err < 1e-3 and np.abs(tau).max() > 5.0
    for name in names[1:]:
        if name in ("hip_flexion_l_moment", "hip_adduction_l_moment", "hip_rotation_l_moment"):
            continue  # the torque projects on the left hip's other axes after flexion
        assert np.abs(change[:, names.index(name)]).max() < 1e-6, name
