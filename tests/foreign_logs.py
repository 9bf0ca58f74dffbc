"""Helpers for the tests of foreign-log replay: ROS 2 (MCAP, sqlite3 rosbag2) / ROS 1 / JSON
recordings written with the field's own libraries (mcap-ros2-support, rosbags,
mcap-ros1-support, mcap), and
synthetic body kinematics with a known hip angle (the truth the tests compare against).

Message definitions come from rosbags' ROS 2 Humble / ROS 1 Noetic type stores, not from
gaitsym.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

T0_NS = 1_700_000_000_000_000_000  # a UNIX time, as ROS drivers stamp


def ros2_def(type_name: str) -> str:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(type_name, ros_version=2)[0]


def stamp(t_ns: int) -> dict:
    return {"sec": int(t_ns // 10**9), "nanosec": int(t_ns % 10**9)}


def imu_msg(t_ns: int, q_xyzw, frame: str = "imu") -> dict:
    x, y, z, w = (float(v) for v in q_xyzw)
    zero3 = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {
        "header": {"stamp": stamp(t_ns), "frame_id": frame},
        "orientation": {"x": x, "y": y, "z": z, "w": w},
        "orientation_covariance": [0.0] * 9,
        "angular_velocity": zero3,
        "angular_velocity_covariance": [0.0] * 9,
        "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.81},
        "linear_acceleration_covariance": [0.0] * 9,
    }


def joint_msg(t_ns: int, names, positions) -> dict:
    return {
        "header": {"stamp": stamp(t_ns), "frame_id": ""},
        "name": list(names),
        "position": [float(p) for p in positions],
        "velocity": [],
        "effort": [],
    }


def write_ros2(path: Path, streams: dict[str, tuple[str, np.ndarray, list[dict]]], latency_ns=1000):
    """An MCAP file written by mcap-ros2-support: ``{topic: (type, stamps, messages)}``,
    messages interleaved by stamp, log time = stamp + latency."""
    from mcap_ros2.writer import Writer

    schemas = {}
    events = []
    for topic, (_, stamps, msgs) in streams.items():
        for k, (t, m) in enumerate(zip(stamps.tolist(), msgs)):
            events.append((t, topic, k, m))
    events.sort(key=lambda e: (e[0], e[1]))
    with open(path, "wb") as f:
        w = Writer(f)
        for type_name, _, _ in streams.values():
            if type_name not in schemas:
                schemas[type_name] = w.register_msgdef(type_name, ros2_def(type_name))
        for t, topic, _, m in events:
            w.write_message(topic, schemas[streams[topic][0]], m, log_time=t + latency_ns)
        w.finish()


def write_json(path: Path, streams: dict[str, tuple[str, np.ndarray, list[dict]]]):
    """The same as :func:`write_ros2` with JSON-encoded channels (as Foxglove's SDKs write)."""
    from mcap.writer import Writer

    events = sorted(
        (t, topic, m) for topic, (_, st, ms) in streams.items() for t, m in zip(st.tolist(), ms)
    )
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ids = {}
        for topic, (type_name, _, _) in streams.items():
            sid = w.register_schema(type_name, "jsonschema", b'{"type": "object"}')
            ids[topic] = w.register_channel(topic, "json", sid)
        for t, topic, m in events:
            w.add_message(ids[topic], t + 1000, json.dumps(m).encode(), t + 1000)
        w.finish()


def _rosbags_message(type_name: str, m: dict, store):
    """A ROS 2-style dict as a rosbags message object of ``store`` (ROS 1 or ROS 2: the
    header gets a ``seq`` where the store's Header has one)."""
    types = store.types
    if type_name == "sensor_msgs/msg/Imu":
        V = types["geometry_msgs/msg/Vector3"]
        return types["sensor_msgs/msg/Imu"](
            header=_rosbags_header(m["header"], store),
            orientation=types["geometry_msgs/msg/Quaternion"](**m["orientation"]),
            orientation_covariance=np.zeros(9),
            angular_velocity=V(**m["angular_velocity"]),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=V(**m["linear_acceleration"]),
            linear_acceleration_covariance=np.zeros(9),
        )
    return types["sensor_msgs/msg/JointState"](
        header=_rosbags_header(m["header"], store),
        name=m["name"],
        position=np.array(m["position"], dtype=float),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def _rosbags_header(h: dict, store):
    Time = store.types["builtin_interfaces/msg/Time"]
    Header = store.types["std_msgs/msg/Header"]
    seq = {"seq": 0} if "seq" in Header.__dataclass_fields__ else {}
    return Header(
        **seq,
        stamp=Time(sec=h["stamp"]["sec"], nanosec=h["stamp"]["nanosec"]),
        frame_id=h["frame_id"],
    )


def write_ros1_bag(path: Path, streams) -> None:
    """A ROS 1 .bag of the same messages, written with rosbags."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as w:
        _write_with_rosbags(w, streams, store, store.serialize_ros1)


def _write_with_rosbags(writer, streams, store, serialize) -> None:
    """The messages of ``streams`` interleaved by stamp into a rosbags writer (log time =
    stamp + 1 us), serialised by ``serialize(message, type)``."""
    events = sorted(
        (t, topic, m) for topic, (_, st, ms) in streams.items() for t, m in zip(st.tolist(), ms)
    )
    conns = {
        topic: writer.add_connection(topic, type_name, typestore=store)
        for topic, (type_name, _, _) in streams.items()
    }
    for t, topic, m in events:
        msg = _rosbags_message(streams[topic][0], m, store)
        writer.write(conns[topic], t + 1000, serialize(msg, streams[topic][0]))


def write_ros2_sqlite3(
    path: Path, streams, layout: str = "iron", compression: str | None = None
) -> None:
    """A rosbag2 folder in sqlite3 storage of the same messages (CDR), written with rosbags
    (log time = stamp + 1 us). ``layout`` "iron": as rosbags writes it (schema 4, the message
    definitions stored); "humble": what ROS 2 Humble writes (schema 3: no definitions, no
    type hashes), made from it by dropping what Iron added. ``compression`` "file" or
    "message": compressed with zstd as rosbag2 does (Iron layout only)."""
    import sqlite3

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    assert compression is None or layout == "iron"
    store = get_typestore(Stores.ROS2_HUMBLE)
    writer = Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3)
    if compression is not None:  # set before the bag is opened
        writer.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
    with writer as w:
        _write_with_rosbags(w, streams, store, store.serialize_cdr)
    if layout == "humble":
        (db_file,) = path.glob("*.db3")
        db = sqlite3.connect(db_file)
        with db:
            db.execute("DROP TABLE message_definitions")
            db.execute("ALTER TABLE topics DROP COLUMN type_description_hash")
            db.execute("UPDATE schema SET schema_version = 3, ros_distro = 'humble'")
        db.close()


def write_ros1_mcap(path: Path, streams) -> None:
    """A ros1-encoded MCAP of the same messages, written with mcap-ros1-support (the message
    objects are its own classes, made by decoding rosbags' ROS 1 serialisation)."""
    from mcap.records import Schema
    from mcap_ros1.decoder import DecoderFactory
    from mcap_ros1.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    factory = DecoderFactory()
    decoders = {}
    for i, (type_name, _, _) in enumerate(streams.values()):
        ros1_name = type_name.replace("/msg/", "/")
        text = store.generate_msgdef(type_name, ros_version=1)[0]
        decoders[type_name] = factory.decoder_for(
            "ros1", Schema(id=i + 1, name=ros1_name, encoding="ros1msg", data=text.encode())
        )
    events = sorted(
        (t, topic, m) for topic, (_, st, ms) in streams.items() for t, m in zip(st.tolist(), ms)
    )
    with open(path, "wb") as f:
        w = Writer(f)
        for t, topic, m in events:
            type_name = streams[topic][0]
            raw = store.serialize_ros1(_rosbags_message(type_name, m, store), type_name)
            w.write_message(topic, decoders[type_name](bytes(raw)), log_time=t + 1000)
        w.finish()


# ---------------------------------------------------------------------- kinematics
def gait_angle(p: np.ndarray, amp_deg: float = 20.0, mid_deg: float = 10.0) -> np.ndarray:
    """A hip-flexion-like angle (rad) over the cycle phase p: flexing over 35 % of the cycle,
    extending over 65 % (as in walking), smooth (C1)."""
    f = np.mod(p, 1.0)
    rise = f < 0.35
    shape = np.where(rise, -np.cos(np.pi * f / 0.35), np.cos(np.pi * (f - 0.35) / 0.65))
    return np.radians(mid_deg + amp_deg * shape)


def ramp(t_s: np.ndarray, start: float, length: float) -> np.ndarray:
    x = np.clip((t_s - start) / length, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def body(
    duration_s: float = 30.0,
    rate_hz: float = 100.0,
    stride_s: float = 1.1,
    heading_deg_s: float = 3.0,
    thigh_mount=None,
    pelvis_mount=None,
    stand_s: float = 5.0,
):
    """Pelvis and both thigh sensors' world orientations with a known hip flexion angle.

    The subject stands still for ``stand_s`` (angle 0: the neutral), then walks; the whole
    body turns slowly (heading drift) and the pelvis sways; each hip adds abduction (about
    x, applied outside the flexion) to flexion about y; each sensor is mounted with a fixed
    rotation. Returns stamps, the three sensor quaternions (x, y, z, w), the true angles
    (rad) and the flexion axis in each thigh sensor's frame.
    """
    t = T0_NS + np.round(np.arange(int(duration_s * rate_hz)) * 1e9 / rate_hz).astype(np.int64)
    s = (t - T0_NS) * 1e-9
    walk = ramp(s, stand_s, 2.0)
    p = s / stride_s
    truth_l = walk * gait_angle(p)
    truth_r = walk * gait_angle(p - 0.5)
    abd_l = walk * np.radians(4.0) * np.sin(2 * np.pi * p)
    abd_r = walk * np.radians(4.0) * np.sin(2 * np.pi * (p - 0.5))
    heading = Rotation.from_euler("z", (np.radians(heading_deg_s) * s)[:, None])
    sway = Rotation.from_euler(
        "xy",
        np.stack(
            [
                walk * np.radians(3) * np.sin(2 * np.pi * p),
                walk * np.radians(2) * np.cos(2 * np.pi * p),
            ],
            1,
        ),
    )
    pelvis = heading * Rotation.from_euler("x", 0.2) * sway
    mp = pelvis_mount or Rotation.from_euler("xyz", [0.4, -0.3, 1.1])
    mt_l = thigh_mount or Rotation.from_euler("xyz", [0.3, -1.2, 0.7])
    mt_r = thigh_mount or Rotation.from_euler("xyz", [-0.5, 0.9, 2.0])
    y = np.array([0.0, 1.0, 0.0])
    x = np.array([1.0, 0.0, 0.0])
    thigh_l = (
        pelvis
        * Rotation.from_rotvec(np.outer(abd_l, x))
        * Rotation.from_rotvec(np.outer(truth_l, y))
    )
    thigh_r = (
        pelvis
        * Rotation.from_rotvec(np.outer(abd_r, x))
        * Rotation.from_rotvec(np.outer(truth_r, y))
    )
    return {
        "t": t,
        "pelvis": (pelvis * mp).as_quat(),
        "left": (thigh_l * mt_l).as_quat(),
        "right": (thigh_r * mt_r).as_quat(),
        "truth_left": truth_l,
        "truth_right": truth_r,
        "axis_left": mt_l.inv().apply(y),
        "axis_right": mt_r.inv().apply(y),
    }


def imu_streams(b: dict, topics=("/pelvis/imu", "/left_thigh/imu", "/right_thigh/imu")) -> dict:
    out = {}
    for topic, key in zip(topics, ("pelvis", "left", "right")):
        out[topic] = (
            "sensor_msgs/msg/Imu",
            b["t"],
            [imu_msg(t, q) for t, q in zip(b["t"].tolist(), b[key])],
        )
    return out


def map_text(
    b: dict | None = None, side="left", axis_left=None, axis_right=None, extra="", relative=True
) -> str:
    def fmt(a):
        return (
            "[" + ", ".join(repr(float(v)) for v in a) + "]" if not isinstance(a, str) else f'"{a}"'
        )

    al = axis_left if axis_left is not None else b["axis_left"]
    ar = axis_right if axis_right is not None else b["axis_right"]
    rel = 'relative_to = "/pelvis/imu"\n' if relative else ""
    return (
        (f'impaired_side = "{side}"\n' if side else "")
        + f'[hip.left]\ntopic = "/left_thigh/imu"\nfield = "orientation"\n{rel}axis = {fmt(al)}\n'
        + f'[hip.right]\ntopic = "/right_thigh/imu"\nfield = "orientation"\n{rel}axis = {fmt(ar)}\n'
        + extra
    )
