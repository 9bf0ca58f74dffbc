"""The map file (``map.toml``): where the controller's inputs come from in a foreign log.

:func:`load_map` parses and checks it (every error names the key), :func:`bind_map` checks
it against a recording's channels (topic present, message type and field paths fit). The
keys are documented in docs/your-logs.md::

    impaired_side = "left"            # required when neither the log nor the command says it
    [hip.left]                        # the left hip angle (degrees, flexion +)
    topic = "/left_thigh/imu"
    field = "orientation"             # a quaternion: give axis; a number: give units
    relative_to = "/pelvis/imu"       # optional: angle of the thigh relative to this one
    relative_field = "orientation"    # optional: its quaternion field (default: field)
    axis = [-0.76, 0.58, 0.27]        # flexion axis in the thigh sensor's frame, "x".."-z", "auto"
    reference = "first:5.0"           # neutral = mean over the first 5 s (default) or "none"
    scale = 1.0                       # optional: angle = scale * angle + offset_deg
    offset_deg = 0.0
    stamp = "auto"                    # "auto" (header.stamp, else log time), "header", "log_time"
    [hip.right] ...
    [encoder.theta]                   # optional, with [encoder.q]: SEA motor / output angle
    topic = "/joint_states"
    joint = "hip_left_motor"          # pick the JointState entry by name
    field = "position"
    units = "rad"                     # "rad" or "deg"
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitsym.errors import InputError
from gaitsym.logs.foreign import (
    STAMPS,
    ChannelDecoder,
    FieldPathError,
    FieldRequest,
    PathT,
    SourceChannel,
    format_path,
    parse_field_path,
)
from gaitsym.vocabulary import SIDES

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
ORIENTATION_KEYS = {"relative_to", "relative_field", "axis", "reference"}
NUMERIC_KEYS = {"units", "joint"}
COMMON_KEYS = {"topic", "field", "scale", "offset_deg", "stamp"}
SECTIONS = ("hip.left", "hip.right", "encoder.theta", "encoder.q")
DEFAULT_REFERENCE_S = 5.0


@dataclass(frozen=True)
class SourceSpec:
    """One input of the controller as the map gives it (``section`` e.g. ``hip.left``).

    ``kind`` "orientation" (a quaternion field turned into an angle about ``axis``; ``axis``
    None = "auto") or "numeric" (a number in ``units``). ``reference_s`` None = no neutral
    orientation ("none").
    """

    section: str
    kind: str
    topic: str
    field: PathT
    stamp: str = "auto"
    scale: float = 1.0
    offset_deg: float = 0.0
    relative_to: str | None = None
    relative_field: PathT | None = None
    axis: tuple[float, float, float] | None = None
    reference_s: float | None = DEFAULT_REFERENCE_S
    units: str | None = None
    joint: str | None = None

    def requests(self) -> list[tuple[str, FieldRequest]]:
        """(topic, request) pairs this input needs (the thigh, then its parent)."""
        kind = "quaternion" if self.kind == "orientation" else "number"
        out = [(self.topic, FieldRequest(self.section, self.field, kind, self.joint))]
        if self.relative_to is not None:
            parent = self.relative_field or self.field
            out.append(
                (self.relative_to, FieldRequest(f"{self.section}.relative_to", parent, kind))
            )
        return out

    def describe(self) -> dict[str, Any]:
        """The map entry as JSON-ready values."""
        out: dict[str, Any] = {
            "section": self.section,
            "topic": self.topic,
            "field": format_path(self.field),
            "kind": self.kind,
        }
        if self.kind == "orientation":
            out.update(
                relative_to=self.relative_to,
                axis="auto" if self.axis is None else list(self.axis),
                reference="none" if self.reference_s is None else f"first:{self.reference_s:g}",
            )
        else:
            out.update(units=self.units, joint=self.joint)
        out.update(scale=self.scale, offset_deg=self.offset_deg)
        return out


@dataclass(frozen=True)
class InputMap:
    """A parsed map file."""

    path: str
    impaired_side: str | None
    hip_left: SourceSpec
    hip_right: SourceSpec
    theta: SourceSpec | None = None
    q: SourceSpec | None = None

    @property
    def specs(self) -> tuple[SourceSpec, ...]:
        """Every input, hips first."""
        extra = (self.theta, self.q) if self.theta is not None and self.q is not None else ()
        return (self.hip_left, self.hip_right, *extra)

    @property
    def topics(self) -> list[str]:
        """Every topic the map reads, in first-use order."""
        out: list[str] = []
        for spec in self.specs:
            for topic, _ in spec.requests():
                if topic not in out:
                    out.append(topic)
        return out


def _err(path: str, where: str, message: str) -> InputError:
    return InputError(f"{path}: {where} {message}")


def _number(path: str, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(path, where, f"= {value!r}: expected a finite number")
    return float(value)


def _axis(path: str, where: str, value: Any) -> tuple[float, float, float] | None:
    if isinstance(value, str):
        text = value.strip().lower()
        if text == "auto":
            return None
        sign = -1.0 if text.startswith("-") else 1.0
        base = AXES.get(text.lstrip("+-"))
        if base is None:
            raise _err(
                path,
                where,
                f'= {value!r}: expected [x, y, z], "x", "y", "z", "-x", "-y", "-z" or "auto"',
            )
        return (sign * base[0], sign * base[1], sign * base[2])
    if not isinstance(value, list) or len(value) != 3:
        raise _err(path, where, f"= {value!r}: expected a vector of three numbers")
    v = [_number(path, where, x) for x in value]
    norm = math.sqrt(sum(x * x for x in v))
    if norm < 1e-9:
        raise _err(
            path, where, "has zero length; give the flexion axis in the thigh sensor's frame"
        )
    return (v[0] / norm, v[1] / norm, v[2] / norm)


def _reference(path: str, where: str, value: Any) -> float | None:
    if not isinstance(value, str):
        raise _err(path, where, f'= {value!r}: expected "first:SECONDS" or "none"')
    text = value.strip().lower()
    if text == "none":
        return None
    if text.startswith("first:"):
        try:
            seconds = float(text[6:])
        except ValueError:
            seconds = float("nan")
        if math.isfinite(seconds) and seconds > 0:
            return seconds
    raise _err(path, where, f'= {value!r}: expected "first:SECONDS" (SECONDS > 0) or "none"')


def _spec(path: str, section: str, table: Any) -> SourceSpec:
    where = f"[{section}]"
    if not isinstance(table, dict):
        raise _err(path, where, "must be a table of keys (topic, field, ...)")
    allowed = COMMON_KEYS | ORIENTATION_KEYS | NUMERIC_KEYS
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise _err(
            path,
            where,
            f"has unknown key(s) {', '.join(unknown)}; keys: {', '.join(sorted(allowed))}",
        )
    for key in ("topic", "field"):
        if not isinstance(table.get(key), str) or not table[key].strip():
            raise _err(path, f"{where} {key}", "is required (a string)")
    is_encoder = section.startswith("encoder.")
    if "axis" in table and "units" in table:
        raise _err(path, where, "has both axis (a quaternion field) and units (a numeric field)")
    if "axis" in table and not is_encoder:
        kind = "orientation"
    elif "units" in table:
        kind = "numeric"
    elif is_encoder:
        raise _err(path, f"{where} units", 'is required: "rad" or "deg"')
    else:
        raise _err(
            path,
            where,
            'needs axis (the flexion axis, for a quaternion field) or units ("rad"/"deg", for a '
            "numeric field)",
        )
    wrong = sorted(set(table) & (NUMERIC_KEYS if kind == "orientation" else ORIENTATION_KEYS))
    if wrong:
        what = "a quaternion" if kind == "orientation" else "a numeric"
        raise _err(path, where, f"key(s) {', '.join(wrong)} do not apply to {what} field")
    try:
        field = parse_field_path(table["field"])
        relative_field = (
            parse_field_path(table["relative_field"]) if "relative_field" in table else None
        )
    except FieldPathError as exc:
        raise _err(path, f"{where} field", str(exc)) from None
    stamp = table.get("stamp", "auto")
    if not isinstance(stamp, str) or not stamp.strip():
        raise _err(
            path, f"{where} stamp", f"= {stamp!r}: expected {', '.join(STAMPS)} or a field path"
        )
    units = table.get("units")
    if kind == "numeric" and units not in ("rad", "deg"):
        raise _err(path, f"{where} units", f'= {units!r}: expected "rad" or "deg"')
    relative_to = table.get("relative_to")
    if relative_to is not None and (not isinstance(relative_to, str) or not relative_to.strip()):
        raise _err(path, f"{where} relative_to", "must be a topic name")
    joint = table.get("joint")
    if joint is not None and not isinstance(joint, str):
        raise _err(path, f"{where} joint", "must be a joint name (string)")
    return SourceSpec(
        section=section,
        kind=kind,
        topic=table["topic"].strip(),
        field=field,
        stamp=stamp.strip(),
        scale=_number(path, f"{where} scale", table.get("scale", 1.0)),
        offset_deg=_number(path, f"{where} offset_deg", table.get("offset_deg", 0.0)),
        relative_to=relative_to.strip() if relative_to else None,
        relative_field=relative_field,
        axis=_axis(path, f"{where} axis", table["axis"]) if kind == "orientation" else None,
        reference_s=_reference(
            path, f"{where} reference", table.get("reference", f"first:{DEFAULT_REFERENCE_S}")
        )
        if kind == "orientation"
        else None,
        units=units,
        joint=joint,
    )


def load_map(path: str | os.PathLike) -> InputMap:
    """Parse and check a map file (InputError naming the key for every problem)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{p}: cannot read the map file ({exc.strerror or exc})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: not valid TOML ({exc}); fix the syntax") from None
    name = str(p)
    unknown = sorted(set(data) - {"impaired_side", "hip", "encoder"})
    if unknown:
        raise _err(
            name,
            "",
            f"has unknown key(s) {', '.join(unknown)}; keys: impaired_side, [hip.left], [hip.right], [encoder.theta], [encoder.q]",
        )
    side = data.get("impaired_side")
    if side is not None and side not in SIDES:
        raise _err(name, "impaired_side", f"= {side!r}: expected one of {', '.join(SIDES)}")
    specs: dict[str, SourceSpec] = {}
    for group, names in (("hip", ("left", "right")), ("encoder", ("theta", "q"))):
        tables = data.get(group, {})
        if not isinstance(tables, dict):
            raise _err(name, f"[{group}]", "must hold tables")
        extra = sorted(set(tables) - set(names))
        if extra:
            raise _err(
                name,
                f"[{group}]",
                f"has unknown part(s) {', '.join(extra)}; expected {', '.join(f'[{group}.{n}]' for n in names)}",
            )
        for n in names:
            if n in tables:
                specs[f"{group}.{n}"] = _spec(name, f"{group}.{n}", tables[n])
    for section in ("hip.left", "hip.right"):
        if section not in specs:
            raise _err(name, f"[{section}]", "is required (where the hip angle comes from)")
    if ("encoder.theta" in specs) != ("encoder.q" in specs):
        have = "encoder.theta" if "encoder.theta" in specs else "encoder.q"
        other = "encoder.q" if have == "encoder.theta" else "encoder.theta"
        raise _err(
            name,
            f"[{other}]",
            f"is missing: give both [encoder.theta] and [encoder.q] or neither (found [{have}])",
        )
    return InputMap(
        path=name,
        impaired_side=side,
        hip_left=specs["hip.left"],
        hip_right=specs["hip.right"],
        theta=specs.get("encoder.theta"),
        q=specs.get("encoder.q"),
    )


def bind_map(input_map: InputMap, channels: list[SourceChannel]) -> dict[str, list[ChannelDecoder]]:
    """The decoders of every mapped topic (one per channel), after checking the map against
    the recording: each topic present, its message type decodable, each field path fitting it
    (InputError naming the map key)."""
    by_topic: dict[str, list[SourceChannel]] = {}
    for ch in channels:
        by_topic.setdefault(ch.topic, []).append(ch)
    requests: dict[str, list[tuple[str, FieldRequest, SourceSpec]]] = {}
    for spec in input_map.specs:
        for i, (topic, request) in enumerate(spec.requests()):
            key = "relative_to" if i else "topic"
            if topic not in by_topic:
                close = difflib.get_close_matches(topic, list(by_topic), n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise _err(
                    input_map.path,
                    f"[{spec.section}] {key} = {topic!r}:",
                    f"no such topic in the log{hint} (topics: {', '.join(sorted(by_topic)) or 'none'})",
                )
            requests.setdefault(topic, []).append((key, request, spec))
    decoders: dict[str, list[ChannelDecoder]] = {}
    for topic, wanted in requests.items():
        stamps = {spec.stamp for _, _, spec in wanted}
        if len(stamps) > 1:
            sections = ", ".join(f"[{s.section}]" for _, _, s in wanted)
            raise _err(
                input_map.path,
                f"{sections} stamp",
                f"differ for topic {topic} ({', '.join(sorted(stamps))}); give one",
            )
        unique: dict[tuple, FieldRequest] = {}
        for _, r, _ in wanted:
            unique.setdefault((r.path, r.kind, r.joint, r.key), r)
        decoders[topic] = []
        for ch in by_topic[topic]:
            try:
                decoders[topic].append(ChannelDecoder(ch, list(unique.values()), stamps.pop()))
            except FieldPathError as exc:
                raise map_error(input_map, exc, ch) from None
            except InputError as exc:
                key, _, spec = wanted[0]
                raise _err(
                    input_map.path,
                    f"[{spec.section}] {key} = {topic!r}:",
                    f"cannot be decoded: {exc}",
                ) from None
            stamps = {spec.stamp for _, _, spec in wanted}
    return decoders


def map_error(input_map: InputMap, exc: FieldPathError, channel: SourceChannel) -> InputError:
    """A field-path problem as a one-line error naming the map key it belongs to."""
    request = exc.request or ""
    section = request.removesuffix(".relative_to") or "?"
    spec = next((s for s in input_map.specs if s.section == section), None)
    if exc.part in ("joint", "stamp"):
        key = exc.part
    elif request.endswith(".relative_to"):
        key = "relative_field" if spec is not None and spec.relative_field else "relative_to"
    else:
        key = "field"
    return _err(
        input_map.path,
        f"[{section}] {key}",
        f"(topic {channel.topic}, {channel.type_name}): {exc}",
    )


# ---------------------------------------------------------------------- inspect support
def check_map(input_map: InputMap, source: Any) -> dict[str, list[ChannelDecoder]]:
    """:func:`bind_map`, then decode the first block of every mapped topic (joint names and
    array lengths are only known from a message): InputError naming the key on a problem."""
    decoders = bind_map(input_map, source.channels)
    by_key = {d.channel.key: d for ds in decoders.values() for d in ds}
    seen: set[str] = set()
    for group in source.iter_blocks(input_map.topics):
        for block in group:
            decoder = by_key.get(block.channel.key)
            if decoder is None or block.channel.topic in seen or not len(block):
                continue
            try:
                decoder.decode(block)
            except FieldPathError as exc:
                raise map_error(input_map, exc, block.channel) from None
            seen.add(block.channel.topic)
        if seen >= set(input_map.topics):
            break
    return decoders


def inspect_mapped(path: str | os.PathLike, map_path: str | os.PathLike) -> Any:
    """``gaitsym inspect LOG --map MAP``: the inspection, with replayability decided by the
    map (checked against the log's channels and first messages)."""
    import dataclasses

    from gaitsym.logs.foreign import open_source
    from gaitsym.logs.inspect import inspect_log

    inspection = inspect_log(path)
    input_map = load_map(map_path)
    with open_source(path) as source:
        decoders = check_map(input_map, source)
    entries = []
    for spec in input_map.specs:
        entry = spec.describe()
        entry["type"] = ", ".join(sorted({d.channel.type_name for d in decoders[spec.topic]}))
        entry["stamp"] = ", ".join(sorted({d.stats.stamp for d in decoders[spec.topic]}))
        entries.append(entry)
    note = (
        "mapped by "
        + input_map.path
        + ": "
        + "; ".join(f"{e['section']} from {e['topic']}.{e['field']}" for e in entries)
    )
    return dataclasses.replace(
        inspection, replayable=True, replay_note=note, verifiable=False, map_inputs=tuple(entries)
    )


_SIDE_WORDS = {
    "left": re.compile(r"(^|[^a-z])(left|l)([^a-z]|$)|left", re.I),
    "right": re.compile(r"(^|[^a-z])(right|r)([^a-z]|$)|right", re.I),
    "parent": re.compile(r"pelvis|waist|trunk|torso|back|hip_center|sacrum|base", re.I),
}


def suggest_map(path: str | os.PathLike) -> str:
    """A starter map.toml for the recording at ``path`` from its channels: orientation topics
    (guessing left, right and pelvis from their names), numeric topics and the joint names of
    JointState topics, with comments saying what the user must check."""
    from gaitsym.logs import schema as _schema
    from gaitsym.logs.foreign import first_messages, open_source, quaternion_paths

    orient: list[tuple[str, str, str]] = []  # topic, field, type
    numeric: list[tuple[str, str]] = []
    joints: dict[str, list[str]] = {}
    with open_source(path) as source:
        channels = source.channels
        joint_topics = [c.topic for c in channels if c.type_name == "sensor_msgs/msg/JointState"]
        first = first_messages(source, joint_topics) if joint_topics else {}
        for ch in channels:
            if ch.topic in {o[0] for o in orient} | {n[0] for n in numeric}:
                continue
            if ch.type_name == "sensor_msgs/msg/JointState":
                names = list(getattr(first.get(ch.topic), "name", []) or [])
                joints[ch.topic] = [str(n) for n in names]
                continue
            if ch.message_encoding not in ("cdr", "ros1") or not ch.schema_data:
                continue
            try:
                defs = _schema.parse_definition(ch.type_name, ch.schema_data.decode("utf-8"))
            except (InputError, UnicodeDecodeError):
                continue
            paths = quaternion_paths(defs, ch.type_name)
            if paths:
                best = ("orientation",) if ("orientation",) in paths else paths[0]
                orient.append((ch.topic, format_path(best), ch.type_name))
            elif ch.type_name in ("std_msgs/msg/Float64", "std_msgs/msg/Float32"):
                numeric.append((ch.topic, ch.type_name))

    def pick(word: str, exclude: set[str]) -> str | None:
        for topic, _, _ in orient:
            if topic not in exclude and _SIDE_WORDS[word].search(topic):
                return topic
        return None

    parent = pick("parent", set())
    left = pick("left", {parent} if parent else set())
    right = pick("right", {t for t in (parent, left) if t})
    rest = [t for t, _, _ in orient if t not in (parent, left, right)]
    left = left or (rest.pop(0) if rest else None)
    right = right or (rest.pop(0) if rest else None)
    fields = {t: f for t, f, _ in orient}
    types = {t: ty for t, _, ty in orient}
    lines = [
        f"# map.toml suggested by `gaitsym inspect --suggest-map` for {path}",
        "# Check every line marked CHECK; the keys are explained in docs/your-logs.md.",
        'impaired_side = "left"            # CHECK: the impaired side (the log does not say it)',
        "",
    ]
    for side, topic in (("left", left), ("right", right)):
        lines.append(f"[hip.{side}]")
        if topic is None and numeric:
            ntopic, ntype = numeric.pop(0)
            lines += [
                f'topic = "{ntopic}"   # {ntype}; CHECK: the {side} hip angle?',
                'field = "data"',
                'units = "rad"                  # CHECK: "rad" or "deg"',
                "",
            ]
            continue
        if topic is None:
            lines += [
                "# no orientation or numeric topic found for this side: fill in by hand",
                'topic = "CHECK"',
                'field = "orientation"',
                'axis = "auto"',
                "",
            ]
            continue
        lines += [
            f'topic = "{topic}"   # {types[topic]}; CHECK: the {side} thigh sensor?',
            f'field = "{fields[topic]}"',
        ]
        if parent is not None:
            lines.append(
                f'relative_to = "{parent}"   # CHECK: the pelvis sensor (delete for the thigh in the world frame)'
            )
        lines += [
            'axis = "auto"                  # CHECK: replay reports the axis it finds; write it here',
            'reference = "first:5.0"        # neutral = mean of the first 5 s: CHECK the subject stands still then ("none" otherwise)',
            "",
        ]
    for topic, names in joints.items():
        lines.append(
            f"# {topic} (sensor_msgs/msg/JointState) joints: {', '.join(names) or 'none seen'}"
        )
        for part, guess in (("theta", 0), ("q", 1)):
            lines += [
                f"# [encoder.{part}]            # CHECK: the SEA {'motor' if part == 'theta' else 'output'}-side angle",
                f'# topic = "{topic}"',
                f'# joint = "{names[guess] if len(names) > guess else "CHECK"}"',
                '# field = "position"',
                '# units = "rad"',
            ]
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"
