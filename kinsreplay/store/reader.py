"""MCAP reader returning numpy records, chunk by chunk (MCAP specification, https://mcap.dev/spec).

The reader locates chunks through the summary's chunk index (or, for a file without one, and
when recovering a damaged file, by scanning the data section record by record), reads
one chunk at a time, checks its CRC, decompresses it (zstd, lz4 or none) and decodes the
messages of the wanted channels: fixed-layout channels in bulk
(:mod:`kinsreplay.store._fixed_layout`), anything else with the protobuf decoder built from
the file's own schema (mcap-protobuf-support).  Messages come back in log-time order.

Damage (missing file, wrong magic, truncated file, corrupted chunk) raises
:class:`kinsreplay.errors.InputError` ``"path: problem"``; with ``recover=True`` the reader
keeps every intact chunk up to the damage and reports how many messages it recovered.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from typing import Any, BinaryIO

import numpy as np

from kinsreplay.errors import InputError, KinsError
from kinsreplay.store._fixed_layout import ChunkMessages
from kinsreplay.store._format import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    FieldReader,
)
from kinsreplay.store.schemas import fixed_layout, message_to_dict

FOOTER_RECORD_SIZE = 1 + 8 + 20
_NO_INDEX = "no chunk index"


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of an MCAP file: topic, schema name, message count, first/last log time (s)."""

    topic: str
    schema_name: str
    count: int
    start_s: float
    end_s: float


@dataclass(frozen=True)
class _Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class _ChannelRec:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


@dataclass
class _Chunk:
    offset: int
    length: int
    start: int
    end: int
    channels: frozenset[int] | None  # None: unknown (no message index)
    mi_offsets: dict[int, int]
    mi_length: int
    raw: bool = False  # an uncompressed run of records outside chunks (unchunked files)


class McapReader:
    """Read an MCAP file's channels as numpy records.

    Args:
        path: the MCAP file.
        recover: read a damaged file up to the damage (see :attr:`recovered_messages`,
            :attr:`damage`) instead of raising :class:`InputError`.
    """

    def __init__(self, path: str | os.PathLike[str], recover: bool = False) -> None:
        self.path = os.fspath(path)
        self.recover = recover
        #: messages in the intact part of the file (set when ``recover=True``)
        self.recovered_messages = 0
        #: descriptions of the damage found (``recover=True``)
        self.damage: list[str] = []
        try:
            self._f: BinaryIO = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        except FileNotFoundError:
            raise InputError(f"{self.path}: no such file") from None
        except IsADirectoryError:
            raise InputError(f"{self.path}: is a folder, not an MCAP file") from None
        except OSError as exc:
            raise InputError(f"{self.path}: cannot open: {exc.strerror}") from None
        try:
            self._open()
        except BaseException:
            self._f.close()
            raise

    # opening -------------------------------------------------------------------------------
    def _err(self, problem: str) -> InputError:
        return InputError(f"{self.path}: {problem}")

    def _open(self) -> None:
        self._size = os.fstat(self._f.fileno()).st_size
        head = self._f.read(8)
        if head != MAGIC:
            if MAGIC.startswith(head):
                raise self._err("truncated: not even a complete MCAP header")
            raise self._err("not an MCAP file (bad magic bytes)")
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _ChannelRec] = {}
        self._chunks: list[_Chunk] = []
        self._metadata_pos: list[tuple[int, int]] = []
        self._counts: dict[int, int] | None = None
        self._info: dict[str, ChannelInfo] | None = None
        self._bad_chunks: set[int] = set()
        #: chunks hold Message records only (a file of our writer, which puts schema and
        #: channel records in the data section, never inside chunks)
        self._plain_chunks = self._header_library().startswith("kins-replay ")
        problem = self._read_summary()
        if problem is None:
            if self.recover:
                self._verify_chunks()
            return
        if problem == _NO_INDEX:
            # a complete file without a chunk index (unchunked, or no summary): scan it
            self._scan(strict=not self.recover)
        elif not self.recover:
            raise self._err(f"{problem}; try --recover to read the intact part")
        else:
            self.damage.append(problem)
            self._scan(strict=False)
        self._verify_chunks()

    def _header_library(self) -> str:
        """The Header record's ``library`` string ("" when unreadable)."""
        self._f.seek(8)
        head = self._f.read(9)
        if len(head) < 9 or head[0] != OP_HEADER:
            return ""
        (length,) = struct.unpack_from("<Q", head, 1)
        if length > 1 << 16 or 8 + 9 + length > self._size:
            return ""
        try:
            body = FieldReader(self._f.read(length))
            body.s()
            return body.s()
        except (ValueError, UnicodeDecodeError):
            return ""

    def _read_summary(self) -> str | None:
        """Load schemas, channels, chunk index, statistics and metadata index from the summary.
        Returns None on success, or a description of why the summary cannot be used."""
        if self._size < 8 + FOOTER_RECORD_SIZE + 8:
            return "truncated: too short for an MCAP footer"
        self._f.seek(self._size - FOOTER_RECORD_SIZE - 8)
        tail = self._f.read(FOOTER_RECORD_SIZE + 8)
        if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
            return "truncated or corrupted: no MCAP footer at the end of the file"
        summary_start, summary_offset_start, summary_crc = struct.unpack_from("<QQI", tail, 9)
        if summary_start == 0:
            return _NO_INDEX
        footer_pos = self._size - FOOTER_RECORD_SIZE - 8
        if not 8 <= summary_start <= footer_pos:
            return "corrupted: footer points outside the file"
        self._f.seek(summary_start)
        summary = self._f.read(footer_pos - summary_start)
        if summary_crc != 0 and zlib.crc32(tail[:25], zlib.crc32(summary)) != summary_crc:
            return "corrupted: summary CRC mismatch"
        buf = FieldReader(summary)
        counts: dict[int, int] | None = None
        n_messages = 0
        try:
            while buf.pos < len(summary):
                op = buf.u("B")
                length = buf.u("Q")
                body = FieldReader(buf.raw(length))
                if op == OP_SCHEMA:
                    self._add_schema(body)
                elif op == OP_CHANNEL:
                    self._add_channel(body)
                elif op == OP_CHUNK_INDEX:
                    start, end, offset, clen = body.u("Q"), body.u("Q"), body.u("Q"), body.u("Q")
                    mi_end = body.pos + body.u("I")
                    mi: dict[int, int] = {}
                    while body.pos < mi_end:
                        cid = body.u("H")
                        mi[cid] = body.u("Q")
                    mi_len = body.u("Q")
                    self._chunks.append(
                        _Chunk(offset, clen, start, end, frozenset(mi) if mi else None, mi, mi_len)
                    )
                elif op == OP_STATISTICS:
                    n_messages = body.u("Q")
                    body.pos = 8 + 2 + 4 * 4 + 16
                    end_counts = body.pos + body.u("I")
                    counts = {}
                    while body.pos < end_counts:
                        cid = body.u("H")
                        counts[cid] = body.u("Q")
                elif op == OP_METADATA_INDEX:
                    self._metadata_pos.append((body.u("Q"), body.u("Q")))
        except (ValueError, UnicodeDecodeError, struct.error):
            return "corrupted: unreadable summary section"
        for c in self._chunks:
            if c.offset + c.length > self._size:
                return "corrupted: chunk index points outside the file"
        if not self._chunks and n_messages:
            return _NO_INDEX
        if counts is not None and all(c.channels is not None for c in self._chunks):
            self._counts = counts
        return None

    def _add_schema(self, body: FieldReader) -> None:
        sid = body.u("H")
        name = body.s()
        encoding = body.s()
        data = body.raw(body.u("I"))
        self.schemas[sid] = _Schema(sid, name, encoding, data)

    def _add_channel(self, body: FieldReader) -> None:
        cid = body.u("H")
        sid = body.u("H")
        topic = body.s()
        enc = body.s()
        self.channels[cid] = _ChannelRec(cid, sid, topic, enc)

    def _scan(self, strict: bool) -> None:
        """Walk the data section record by record (a file without chunk index, or recovery):
        chunks, schemas, channels, metadata, and runs of messages outside chunks.  ``strict``:
        damage raises InputError; otherwise reading stops at the damage, which is noted."""
        self.schemas.clear()
        self.channels.clear()
        self._chunks.clear()
        self._metadata_pos.clear()
        self._counts = None
        pos = 8
        problem = None
        while True:
            if pos + 9 > self._size:
                if pos < self._size:
                    problem = f"truncated at byte {pos}"
                elif strict:
                    problem = "truncated: the file ends without a data-end record"
                break
            self._f.seek(pos)
            op, length = struct.unpack("<BQ", self._f.read(9))
            end = pos + 9 + length
            if end > self._size:
                problem = f"truncated inside a record at byte {pos}"
                break
            if op in (OP_DATA_END, OP_FOOTER):
                break
            try:
                if op in (OP_SCHEMA, OP_CHANNEL):
                    body = FieldReader(self._f.read(length))
                    (self._add_schema if op == OP_SCHEMA else self._add_channel)(body)
                elif op == OP_CHUNK:
                    start, cend = struct.unpack("<QQ", self._f.read(16))
                    self._chunks.append(_Chunk(pos, 9 + length, start, cend, None, {}, 0))
                elif op == OP_METADATA:
                    self._metadata_pos.append((pos, 9 + length))
                elif op == OP_MESSAGE:
                    if length < 22:
                        raise ValueError("message record too short")
                    (t,) = struct.unpack_from("<Q", self._f.read(22), 6)
                    last = self._chunks[-1] if self._chunks else None
                    if (
                        last is not None
                        and last.raw
                        and last.offset + last.length == pos
                        and last.length < 4 << 20
                    ):
                        last.length += 9 + length
                        last.start, last.end = min(last.start, t), max(last.end, t)
                    else:
                        self._chunks.append(_Chunk(pos, 9 + length, t, t, None, {}, 0, raw=True))
            except (ValueError, UnicodeDecodeError, struct.error):
                problem = f"corrupted record at byte {pos}"
                break
            pos = end
        if problem is not None:
            if strict:
                raise self._err(f"{problem}; try --recover to read the intact part")
            self.damage.append(problem)

    def _verify_chunks(self) -> None:
        """Decode every chunk once (files scanned without a chunk index, and recovery): learn
        the channels of each chunk and any schema/channel defined inside chunks, note damaged
        chunks (when recovering), count the intact messages."""
        total = 0
        counts: dict[int, int] = {}
        for i, c in enumerate(self._chunks):
            cm = self._load(i)
            if cm is None:
                continue
            for op, body in cm.definitions:  # schemas and channels defined inside chunks
                try:
                    (self._add_schema if op == OP_SCHEMA else self._add_channel)(FieldReader(body))
                except (ValueError, UnicodeDecodeError, struct.error):
                    self.damage.append(f"unreadable {'schema' if op == OP_SCHEMA else 'channel'} record")
            ids, n = np.unique(cm.chans, return_counts=True)
            c.channels = frozenset(int(x) for x in ids)
            for cid, k in zip(ids, n, strict=True):
                counts[int(cid)] = counts.get(int(cid), 0) + int(k)
            total += len(cm.chans)
        self._counts = counts
        self.recovered_messages = total

    # context manager -------------------------------------------------------------------------
    def __enter__(self) -> McapReader:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    # chunks --------------------------------------------------------------------------------
    def _load(self, i: int) -> ChunkMessages | None:
        """Read, check and decompress chunk ``i``; None if damaged and recovering."""
        if i in self._bad_chunks:
            return None
        c = self._chunks[i]
        try:
            return self._load_chunk(c)
        except ValueError as exc:
            problem = f"chunk at byte {c.offset} is corrupted ({exc})"
            if not self.recover:
                raise self._err(problem) from None
            self._bad_chunks.add(i)
            self.damage.append(problem)
            return None

    def _load_chunk(self, c: _Chunk) -> ChunkMessages:
        self._f.seek(c.offset)
        rec = self._f.read(c.length)
        if len(rec) != c.length:
            raise ValueError("file ends inside the chunk")
        if c.raw:
            cm = ChunkMessages(rec)
            if cm.status:
                raise ValueError(f"bad record framing at byte {c.offset + cm.status - 1}")
            return cm
        b = FieldReader(rec)
        if b.u("B") != OP_CHUNK:
            raise ValueError("no chunk record at the indexed offset")
        length = b.u("Q")
        if 9 + length > c.length:
            raise ValueError("chunk length exceeds the record")
        b.u("Q")
        b.u("Q")
        usize = b.u("Q")
        crc = b.u("I")
        compression = b.s()
        dlen = b.u("Q")
        if b.pos + dlen > len(rec):
            raise ValueError("chunk data runs past its record")
        data = memoryview(rec)[b.pos : b.pos + dlen]
        try:
            if compression == "zstd":
                raw: Any = _zstd_decompressor().decompress(data, max_output_size=usize)
            elif compression == "lz4":
                import lz4.frame

                raw = lz4.frame.decompress(bytes(data))
            elif compression == "":
                raw = data
            else:
                raise ValueError(f"unsupported compression {compression!r}")
        except ValueError:
            raise
        except Exception as exc:  # zstd/lz4 raise their own error types
            raise ValueError(f"cannot decompress: {exc}") from None
        if len(raw) != usize:
            raise ValueError(f"decompressed to {len(raw)} bytes, expected {usize}")
        if crc != 0 and zlib.crc32(raw) != crc:
            raise ValueError("CRC mismatch")
        cm = ChunkMessages(raw)
        if cm.status:
            raise ValueError(f"bad record framing at byte {cm.status - 1} of the chunk")
        return cm

    def _chunk_order(self, cids: set[int]) -> list[int]:
        """Indices of the (intact) chunks that may hold any channel of ``cids``, in time order."""
        out = [
            i
            for i, c in enumerate(self._chunks)
            if i not in self._bad_chunks and (c.channels is None or c.channels & cids)
        ]
        out.sort(key=lambda i: (self._chunks[i].start, self._chunks[i].offset))
        return out

    def _raw_chunk_record(self, c: _Chunk) -> tuple[bytes, int, int, str, int, int] | None:
        """The whole Chunk record of ``c`` as it is in the file, with its message start/end
        time (ns), compression, compressed and uncompressed size; None if it is not a
        well-formed chunk record (the caller then decodes it, which reports the damage)."""
        if c.raw:
            return None
        self._f.seek(c.offset)
        rec = self._f.read(c.length)
        if len(rec) != c.length or len(rec) < 9 + 8 * 3 + 4 + 4 + 8 or rec[0] != OP_CHUNK:
            return None
        try:
            b = FieldReader(rec, 1)
            if 9 + b.u("Q") != len(rec):
                return None
            start, end, usize, _crc = b.u("Q"), b.u("Q"), b.u("Q"), b.u("I")
            compression = b.s()
            csize = b.u("Q")
        except (ValueError, UnicodeDecodeError):
            return None
        if b.pos + csize != len(rec) or start > end:
            return None
        return rec, start, end, compression, csize, usize

    def _message_index_records(self, c: _Chunk) -> tuple[bytes, dict[int, int], dict[int, int]] | None:
        """The Message Index records after chunk ``c`` as they are in the file, each channel's
        record offset within them and its message count; None when absent or inconsistent
        with the chunk index."""
        if not c.mi_offsets or c.channels is None:
            return None
        start = min(c.mi_offsets.values())
        self._f.seek(start)
        data = self._f.read(c.mi_length)
        if len(data) != c.mi_length:
            return None
        rel: dict[int, int] = {}
        counts: dict[int, int] = {}
        pos = 0
        while pos < len(data):
            if pos + 15 > len(data):
                return None
            op, length, cid, nbytes = struct.unpack_from("<BQHI", data, pos)
            if op != OP_MESSAGE_INDEX or length != 6 + nbytes or pos + 9 + length > len(data) or nbytes % 16:
                return None
            if c.mi_offsets.get(cid) != start + pos or cid in rel:
                return None
            rel[cid] = pos
            counts[cid] = nbytes // 16
            pos += 9 + length
        if set(rel) != set(c.channels):
            return None
        return data, rel, counts

    def _chunks_of(self, cid: int, start_ns: int = 0, end_ns: int | None = None) -> list[int]:
        out = [
            i
            for i, c in enumerate(self._chunks)
            if (c.channels is None or cid in c.channels)
            and c.end >= start_ns
            and (end_ns is None or c.start < end_ns)
        ]
        out.sort(key=lambda i: (self._chunks[i].start, self._chunks[i].offset))
        return out

    def _select(
        self, cm: ChunkMessages, cid: int, start_ns: int = 0, end_ns: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(message indices in log-time order, their log times ns) of channel ``cid`` in a chunk,
        restricted to ``start_ns <= t < end_ns``."""
        idx = cm.select(cid)
        lt = cm.times[idx]
        if len(lt) > 1 and np.any(lt[1:] < lt[:-1]):
            order = np.argsort(lt, kind="stable")
            idx, lt = idx[order], lt[order]
        if start_ns > 0 or end_ns is not None:
            a = int(np.searchsorted(lt, np.uint64(start_ns), side="left"))
            b = len(lt) if end_ns is None else int(np.searchsorted(lt, np.uint64(end_ns), side="left"))
            idx, lt = idx[a:b], lt[a:b]
        return idx, lt

    def _fixed_of(self, ch: _ChannelRec) -> Any:
        schema = self.schemas.get(ch.schema_id)
        if schema is None or schema.encoding != "protobuf" or ch.message_encoding != "protobuf":
            return None
        if schema.name not in _known_schemas():
            return None
        return fixed_layout(schema.name)

    def _records(
        self, cm: ChunkMessages, idx: np.ndarray, ch: _ChannelRec, layout: Any, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Records of messages ``idx`` (fast path, else the protobuf decoder), into ``out`` if given."""
        recs = cm.decode_fixed(layout, idx, out)
        if recs is None:
            recs = self._decode_protobuf(cm, idx, ch, layout)
            if out is not None:
                out[:] = recs
                recs = out
        return recs

    def _decode(self, cm: ChunkMessages, cid: int) -> tuple[np.ndarray, Any, list[bytes] | None]:
        """(log_time ns, records or None, payloads or None) of channel ``cid`` in a chunk, time order."""
        idx, log_time = self._select(cm, cid)
        ch = self.channels[cid]
        layout = self._fixed_of(ch)
        if layout is not None:
            return log_time, self._records(cm, idx, ch, layout), None
        return log_time, None, [cm.payload(int(i)) for i in idx]

    def _copy_messages(self, cm: ChunkMessages, cid: int) -> tuple[np.ndarray, Any, list[bytes] | None]:
        """Like :meth:`_decode`, for copying: records only when every message has our fixed
        layout (so re-encoding gives the same bytes), else the raw payloads."""
        idx, log_time = self._select(cm, cid)
        layout = self._fixed_of(self.channels[cid])
        if layout is not None:
            recs = cm.decode_fixed(layout, idx)
            if recs is not None:
                return log_time, recs, None
        return log_time, None, [cm.payload(int(i)) for i in idx]

    def _decode_protobuf(
        self, cm: ChunkMessages, idx: np.ndarray, ch: _ChannelRec, layout: Any
    ) -> np.ndarray:
        """Slow path for messages not in the fixed layout (another writer; zero fields omitted)."""
        decode = self._decoder(ch)
        out = np.zeros(len(idx), dtype=layout.dtype)
        for k, i in enumerate(idx):
            try:
                msg = decode(cm.payload(int(i)))
            except Exception as exc:
                raise self._err(
                    f"channel {ch.topic}: message does not decode as {layout.schema_name}: {exc}"
                ) from None
            try:
                out[k] = tuple(getattr(msg, name) for name in layout.dtype.names)
            except (AttributeError, TypeError, ValueError, OverflowError) as exc:
                raise self._err(
                    f"channel {ch.topic}: schema {layout.schema_name} in the file differs from ours ({exc})"
                ) from None
        return out

    def _decoder(self, ch: _ChannelRec) -> Any:
        if not hasattr(self, "_decoders"):
            self._decoders: dict[int, Any] = {}
        if ch.id not in self._decoders:
            from mcap.records import Schema
            from mcap_protobuf.decoder import DecoderFactory

            s = self.schemas.get(ch.schema_id)
            if s is None or s.encoding != "protobuf" or ch.message_encoding != "protobuf":
                raise self._err(f"channel {ch.topic}: not a protobuf channel (cannot decode)")
            try:
                dec = DecoderFactory().decoder_for(
                    "protobuf", Schema(id=s.id, name=s.name, encoding=s.encoding, data=s.data)
                )
            except Exception as exc:  # protobuf DecodeError, TypeError from a broken descriptor
                raise self._err(
                    f"channel {ch.topic}: schema {s.name} is not a valid descriptor set ({exc})"
                ) from None
            if dec is None:
                raise self._err(f"channel {ch.topic}: no decoder for schema {s.name}")
            self._decoders[ch.id] = dec
        return self._decoders[ch.id]

    def _iter_channel(self, cid: int) -> Iterator[tuple[np.ndarray, Any, list[bytes] | None]]:
        """Per chunk: (log_time ns, records, None) of a fixed-layout channel ``cid``, or
        (log_time ns, None, raw message payloads) of any other channel; time order."""
        for i in self._chunks_of(cid):
            cm = self._load(i)
            if cm is None:
                continue
            log_time, recs, payloads = self._decode(cm, cid)
            if len(log_time):
                yield log_time, recs, payloads

    # public API ----------------------------------------------------------------------------
    def _channel_for(self, topic: str) -> _ChannelRec:
        for ch in self.channels.values():
            if ch.topic == topic:
                return ch
        have = sorted({c.topic for c in self.channels.values()})
        raise InputError(f"{self.path}: no channel {topic}; the file has {', '.join(have) or 'no channels'}")

    def _schema_of(self, ch: _ChannelRec) -> _Schema:
        s = self.schemas.get(ch.schema_id)
        if s is None:
            raise self._err(f"channel {ch.topic} refers to a missing schema {ch.schema_id}")
        return s

    def topics(self) -> dict[str, ChannelInfo]:
        """Every channel: topic -> :class:`ChannelInfo` (count, first and last log time, s)."""
        if self._info is not None:
            return self._info
        counts: dict[int, int] = {}
        first: dict[int, int] = {}
        last: dict[int, int] = {}

        def note(cid: int, n: int, t0: int, t1: int) -> None:
            counts[cid] = counts.get(cid, 0) + n
            first[cid] = min(first.get(cid, t0), t0)
            last[cid] = max(last.get(cid, t1), t1)

        for i, c in enumerate(self._chunks):
            if i in self._bad_chunks:
                continue
            if c.channels is not None and len(c.channels) == 1 and self._counts is not None:
                (cid,) = c.channels
                note(cid, 0, c.start, c.end)
                continue
            times = self._message_index(c) if c.mi_offsets else None
            if times is None:
                cm = self._load(i)
                if cm is None:
                    continue
                times = {}
                for cid in np.unique(cm.chans):
                    times[int(cid)] = cm.times[cm.chans == cid]
            for cid, t in times.items():
                if len(t):
                    note(cid, len(t), int(t.min()), int(t.max()))
        if self._counts is not None:
            counts = {cid: self._counts.get(cid, counts.get(cid, 0)) for cid in counts}
        info: dict[str, ChannelInfo] = {}
        for cid, ch in self.channels.items():  # file order: the order the channels were created
            s = self.schemas.get(ch.schema_id)
            n = counts.get(cid, 0)
            info[ch.topic] = ChannelInfo(
                topic=ch.topic,
                schema_name=s.name if s else "",
                count=n,
                start_s=first[cid] / 1e9 if cid in first else float("nan"),
                end_s=last[cid] / 1e9 if cid in last else float("nan"),
            )
        self._info = info
        self._ns_range = {cid: (first[cid], last[cid]) for cid in first}
        return info

    def _message_index(self, c: _Chunk) -> dict[int, np.ndarray] | None:
        """Log times per channel from a chunk's message index records (None if unreadable)."""
        start = min(c.mi_offsets.values())
        self._f.seek(start)
        data = self._f.read(c.mi_length)
        out: dict[int, np.ndarray] = {}
        pos = 0
        try:
            while pos + 15 <= len(data):
                op, length, cid, nbytes = struct.unpack_from("<BQHI", data, pos)
                if op != OP_MESSAGE_INDEX or pos + 9 + length > len(data) or nbytes % 16:
                    return None
                pairs = np.frombuffer(data, dtype="<u8", count=nbytes // 8, offset=pos + 15)
                out[cid] = pairs[0::2].astype(np.uint64)
                pos += 9 + length
        except (struct.error, ValueError):
            return None
        if set(out) != set(c.mi_offsets):
            return None
        return out

    def read(self, topic: str, start_s: float | None = None, end_s: float | None = None) -> np.ndarray:
        """All records of a fixed-layout channel with ``start_s <= log time < end_s`` (s), time order."""
        ch = self._channel_for(topic)
        layout = self._layout(ch)
        start_ns = 0 if start_s is None else max(0, int(round(start_s * 1e9)))
        end_ns = None if end_s is None else max(0, int(round(end_s * 1e9)))
        # decode chunk by chunk straight into one output array (np.empty is lazily committed)
        capacity = max(self.topics()[topic].count, 1)
        out = np.empty(capacity, dtype=layout.dtype)
        times = np.empty(capacity, dtype=np.uint64)
        pos = 0
        for i in self._chunks_of(ch.id, start_ns, end_ns):
            cm = self._load(i)
            if cm is None:
                continue
            idx, lt = self._select(cm, ch.id, start_ns, end_ns)
            k = len(idx)
            if pos + k > len(out):  # statistics undercounted (another writer): grow
                grow = max(pos + k, 2 * len(out))
                out = np.concatenate([out[:pos], np.empty(grow - pos, dtype=layout.dtype)])
                times = np.concatenate([times[:pos], np.empty(grow - pos, dtype=np.uint64)])
            self._records(cm, idx, ch, layout, out[pos : pos + k])
            times[pos : pos + k] = lt
            pos += k
        out, times = out[:pos], times[:pos]
        if pos > 1 and np.any(times[1:] < times[:-1]):
            out = out[np.argsort(times, kind="stable")]
        elif pos < capacity // 2:
            out = out.copy()
        return out

    def _layout(self, ch: _ChannelRec) -> Any:
        s = self._schema_of(ch)
        if s.encoding != "protobuf" or ch.message_encoding != "protobuf":
            raise InputError(
                f"{self.path}: channel {ch.topic} is encoded as {ch.message_encoding!r} with a "
                f"{s.encoding!r} schema, not protobuf"
            )
        layout = fixed_layout(s.name) if s.name in _known_schemas() else None
        if layout is None:
            raise KinsError(
                f"{self.path}: channel {ch.topic} (schema {s.name}) has no fixed layout; use read_messages"
            )
        return layout

    def read_messages(self, topic: str) -> list[dict[str, Any]]:
        """Every message of ``topic`` (any protobuf schema) as a dict of fields, time order."""
        ch = self._channel_for(topic)
        out: list[dict[str, Any]] = []
        for _, recs, payloads in self._iter_channel(ch.id):
            if recs is not None:
                names = recs.dtype.names
                out.extend({n: r[n].item() for n in names} for r in recs)
            else:
                decode = self._decoder(ch)
                for p in payloads or []:
                    try:
                        out.append(message_to_dict(decode(p)))
                    except Exception as exc:  # protobuf DecodeError
                        raise self._err(f"channel {ch.topic}: a message does not decode ({exc})") from None
        return out

    def iter_blocks(
        self, topics: list[str] | tuple[str, ...], block_s: float = 10.0
    ) -> Iterator[tuple[float, float, dict[str, np.ndarray]]]:
        """Time-ordered windows ``[t0, t1)`` (s) of ``block_s`` across channels.

        Yields ``(t0, t1, {topic: records})`` from the first message of the channels to the
        last, every window (possibly with empty arrays), records in time order.  Memory is
        bounded: chunks are decoded as the windows reach them and dropped once consumed.
        """
        if block_s <= 0:
            raise KinsError(f"block length must be positive, got {block_s} s")
        missing = [t for t in topics if t not in {c.topic for c in self.channels.values()}]
        if missing:
            have = sorted({c.topic for c in self.channels.values()})
            raise InputError(f"{self.path}: no channel {', '.join(missing)}; the file has {', '.join(have)}")
        chans = {t: self._channel_for(t) for t in topics}
        layouts = {t: self._layout(ch) for t, ch in chans.items()}
        self.topics()
        ranges = [self._ns_range[ch.id] for ch in chans.values() if ch.id in self._ns_range]
        if not ranges:
            return
        first_ns = min(r[0] for r in ranges)
        last_ns = max(r[1] for r in ranges)
        block_ns = max(1, int(round(block_s * 1e9)))
        wanted = {ch.id: t for t, ch in chans.items()}
        order = sorted(
            (i for i, c in enumerate(self._chunks) if c.channels is None or c.channels & set(wanted)),
            key=lambda i: (self._chunks[i].start, self._chunks[i].offset),
        )
        nxt = 0
        # active pieces: [topic, log_time, records, cursor]
        active: list[list[Any]] = []
        k = 0
        while True:
            t0 = first_ns + k * block_ns
            if t0 > last_ns:
                break
            t1 = t0 + block_ns
            while nxt < len(order) and self._chunks[order[nxt]].start < t1:
                cm = self._load(order[nxt])
                nxt += 1
                if cm is None:
                    continue
                for cid, topic in wanted.items():
                    lt, recs, _ = self._decode(cm, cid)
                    if len(lt):
                        active.append([topic, lt, recs, 0])
            parts: dict[str, list[np.ndarray]] = {t: [] for t in topics}
            ptimes: dict[str, list[np.ndarray]] = {t: [] for t in topics}
            for piece in active:
                topic, lt, recs, cur = piece
                stop = int(np.searchsorted(lt, np.uint64(t1), side="left"))
                if stop > cur:
                    parts[topic].append(recs[cur:stop])
                    ptimes[topic].append(lt[cur:stop])
                    piece[3] = stop
            active = [p for p in active if p[3] < len(p[1])]
            block: dict[str, np.ndarray] = {}
            for t in topics:
                if not parts[t]:
                    block[t] = np.empty(0, dtype=layouts[t].dtype)
                elif len(parts[t]) == 1:
                    block[t] = parts[t][0]
                else:
                    recs = np.concatenate(parts[t])
                    lt = np.concatenate(ptimes[t])
                    block[t] = recs[np.argsort(lt, kind="stable")]
            yield t0 / 1e9, t1 / 1e9, block
            k += 1

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records: name -> {key: value} (later records of the same name win)."""
        out: dict[str, dict[str, str]] = {}
        for off, length in self._metadata_pos:
            self._f.seek(off)
            rec = self._f.read(length)
            try:
                b = FieldReader(rec)
                if b.u("B") != OP_METADATA:
                    raise ValueError("not a metadata record")
                b.u("Q")
                name = b.s()
                out[name] = b.smap()
            except (ValueError, UnicodeDecodeError, struct.error):
                if not self.recover:
                    raise self._err(f"corrupted metadata record at byte {off}") from None
                self.damage.append(f"corrupted metadata record at byte {off}")
        return out


def _known_schemas() -> set[str]:
    from kinsreplay.channels import _SCHEMA_MODULES

    return set(_SCHEMA_MODULES)


__all__ = ["ChannelInfo", "McapReader"]


@cache
def _zstd_decompressor() -> Any:
    import zstandard

    return zstandard.ZstdDecompressor()
