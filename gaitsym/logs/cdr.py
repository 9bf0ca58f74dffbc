"""The vectorised fixed-layout CDR fast path (encode and decode whole arrays of messages).

A ROS 2 message whose fields are all fixed-size (primitives, fixed arrays of primitives and
nested messages made of those) serialises to the same number of bytes every time, at the
same offsets. Classic CDR (XCDR1, what ROS 2 writes) places a primitive of size ``n`` at the
next offset that is a multiple of ``n``, counted from the first byte after the 4-byte
encapsulation header (``00 01 00 00`` = little-endian CDR, ``00 00 00 00`` = big-endian).
Nothing pads the end. So a block of N messages is a numpy structured array with explicit
offsets, and decoding is a view of the payload bytes; no per-message Python code runs.

:class:`FixedLayout` derives that dtype from a parsed definition (:mod:`gaitsym.logs.schema`),
so changing the fields of a ``.msg`` needs no code change. Byte equality with
mcap-ros2-support's serialiser and field equality with its decoder are tested.

:class:`TemplateLayout` extends the idea to messages with strings and sequences whose
values are constant in a log (``sensor_msgs/JointState`` with fixed joint names): the
constant parts are serialised once and only the numeric slots vary.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs.schema import PRIMITIVES, MessageDef

CDR_LE_HEADER = b"\x00\x01\x00\x00"
CDR_BE_HEADER = b"\x00\x00\x00\x00"
HEADER_SIZE = 4
EMPTY_MEMBER = "structure_needs_at_least_one_member"
"""The one-byte field rosidl gives a message without fields (e.g. only constants)."""


def _align(offset: int, size: int) -> int:
    return offset + (-offset % size)


def _flatten(
    defs: Mapping[str, MessageDef],
    name: str,
    prefix: str,
    offset: int,
    out: list[tuple[str, str, int, int]],
) -> int | None:
    """Append (path, primitive, count, offset) for every leaf; None if not fixed-size."""
    message = defs.get(name)
    if message is None:
        raise InputError(f"schema has no definition for message type {name!r}")
    if not message.fields:  # ROS 2 serialises an empty message as one uint8
        out.append((prefix + EMPTY_MEMBER, "uint8", 0, offset))
        return offset + 1
    for field in message.fields:
        path = prefix + field.name
        if field.is_string or field.array in ("sequence", "bounded"):
            return None
        count = (field.length or 0) if field.array == "fixed" else 1
        if field.is_primitive:
            size = PRIMITIVES[field.type][1]
            offset = _align(offset, size)
            out.append((path, field.type, count if field.array == "fixed" else 0, offset))
            offset += size * count
        else:
            for index in range(count):
                sub = f"{path}.{index}." if field.array == "fixed" else f"{path}."
                end = _flatten(defs, field.type, sub, offset, out)
                if end is None:
                    return None
                offset = end
    return offset


@dataclass(frozen=True)
class FixedLayout:
    """The byte layout of a fixed-size message, as a numpy structured dtype.

    ``dtype`` has one field per leaf (nested fields named ``outer.inner``; fixed primitive
    arrays as sub-arrays) at its CDR offset relative to the first byte after the
    encapsulation header; ``size`` is the serialised body size (so a payload is
    ``4 + size`` bytes). ``dtype`` is little-endian; :meth:`dtype_for` gives either order.
    """

    type_name: str
    dtype: np.dtype
    size: int

    @classmethod
    def from_definitions(cls, defs: Mapping[str, MessageDef], type_name: str) -> FixedLayout | None:
        """The layout of ``type_name`` in ``defs``, or None if the message is not fixed-size."""
        leaves: list[tuple[str, str, int, int]] = []
        size = _flatten(defs, type_name, "", 0, leaves)
        if size is None or not leaves:
            return None
        names, formats, offsets = [], [], []
        for path, primitive, count, offset in leaves:
            code = PRIMITIVES[primitive][0]
            fmt = code if code in ("?", "u1", "i1") else "<" + code
            names.append(path)
            formats.append((fmt, (count,)) if count else fmt)
            offsets.append(offset)
        dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": size})
        return cls(type_name, dtype, size)

    @property
    def fields(self) -> tuple[str, ...]:
        """The flattened field paths, in wire order."""
        return tuple(self.dtype.names or ())

    def field_dtype(self, name: str) -> np.dtype:
        """The numpy type of field ``name`` (with its shape for a fixed array)."""
        return self._field(name)[0]

    def _field(self, name: str) -> tuple[np.dtype, int]:
        """(dtype, byte offset) of field ``name`` in the message body."""
        fields = self.dtype.fields
        if fields is None or name not in fields:
            raise InputError(f"{self.type_name}: no field {name!r}; fields: {list(self.fields)}")
        return fields[name][0], fields[name][1]

    def dtype_for(self, little_endian: bool) -> np.dtype:
        return self.dtype if little_endian else self.dtype.newbyteorder(">")

    def pack(self, values: Mapping[str, object], n: int | None = None) -> np.ndarray:
        """Encode ``n`` messages from ``{field: array or scalar}`` into a (n, 4 + size) uint8 array.

        Every field must be given (InputError names the missing or unknown ones). Values are
        cast to the field type; out-of-range integers raise instead of wrapping.
        """
        missing = [name for name in self.fields if name not in values]
        unknown = [name for name in values if name not in self.fields]
        if missing or unknown:
            raise InputError(
                f"{self.type_name}: fields missing {missing} / unknown {unknown}; "
                f"expected exactly {list(self.fields)}"
            )
        if n is None:
            n = max(
                (len(np.asarray(v)) for v in values.values() if np.ndim(np.asarray(v)) > 0),
                default=1,
            )
        body = np.zeros(n, dtype=self.dtype)
        for name in self.fields:
            body[name] = _checked(values[name], self.field_dtype(name), self.type_name, name)
        out = np.empty((n, HEADER_SIZE + self.size), dtype=np.uint8)
        out[:, :HEADER_SIZE] = np.frombuffer(CDR_LE_HEADER, dtype=np.uint8)
        out[:, HEADER_SIZE:] = body.view(np.uint8).reshape(n, self.size)
        return out

    def unpack(self, payloads: np.ndarray) -> np.ndarray:
        """Decode a (n, >= 4 + size) uint8 array of CDR payloads into an array of ``dtype``.

        Each row's encapsulation header selects its byte order (big-endian rows are
        converted); any other encapsulation kind raises InputError.
        """
        if payloads.ndim != 2 or payloads.shape[1] < HEADER_SIZE + self.size:
            raise InputError(
                f"{self.type_name}: payloads of {payloads.shape[1] if payloads.ndim == 2 else '?'} "
                f"bytes, expected at least {HEADER_SIZE + self.size}"
            )
        n = payloads.shape[0]
        body = np.ascontiguousarray(payloads[:, HEADER_SIZE : HEADER_SIZE + self.size])
        kind = payloads[:, 1]
        little = kind == 1
        valid = (payloads[:, 0] == 0) & (little | (kind == 0))
        if not valid.all():
            bad = int(np.flatnonzero(~valid)[0])
            raise InputError(
                f"{self.type_name}: message {bad} has encapsulation "
                f"{bytes(payloads[bad, :2]).hex()}, expected 0001 (CDR_LE) or 0000 (CDR_BE)"
            )
        if little.all():
            return body.view(self.dtype).reshape(n)
        out = np.empty(n, dtype=self.dtype)
        for flag in (True, False):
            rows = np.flatnonzero(little == flag)
            if rows.size:
                out[rows] = (
                    body[rows].view(self.dtype_for(flag)).reshape(rows.size).astype(self.dtype)
                )
        return out

    def struct(self) -> struct.Struct:
        """A ``struct.Struct`` packing one message body (fields in dtype order, with padding).

        Only for layouts without fixed arrays; used by the per-message write path.
        """
        fmt = ["<"]
        position = 0
        for name in self.fields:
            sub, offset = self._field(name)
            if sub.shape:
                raise InputError(f"{self.type_name}.{name}: fixed arrays need the batch path")
            if offset > position:
                fmt.append(f"{offset - position}x")
            fmt.append(_STRUCT_CODES[sub.kind + str(sub.itemsize)])
            position = offset + sub.itemsize
        if self.size > position:
            fmt.append(f"{self.size - position}x")
        return struct.Struct("".join(fmt))


_STRUCT_CODES = {
    "b1": "?",
    "i1": "b",
    "u1": "B",
    "i2": "h",
    "u2": "H",
    "i4": "i",
    "u4": "I",
    "i8": "q",
    "u8": "Q",
    "f4": "f",
    "f8": "d",
}


def _checked(value: object, dtype: np.dtype, type_name: str, field: str) -> np.ndarray:
    array = np.asarray(value)
    if dtype.kind in "iu" and array.size:
        if array.dtype.kind == "f":
            if not np.all(np.isfinite(array)) or not np.all(array == np.round(array)):
                raise InputError(f"{type_name}.{field}: non-integer values for an integer field")
        info = np.iinfo(dtype)
        low, high = array.min(), array.max()
        if low < info.min or high > info.max:
            raise InputError(
                f"{type_name}.{field}: values {low}..{high} outside {dtype.name} range "
                f"{info.min}..{info.max}"
            )
    return array


class TemplateLayout:
    """A message with constant strings / sequence lengths and numeric slots (CDR little-endian).

    Build it with the same calls a CDR writer would make, in field order: :meth:`const`
    for values that never change (strings, sequence lengths, constant numbers) and
    :meth:`slot` for the numbers that vary per message. :meth:`pack` then fills the slots of
    n messages at once. Used for ``sensor_msgs/JointState`` with fixed joint names.
    """

    def __init__(self, type_name: str) -> None:
        self.type_name = type_name
        self._template = bytearray(CDR_LE_HEADER)
        self._slots: list[tuple[str, str, int]] = []

    @property
    def _pos(self) -> int:
        return len(self._template) - HEADER_SIZE

    def _pad(self, size: int) -> None:
        self._template.extend(b"\x00" * (-self._pos % size))

    def const(self, primitive: str, value: int | float) -> TemplateLayout:
        code, size = PRIMITIVES[primitive]
        self._pad(size)
        self._template.extend(np.array(value, dtype="<" + code).tobytes())
        return self

    def string(self, value: str) -> TemplateLayout:
        raw = value.encode("utf-8") + b"\x00"
        self.const("uint32", len(raw))
        self._template.extend(raw)
        return self

    def slot(self, name: str, primitive: str) -> TemplateLayout:
        code, size = PRIMITIVES[primitive]
        self._pad(size)
        self._slots.append((name, "<" + code, len(self._template)))
        self._template.extend(b"\x00" * size)
        return self

    @property
    def size(self) -> int:
        """Payload size in bytes, header included."""
        return len(self._template)

    def pack(self, values: Mapping[str, Sequence[float] | np.ndarray], n: int) -> np.ndarray:
        """Encode ``n`` messages into a (n, size) uint8 array."""
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = np.frombuffer(bytes(self._template), dtype=np.uint8)
        for name, code, offset in self._slots:
            column = np.asarray(values[name], dtype=code)
            out[:, offset : offset + column.itemsize] = (
                np.broadcast_to(column, (n,)).copy().view(np.uint8).reshape(n, column.itemsize)
            )
        return out


# ---------------------------------------------------------------------- variable layouts
class _ShortPayload(ValueError):
    pass


@dataclass(frozen=True)
class Leaf:
    """A primitive field (or a run of ``count`` primitives: an array) at a byte offset of a
    whole payload (encapsulation header included)."""

    primitive: str
    offset: int
    count: int  # elements of an array (fixed or sequence); 0 for a scalar
    is_array: bool = False


class PayloadLayout:
    """The byte layout of one CDR payload of a message with strings or sequences.

    Found by walking one payload with its definition: every primitive leaf's offset, every
    string's value, and the *structural* bytes (the encapsulation header, every string's and
    sequence's length prefix and every string's bytes) that decide where the leaves are.
    Payloads of the same length whose structural bytes equal this one's have every leaf at
    the same offset, so a chunk of them is decoded by strided views, without per-message
    Python: ``sensor_msgs/Imu`` with a constant ``frame_id``, ``JointState`` with constant
    joint names. :meth:`matching` says which rows of a payload matrix qualify; the others go
    through the generic decoder. Leaves are keyed by path tuples (field names and, for arrays
    of messages, element indices): ``("header", "stamp", "sec")``, ``("position",)``.
    """

    def __init__(
        self,
        type_name: str,
        size: int,
        little_endian: bool,
        leaves: dict[tuple[str | int, ...], Leaf],
        strings: dict[tuple[str | int, ...], str],
        structural: np.ndarray,
        signature: np.ndarray,
    ) -> None:
        self.type_name = type_name
        self.size = size
        self.little_endian = little_endian
        self.leaves = leaves
        self.strings = strings
        self.structural = structural
        self.signature = signature

    @classmethod
    def walk(
        cls, defs: Mapping[str, MessageDef], type_name: str, payload: bytes | np.ndarray
    ) -> PayloadLayout | None:
        """The layout of ``payload`` (bytes after the MCAP record head), or None when it
        cannot be walked (not classic CDR, ``wstring``, or shorter than its definition)."""
        data = bytes(payload)
        if len(data) < HEADER_SIZE or data[0] != 0 or data[1] not in (0, 1):
            return None
        little = data[1] == 1
        order = "<" if little else ">"
        leaves: dict[tuple[str | int, ...], Leaf] = {}
        strings: dict[tuple[str | int, ...], str] = {}
        structural: list[range] = [range(0, HEADER_SIZE)]
        pos = 0  # relative to the body (after the encapsulation header)

        def need(n: int) -> None:
            if HEADER_SIZE + pos + n > len(data):
                raise _ShortPayload

        def count_at() -> int:
            nonlocal pos
            pos = _align(pos, 4)
            need(4)
            value = struct.unpack_from(order + "I", data, HEADER_SIZE + pos)[0]
            structural.append(range(HEADER_SIZE + pos, HEADER_SIZE + pos + 4))
            pos += 4
            return int(value)

        def string(path: tuple[str | int, ...]) -> None:
            nonlocal pos
            n = count_at()
            need(n)
            raw = data[HEADER_SIZE + pos : HEADER_SIZE + pos + n]
            structural.append(range(HEADER_SIZE + pos, HEADER_SIZE + pos + n))
            strings[path] = raw.rstrip(b"\x00").decode("utf-8", errors="replace")
            pos += n

        def primitives(path: tuple[str | int, ...], primitive: str, count: int) -> None:
            nonlocal pos
            size = PRIMITIVES[primitive][1]
            if count:
                pos = _align(pos, size)
            need(size * count)
            leaves[path] = Leaf(primitive, HEADER_SIZE + pos, count, True)
            pos += size * count

        def message(name: str, prefix: tuple[str | int, ...], depth: int) -> None:
            nonlocal pos
            definition = defs.get(name)
            if definition is None or depth > 32:
                raise _ShortPayload
            if not definition.fields:
                need(1)
                leaves[(*prefix, EMPTY_MEMBER)] = Leaf("uint8", HEADER_SIZE + pos, 0)
                pos += 1
                return
            for f in definition.fields:
                path = (*prefix, f.name)
                if f.type == "wstring":
                    raise _ShortPayload
                n = (
                    count_at()
                    if f.array in ("sequence", "bounded")
                    else (f.length or 0)
                    if f.array == "fixed"
                    else None
                )
                if f.is_string:
                    if n is None:
                        string(path)
                    else:
                        for i in range(n):
                            string((*path, i))
                elif f.is_primitive:
                    if n is None:
                        size = PRIMITIVES[f.type][1]
                        pos = _align(pos, size)
                        need(size)
                        leaves[path] = Leaf(f.type, HEADER_SIZE + pos, 0)
                        pos += size
                    else:
                        primitives(path, f.type, n)
                elif n is None:
                    message(f.type, path, depth + 1)
                else:
                    for i in range(n):
                        message(f.type, (*path, i), depth + 1)

        try:
            message(type_name, (), 0)
        except (_ShortPayload, struct.error):
            return None
        if HEADER_SIZE + pos > len(data) or len(data) - HEADER_SIZE - pos > 3:
            return None  # CDR pads the end to at most 4 bytes
        index = np.concatenate([np.arange(r.start, r.stop) for r in structural]).astype(np.intp)
        signature = np.frombuffer(data, dtype=np.uint8)[index].copy()
        return cls(type_name, len(data), little, leaves, strings, index, signature)

    def matching(self, payloads: np.ndarray) -> np.ndarray:
        """Per row of a (n, width) payload matrix: laid out exactly like this payload."""
        if payloads.ndim != 2 or payloads.shape[1] != self.size:
            return np.zeros(len(payloads), dtype=bool)
        return np.all(payloads[:, self.structural] == self.signature, axis=1)

    def column(self, payloads: np.ndarray, path: tuple[str | int, ...], index: int | None = None):
        """The values of leaf ``path`` (element ``index`` of an array leaf) in every row of a
        C-contiguous (n, size) payload matrix, as a numpy array of the leaf's type."""
        leaf = self.leaves[path]
        code, size = PRIMITIVES[leaf.primitive]
        offset = leaf.offset + (size * index if index is not None else 0)
        dtype = np.dtype(code if size == 1 else ("<" if self.little_endian else ">") + code)
        n = payloads.shape[0]
        return np.ndarray(
            (n,), dtype=dtype, buffer=payloads, offset=offset, strides=(payloads.strides[0],)
        ).astype(dtype.newbyteorder("="))
