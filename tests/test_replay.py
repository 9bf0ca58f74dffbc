"""Replay: verified logs match bit for bit; changed, gapped, damaged and CSV inputs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from gaitsym.cli.main import main
from gaitsym.control.controller import ControllerConfig
from gaitsym.logs import topics
from gaitsym.logs.reader import read_log
from gaitsym.logs.recorder import Recorder
from gaitsym.replay import replay_log
from gaitsym.synthetic import (
    hip_waveform_rad,
    record_synthetic_session as record_synthetic,
    stamps_ns,
    two_legs,
)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "session.mcap"
    # NORMAL-like start in zero impedance, then the HIL schedule from tick 5000 on
    record_synthetic(path, 150.0, ControllerConfig(mode="zero-impedance"), commands={5000: "hil"})
    return path


def rewrite(src, dst, edit):
    """Copy a log message by message through ``edit(topic, columns) -> columns``."""
    log = read_log(src)
    with Recorder(
        dst, {k: v for k, v in log.session_info.items() if k != "software_version"}
    ) as rec:
        batch = {}
        for topic in (
            topics.TOPIC_HIP_ANGLES,
            topics.TOPIC_SEA_STATE,
            topics.TOPIC_CONTROLLER_TICK,
        ):
            data = log.topics[topic].data
            cols = {n: data[n].copy() for n in data.dtype.names}
            batch[topic] = edit(topic, cols)
        rec.write_batch(batch)


@pytest.mark.slow
def test_a_recorded_session_replays_bit_for_bit(session, capsys):
    assert main(["replay", str(session), "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "match" and out["first_divergence"] is None
    assert out["ticks"] == 150 * 250 and out["damaged"] is None
    assert abs(out["duration_s"] - 150.0) < 0.01
    assert len(out["episodes"]) >= 4 and {
        "index",
        "k_theta",
        "k_varphi",
        "k_phi",
        "objective",
    } <= set(out["episodes"][0])
    assert abs(out["stride_frequency_hz"]["left"] - 1 / 1.13) < 0.01
    assert out["optimization"]["converged"] is False
    # the HIL schedule started at tick 5000 (20 s): its duration excludes the zero-impedance part
    assert out["optimization"]["duration_s"] == pytest.approx(130.0, abs=0.01)


@pytest.mark.slow
def test_a_changed_logged_value_is_found_at_its_tick_and_field(session, tmp_path):
    target = tmp_path / "edited.mcap"

    def edit(topic, cols):
        if topic == topics.TOPIC_CONTROLLER_TICK:
            cols["tau_m_nm"][20000] = np.nextafter(cols["tau_m_nm"][20000], np.inf)  # one ulp
        return cols

    rewrite(session, target, edit)
    result = replay_log(target)
    assert result.verdict == "diverged"
    d = result.first_divergence
    assert (d.tick, d.field) == (20000, "tau_m_nm")
    assert d.time_s == pytest.approx(80.0)
    assert result.max_abs_diff["tau_m_nm"] > 0 and result.max_abs_diff["phi_left"] == 0


@pytest.mark.slow
def test_counterfactual_parameters_diverge_and_say_so(session, capsys):
    assert (
        main(["replay", str(session), "--set", "oscillator.robust.phase_gain=0.45", "--quiet"]) == 1
    )
    text = capsys.readouterr().out
    assert "diverged at tick" in text and "counterfactual" in text


@pytest.mark.slow
def test_an_override_the_logged_form_does_not_read_is_a_warning_and_changes_nothing(
    session, capsys
):
    # the log is of the robust form (the default); psi is the paper form's coupling gain
    assert main(["replay", str(session), "--set", "oscillator.psi=10", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] == "match"
    assert any("oscillator.psi has no effect" in n and "'robust'" in n for n in doc["notes"])


def _copy_without_ticks(src, dst, hip_channels: int) -> None:
    """Copy a log without its ControllerTick topic (so it replays open loop), publishing the
    hip angles round-robin on ``hip_channels`` channels of the same topic (as a foreign writer
    may)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        writer = Writer(f_out, chunk_size=64 * 1024)
        writer.start(profile="ros2")
        schemas, channels, n = {}, {}, 0
        for schema, channel, message in make_reader(f_in).iter_messages(log_time_order=False):
            if channel.topic == topics.TOPIC_CONTROLLER_TICK:
                continue
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in channels:
                copies = hip_channels if channel.topic == topics.TOPIC_HIP_ANGLES else 1
                channels[channel.id] = [
                    writer.register_channel(
                        channel.topic, channel.message_encoding, schemas[schema.id]
                    )
                    for _ in range(copies)
                ]
            ids = channels[channel.id]
            n += 1
            writer.add_message(
                ids[n % len(ids)], message.log_time, message.data, message.publish_time
            )
        writer.finish()


@pytest.mark.slow
def test_hip_angles_split_over_two_channels_replay_the_same(session, tmp_path):
    """One topic on two channels is merged in time order: the open-loop replay is unchanged."""
    one, two = tmp_path / "one.mcap", tmp_path / "two.mcap"
    _copy_without_ticks(session, one, 1)
    _copy_without_ticks(session, two, 2)
    a, b = (
        replay_log(one, table_path=tmp_path / "one.csv"),
        replay_log(two, table_path=tmp_path / "two.csv"),
    )
    assert a.verdict == b.verdict == "open-loop" and a.ticks == b.ticks > 140 * 250
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


def test_a_sensor_topic_with_two_definitions_is_a_one_line_error(tmp_path, capsys):
    from tests.test_logs_reader import _two_channel_file

    path = tmp_path / "mixed.mcap"
    _two_channel_file(path, "int64 stamp_ns\nfloat32 left_rad\nfloat32 right_rad\nuint8 quality\n")
    # the file says no side: without one an open-loop replay stops before reading (tested below)
    assert main(["replay", str(path), "--quiet", "--impaired-side", "left"]) == 2
    err = capsys.readouterr().err.strip()
    assert "different message definitions" in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_missing_samples_are_gaps_and_the_replay_goes_on(session, tmp_path):
    target = tmp_path / "gap.mcap"

    def edit(topic, cols):
        if topic == topics.TOPIC_HIP_ANGLES:
            keep = (cols["seq"] < 20000) | (cols["seq"] >= 20010)
            return {k: v[keep] for k, v in cols.items()}
        return cols

    rewrite(session, target, edit)
    result = replay_log(target)
    assert 5 <= result.gap_ticks <= 8  # 10 IMU samples at 400 Hz span ~6 ticks at 250 Hz
    assert result.ticks == 150 * 250 - result.gap_ticks
    assert any("gap" in n for n in result.notes)


def test_a_truncated_log_replays_its_intact_part_and_exits_3(session, tmp_path, capsys):
    data = session.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert main(["replay", str(cut), "--json", "--quiet"]) == 3
    out = json.loads(capsys.readouterr().out)
    assert out["damaged"]["file_bytes"] == len(data) // 2
    assert out["verdict"] == "match" and 0 < out["ticks"] < 150 * 250


@pytest.mark.slow
def test_outputs_are_deterministic_and_complete(session, tmp_path):
    for name in ("a", "b"):
        assert (
            main(
                [
                    "replay",
                    str(session),
                    "--quiet",
                    "--table",
                    str(tmp_path / f"{name}.csv"),
                    "--out",
                    str(tmp_path / f"{name}.mcap"),
                ]
            )
            == 0
        )
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    table = pd.read_csv(tmp_path / "a.csv")
    assert len(table) == 150 * 250 and table["matches_log"].all()
    out_log = read_log(tmp_path / "a.mcap")
    a = out_log.topics[topics.TOPIC_CONTROLLER_TICK].data
    b = out_log.topics["/gaitsym/replay/controller_tick"].data
    assert np.array_equal(a["tau_m_nm"], b["tau_m_nm"])
    assert len(out_log.topics[topics.TOPIC_HIP_ANGLES]) == len(
        read_log(session).topics[topics.TOPIC_HIP_ANGLES]
    )


def _two_leg_csv(path, duration_s: float, encoders: bool = False):
    """A 100-Hz CSV of two legs, the left 0.8 x the right's waveform (half a cycle apart);
    with ``encoders``, theta and q columns that follow the left hip."""
    t_ns = stamps_ns(100.0, duration_s)
    left, right, _ = two_legs(t_ns * 1e-9, imp_scale=0.8)
    columns = {
        "time_s": t_ns * 1e-9,
        "hip_left_deg": np.degrees(left),
        "hip_right_deg": np.degrees(right),
    }
    if encoders:
        columns |= {"theta_deg": np.degrees(left) + 0.5, "q_deg": np.degrees(left)}
    pd.DataFrame(columns).to_csv(path, index=False)
    return path


def test_csv_from_another_system_replays_open_loop(tmp_path, capsys):
    csv = _two_leg_csv(tmp_path / "other.csv", 60.0)
    assert main(["replay", str(csv), "--impaired-side", "right", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "open-loop" and out["torque_loop"] is False
    assert abs(out["stride_frequency_hz"]["right"] * 1.13 - 1) < 0.01
    assert any("tau_d is the output" in n for n in out["notes"])


@pytest.mark.parametrize(
    "content, message",
    [
        ("time_s,hip_left_deg\n0,1\n", "missing column(s) hip_right_deg"),
        ("time_s,hip_left_deg,hip_right_deg\n0,1,2\n0,1,2\n", "strictly increasing"),
        ("time_s,hip_left_deg,hip_right_deg\n0,a,2\n0.1,1,2\n", "non-numeric"),
    ],
)
def test_bad_csv_gives_one_line_and_exit_2(tmp_path, capsys, content, message):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    assert main(["replay", str(p), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_not_mcap_and_missing_file(tmp_path, capsys):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello world, not a log")
    assert main(["replay", str(p)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "none.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.fixture(scope="module")
def short_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("short") / "short.mcap"
    record_synthetic(path, 20.0, chunk_duration_ns=2_000_000_000)
    return path


def _summary_start(data: bytes) -> int:
    import struct

    return struct.unpack_from("<Q", data, len(data) - 8 - 20)[0]  # footer: summary_start


@pytest.mark.parametrize("where", ["first_chunk", "quarter", "half", "summary", "footer"])
def test_cut_anywhere_never_a_traceback_and_intact_ticks_match(
    short_session, tmp_path, capsys, where
):
    data = short_session.read_bytes()
    cuts = {
        "first_chunk": 2000,
        "quarter": len(data) // 4,
        "half": len(data) // 2,
        "summary": _summary_start(data) + 40,
        "footer": len(data) - 10,
    }
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[: cuts[where]])
    code = main(["replay", str(p), "--json", "--quiet"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if where == "first_chunk":  # inside the schema/channel records: nothing replayable is left
        assert code == 2 and "no intact message" in captured.err and "recovered" in captured.err
        return
    assert code == 3, captured.err
    out = json.loads(captured.out)
    assert out["damaged"] is not None
    # whatever was recovered replays exactly: a cut never produces a silently wrong value
    assert out["verdict"] in ("match", "diverged")
    if out["ticks"]:
        assert out["verdict"] == "match"


def test_flipped_bytes_in_a_chunk_are_skipped_and_reported(short_session, tmp_path, capsys):
    data = bytearray(short_session.read_bytes())
    i = len(data) // 3
    data[i : i + 4] = bytes(b ^ 0xFF for b in data[i : i + 4])
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(data))
    code = main(["replay", str(p), "--json", "--quiet"])
    captured = capsys.readouterr()
    assert code == 3 and "Traceback" not in captured.err
    out = json.loads(captured.out)
    assert "CRC" in out["damaged"]["reason"] or "corrupt" in out["damaged"]["reason"]
    # the ticks after the skipped chunk miss their samples (gap) or run from a state that
    # missed a chunk: either way it is reported, never silently equal
    assert out["gap_ticks"] > 0 or out["verdict"] == "diverged" or out["ticks"] < 20 * 250


@pytest.mark.parametrize(
    "name", ["truncated.mcap", "crc_corrupt.mcap", "summaryless.mcap", "incomplete.mcap"]
)
def test_shared_damaged_files_give_one_line(real_data, capsys, name):
    code = main(["replay", str(real_data / "mcap" / "damaged" / name), "--quiet"])
    err = capsys.readouterr().err
    assert code in (2, 3) and "Traceback" not in err
    if code == 2:
        assert err.count("\n") == 1 and "hip-angle" in err


def test_csv_without_a_side_is_one_line_exit_2(tmp_path, capsys):
    t = np.arange(200) / 100.0
    p = tmp_path / "hips.csv"
    pd.DataFrame({"time_s": t, "hip_left_deg": np.sin(t), "hip_right_deg": np.cos(t)}).to_csv(
        p, index=False
    )
    assert main(["replay", str(p), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "impaired" in err and "Traceback" not in err


def test_csv_out_is_a_log_that_replays_match(tmp_path, capsys):
    csv = _two_leg_csv(tmp_path / "other.csv", 40.0, encoders=True)
    out = tmp_path / "converted.mcap"
    table = tmp_path / "t.csv"
    args = ["replay", str(csv), "--impaired-side", "right", "--quiet", "--json"]
    assert main([*args, "--out", str(out), "--table", str(table)]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["source_kind"] == "csv" and first["torque_loop"] is True
    tab = pd.read_csv(table)
    assert {"hip_left_deg", "hip_right_deg", "theta_deg", "q_deg"} <= set(tab.columns)
    again = replay_log(out)
    assert again.verdict == "match" and again.ticks == first["ticks"]
    assert again.config.impaired_side == "right"


def test_an_empty_controller_tick_channel_is_open_loop_not_diverged(tmp_path, capsys):
    """gaitsym's own Recorder writes every channel; a sensors-only recording has an empty
    ControllerTick channel: open loop, exit 0, and its --out replays match."""
    from gaitsym.synthetic import SESSION_INFO, walking_streams

    s = walking_streams(30.0)
    path = tmp_path / "sensors.mcap"
    with Recorder(
        path,
        {k: v for k, v in SESSION_INFO.items() if k != "controller_config_toml"}
        | {"controller_config_toml": ""},
    ) as rec:
        rec.write_batch(
            {
                topics.TOPIC_HIP_ANGLES: {
                    "stamp_ns": s.imu_t_ns,
                    "seq": s.imu_seq,
                    "left_rad": s.hip_left_rad,
                    "right_rad": s.hip_right_rad,
                },
                topics.TOPIC_SEA_STATE: {
                    "stamp_ns": s.enc_t_ns,
                    "seq": s.enc_seq,
                    "theta_rad": s.theta_rad,
                    "q_rad": s.q_rad,
                },
            }
        )
    out = tmp_path / "replayed.mcap"
    assert main(["replay", str(path), "--json", "--quiet", "--out", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["verdict"] == "open-loop" and "empty" in result["replay_reason"]
    assert result["impaired_side"] == "left" and result["ticks"] > 29 * 250
    assert replay_log(out).verdict == "match"


def test_the_mean_symmetry_errors_are_the_closed_form_of_a_scaled_leg(tmp_path, capsys):
    """Left leg = 0.8 x the right one's waveform, half a cycle apart: per gait cycle the
    flexion error (healthy - impaired peak, eq. 17) is 0.2 x the waveform's peak flexion and
    the extension error 0.2 x its peak extension; the phase errors are 0 up to the peaks'
    quantisation (samples every 10 ms: 0.009 of a 1.13 s cycle)."""
    csv = _two_leg_csv(tmp_path / "scaled.csv", 60.0)
    assert main(["replay", str(csv), "--impaired-side", "left", "--json", "--quiet"]) == 0
    asym = json.loads(capsys.readouterr().out)["asymmetry"]
    waveform = np.degrees(hip_waveform_rad(np.linspace(0.0, 1.0, 200_001)))
    assert asym["gait_cycles"] >= 45  # 60 s of 1.13 s strides, less the first N_s
    assert asym["mean_abs_e_theta_fle_deg"] == pytest.approx(0.2 * waveform.max(), abs=0.02)
    assert asym["mean_abs_e_theta_ex_deg"] == pytest.approx(0.2 * -waveform.min(), abs=0.02)
    sample = 0.01 / 1.13
    assert asym["mean_abs_e_varphi_fle"] < 3 * sample and asym["mean_abs_e_varphi_ex"] < 3 * sample


def test_a_rosbag2_folder_of_a_session_log_replays_unless_rosbag2_compressed_it(
    short_session, tmp_path, capsys
):
    """A session log in a rosbag2 folder (metadata.yaml beside it) replays as the log does;
    when metadata.yaml says rosbag2 compressed it, the verified replay, which reads the MCAP
    as it is, says so in one line (exit 2) instead of decoding compressed payloads."""
    import shutil

    bag = tmp_path / "bag"
    bag.mkdir()
    shutil.copy(short_session, bag / "bag_0.mcap")
    meta = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
    files = "  relative_file_paths:\n  - bag_0.mcap\n"
    (bag / "metadata.yaml").write_text(meta + files)
    assert main(["replay", str(bag), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == "match"
    zstd = "  compression_format: zstd\n  compression_mode: MESSAGE\n"
    (bag / "metadata.yaml").write_text(meta + zstd + files)
    assert main(["replay", str(bag), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "compressed by rosbag2 (zstd per message)" in err, err
    assert err.endswith("(option --map)"), err
