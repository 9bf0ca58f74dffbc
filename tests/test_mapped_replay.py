"""Replay of logs gaitsym did not write, through a map file: the hip angle from orientations
against a known truth, encoders from JointState, rosbag2 folders, ROS 1 bags and MCAP, JSON
channels, --out files that replay `match`, and every bad map key as one line, exit 2."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from gaitsym.cli.main import main
from gaitsym.replay import replay_log
from tests.foreign_logs import (
    T0_NS,
    body,
    imu_streams,
    joint_msg,
    map_text,
    write_json,
    write_ros1_bag,
    write_ros1_mcap,
    write_ros2,
    write_ros2_sqlite3,
)


def _consumed_truth(table: pd.DataFrame, b: dict, side: str, t0_ns: int) -> np.ndarray:
    """The true angle (deg) of the sample each tick consumed: the newest at or before it."""
    tick_ns = t0_ns + np.round(table["time_s"].to_numpy() * 1e9).astype(np.int64)
    idx = np.searchsorted(b["t"], tick_ns, side="right") - 1
    return np.degrees(b[f"truth_{side}"][idx])


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    d = tmp_path_factory.mktemp("walk")
    b = body(30.0)
    path = d / "walk.mcap"
    write_ros2(path, imu_streams(b))
    return b, path, d


def _replay(path, map_body, tmp_path, *args):
    m = tmp_path / "map.toml"
    m.write_text(map_body)
    table = tmp_path / "t.csv"
    code = main(
        ["replay", str(path), "--map", str(m), "--table", str(table), "--json", "--quiet", *args]
    )
    return code, table


def test_mapped_angle_equals_the_known_hip_angle(walk, tmp_path, capsys):
    """Mounting rotations, heading drift, pelvis sway and abduction: the twist about the
    flexion axis is the flexion angle (the body's construction, not gaitsym's maths)."""
    b, path, _ = walk
    code, table = _replay(path, map_text(b), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["verdict"] == "open-loop" and out["source_kind"] == "mcap"
    tab = pd.read_csv(table)
    for side in ("left", "right"):
        err = tab[f"hip_{side}_deg"].to_numpy() - _consumed_truth(tab, b, side, int(b["t"][0]))
        assert np.nanmax(np.abs(err)) < 0.05, side
    assert {i["stamp"] for i in out["inputs"]} == {"header.stamp"}
    assert out["impaired_side"] == "left" and out["mode"] == "hil"  # the default mode
    assert "the defaults" in out["mode_reason"] and "map" in out["replay_reason"]
    assert any("no human responded" in n for n in out["notes"])


@pytest.mark.slow
def test_near_an_euler_singularity_the_angle_is_still_exact(tmp_path, capsys):
    """Sensor mounted so that the xyz Euler angles of R_pelvis^T R_thigh pass through their
    singularity (middle angle 90 deg): the Euler angle is useless there, the twist is not."""
    mount = Rotation.from_euler("y", 90, degrees=True)
    b = body(20.0, thigh_mount=mount, pelvis_mount=Rotation.identity())
    rel = Rotation.from_quat(b["pelvis"]).inv() * Rotation.from_quat(b["left"])
    middle = np.degrees(rel.as_euler("xyz")[:, 1])
    assert np.max(np.abs(middle)) > 89.0  # the case is real
    path = tmp_path / "sing.mcap"
    write_ros2(path, imu_streams(b))
    code, table = _replay(path, map_text(b), tmp_path)
    capsys.readouterr()
    tab = pd.read_csv(table)
    truth = _consumed_truth(tab, b, "left", int(b["t"][0]))
    assert np.nanmax(np.abs(tab["hip_left_deg"] - truth)) < 0.05
    # an Euler angle of the same rotation is off by degrees somewhere (why the twist is used)
    euler_x = np.degrees(rel.as_euler("xyz")[:, 0])
    assert np.max(np.abs(np.abs(euler_x) - np.abs(np.degrees(b["truth_left"])))) > 5.0


def test_thigh_only_in_the_world_frame_and_unnormalised_quaternions(tmp_path, capsys):
    """Without relative_to and without body rotation the thigh's own orientation gives the
    angle; quaternions scaled by 1.03 are normalised, NaN and zero ones skipped and counted."""
    b = body(20.0, heading_deg_s=0.0)
    b["left"] = b["left"] * 1.03
    b["right"][100] = np.nan
    b["right"][200] = 0.0
    path = tmp_path / "world.mcap"
    streams = imu_streams(b)
    del streams["/pelvis/imu"]
    write_ros2(path, streams)
    # the pelvis sways, so thigh-only angles differ from the truth by the sway: remove it
    b2 = body(20.0, heading_deg_s=0.0)
    assert np.allclose(b2["truth_left"], b["truth_left"])
    code, table = _replay(path, map_text(b, relative=False), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    right = next(i for i in out["inputs"] if i["section"] == "hip.right")
    assert right["skipped_samples"] == 2 and right["used_samples"] == len(b["t"]) - 2
    tab = pd.read_csv(table)
    standing = tab["time_s"] < 4.9
    assert np.nanmax(np.abs(tab.loc[standing, "hip_left_deg"])) < 1e-6  # neutral = 0
    assert any("2 samples skipped" in n for n in out["notes"])


def test_auto_axis_finds_the_flexion_axis_and_its_sign(walk, tmp_path, capsys):
    b, path, _ = walk
    code, _ = _replay(path, map_text(b, axis_left="auto", axis_right="auto"), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    for inp in out["inputs"][:2]:
        side = inp["section"].split(".")[1]
        assert inp["axis_source"] == "auto"
        # direction and sign; the 4 deg abduction and the pelvis sway tilt the principal
        # axis of the angular velocity by a few degrees off the flexion axis
        assert np.dot(inp["axis"], b[f"axis_{side}"]) > np.cos(np.radians(6.0))
        assert 0.3 < inp["flexing_fraction"] < 0.4
    assert sum('axis = "auto" found' in n for n in out["notes"]) == 2


@pytest.fixture(scope="module")
def with_encoders(tmp_path_factory):
    """Imu hips plus a JointState with the SEA motor and output angles (rad) and a second
    JointState in degrees; the SEA deflection is a known 0.02 rad sine."""
    d = tmp_path_factory.mktemp("enc")
    b = body(25.0, rate_hz=100.0)
    t = b["t"]
    s = (t - T0_NS) * 1e-9
    q = 0.3 * np.sin(2 * np.pi * s / 1.1)
    theta = q + 0.02 * np.sin(2 * np.pi * s / 0.37)
    streams = imu_streams(b)
    streams["/joint_states"] = (
        "sensor_msgs/msg/JointState",
        t + 2_000_000,
        [
            joint_msg(ti + 2_000_000, ["knee", "hip_left_motor", "hip_left_output"], [0.0, a, c])
            for ti, a, c in zip(t.tolist(), theta, q)
        ],
    )
    path = d / "enc.mcap"
    write_ros2(path, streams)
    extra = (
        '[encoder.theta]\ntopic = "/joint_states"\njoint = "hip_left_motor"\nfield = "position"\nunits = "rad"\n'
        '[encoder.q]\ntopic = "/joint_states"\njoint = "hip_left_output"\nfield = "position"\nunits = "rad"\n'
    )
    return b, path, theta, q, extra


def test_joint_state_encoders_reach_the_torque_loop_in_the_right_units(
    with_encoders, tmp_path, capsys
):
    b, path, theta, q, extra = with_encoders
    code, table = _replay(path, map_text(b, extra=extra), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["torque_loop"] is True
    tab = pd.read_csv(table)
    tick_ns = int(b["t"][0]) + np.round(tab["time_s"].to_numpy() * 1e9).astype(np.int64)
    idx = np.searchsorted(b["t"] + 2_000_000, tick_ns, side="right") - 1
    ok = idx >= 0
    assert np.allclose(tab["theta_deg"][ok], np.degrees(theta[idx[ok]]), atol=1e-9)
    assert np.allclose(tab["q_deg"][ok], np.degrees(q[idx[ok]]), atol=1e-9)
    # the SEA loop sees the deflection theta - q (in rad): alpha_rad
    assert np.allclose(tab["alpha_rad"][ok], theta[idx[ok]] - q[idx[ok]], atol=1e-12)
    # the same encoders given in degrees with a scale give the same replay
    extra_deg = extra.replace('units = "rad"', 'units = "deg"\nscale = 57.29577951308232')
    code, table2 = _replay(path, map_text(b, extra=extra_deg), tmp_path)
    capsys.readouterr()
    tab2 = pd.read_csv(table2)
    assert np.allclose(tab2["theta_deg"], tab["theta_deg"], atol=1e-9, equal_nan=True)
    assert np.allclose(tab2["alpha_rad"], tab["alpha_rad"], atol=1e-9, equal_nan=True)


def test_out_of_a_mapped_replay_replays_match_and_keeps_the_stamps(with_encoders, tmp_path, capsys):
    from gaitsym.logs import read_log

    b, path, _, _, extra = with_encoders
    out_path = tmp_path / "converted.mcap"
    code, _ = _replay(
        path,
        map_text(b, extra=extra).replace('"left"', '"right"', 1),
        tmp_path,
        "--out",
        str(out_path),
        "--set",
        "mode=hil",
    )
    first = json.loads(capsys.readouterr().out)
    assert code == 0 and any("no human responded" in n for n in first["notes"])
    assert first["mode"] == "hil" and "override" in first["mode_reason"]
    again = replay_log(out_path)
    assert again.verdict == "match" and again.ticks == first["ticks"]
    assert again.config.impaired_side == "right" and again.config.mode == "hil"
    log = read_log(out_path)
    assert log.session_info["stamp_ns"] == int(b["t"][0])  # the session's real start time
    assert int(log.topics["/gaitsym/hip_angles"].data["stamp_ns"][0]) == int(b["t"][0])


@pytest.mark.slow
def test_a_rosbag2_folder_with_two_splits_replays_as_one(walk, tmp_path, capsys):
    b, path, _ = walk
    folder = tmp_path / "bag"
    folder.mkdir()
    streams = imu_streams(b)
    half = len(b["t"]) // 2
    for i, part in enumerate((slice(0, half), slice(half, None))):
        write_ros2(
            folder / f"bag_{i}.mcap",
            {k: (ty, st[part], ms[part]) for k, (ty, st, ms) in streams.items()},
        )
    (folder / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n    - bag_0.mcap\n    - bag_1.mcap\n"
    )
    code, table_one = _replay(path, map_text(b), tmp_path)
    one = json.loads(capsys.readouterr().out)
    (tmp_path / "t.csv").rename(tmp_path / "one.csv")
    code2, table_two = _replay(folder, map_text(b), tmp_path)
    two = json.loads(capsys.readouterr().out)
    assert code == code2 == 0 and two["source_kind"] == "rosbag2"
    assert (tmp_path / "one.csv").read_bytes() == table_two.read_bytes()
    assert one["ticks"] == two["ticks"]
    assert main(["inspect", str(folder), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert sum(c["message_count"] for c in info["channels"]) == 3 * len(b["t"])


@pytest.mark.slow
def test_ros1_bag_ros1_mcap_json_and_sqlite3_replay_like_the_ros2_log(
    with_encoders, tmp_path, capsys
):
    b, path, theta, q, extra = with_encoders
    streams = imu_streams(b)
    t = b["t"] + 2_000_000
    streams["/joint_states"] = (
        "sensor_msgs/msg/JointState",
        t,
        [
            joint_msg(ti, ["knee", "hip_left_motor", "hip_left_output"], [0.0, a, c])
            for ti, a, c in zip(t.tolist(), theta, q)
        ],
    )
    bag, ros1, js = tmp_path / "walk.bag", tmp_path / "walk_ros1.mcap", tmp_path / "walk_json.mcap"
    write_ros1_bag(bag, streams)
    write_ros1_mcap(ros1, streams)
    write_json(js, streams)
    iron, humble = tmp_path / "walk_iron", tmp_path / "walk_humble"  # rosbag2, sqlite3
    write_ros2_sqlite3(iron, streams)
    write_ros2_sqlite3(humble, streams, layout="humble")
    zipped = {m: tmp_path / f"walk_zstd_{m}" for m in ("file", "message")}  # rosbag2's zstd
    for mode, folder in zipped.items():
        write_ros2_sqlite3(folder, streams, compression=mode)
    tables = {}
    inputs = (("ros2", path), ("bag", bag), ("ros1", ros1), ("json", js))
    rosbag2 = (("iron", iron), ("humble", humble), *zipped.items())
    for name, p in (*inputs, *rosbag2):
        code, table = _replay(p, map_text(b, extra=extra), tmp_path)
        out = json.loads(capsys.readouterr().out)
        assert code == 0, (name, out)
        tables[name] = table.read_bytes()
        if name == "bag":
            assert out["source_kind"] == "ros1-bag"
        if name in ("iron", "humble", *zipped):
            assert out["source_kind"] == "rosbag2-sqlite3"
            told = any("no message definitions" in n for n in out["notes"])
            assert told == (name == "humble"), out["notes"]
        unpacked = any("compressed whole (zstd)" in n for n in out.get("notes", []))
        assert unpacked == (name == "file"), out.get("notes")
    assert len(set(tables.values())) == 1, {k: len(v) for k, v in tables.items()}


def test_ros1_without_the_extra_says_how_to_install_it(
    tmp_path, monkeypatch, capsys, with_encoders
):
    import sys

    b, _, _, _, _ = with_encoders
    ros1 = tmp_path / "r1.mcap"
    short = {k: (ty, st[:50], ms[:50]) for k, (ty, st, ms) in imu_streams(b).items()}
    write_ros1_mcap(ros1, short)
    monkeypatch.setitem(sys.modules, "mcap_ros1", None)
    monkeypatch.setitem(sys.modules, "mcap_ros1.decoder", None)
    m = tmp_path / "m.toml"
    m.write_text(map_text(b))
    assert main(["replay", str(ros1), "--map", str(m), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'gaitsym[ros1]'" in err


def _bad_cases(b):
    good = map_text(b)
    return [
        (good.replace('"/left_thigh/imu"', '"/left_thigh/imuu"'), "[hip.left] topic"),
        (good.replace('field = "orientation"', 'field = "orientaton"', 1), "[hip.left] field"),
        (good.replace('field = "orientation"', 'field = "header.frame_id"', 1), "[hip.left] field"),
        (
            good.replace('field = "orientation"', 'field = "angular_velocity"', 1),
            "[hip.left] field",
        ),
        (good.replace("axis = [", "axis = [0.0, 0.0, 0.0]\n#", 1), "[hip.left] axis"),
        (
            good
            + '[encoder.theta]\ntopic = "/pelvis/imu"\nfield = "orientation_covariance"\nunits = "rad"\n',
            "[encoder.q]",
        ),
        (
            good
            + '[encoder.theta]\ntopic = "/pelvis/imu"\nfield = "orientation_covariance"\nunits = "rad"\n[encoder.q]\ntopic = "/pelvis/imu"\nfield = "orientation.x"\nunits = "rad"\n',
            "[encoder.theta] field",
        ),
        (
            good
            + '[encoder.theta]\ntopic = "/pelvis/imu"\nfield = "orientation.x"\nunits = "rad"\njoint = "a"\n[encoder.q]\ntopic = "/pelvis/imu"\nfield = "orientation.x"\nunits = "rad"\n',
            "[encoder.theta] joint",
        ),
        (
            good.replace('relative_to = "/pelvis/imu"', 'relative_to = "/nowhere"', 1),
            "[hip.left] relative_to",
        ),
        (good.replace('impaired_side = "left"\n', ""), "impaired_side"),
        (good.replace("axis", "axes", 1), "[hip.left]"),
    ]


def test_every_bad_map_key_is_one_line_exit_2_naming_it(walk, tmp_path, capsys):
    b, path, _ = walk
    for text, key in _bad_cases(b):
        m = tmp_path / "bad.toml"
        m.write_text(text)
        code = main(["replay", str(path), "--map", str(m), "--quiet"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and key in err and "Traceback" not in err, (
            key,
            err,
        )


def test_a_joint_name_not_in_the_joint_state_names_the_joint_key(with_encoders, tmp_path, capsys):
    b, path, _, _, extra = with_encoders
    code, _ = _replay(
        path, map_text(b, extra=extra.replace("hip_left_motor", "hip_motor")), tmp_path
    )
    err = capsys.readouterr().err
    assert (
        code == 2
        and "[encoder.theta] joint" in err
        and "hip_left_motor" in err
        and err.count("\n") == 1
    )


@pytest.mark.slow
def test_relative_to_on_another_clock_is_no_overlap(walk, tmp_path, capsys):
    b, _, _ = walk
    streams = imu_streams(b)
    ty, st, ms = streams["/pelvis/imu"]
    shifted = st + 3_600_000_000_000
    from tests.foreign_logs import imu_msg

    streams["/pelvis/imu"] = (
        ty,
        shifted,
        [imu_msg(t, q) for t, q in zip(shifted.tolist(), b["pelvis"])],
    )
    path = tmp_path / "clock.mcap"
    write_ros2(path, streams)
    code, _ = _replay(path, map_text(b), tmp_path)
    err = capsys.readouterr().err
    assert code == 2 and "relative_to" in err and "overlap" in err and err.count("\n") == 1


def test_a_cut_foreign_log_replays_its_intact_part_and_exits_3(walk, tmp_path, capsys):
    b, path, _ = walk
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    code, _ = _replay(cut, map_text(b), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 3 and out["damaged"] is not None and 0 < out["ticks"] < 30 * 250


def test_inspect_suggest_map_and_check_map(walk, tmp_path, capsys):
    b, path, _ = walk
    assert main(["inspect", str(path), "--suggest-map"]) == 0
    text = capsys.readouterr().out
    suggested = tomllib.loads(text)
    assert suggested["hip"]["left"]["topic"] == "/left_thigh/imu"
    assert suggested["hip"]["right"]["relative_to"] == "/pelvis/imu"
    assert "CHECK" in text
    m = tmp_path / "suggested.toml"
    m.write_text(text)
    assert main(["inspect", str(path), "--map", str(m), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["replayable"] is True and len(info["map"]) == 2
    assert main(["inspect", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["replayable"] is False


def test_the_foxglove_layout_reads_only_paths_that_exist():
    from gaitsym.logs import schema, topics
    from gaitsym.logs.foreign import parse_field_path, resolve_path
    from gaitsym.logs.foxglove import layout_path, message_paths
    from gaitsym.replay.outputs import ReplayLogWriter

    types = dict(topics.TOPICS)
    types[ReplayLogWriter.REPLAY_TICKS] = topics.TOPICS[topics.TOPIC_CONTROLLER_TICK]
    types[ReplayLogWriter.REPLAY_EPISODES] = topics.TOPICS[topics.TOPIC_BO_EPISODE]
    paths = message_paths(json.loads(layout_path().read_text()))
    assert len(paths) > 10
    for p in paths:
        topic = next(
            t for t in sorted(types, key=len, reverse=True) if p == t or p.startswith(t + ".")
        )
        if p == topic:
            continue
        field = parse_field_path(p[len(topic) + 1 :])
        res = resolve_path(schema.bundled_definitions(types[topic]), types[topic], field)
        assert res.kind == "number", p


def _tum(folder):
    """The TUM walk's quaternions and thigh gyroscopes, stamps as UNIX ns of a fixed date."""

    def read(name):
        frame = pd.read_csv(folder / name, sep="\t")
        clock = pd.to_timedelta(frame["Time"]).to_numpy().astype("timedelta64[ns]").astype(np.int64)
        return frame, T0_NS + clock - clock[0]

    quats = {side: read(f"Quaternions_{side}.txt") for side in ("left", "right")}
    gyro = {side: read(f"Gyroscopes_{side}.txt")[0] for side in ("left", "right")}
    return quats, gyro


def _stride_frequency_from_gyro(frame, t_ns) -> float:
    """Strides per second from the peaks of the thigh gyroscope's dominant component."""
    from scipy.signal import find_peaks

    g = frame[["UppLeg_x", "UppLeg_y", "UppLeg_z"]].to_numpy(dtype=float)
    g = g - g.mean(axis=0)
    _, _, vt = np.linalg.svd(g, full_matrices=False)
    signal = g @ vt[0]
    t = (t_ns - t_ns[0]) * 1e-9
    rate = 1.0 / np.median(np.diff(t))
    peaks, _ = find_peaks(signal, distance=int(0.6 * rate), prominence=0.5 * np.std(signal))
    if np.mean(signal[peaks]) < 0:
        peaks, _ = find_peaks(-signal, distance=int(0.6 * rate), prominence=0.5 * np.std(signal))
    return 1.0 / float(np.median(np.diff(t[peaks])))


@pytest.mark.slow
@pytest.mark.parametrize("walk_name", ["walk_4", "walk_5"])
def test_tum_walks_legs_in_anti_phase_and_oscillators_lock_on_the_stride(
    walk_name, tmp_path, capsys
):
    """Real thigh and pelvis IMU orientations (TUM, ../shared), written as sensor_msgs/Imu."""
    from tests.foreign_logs import imu_msg
    from tests.shared import REAL, shared_file

    folder = shared_file(REAL / "imu" / "tum-aries" / walk_name)
    quats, gyro = _tum(folder)
    streams = {}
    for side, (frame, t) in quats.items():
        for segment, topic in (("Pelvis", f"/{side}/pelvis/imu"), ("UppLeg", f"/{side}/thigh/imu")):
            q = frame[[f"{segment}_{c}" for c in "xyzw"]].to_numpy(dtype=float)
            streams[topic] = (
                "sensor_msgs/msg/Imu",
                t,
                [imu_msg(ti, qi) for ti, qi in zip(t.tolist(), q)],
            )
    path = tmp_path / f"{walk_name}.mcap"
    write_ros2(path, streams)
    m = tmp_path / "map.toml"
    m.write_text(
        'impaired_side = "left"\n'
        + "".join(
            f'[hip.{s}]\ntopic = "/{s}/thigh/imu"\nfield = "orientation"\n'
            f'relative_to = "/{s}/pelvis/imu"\naxis = "auto"\n'
            for s in ("left", "right")
        )
    )
    table = tmp_path / "t.csv"
    assert (
        main(["replay", str(path), "--map", str(m), "--table", str(table), "--json", "--quiet"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    tab = pd.read_csv(table)
    late = tab["time_s"] > tab["time_s"].iloc[-1] - 20.0
    for side in ("left", "right"):
        measured = _stride_frequency_from_gyro(gyro[side], quats[side][1])
        locked = tab.loc[late, f"omega_{side}_rad_s"].mean() / (2 * np.pi)
        assert abs(locked / measured - 1) < 0.02, (side, locked, measured)
        assert abs(out["stride_frequency_hz"][side] / measured - 1) < 0.02
    # anti-phase: the mapped angles' cross-correlation peaks at half a stride, they correlate
    # negatively, and the replay's own check of the channels agrees
    assert out["hip_correlation"] < -0.5
    a = tab.loc[late, "hip_left_deg"].to_numpy()
    b = tab.loc[late, "hip_right_deg"].to_numpy()
    a, b = a - a.mean(), b - b.mean()
    stride_ticks = int(round(250 / out["stride_frequency_hz"]["left"]))
    lags = np.arange(stride_ticks)
    xc = [np.dot(a[: len(a) - k], b[k:]) for k in lags]
    assert abs(lags[int(np.argmax(xc))] / stride_ticks - 0.5) < 0.1
    assert np.corrcoef(a, b)[0, 1] < -0.5


@pytest.mark.slow
def test_a_cut_ros1_bag_replays_its_intact_part_and_exits_3(walk, tmp_path, capsys):
    """rosbags refuses a bag without its index (cut while recording); its records are
    scanned instead and every message before the cut is replayed."""
    b, _, _ = walk
    bag = tmp_path / "walk.bag"
    write_ros1_bag(bag, imu_streams(b))
    data = bag.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.5)])
    code, table = _replay(cut, map_text(b), tmp_path)
    out = json.loads(capsys.readouterr().out)
    assert code == 3 and out["damaged"] is not None and out["source_kind"] == "ros1-bag"
    assert 5 * 250 < out["ticks"] < 30 * 250
    # the recovered part is the full bag's replay up to the cut, tick for tick
    full = tmp_path / "full"
    full.mkdir()
    code_full, table_full = _replay(bag, map_text(b), full)
    capsys.readouterr()
    a, f = pd.read_csv(table), pd.read_csv(table_full)
    n = len(a) - 2 * 250  # the last seconds may miss samples of the cut topics
    assert code_full == 0
    assert np.allclose(a["hip_left_deg"][:n], f["hip_left_deg"][:n], equal_nan=True)
    assert main(["inspect", str(cut), "--json"]) == 3
