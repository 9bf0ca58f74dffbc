"""Decoding foreign messages: the PayloadLayout fast path against mcap-ros2-support and
rosbags (little- and big-endian, strings and sequences of any length, the real rosbag2 test
files), field paths, and the per-message fallback."""

from __future__ import annotations

import numpy as np
import pytest

from gaitsym.logs import schema
from gaitsym.logs.cdr import EMPTY_MEMBER, PayloadLayout
from gaitsym.logs.foreign import (
    ChannelDecoder,
    FieldPathError,
    FieldRequest,
    RawBlock,
    SourceChannel,
    open_source,
    parse_field_path,
    resolve_path,
)
from tests.foreign_logs import imu_msg, joint_msg, ros2_def


def _channel(type_name: str, encoding: str = "cdr") -> SourceChannel:
    return SourceChannel((0, 1), "/x", type_name, "ros2msg", ros2_def(type_name).encode(), encoding)


def _encode(type_name: str, messages: list[dict]) -> list[bytes]:
    from mcap_ros2._dynamic import serialize_dynamic

    encode = serialize_dynamic(type_name, ros2_def(type_name))[type_name]
    return [encode(m) for m in messages]


def _block(channel: SourceChannel, payloads: list[bytes]) -> RawBlock:
    times = np.arange(len(payloads), dtype=np.int64)
    if len({len(p) for p in payloads}) == 1:
        matrix = np.frombuffer(b"".join(payloads), np.uint8).reshape(len(payloads), -1).copy()
        return RawBlock(channel, times, matrix, None)
    return RawBlock(channel, times, None, tuple(payloads))


def test_imu_fast_path_equals_the_values_written():
    rng = np.random.default_rng(4)
    t = 1_700_000_000_000_000_000 + np.arange(300) * 5_000_000
    q = rng.normal(size=(300, 4))
    msgs = [imu_msg(ti, qi, frame="thigh_l") for ti, qi in zip(t.tolist(), q)]
    ch = _channel("sensor_msgs/msg/Imu")
    dec = ChannelDecoder(
        ch,
        [
            FieldRequest("q", ("orientation",), "quaternion"),
            FieldRequest("az", ("linear_acceleration", "z"), "number"),
            FieldRequest("c4", ("orientation_covariance", 4), "number"),
        ],
    )
    out = dec.decode(_block(ch, _encode("sensor_msgs/msg/Imu", msgs)))
    assert dec.stats.fast == 300 and dec.stats.generic == 0 and dec.stats.stamp == "header.stamp"
    assert np.array_equal(out.values["q"], q) and np.array_equal(out.stamp_ns, t)
    assert np.all(out.values["az"] == 9.81) and np.all(out.values["c4"] == 0.0)


def test_rows_with_another_layout_go_through_mcap_ros2_support():
    """A frame_id that changes (another payload length or other structural bytes): those
    messages are decoded one by one, with the same values."""
    t = np.arange(40) * 10_000_000
    frames = ["a" if i % 3 else "bb" for i in range(40)]
    frames[7] = "c"  # same length as "a", other string: other structural bytes
    msgs = [
        imu_msg(int(ti), (0.1 * i, 0.2, 0.3, 0.9), f) for i, (ti, f) in enumerate(zip(t, frames))
    ]
    ch = _channel("sensor_msgs/msg/Imu")
    dec = ChannelDecoder(ch, [FieldRequest("q", ("orientation",), "quaternion")])
    payloads = _encode("sensor_msgs/msg/Imu", msgs)
    same_length = [p for p, f in zip(payloads, frames) if len(f) == 1]
    out = dec.decode(_block(ch, same_length))
    assert dec.stats.generic == 1 and dec.stats.fast == len(same_length) - 1
    expected = [0.1 * i for i, f in enumerate(frames) if len(f) == 1]
    assert np.allclose(out.values["q"][:, 0], expected, rtol=0, atol=0)
    out2 = dec.decode(_block(ch, payloads))  # lengths differ: no matrix, all per message
    assert np.array_equal(out2.values["q"][:, 0], [0.1 * i for i in range(40)])


@pytest.mark.parametrize("n_joints", [1, 3, 6])
def test_joint_state_by_name_equals_the_values_written(n_joints):
    rng = np.random.default_rng(n_joints)
    names = [f"joint_{k}" for k in range(n_joints)]
    pos = rng.normal(size=(50, n_joints))
    msgs = [joint_msg(i * 1000, names, p) for i, p in enumerate(pos)]
    ch = _channel("sensor_msgs/msg/JointState")
    want = names[-1]
    dec = ChannelDecoder(ch, [FieldRequest("j", ("position",), "number", want)])
    out = dec.decode(_block(ch, _encode("sensor_msgs/msg/JointState", msgs)))
    assert dec.stats.fast == 50
    assert np.array_equal(out.values["j"], pos[:, -1])
    missing = ChannelDecoder(ch, [FieldRequest("j", ("position",), "number", "nope")])
    with pytest.raises(FieldPathError, match="joint 'nope' is not in"):
        missing.decode(_block(ch, _encode("sensor_msgs/msg/JointState", msgs)))


def test_big_endian_cdr_from_rosbags_decodes():
    """mcap-ros2-support writes only little-endian CDR; rosbags writes big-endian too."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=12, nanosec=345), frame_id="base"
        ),
        name=["a", "hip"],
        position=np.array([1.5, -2.25]),
        velocity=np.array([0.5]),
        effort=np.zeros(0),
    )
    ch = _channel("sensor_msgs/msg/JointState")
    for little in (True, False):
        raw = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=little))
        dec = ChannelDecoder(ch, [FieldRequest("h", ("position",), "number", "hip")])
        out = dec.decode(_block(ch, [raw, raw]))
        assert out.values["h"].tolist() == [-2.25, -2.25]
        assert out.stamp_ns.tolist() == [12_000_000_345] * 2
        layout = PayloadLayout.walk(
            schema.parse_definition(
                "sensor_msgs/msg/JointState", ros2_def("sensor_msgs/msg/JointState")
            ),
            "sensor_msgs/msg/JointState",
            raw,
        )
        assert layout is not None and layout.little_endian == little


def test_every_leaf_of_the_rosbag2_test_files_equals_mcap_ros2_support(real_data):
    """The real rosbag2 files (../shared): for each decodable channel, every numeric leaf the
    walk finds equals mcap-ros2-support's value."""
    from mcap_ros2._dynamic import generate_dynamic

    from gaitsym.logs.foreign import _get

    checked = 0
    for path in sorted((real_data / "mcap" / "rosbag2").glob("*.mcap")):
        with open_source(path) as source:
            for group in source.iter_blocks([c.topic for c in source.channels]):
                for block in group:
                    ch = block.channel
                    if ch.message_encoding != "cdr" or ch.schema_encoding != "ros2msg":
                        continue
                    text = ch.schema_data.decode()
                    try:
                        decode = generate_dynamic(ch.schema_name, text)[ch.schema_name]
                        defs = schema.parse_definition(schema.normalize_name(ch.schema_name), text)
                    except Exception:
                        continue
                    payload = block.payload(0)
                    layout = PayloadLayout.walk(
                        defs, schema.normalize_name(ch.schema_name), payload
                    )
                    assert layout is not None, (path.name, ch.topic)
                    msg = decode(payload)
                    matrix = np.frombuffer(payload, np.uint8).reshape(1, -1).copy()
                    for leaf_path, leaf in layout.leaves.items():
                        if leaf_path[-1] == EMPTY_MEMBER:  # rosidl's filler of an empty message
                            continue
                        ref = _get(msg, leaf_path)
                        if isinstance(ref, bytes) and not leaf.is_array:  # mcap-ros2's byte
                            ref = int.from_bytes(ref or b"\0", "little")
                        if leaf.is_array:
                            ref = list(ref)
                            got = [
                                layout.column(matrix, leaf_path, i)[0] for i in range(leaf.count)
                            ]
                            assert [float(x) for x in got] == [float(x) for x in ref]
                        else:
                            assert float(layout.column(matrix, leaf_path)[0]) == float(ref)
                        checked += 1
    assert checked > 100


@pytest.mark.parametrize(
    "text, parsed",
    [
        ("orientation", ("orientation",)),
        ("position[2]", ("position", 2)),
        ("pose.pose.orientation", ("pose", "pose", "orientation")),
        ("poses[0].position.x", ("poses", 0, "position", "x")),
    ],
)
def test_field_paths_parse(text, parsed):
    assert parse_field_path(text) == parsed


@pytest.mark.parametrize("text", ["", "a..b", "[1]", "a.", "a b", "a.[1]"])
def test_malformed_field_paths_are_errors(text):
    with pytest.raises(FieldPathError):
        parse_field_path(text)


def test_resolve_says_what_a_path_points_at():
    name = "sensor_msgs/msg/Imu"
    defs = schema.parse_definition(name, ros2_def(name))
    assert resolve_path(defs, name, ("orientation",)).kind == "quaternion"
    assert resolve_path(defs, name, ("header", "stamp")).kind == "time"
    assert resolve_path(defs, name, ("orientation_covariance",)).kind == "array"
    assert resolve_path(defs, name, ("orientation_covariance", 8)).kind == "number"
    assert resolve_path(defs, name, ("header", "frame_id")).kind == "string"
    with pytest.raises(FieldPathError, match="out of range"):
        resolve_path(defs, name, ("orientation_covariance", 9))
    with pytest.raises(FieldPathError, match="no field"):
        resolve_path(defs, name, ("orientaton",))


@pytest.mark.parametrize("layout", ["iron", "humble"])
def test_a_sqlite3_bag_reads_back_as_written(tmp_path, capsys, monkeypatch, layout):
    """ROS 2 Humble records rosbag2 folders in sqlite3 storage by default: read with Python's
    sqlite3, the orientations come back exactly as rosbags wrote them, from the bag's own
    definitions (Iron layout) or, when it stores none (Humble layout), rosbags' type store
    (said in the notes). Without a map the folder is a one-line exit 2 naming the map."""
    import sys

    from gaitsym.cli.main import main
    from gaitsym.errors import InputError
    from gaitsym.logs.foreign import open_source
    from tests.foreign_logs import T0_NS, imu_msg, write_ros2_sqlite3

    t = T0_NS + 5_000_000 * np.arange(40)
    z = np.sin(0.01 * np.arange(40))
    messages = [imu_msg(ti, (0.0, 0.0, zi, 1.0)) for ti, zi in zip(t.tolist(), z)]
    bag = tmp_path / "walk"
    write_ros2_sqlite3(bag, {"/imu/thigh_left": ("sensor_msgs/msg/Imu", t, messages)}, layout)

    with open_source(bag) as source:
        (channel,) = source.channels
        assert (channel.topic, channel.type_name, channel.message_count) == (
            "/imu/thigh_left",
            "sensor_msgs/msg/Imu",
            40,
        )
        request = FieldRequest("z", ("orientation", "z"), "number")
        read = [
            ChannelDecoder(b.channel, [request]).decode(b)
            for group in source.iter_blocks(["/imu/thigh_left"])
            for b in group
        ]
        told = any("no message definitions" in n for n in source.notes)
    assert np.concatenate([r.values["z"] for r in read]).tolist() == z.tolist()
    assert np.concatenate([r.stamp_ns for r in read]).tolist() == t.tolist()
    assert told == (layout == "humble")
    if layout == "humble":  # without rosbags: one line saying what to install
        with monkeypatch.context() as m:
            m.setitem(sys.modules, "rosbags.typesys", None)
            with pytest.raises(InputError, match=r"no message definitions .*gaitsym\[ros1\]"):
                open_source(bag)

    assert main(["inspect", str(bag)]) == 0
    assert "/imu/thigh_left  sensor_msgs/msg/Imu  cdr" in capsys.readouterr().out
    assert main(["replay", str(bag)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "map file" in err and err.endswith("(option --map)"), err


@pytest.mark.parametrize(
    ("fields", "needle"),
    [
        ("storage_identifier: leveldb", "'leveldb'"),
        (
            "storage_identifier: sqlite3\n  compression_format: lz4\n  compression_mode: MESSAGE",
            "'lz4' (compression_mode MESSAGE)",
        ),
        (
            "storage_identifier: mcap\n  compression_format: bz2\n  compression_mode: file",
            "'bz2' (compression_mode FILE)",
        ),
    ],
)
def test_a_rosbag2_folder_gaitsym_cannot_read_is_one_line_naming_a_conversion(
    tmp_path, capsys, fields, needle
):
    """Another storage plugin, or a compression other than rosbag2's zstd (whose payloads
    would decode as garbage), is refused before any message is read."""
    from gaitsym.cli.main import main

    bag = tmp_path / "walk"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(f"rosbag2_bagfile_information:\n  version: 5\n  {fields}\n")
    (bag / "walk_0.db3").write_bytes(b"")
    (bag / "walk_0.mcap").write_bytes(b"")
    assert main(["inspect", str(bag)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "ros2 bag convert" in err and "\n" not in err, err


def _messages(path) -> tuple[list[tuple[str, str, int]], dict[str, list[tuple[int, bytes]]]]:
    """(topic, type, count) of every channel and, per topic, its (log time, payload) pairs."""
    from gaitsym.logs.foreign import open_source

    with open_source(path) as source:
        channels = sorted((c.topic, c.type_name, c.message_count or 0) for c in source.channels)
        data: dict[str, list[tuple[int, bytes]]] = {}
        for group in source.iter_blocks([c.topic for c in source.channels]):
            for b in group:
                pairs = data.setdefault(b.channel.topic, [])
                pairs += [(int(b.log_time_ns[i]), b.payload(i)) for i in range(len(b))]
    return channels, {topic: sorted(pairs) for topic, pairs in data.items()}


def _convert(original, folder, storage: str, compression: str | None = None) -> None:
    """``original`` converted by rosbags-convert (an independent implementation) into a
    rosbag2 folder in ``storage``, compressed with zstd per ``compression`` (file, message)."""
    import subprocess
    import sys

    subprocess.run(
        [sys.executable, "-m", "rosbags.convert", "--src", str(original), "--dst", str(folder)]
        + ["--dst-storage", storage]
        + ([] if compression is None else ["--compress", "zstd", "--compress-mode", compression]),
        check=True,
        capture_output=True,
    )


@pytest.mark.parametrize("name", ["talker", "cdr_test_0", "wbag_0"])
def test_real_rosbag2_files_read_the_same_from_sqlite3_storage(real_data, tmp_path, name):
    """The real rosbag2 files (../shared), converted to sqlite3 storage by rosbags-convert,
    read back with the same channels, counts, log times and payload bytes as the MCAP
    originals."""
    original = real_data / "mcap" / "rosbag2" / f"{name}.mcap"
    converted = tmp_path / name
    _convert(original, converted, "sqlite3")
    assert any(converted.glob("*.db3"))
    assert _messages(converted) == _messages(original)


@pytest.mark.slow  # 12 conversions by rosbags-convert
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("mode", ["file", "message"])
def test_real_rosbag2_files_compressed_by_rosbag2_read_the_same(
    real_data, tmp_path, monkeypatch, storage, mode
):
    """``ros2 bag record --compression-format zstd --compression-mode file|message``: the
    real rosbag2 files compressed so by rosbags-convert read back with the original channels,
    counts, log times and payload bytes; the decompressed copy of a file-compressed bag is
    gone once the source is closed, and inspect names the compression."""
    import tempfile

    from gaitsym.logs import inspect_log

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    for name in ("talker", "cdr_test_0", "wbag_0"):
        original = real_data / "mcap" / "rosbag2" / f"{name}.mcap"
        folder = tmp_path / f"{name}_{storage}_{mode}"
        _convert(original, folder, storage, mode)
        assert any(folder.glob("*.zstd")) == (mode == "file")
        assert _messages(folder) == _messages(original)
        assert inspect_log(folder).compression.endswith(f"; rosbag2 zstd per {mode}")
    assert not any((tmp_path / "tmp").iterdir())


def test_sqlite3_splits_read_in_order_as_one_log(tmp_path):
    """A bag split over two .db3 files (listed in metadata.yaml) reads as the one bag."""
    import yaml

    from tests.foreign_logs import T0_NS, imu_msg, write_ros2_sqlite3

    t = T0_NS + 5_000_000 * np.arange(30)
    streams = [
        {"/imu": ("sensor_msgs/msg/Imu", t[a:b], [imu_msg(ti, (0, 0, 0, 1)) for ti in t[a:b]])}
        for a, b in ((0, 30), (0, 12), (12, 30))
    ]
    whole, first, second = (tmp_path / n for n in ("whole", "first", "second"))
    for folder, s in zip((whole, first, second), streams):
        write_ros2_sqlite3(folder, s)
    (db,) = second.glob("*.db3")
    db.rename(first / "first_1.db3")
    meta = yaml.safe_load((first / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = [info["relative_file_paths"][0], "first_1.db3"]
    (first / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert _messages(first) == _messages(whole)
    (first / "first_1.db3").unlink()  # a listed split that is missing is damage
    from gaitsym.logs.foreign import open_source

    with open_source(first) as source:
        assert source.damage is not None and "first_1.db3" in source.damage.reason
        assert source.damage.recovered_messages == 12


def test_damaged_zstd_compression_is_one_line_and_leaves_no_copy(tmp_path, monkeypatch, capsys):
    """A file-compressed split that ends inside its zstd frame, or a per-message payload that
    is not a whole zstd frame, is a one-line exit 2 naming the file (and the message), never a
    shorter log; no decompressed copy is left behind."""
    import sqlite3
    import tempfile

    from gaitsym.cli.main import main
    from tests.foreign_logs import T0_NS, imu_msg, write_ros2_sqlite3

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    t = T0_NS + 5_000_000 * np.arange(30)
    streams = {"/imu": ("sensor_msgs/msg/Imu", t, [imu_msg(ti, (0, 0, 0, 1)) for ti in t])}
    whole, each = tmp_path / "whole", tmp_path / "each"
    write_ros2_sqlite3(whole, streams, compression="file")
    write_ros2_sqlite3(each, streams, compression="message")
    assert main(["inspect", str(whole)]) == main(["inspect", str(each)]) == 0
    capsys.readouterr()

    (split,) = whole.glob("*.db3.zstd")
    meta = whole / "metadata.yaml"  # as ROS 2 Foxy wrote it (ros2/rosbag2#794): still found
    meta.write_text(meta.read_text().replace(f"- {split.name}", f"- whole/{split.name}"))
    assert "- whole/" in meta.read_text() and _messages(whole) == _messages(each)
    split.write_bytes(split.read_bytes()[: split.stat().st_size // 2])
    assert main(["inspect", str(whole)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and split.name in err and "ends inside a frame" in err, err

    (db_file,) = each.glob("*.db3")
    with sqlite3.connect(db_file) as db:  # the 8th message's frame loses its last bytes
        (data,) = db.execute("SELECT data FROM messages WHERE id = 8").fetchone()
        db.execute("UPDATE messages SET data = ? WHERE id = 8", (data[:-3],))
    db.close()
    bad = sorted(t.tolist())[7] + 1_000  # log time = stamp + 1 us
    from gaitsym.errors import InputError
    from gaitsym.logs.foreign import open_source

    with open_source(each) as source, pytest.raises(InputError) as caught:
        for _ in source.iter_blocks(["/imu"]):
            pass
    assert f"/imu at log time {bad} ns is not a whole zstd frame" in str(caught.value)
    assert not any((tmp_path / "tmp").iterdir())


def test_a_file_compressed_recording_that_did_not_close_reads_every_split(tmp_path):
    """Killed while recording with file compression: no metadata.yaml, the closed splits are
    .zstd, the last one is not, and a split whose compression was cut short lies beside its
    uncompressed original. Every split is read once, in split order."""
    import zstandard

    from tests.foreign_logs import T0_NS, imu_msg, write_ros2_sqlite3

    t = T0_NS + 5_000_000 * np.arange(36)
    parts = ((0, 36), (0, 12), (12, 24), (24, 36))
    folders = [tmp_path / n for n in ("whole", "a", "b", "c")]
    for folder, (lo, hi) in zip(folders, parts):
        msgs = [imu_msg(ti, (0, 0, 0, 1)) for ti in t[lo:hi]]
        write_ros2_sqlite3(folder, {"/imu": ("sensor_msgs/msg/Imu", t[lo:hi], msgs)})
    cut = tmp_path / "cut"
    cut.mkdir()
    for i, folder in enumerate(folders[1:]):
        (db,) = folder.glob("*.db3")
        db.rename(cut / f"cut_{i}.db3")
    for i in (0, 1):  # closed splits, compressed as rosbag2 does; the last stays as it is
        split = cut / f"cut_{i}.db3"
        packed = zstandard.ZstdCompressor().compress(split.read_bytes())
        split.with_name(split.name + ".zstd").write_bytes(packed)
        if i == 0:
            split.unlink()
        else:  # compression cut short: the original is still there
            split.with_name(split.name + ".zstd").write_bytes(packed[: len(packed) // 3])
    assert sorted(p.name for p in cut.iterdir()) == [
        "cut_0.db3.zstd",
        "cut_1.db3",
        "cut_1.db3.zstd",
        "cut_2.db3",
    ]
    assert _messages(cut) == _messages(folders[0])
