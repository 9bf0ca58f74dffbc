"""Mapped open-loop replay of a foreign ROS 2 log: speed, its parts, and memory.

`python benchmarks/bench_foreign.py [--minutes 10] [--repeat 3] [--memory-minutes 10 60]
[--storage mcap|sqlite3] [--compression none|file|message]`

Writes a rosbag2-like MCAP (uncompressed chunks, as rosbag2 writes by default): three
``sensor_msgs/msg/Imu`` topics (pelvis, left and right thigh) at 200 Hz with a constant
``frame_id`` and a ``sensor_msgs/msg/JointState`` at 200 Hz with three named joints, from a
walking body with a known hip angle. The payloads are built with gaitsym's TemplateLayout
and checked against mcap-ros2-support's decoder; the container is written by ``mcap``.

Measures, in this one run (medians of the repeats):

- end to end: ``replay_log(log, map_path=..., keep_ticks=False)`` (decode + conversion +
  controller, the ticks streamed as the command does), as a
  multiple of real time;
- decode only: the mapped topics' blocks through their ChannelDecoders;
- decode + conversion: the same plus MappedStreams (hip angles, merging), no controller;
- the verified replay of the log that ``--out`` wrote from it (the same ticks in gaitsym's
  own schema): the same-run reference, so the ratio does not depend on the machine's load;
- peak memory (VmHWM of a fresh process) of the replay of a 10- and a 60-minute log.

Prints; never asserts (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

T0 = 1_700_000_000_000_000_000
RATE = 200.0
TOPICS = ("/pelvis/imu", "/left_thigh/imu", "/right_thigh/imu")
MAP = """impaired_side = "left"
[hip.left]
topic = "/left_thigh/imu"
field = "orientation"
relative_to = "/pelvis/imu"
axis = [0.0, 1.0, 0.0]
[hip.right]
topic = "/right_thigh/imu"
field = "orientation"
relative_to = "/pelvis/imu"
axis = [0.0, 1.0, 0.0]
[encoder.theta]
topic = "/joint_states"
joint = "hip_left_motor"
field = "position"
units = "rad"
[encoder.q]
topic = "/joint_states"
joint = "hip_left_output"
field = "position"
units = "rad"
"""
MEMORY_SNIPPET = """
import json, sys
from gaitsym.replay import replay_log
r = replay_log(sys.argv[1], map_path=sys.argv[2], keep_ticks=False)  # as the command runs it
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print(json.dumps({"verdict": r.verdict, "ticks": r.ticks, "maxrss_mb": int(hwm) / 1024}))
"""


def _defs() -> dict[str, str]:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    return {
        name: store.generate_msgdef(name, ros_version=2)[0]
        for name in ("sensor_msgs/msg/Imu", "sensor_msgs/msg/JointState")
    }


def _imu_template():
    from gaitsym.logs.cdr import TemplateLayout

    tpl = TemplateLayout("sensor_msgs/msg/Imu")
    tpl.slot("sec", "int32").slot("nanosec", "uint32").string("imu_link")
    for c in "xyzw":
        tpl.slot(c, "float64")
    for _ in range(9):
        tpl.const("float64", 0.0)
    for c in "xyz":
        tpl.slot("g" + c, "float64")
    for _ in range(9):
        tpl.const("float64", 0.0)
    for c in "xyz":
        tpl.slot("a" + c, "float64")
    for _ in range(9):
        tpl.const("float64", 0.0)
    return tpl


def _joint_template():
    from gaitsym.logs.cdr import TemplateLayout

    tpl = TemplateLayout("sensor_msgs/msg/JointState")
    tpl.slot("sec", "int32").slot("nanosec", "uint32").string("")
    names = ("hip_left_motor", "hip_left_output", "hip_right_motor")
    tpl.const("uint32", len(names))
    for n in names:
        tpl.string(n)
    tpl.const("uint32", 3)
    for k in range(3):
        tpl.slot(f"p{k}", "float64")
    tpl.const("uint32", 0).const("uint32", 0)
    return tpl


def write_log(path: Path, minutes: float) -> int:
    """The benchmark log, second by second (bounded memory). Returns the message count."""
    from mcap.writer import CompressionType, Writer
    from scipy.spatial.transform import Rotation

    defs = _defs()
    imu, joint = _imu_template(), _joint_template()
    n_total = 0
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start(profile="ros2", library="bench_foreign")
        sid = {k: w.register_schema(k, "ros2msg", v.encode()) for k, v in defs.items()}
        ch = {t: w.register_channel(t, "cdr", sid["sensor_msgs/msg/Imu"]) for t in TOPICS}
        ch["/joint_states"] = w.register_channel(
            "/joint_states", "cdr", sid["sensor_msgs/msg/JointState"]
        )
        for second in range(int(minutes * 60)):
            t = T0 + np.round((second + np.arange(int(RATE)) / RATE) * 1e9).astype(np.int64)
            s = (t - T0) * 1e-9
            p = s / 1.1
            hip_l = np.radians(10 + 20 * np.sin(2 * np.pi * p))
            hip_r = np.radians(10 + 20 * np.sin(2 * np.pi * (p - 0.5)))
            pelvis = Rotation.from_euler("z", (0.05 * s)[:, None])
            quats = {
                "/pelvis/imu": pelvis.as_quat(),
                "/left_thigh/imu": (
                    pelvis * Rotation.from_rotvec(np.outer(hip_l, [0, 1, 0]))
                ).as_quat(),
                "/right_thigh/imu": (
                    pelvis * Rotation.from_rotvec(np.outer(hip_r, [0, 1, 0]))
                ).as_quat(),
            }
            n = len(t)
            common = {"sec": t // 10**9, "nanosec": t % 10**9}
            zeros = np.zeros(n)
            payloads = {
                topic: imu.pack(
                    common
                    | {c: quats[topic][:, i] for i, c in enumerate("xyzw")}
                    | {
                        "gx": zeros,
                        "gy": zeros,
                        "gz": zeros,
                        "ax": zeros,
                        "ay": zeros,
                        "az": zeros + 9.81,
                    },
                    n,
                )
                for topic in TOPICS
            }
            q_out = 0.3 * np.sin(2 * np.pi * p)
            payloads["/joint_states"] = joint.pack(
                common | {"p0": q_out + 0.01, "p1": q_out, "p2": zeros}, n
            )
            for i in range(n):
                for topic, rows in payloads.items():
                    w.add_message(ch[topic], int(t[i]) + 1000, rows[i].tobytes(), int(t[i]))
            n_total += n * len(payloads)
        w.finish()
    return n_total


def check_payloads(path: Path) -> None:
    """The benchmark's payloads decode with mcap-ros2-support to the values gaitsym reads."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        for i, (_, channel, _, msg) in enumerate(
            make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        ):
            if channel.topic == "/joint_states":
                assert list(msg.name) == ["hip_left_motor", "hip_left_output", "hip_right_motor"]
            else:
                assert (
                    abs(
                        msg.orientation.x**2
                        + msg.orientation.y**2
                        + msg.orientation.z**2
                        + msg.orientation.w**2
                        - 1
                    )
                    < 1e-9
                )
            if i > 50:
                break


def decode_only(path: Path, map_path: Path, convert: bool) -> int:
    from gaitsym.logs.foreign import open_source
    from gaitsym.replay.convert import MappedStreams
    from gaitsym.replay.mapping import bind_map, load_map

    m = load_map(map_path)
    n = 0
    with open_source(path) as source:
        decoders = {d.channel.key: d for ds in bind_map(m, source.channels).values() for d in ds}
        streams = MappedStreams(m, 50_000_000)
        for group in source.iter_blocks(m.topics):
            for block in group:
                samples = decoders[block.channel.key].decode(block)
                n += len(block)
                if convert:
                    streams.add(samples)
            if convert:
                streams.emit()
        if convert:
            streams.emit(final=True)
    return n


def as_storage(log: Path, storage: str, compression: str = "none") -> Path:
    """``log`` itself (``mcap``, no compression), or a rosbag2 folder converted from it by
    rosbags-convert (needs rosbags) in ``storage`` (``sqlite3``: ROS 2 Humble's default),
    compressed with zstd as rosbag2 does per ``compression`` (``file``, ``message``)."""
    if storage == "mcap" and compression == "none":
        return log
    folder = log.with_name(f"{log.stem}_{storage}_{compression}")
    subprocess.run(
        [sys.executable, "-m", "rosbags.convert", "--src", str(log), "--dst", str(folder)]
        + ["--dst-storage", storage]
        + ([] if compression == "none" else ["--compress", "zstd", "--compress-mode", compression]),
        check=True,
        capture_output=True,
    )
    log.unlink()
    return folder


def _size_mb(path: Path) -> float:
    files = [path] if path.is_file() else [p for p in path.iterdir() if p.is_file()]
    return sum(p.stat().st_size for p in files) / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--memory-minutes", type=float, nargs="*", default=[10.0, 60.0])
    ap.add_argument(
        "--storage",
        choices=("mcap", "sqlite3"),
        default="mcap",
        help="replay the log as written (mcap) or converted to a sqlite3 rosbag2 folder",
    )
    ap.add_argument(
        "--compression",
        choices=("none", "file", "message"),
        default="none",
        help="compress the rosbag2 folder with zstd as rosbag2 does: split files whole, or "
        "every message (converted by rosbags-convert)",
    )
    args = ap.parse_args()

    import gaitsym.control.oscillator as osc
    from gaitsym.replay import replay_log

    compiled = osc.__file__.endswith((".so", ".pyd"))
    with tempfile.TemporaryDirectory() as tmp:
        log, map_path = Path(tmp) / "foreign.mcap", Path(tmp) / "map.toml"
        map_path.write_text(MAP)
        t0 = time.perf_counter()
        n_messages = write_log(log, args.minutes)
        write_s = time.perf_counter() - t0
        check_payloads(log)
        log = as_storage(log, args.storage, args.compression)
        session_s = 60.0 * args.minutes
        converted = Path(tmp) / "converted.mcap"
        replay_log(log, map_path=map_path, out_path=converted)
        times: dict[str, list[float]] = {"replay": [], "decode": [], "convert": [], "own": []}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            decode_only(log, map_path, convert=False)
            times["decode"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            decode_only(log, map_path, convert=True)
            times["convert"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            # as `gaitsym replay LOG --map MAP` runs it: the ticks streamed, not kept in memory
            result = replay_log(log, map_path=map_path, keep_ticks=False)
            times["replay"].append(time.perf_counter() - t0)
            assert result.verdict == "open-loop"
            t0 = time.perf_counter()
            own = replay_log(converted, keep_ticks=False)
            times["own"].append(time.perf_counter() - t0)
            assert own.verdict == "match" and own.ticks == result.ticks
        med = {k: statistics.median(v) for k, v in times.items()}
        print(f"controller modules: {'compiled (mypyc)' if compiled else 'pure Python'}")
        print(
            f"log: {args.minutes:g} min, 3 Imu + 1 JointState topics at {RATE:g} Hz, "
            f"{n_messages} messages, {_size_mb(log):.1f} MB in {args.storage} storage, "
            f"rosbag2 compression {args.compression} (written "
            f"in {write_s:.1f} s); "
            f"{result.ticks} ticks"
        )
        print(f"{'':34s}{'median s':>10s}{'x real time':>13s}{'share':>8s}")
        for label, key in (
            ("mapped replay end to end", "replay"),
            ("decode (4 topics)", "decode"),
            ("decode + conversion", "convert"),
            ("verified replay of the --out log", "own"),
        ):
            share = med[key] / med["replay"] * 100
            print(f"{label:34s}{med[key]:10.3f}{session_s / med[key]:13.0f}{share:7.0f}%")
        conv = med["convert"] - med["decode"]
        ctl = med["replay"] - med["convert"]
        print(
            f"shares of the replay: decode {med['decode'] / med['replay'] * 100:.0f} %, conversion "
            f"{conv / med['replay'] * 100:.0f} %, controller and outputs {ctl / med['replay'] * 100:.0f} %"
            f"   (repeats: {args.repeat})"
        )
        print(
            f"mapped replay / verified replay of the same ticks: {med['replay'] / med['own']:.2f}"
        )
        rows = []
        for minutes in args.memory_minutes:
            path = Path(tmp) / f"mem_{minutes:g}.mcap"
            write_log(path, minutes)
            path = as_storage(path, args.storage, args.compression)
            out = subprocess.run(
                [sys.executable, "-c", MEMORY_SNIPPET, str(path), str(map_path)],
                check=True,
                capture_output=True,
                text=True,
                cwd=tmp,
            )
            info = json.loads(out.stdout)
            rows.append((minutes, _size_mb(path), info["maxrss_mb"], info["ticks"]))
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        print(f"{'log minutes':>12s}{'file MB':>10s}{'peak RSS MB':>14s}{'ticks':>10s}")
        for minutes, size, rss, ticks in rows:
            print(f"{minutes:12g}{size:10.1f}{rss:14.1f}{ticks:10d}")
        if len(rows) == 2:
            print(
                f"memory, {rows[1][0]:g} vs {rows[0][0]:g} min: {rows[1][2] / rows[0][2] * 100 - 100:+.1f} %"
            )


if __name__ == "__main__":
    main()
