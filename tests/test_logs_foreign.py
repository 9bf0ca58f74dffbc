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


@pytest.mark.parametrize("distro", ["iron", "humble"])
def test_a_sqlite3_bag_is_refused_with_a_conversion_that_works(tmp_path, capsys, distro):
    """ROS 2 Humble records rosbag2 folders in sqlite3 storage by default. gaitsym reads MCAP
    storage; its one-line error names a conversion without ROS, and that very command (run
    here as the user would) gives a bag whose orientations read back as written. rosbags
    writes the Iron layout (schema 4: the message definitions stored); the Humble layout
    (schema 3: no definitions, which the conversion takes from rosbags' type store) is made
    from it by dropping what Iron added."""
    import shlex
    import sqlite3
    import subprocess
    import sys

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from gaitsym.cli.main import main
    from gaitsym.logs.foreign import open_source

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    cov = np.zeros(9)
    bag = tmp_path / "walk_sqlite"
    z = [np.sin(0.01 * i) for i in range(40)]
    with Writer(bag, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/imu/thigh_left", "sensor_msgs/msg/Imu", typestore=store)
        for i, zi in enumerate(z):
            t = 1_700_000_000_000_000_000 + 5_000_000 * i
            stamp = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
            msg = T["sensor_msgs/msg/Imu"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="thigh"),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=zi, w=1.0),
                orientation_covariance=cov,
                angular_velocity=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=cov,
                linear_acceleration=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.8),
                linear_acceleration_covariance=cov,
            )
            writer.write(conn, t, store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
    if distro == "humble":
        (db_file,) = bag.glob("*.db3")
        with sqlite3.connect(db_file) as db:
            db.execute("DROP TABLE message_definitions")
            db.execute("ALTER TABLE topics DROP COLUMN type_description_hash")
            db.execute("UPDATE schema SET schema_version = 3, ros_distro = 'humble'")
        db.close()

    for verb in ("inspect", "replay"):
        assert main([verb, str(bag)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "sqlite3" in err and "rosbags-convert" in err, err
    command = shlex.split(err.split("`")[3])  # the second `...`: the rosbags-convert line
    assert command[0] == "rosbags-convert"
    subprocess.run([sys.executable, "-m", "rosbags.convert", *command[1:]], check=True)

    with open_source(command[command.index("--dst") + 1]) as source:
        (channel,) = source.channels
        assert (channel.topic, channel.type_name) == ("/imu/thigh_left", "sensor_msgs/msg/Imu")
        request = FieldRequest("z", ("orientation", "z"), "number")
        read = [
            ChannelDecoder(b.channel, [request]).decode(b)
            for g in source.iter_blocks(["/imu/thigh_left"])
            for b in g
        ]
    assert np.concatenate([r.values["z"] for r in read]).tolist() == z
