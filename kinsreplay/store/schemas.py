"""Protobuf schemas as stored in MCAP, and the fixed byte layout of the fixed-layout schemas.

MCAP schema records carry a serialized ``google.protobuf.FileDescriptorSet`` (schema encoding
``"protobuf"``) holding the message's ``.proto`` file and every file it imports, as the MCAP
well-known-encodings specification asks, so that any reader (the ``mcap`` library's protobuf
decoder, Foxglove, Rerun) can decode the channel without our generated code.

A *fixed-layout* schema (every field ``double`` or ``fixed32``, see
:func:`kinsreplay.channels.record_dtype`) is written with **every field present** in
field-number order: the field's tag varint, then 8 little-endian bytes (double, wire type 1)
or 4 bytes (fixed32, wire type 5).  Proto3 serializers drop zero-valued fields; we do not,
so every message of the channel has the same length and the same tag bytes at the same
offsets, which lets :mod:`kinsreplay.store._fixed_layout` encode and decode whole chunks as
numpy arrays.  The bytes are still a valid protobuf encoding of the same message (the protobuf
encoding spec allows explicitly-present default values), so standard decoders read them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from kinsreplay.channels import message_class, record_dtype

#: MCAP message record header inside a chunk: opcode u8, record length u64, channel id u16,
#: sequence u32, log time u64, publish time u64 (bytes)
MESSAGE_HEADER_SIZE = 1 + 8 + 2 + 4 + 8 + 8


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


@dataclass(frozen=True)
class FixedLayout:
    """Byte layout of one fixed-layout protobuf message (all fields present).

    Attributes:
        schema_name: fully qualified protobuf message name.
        dtype: numpy record dtype (native field types, field-number order).
        payload_dtype: packed numpy dtype of the serialized payload: ``tag_<name>`` byte
            fields followed by the little-endian value ``<name>``.
        payload_size: bytes of one serialized message.
        tag_positions: byte offsets of the tag bytes within the payload.
        tag_values: the expected tag byte at each of those offsets.
        template: one payload with the tags filled in and zero values.
        value_offsets: byte offset of each field's value within the payload.
        record_offsets: byte offset of each field within a ``dtype`` record.
        value_widths: bytes of each field's value (8 or 4).
    """

    schema_name: str
    dtype: np.dtype
    payload_dtype: np.dtype
    payload_size: int
    tag_positions: np.ndarray
    tag_values: np.ndarray
    template: np.ndarray
    value_offsets: np.ndarray
    record_offsets: np.ndarray
    value_widths: np.ndarray

    def message_record_dtype(self) -> np.dtype:
        """Packed dtype of one whole MCAP message record (header + payload) in a chunk."""
        names = ["opcode", "length", "channel_id", "sequence", "log_time", "publish_time"]
        formats: list[Any] = ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"]
        offsets = [0, 1, 9, 11, 15, 23]
        for name in self.payload_dtype.names:
            fmt, off = self.payload_dtype.fields[name][:2]
            names.append("p_" + name)
            formats.append(fmt)
            offsets.append(MESSAGE_HEADER_SIZE + off)
        return np.dtype(
            {
                "names": names,
                "formats": formats,
                "offsets": offsets,
                "itemsize": MESSAGE_HEADER_SIZE + self.payload_size,
            }
        )


@cache
def fixed_layout(schema_name: str) -> FixedLayout | None:
    """The :class:`FixedLayout` of ``schema_name``, or None when it has no fixed layout."""
    dtype = record_dtype(schema_name)
    if dtype is None:
        return None
    desc = message_class(schema_name).DESCRIPTOR
    numbers = {f.name: f.number for f in desc.fields}
    names: list[str] = []
    formats: list[Any] = []
    offsets: list[int] = []
    tag_pos: list[int] = []
    tag_val: list[int] = []
    off = 0
    for name in dtype.names:
        kind = dtype[name]
        wire = 1 if kind == np.dtype("<f8") else 5
        tag = _varint((numbers[name] << 3) | wire)
        names.append("tag_" + name)
        formats.append(("u1", (len(tag),)) if len(tag) > 1 else "u1")
        offsets.append(off)
        for i, b in enumerate(tag):
            tag_pos.append(off + i)
            tag_val.append(b)
        off += len(tag)
        names.append(name)
        formats.append(kind.newbyteorder("<"))
        offsets.append(off)
        off += kind.itemsize
    payload_dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": off})
    template = np.zeros(off, dtype=np.uint8)
    template[tag_pos] = tag_val
    return FixedLayout(
        schema_name=schema_name,
        dtype=dtype,
        payload_dtype=payload_dtype,
        payload_size=off,
        tag_positions=np.asarray(tag_pos, dtype=np.int64),
        tag_values=np.asarray(tag_val, dtype=np.uint8),
        template=template,
        value_offsets=np.asarray([payload_dtype.fields[n][1] for n in dtype.names], dtype=np.int64),
        record_offsets=np.asarray([dtype.fields[n][1] for n in dtype.names], dtype=np.int64),
        value_widths=np.asarray([dtype[n].itemsize for n in dtype.names], dtype=np.int64),
    )


@cache
def file_descriptor_set(schema_name: str) -> bytes:
    """Serialized FileDescriptorSet of ``schema_name``: its file and all imports, imports first."""
    from google.protobuf.descriptor_pb2 import FileDescriptorProto, FileDescriptorSet

    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(file_desc: Any) -> None:
        if file_desc.name in seen:
            return
        seen.add(file_desc.name)
        for dep in file_desc.dependencies:
            add(dep)
        proto = FileDescriptorProto()
        file_desc.CopyToProto(proto)
        fds.file.append(proto)

    add(message_class(schema_name).DESCRIPTOR.file)
    return fds.SerializeToString()


def message_to_dict(msg: Any) -> dict[str, Any]:
    """A protobuf message as a plain dict: every field (defaults included), nested messages as
    dicts, repeated fields as lists, enums as ints.  ``message_class(name)(**d)`` rebuilds it."""
    out: dict[str, Any] = {}
    for field in msg.DESCRIPTOR.fields:
        value = getattr(msg, field.name)
        is_message = field.message_type is not None
        if field.is_repeated:
            if is_message and field.message_type.GetOptions().map_entry:
                out[field.name] = dict(value)
            elif is_message:
                out[field.name] = [message_to_dict(v) for v in value]
            else:
                out[field.name] = list(value)
        elif is_message:
            out[field.name] = message_to_dict(value)
        else:
            out[field.name] = value
    return out
