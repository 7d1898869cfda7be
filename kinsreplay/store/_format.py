"""MCAP binary records (https://mcap.dev/spec): magic, opcodes, little-endian field encoding
for the writer, and a bounds-checked field reader for the reader.

Strings are ``uint32`` byte length + UTF-8; byte arrays ``uint32`` length + bytes; maps
``uint32`` byte length + key/value pairs; every record ``opcode u8 | length u64 | body``.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL = 0x01, 0x02, 0x03, 0x04
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F
OP_MESSAGE = 0x05


def record(opcode: int, body: bytes) -> bytes:
    """A whole record: opcode, body length, body."""
    return struct.pack("<BQ", opcode, len(body)) + body


def string(s: str) -> bytes:
    """An MCAP string: uint32 byte length + UTF-8."""
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def string_map(m: Mapping[str, str]) -> bytes:
    """An MCAP ``Map<string, string>``: uint32 byte length + key/value strings."""
    body = b"".join(string(k) + string(v) for k, v in m.items())
    return struct.pack("<I", len(body)) + body


def byte_array(data: bytes) -> bytes:
    """MCAP ``Bytes`` with a uint32 length prefix (schema data)."""
    return struct.pack("<I", len(data)) + data


class FieldReader:
    """Little-endian field reader over a bytes object; ValueError when a field runs past the end.

    ``u(fmt)`` reads one struct field (``"B"``, ``"H"``, ``"I"``, ``"Q"``), ``raw(n)`` n bytes,
    ``s()`` a string, ``smap()`` a string map."""

    def __init__(self, data: bytes, pos: int = 0) -> None:
        self.data = data
        self.pos = pos

    def u(self, fmt: str) -> int:
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise ValueError("record too short")
        (v,) = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += size
        return v

    def raw(self, n: int) -> bytes:
        if self.pos + n > len(self.data):
            raise ValueError("record too short")
        v = self.data[self.pos : self.pos + n]
        self.pos += n
        return v

    def s(self) -> str:
        return self.raw(self.u("I")).decode()

    def smap(self) -> dict[str, str]:
        end = self.pos + self.u("I")
        out = {}
        while self.pos < end:
            k = self.s()
            out[k] = self.s()
        return out
