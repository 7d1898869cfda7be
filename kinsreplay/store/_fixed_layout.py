"""Vectorised encoder and decoder of MCAP chunk records for fixed-layout protobuf channels.

Follows the MCAP specification (https://mcap.dev/spec): a chunk's uncompressed records are
a sequence of ``opcode u8 | length u64 | body``; a Message record body is
``channel_id u16 | sequence u32 | log_time u64 | publish_time u64 | data``, all little endian.
The payload layout is the one of :class:`kinsreplay.store.schemas.FixedLayout`.

Encoding fills a chunk buffer row by row with a numba kernel (header, tags, value bytes).
Decoding scans the record framing with a numba kernel (any records, any channel mix, as
other writers produce), then gathers the payloads of one channel into a contiguous array
that is viewed through the packed payload dtype; a channel whose payloads do not have the
fixed length or tag bytes (a file from a writer that drops zero fields) is reported so the
caller falls back to the protobuf decoder.
"""

from __future__ import annotations

import numba
import numpy as np

from kinsreplay.store.schemas import MESSAGE_HEADER_SIZE, FixedLayout

OPCODE_MESSAGE = 0x05


def log_times_ns(time_s: np.ndarray) -> np.ndarray:
    """MCAP log times (uint64 ns) from recording times in seconds: ``round(time_s * 1e9)``."""
    return np.rint(np.asarray(time_s, dtype=np.float64) * 1e9).astype(np.uint64)


def message_header(layout: FixedLayout, channel_id: int) -> np.ndarray:
    """The first 11 bytes of every Message record of a fixed-layout channel: opcode, record
    length (u64), channel id (u16), little endian."""
    head = np.zeros(11, dtype=np.uint8)
    head[0] = OPCODE_MESSAGE
    length = MESSAGE_HEADER_SIZE - 9 + layout.payload_size
    head[1:9] = np.frombuffer(int(length).to_bytes(8, "little"), np.uint8)
    head[9:11] = np.frombuffer(int(channel_id).to_bytes(2, "little"), np.uint8)
    return head


def encode_messages(
    layout: FixedLayout,
    records: np.ndarray,
    log_time: np.ndarray,
    channel_id: int,
    sequence0: int,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Message records (header + fixed-layout payload) of ``records``, as one flat uint8 array.

    Args:
        layout: the channel's fixed layout.
        records: structured array of ``layout.dtype``.
        log_time: uint64 ns, one per record (also used as publish time).
        channel_id: MCAP channel id.
        sequence0: sequence number of the first record (incremented per message, mod 2**32).
        out: optional C-contiguous uint8 array ``(len(records), 31 + payload_size)`` to encode
            into (a slice of a chunk buffer); allocated when None.
    """
    n = len(records)
    size = MESSAGE_HEADER_SIZE + layout.payload_size
    if out is None:
        out = np.empty((n, size), dtype=np.uint8)
    src = np.ascontiguousarray(records).view(np.uint8).reshape(n, layout.dtype.itemsize)
    _encode_fixed(
        out,
        src,
        np.ascontiguousarray(log_time, dtype=np.uint64),
        message_header(layout, channel_id),
        sequence0 & 0xFFFFFFFF,
        layout.tag_positions + MESSAGE_HEADER_SIZE,
        layout.tag_values,
        layout.value_offsets + MESSAGE_HEADER_SIZE,
        layout.record_offsets,
        layout.value_widths,
    )
    return out.reshape(-1)


@numba.njit(cache=True)
def _encode_fixed(
    out: np.ndarray,
    src: np.ndarray,
    log_time: np.ndarray,
    head: np.ndarray,
    sequence0: int,
    tag_pos: np.ndarray,
    tag_val: np.ndarray,
    dst_off: np.ndarray,
    src_off: np.ndarray,
    width: np.ndarray,
) -> None:
    """Fill ``out`` (n, 31 + payload) with MCAP message records: the constant 11 header bytes
    ``head``, sequence, log and publish time, the tag bytes, then each field's value bytes
    copied from the record rows ``src`` (every byte written once)."""
    n = src.shape[0]
    for r in range(n):
        o = out[r]
        for j in range(11):
            o[j] = head[j]
        s = np.uint32((sequence0 + r) & 0xFFFFFFFF)
        for b in range(4):
            o[11 + b] = np.uint8((s >> np.uint32(8 * b)) & np.uint32(0xFF))
        t = log_time[r]
        for b in range(8):
            v = np.uint8((t >> np.uint64(8 * b)) & np.uint64(0xFF))
            o[15 + b] = v
            o[23 + b] = v
        for j in range(tag_pos.shape[0]):
            o[tag_pos[j]] = tag_val[j]
        sr = src[r]
        for f in range(dst_off.shape[0]):
            d = dst_off[f]
            a = src_off[f]
            if width[f] == 8:
                for b in range(8):
                    o[d + b] = sr[a + b]
            else:
                for b in range(width[f]):
                    o[d + b] = sr[a + b]


@numba.njit(cache=True)
def _scan_messages(
    buf: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Walk the records of an uncompressed chunk.

    Returns (payload_start int64, payload_len int64, channel_id int64, log_time uint64,
    defs int64 (k, 3), status): the first four for every Message record; ``defs`` holds
    (opcode, body start, body length) of the Schema and Channel records; status 0 = well
    formed, else the byte offset + 1 of the first record that runs past the end of the buffer
    or is too short for a message header.
    """
    n_bytes = buf.shape[0]
    # upper bound on the number of messages: every record is at least 9 bytes
    cap = n_bytes // 9 + 1
    starts = np.empty(cap, dtype=np.int64)
    lens = np.empty(cap, dtype=np.int64)
    chans = np.empty(cap, dtype=np.int64)
    times = np.empty(cap, dtype=np.uint64)
    defs = np.empty((16, 3), dtype=np.int64)
    n_defs = 0
    pos = 0
    k = 0
    status = 0
    while pos < n_bytes:
        if pos + 9 > n_bytes:
            status = pos + 1
            break
        op = buf[pos]
        length = np.uint64(0)
        for i in range(8):
            length |= np.uint64(buf[pos + 1 + i]) << np.uint64(8 * i)
        body = pos + 9
        if length > np.uint64(n_bytes - body):
            status = pos + 1
            break
        end = body + np.int64(length)
        if op == OPCODE_MESSAGE:
            if length < np.uint64(MESSAGE_HEADER_SIZE - 9):
                status = pos + 1
                break
            chans[k] = np.int64(buf[body]) | (np.int64(buf[body + 1]) << 8)
            t = np.uint64(0)
            for i in range(8):
                t |= np.uint64(buf[body + 6 + i]) << np.uint64(8 * i)
            times[k] = t
            starts[k] = body + 22
            lens[k] = end - (body + 22)
            k += 1
        elif op == 0x03 or op == 0x04:
            if n_defs == defs.shape[0]:
                grown = np.empty((2 * n_defs, 3), dtype=np.int64)
                grown[:n_defs] = defs
                defs = grown
            defs[n_defs, 0] = op
            defs[n_defs, 1] = body
            defs[n_defs, 2] = end - body
            n_defs += 1
        pos = end
    return starts[:k], lens[:k], chans[:k], times[:k], defs[:n_defs], status


@numba.njit(cache=True)
def _extract_fixed(
    buf: np.ndarray,
    starts: np.ndarray,
    tag_pos: np.ndarray,
    tag_val: np.ndarray,
    src_off: np.ndarray,
    dst_off: np.ndarray,
    width: np.ndarray,
    out: np.ndarray,
) -> bool:
    """Copy each field's value bytes from the payloads at ``starts`` into the record rows of
    ``out`` (n, itemsize) uint8, in one pass; False as soon as a tag byte is not the expected one."""
    for r in range(starts.shape[0]):
        s = starts[r]
        for j in range(tag_pos.shape[0]):
            if buf[s + tag_pos[j]] != tag_val[j]:
                return False
        for f in range(src_off.shape[0]):
            a = s + src_off[f]
            d = dst_off[f]
            if width[f] == 8:
                # byte-wise little-endian assemble/store; LLVM merges these into one 8-byte move
                v = np.uint64(0)
                for b in range(8):
                    v |= np.uint64(buf[a + b]) << np.uint64(8 * b)
                for b in range(8):
                    out[r, d + b] = np.uint8((v >> np.uint64(8 * b)) & np.uint64(0xFF))
            else:
                for b in range(width[f]):
                    out[r, d + b] = buf[a + b]
    return True


class ChunkMessages:
    """The Message records of one uncompressed chunk, indexed by channel."""

    def __init__(self, data: bytes | bytearray | memoryview) -> None:
        self.buf = np.frombuffer(data, dtype=np.uint8)
        starts, lens, chans, times, defs, status = _scan_messages(self.buf)
        self.status = int(status)
        #: (opcode, body bytes) of the Schema (3) and Channel (4) records in the chunk
        self.definitions = [(int(op), self.buf[int(a) : int(a) + int(n)].tobytes()) for op, a, n in defs]
        self.starts = starts
        self.lens = lens
        self.chans = chans
        self.times = times

    def select(self, channel_id: int) -> np.ndarray:
        """Indices (in chunk order) of the messages of ``channel_id``."""
        return np.flatnonzero(self.chans == channel_id)

    def decode_fixed(
        self, layout: FixedLayout, idx: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray | None:
        """Records of the messages ``idx`` as ``layout.dtype`` (written into ``out`` if given, a
        contiguous array of ``len(idx)`` records), or None if any message does not have the
        exact fixed layout (the caller then falls back to the protobuf decoder)."""
        n = len(idx)
        if n and not np.all(self.lens[idx] == layout.payload_size):
            return None
        if out is None:
            out = np.empty(n, dtype=layout.dtype)
        ok = _extract_fixed(
            self.buf,
            self.starts[idx],
            layout.tag_positions,
            layout.tag_values,
            layout.value_offsets,
            layout.record_offsets,
            layout.value_widths,
            out.view(np.uint8).reshape(n, layout.dtype.itemsize),
        )
        return out if ok else None

    def payload(self, i: int) -> bytes:
        """The raw serialized payload of message ``i``."""
        s = int(self.starts[i])
        return self.buf[s : s + int(self.lens[i])].tobytes()
