"""MCAP writer: chunked, zstd-compressed, with message indexes, chunk indexes, statistics and
metadata indexes in the summary (MCAP specification, https://mcap.dev/spec).

Each channel buffers its messages and emits a chunk of its own when the buffer reaches
``chunk_size`` uncompressed bytes (so memory stays bounded however long the recording);
chunks of different channels overlap in time, which MCAP readers resolve through the chunk
index.  Fixed-layout channels (``kinsreplay.channels.record_dtype`` not None) are encoded in
bulk by :mod:`kinsreplay.store._fixed_layout`; other schemas are serialized by the protobuf
library.  Schemas are FileDescriptorSets (schema encoding ``protobuf``), message encoding
``protobuf``, so Foxglove, Rerun and the ``mcap`` library's protobuf decoder read the files.

The file is written under a temporary name (:func:`kinsreplay.fileio.atomic_output`) and
renamed only when the summary and footer are complete.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, BinaryIO

import numpy as np

from kinsreplay import __version__
from kinsreplay.channels import _SCHEMA_MODULES, CHANNEL_SCHEMAS, message_class
from kinsreplay.errors import KinsError
from kinsreplay.fileio import atomic_output
from kinsreplay.store._fixed_layout import OPCODE_MESSAGE, encode_messages, log_times_ns
from kinsreplay.store._format import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    OP_SUMMARY_OFFSET,
    byte_array,
    record,
    string,
    string_map,
)
from kinsreplay.store._records import check_times, coerce_records
from kinsreplay.store.schemas import FixedLayout, file_descriptor_set, fixed_layout, message_to_dict

#: default chunk size, uncompressed bytes
DEFAULT_CHUNK_SIZE = 4 * 1024 * 1024


@dataclass
class _Channel:
    id: int
    topic: str
    schema_id: int
    schema_name: str
    layout: FixedLayout | None
    sequence: int = 0
    count: int = 0
    # pending fixed-layout records and their log times
    pending: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    pending_n: int = 0
    # pending raw messages (log_time ns, payload)
    raw: list[tuple[int, bytes]] = field(default_factory=list)
    raw_bytes: int = 0


@dataclass
class _ChunkIndex:
    start: int
    end: int
    offset: int
    length: int
    mi_offsets: dict[int, int]
    mi_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


class McapWriter:
    """Write an MCAP file of KINS channels.

    Usage::

        with McapWriter("out.mcap", metadata={"kins-replay": {"command": "..."}}) as w:
            w.write_records("/imu", imu_records)            # numpy records, many calls OK
            w.write_messages("/replay/events", [{"time_s": 1.0, "kind": "x", "detail": ""}], [1.0])

    Args:
        path: final file path; written under a temporary name and renamed on a clean exit.
        metadata: metadata records (name -> {key: value}) written at the start.
        chunk_size: target uncompressed chunk size, bytes.
        compression: ``"zstd"`` (default), ``"lz4"`` or ``""`` (none).
        level: zstd compression level.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: dict[str, dict[str, str]] | None = None,
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        level: int = 1,
    ) -> None:
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"unsupported compression {compression!r}")
        self.path = os.fspath(path)
        self._chunk_size = max(1024, int(chunk_size))
        self._compression = compression
        self._level = level
        self._initial_metadata = dict(metadata or {})
        self._f: BinaryIO | None = None
        self._ctx: Any = None
        self._pos = 0
        self._crc = 0
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._schema_records: list[bytes] = []
        self._channels: dict[str, _Channel] = {}
        self._channel_records: list[bytes] = []
        self._chunks: list[_ChunkIndex] = []
        self._metadata_index: list[tuple[int, int, str]] = []
        self._start = None
        self._end = None
        self._closed = False
        if compression == "zstd":
            import zstandard

            self._zstd = zstandard.ZstdCompressor(level=level)

    # context manager -------------------------------------------------------------------
    def __enter__(self) -> McapWriter:
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort(exc_type, exc, tb)

    def open(self) -> None:
        """Open the temporary file and write the MCAP magic, header and initial metadata."""
        self._ctx = atomic_output(self.path)
        tmp = self._ctx.__enter__()
        try:
            self._f = open(tmp, "wb", buffering=1024 * 1024)  # noqa: SIM115 - closed in close()
        except OSError as exc:
            self._ctx.__exit__(type(exc), exc, None)
            raise KinsError(f"{self.path}: cannot write: {exc.strerror}") from exc
        self._write(MAGIC)
        self._write(record(OP_HEADER, string("") + string(f"kins-replay {__version__}")))
        for name, values in self._initial_metadata.items():
            self.add_metadata(name, values)

    def abort(self, exc_type: Any = None, exc: Any = None, tb: Any = None) -> None:
        """Drop the partial file (after an error)."""
        if self._closed:
            return
        self._closed = True
        if self._f is not None:
            self._f.close()
        if self._ctx is not None:
            err = exc if exc is not None else KinsError("aborted")
            try:
                self._ctx.__exit__(type(err), err, tb)
            except BaseException as e:
                if e is not err:
                    raise

    # low level ---------------------------------------------------------------------------
    def _write(self, data: bytes | memoryview) -> None:
        if self._f is None:
            if self._closed:
                raise RuntimeError(f"{self.path}: McapWriter is already closed")
            self.open()  # used without a with-block: open on first write, close() finishes
            assert self._f is not None
        self._f.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    def _schema_id(self, name: str, encoding: str, data: bytes) -> int:
        key = (name, encoding, data)
        if key not in self._schemas:
            sid = len(self._schemas) + 1
            self._schemas[key] = sid
            rec = record(
                OP_SCHEMA, struct.pack("<H", sid) + string(name) + string(encoding) + byte_array(data)
            )
            self._schema_records.append(rec)
            self._write(rec)
        return self._schemas[key]

    def _channel(
        self,
        topic: str,
        schema: str | None,
        *,
        schema_data: tuple[str, bytes] | None = None,
        message_encoding: str = "protobuf",
    ) -> _Channel:
        if not isinstance(topic, str) or not topic:
            raise KinsError(f"invalid topic {topic!r}")
        name = schema or CHANNEL_SCHEMAS.get(topic)
        if name is None:
            raise KinsError(
                f"{topic}: unknown channel; pass schema= (known channels: {sorted(CHANNEL_SCHEMAS)})"
            )
        ch = self._channels.get(topic)
        if ch is not None:
            if ch.schema_name != name:
                raise KinsError(f"{topic}: channel already written with schema {ch.schema_name}, not {name}")
            return ch
        if schema_data is None:
            try:
                message_class(name)
            except KeyError:
                raise KinsError(f"{topic}: unknown schema {name!r}") from None
            encoding, data = "protobuf", file_descriptor_set(name)
        else:
            encoding, data = schema_data
        sid = self._schema_id(name, encoding, data)
        cid = len(self._channels) + 1
        rec = record(
            OP_CHANNEL,
            struct.pack("<HH", cid, sid) + string(topic) + string(message_encoding) + string_map({}),
        )
        self._channel_records.append(rec)
        self._write(rec)
        ours = encoding == "protobuf" and message_encoding == "protobuf" and name in _SCHEMA_MODULES
        layout = fixed_layout(name) if ours else None
        ch = _Channel(id=cid, topic=topic, schema_id=sid, schema_name=name, layout=layout)
        self._channels[topic] = ch
        return ch

    # public API --------------------------------------------------------------------------
    def write_records(self, topic: str, records: Any, schema: str | None = None) -> None:
        """Append fixed-layout records to ``topic``.

        Args:
            topic: channel name, e.g. ``"/imu"``.
            records: structured array of ``channel_dtype(topic)`` or a dict of equal-length
                columns (missing float columns NaN; ``time_s`` and integer columns required).
                ``time_s`` (s, >= 0) gives the MCAP log time ``round(time_s * 1e9)`` ns.
            schema: schema name, for a topic not in :data:`kinsreplay.channels.CHANNEL_SCHEMAS`.
        """
        ch = self._channel(topic, schema)
        if ch.layout is None:
            raise KinsError(f"{topic}: schema {ch.schema_name} has no fixed layout; use write_messages")
        recs = coerce_records(topic, records, ch.layout.dtype)
        if len(recs) == 0:
            return
        self._append_fixed(ch, recs, log_times_ns(recs["time_s"]))

    def write_messages(
        self, topic: str, messages: Sequence[Any], times_s: Iterable[float], schema: str | None = None
    ) -> None:
        """Append messages (dicts or protobuf messages) at ``times_s`` (s, >= 0) to ``topic``.

        For variable-layout schemas (``kins.ReplayEvent``, ``foxglove.LocationFix``); dicts are
        passed to the message constructor (nested messages as dicts).  Fixed-layout schemas are
        accepted too and written with their fixed layout.
        """
        ch = self._channel(topic, schema)
        messages = list(messages)
        t = check_times(topic, list(times_s), len(messages))
        if not messages:
            return
        if ch.schema_name not in _SCHEMA_MODULES:
            raise KinsError(
                f"{topic}: schema {ch.schema_name} is not a kins-replay schema; cannot write to it"
            )
        cls = message_class(ch.schema_name)
        if ch.layout is not None:
            rows = [message_to_dict(m) if isinstance(m, cls) else m for m in messages]
            for i, r in enumerate(rows):
                if not isinstance(r, Mapping):
                    raise KinsError(
                        f"{topic}: message {i} is a {type(r).__name__}, not a dict or {ch.schema_name}"
                    )
            cols = {k: [r.get(k, np.nan) for r in rows] for k in rows[0]}
            for i, r in enumerate(rows):
                if set(r) != set(rows[0]):
                    raise KinsError(
                        f"{topic}: message {i} has fields {sorted(r)}, message 0 has {sorted(rows[0])}"
                    )
            recs = coerce_records(topic, cols, ch.layout.dtype)
            self._append_fixed(ch, recs, log_times_ns(t))
            return
        payloads = []
        for i, m in enumerate(messages):
            if isinstance(m, cls):
                msg = m
            elif isinstance(m, Mapping):
                try:
                    msg = cls(**m)
                except (TypeError, ValueError, AttributeError) as exc:
                    raise KinsError(
                        f"{topic}: message {i} does not fit schema {ch.schema_name}: {exc}"
                    ) from None
            else:
                raise KinsError(
                    f"{topic}: message {i} is a {type(m).__name__}, not a dict or {ch.schema_name}"
                )
            payloads.append(msg.SerializeToString())
        self._append_raw(ch, log_times_ns(t).tolist(), payloads)

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """Write a metadata record ``name`` with string keys and values."""
        bad = [k for k, v in values.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise KinsError(f"metadata {name!r}: keys and values must be strings (bad: {bad})")
        rec = record(OP_METADATA, string(name) + string_map(values))
        self._metadata_index.append((self._pos, len(rec), name))
        self._write(rec)

    def copy_channels(self, reader: Any, topics: Iterable[str]) -> None:
        """Copy whole channels from an open :class:`~kinsreplay.store.McapReader`, chunk by
        chunk (bounded memory), keeping their schemas, log times and message bytes."""
        for topic in topics:
            if topic in self._channels:
                raise KinsError(f"{self.path}: channel {topic} is already written; cannot copy it again")
            src = reader._channel_for(topic)
            schema = reader._schema_of(src)
            ch = self._channel(
                topic,
                schema.name,
                schema_data=(schema.encoding, schema.data),
                message_encoding=src.message_encoding,
            )
            for log_time, records, payloads in reader._iter_channel(src.id):
                if records is not None and ch.layout is not None and records.dtype == ch.layout.dtype:
                    self._append_fixed(ch, records, log_time)
                else:
                    self._append_raw(ch, log_time.tolist(), payloads)

    # chunking ------------------------------------------------------------------------------
    def _append_fixed(self, ch: _Channel, recs: np.ndarray, log_time: np.ndarray) -> None:
        assert ch.layout is not None
        per_chunk = max(1, self._chunk_size // (ch.layout.payload_size + 31))
        ch.pending.append((recs, log_time))
        ch.pending_n += len(recs)
        if ch.pending_n >= per_chunk:
            allr = np.concatenate([p[0] for p in ch.pending]) if len(ch.pending) > 1 else ch.pending[0][0]
            allt = np.concatenate([p[1] for p in ch.pending]) if len(ch.pending) > 1 else ch.pending[0][1]
            n_full = (len(allr) // per_chunk) * per_chunk
            for s in range(0, n_full, per_chunk):
                self._flush_fixed(ch, allr[s : s + per_chunk], allt[s : s + per_chunk])
            rest = len(allr) - n_full
            ch.pending = [(allr[n_full:].copy(), allt[n_full:].copy())] if rest else []
            ch.pending_n = rest

    def _flush_fixed(self, ch: _Channel, recs: np.ndarray, log_time: np.ndarray) -> None:
        assert ch.layout is not None
        data = encode_messages(ch.layout, recs, log_time, ch.id, ch.sequence)
        size = ch.layout.payload_size + 31
        offsets = np.arange(len(recs), dtype=np.uint64) * np.uint64(size)
        ch.sequence += len(recs)
        ch.count += len(recs)
        self._write_chunk(data, {ch.id: (log_time, offsets)})

    def _append_raw(self, ch: _Channel, log_times: list[int], payloads: list[bytes]) -> None:
        for t, p in zip(log_times, payloads, strict=True):
            ch.raw.append((int(t), p))
            ch.raw_bytes += len(p) + 31
            if ch.raw_bytes >= self._chunk_size:
                self._flush_raw(ch)

    def _flush_raw(self, ch: _Channel) -> None:
        if not ch.raw:
            return
        parts = []
        offsets = np.empty(len(ch.raw), dtype=np.uint64)
        times = np.empty(len(ch.raw), dtype=np.uint64)
        pos = 0
        for i, (t, p) in enumerate(ch.raw):
            rec = (
                struct.pack("<BQHIQQ", OPCODE_MESSAGE, 22 + len(p), ch.id, ch.sequence & 0xFFFFFFFF, t, t) + p
            )
            ch.sequence += 1
            parts.append(rec)
            offsets[i] = pos
            times[i] = t
            pos += len(rec)
        ch.count += len(ch.raw)
        ch.raw = []
        ch.raw_bytes = 0
        self._write_chunk(np.frombuffer(b"".join(parts), dtype=np.uint8), {ch.id: (times, offsets)})

    def _compress(self, data: np.ndarray) -> bytes | memoryview:
        if self._compression == "zstd":
            return self._zstd.compress(data)
        if self._compression == "lz4":
            import lz4.frame

            return lz4.frame.compress(data.tobytes())
        return memoryview(data)

    def _write_chunk(self, data: np.ndarray, index: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        crc = zlib.crc32(data)
        comp = self._compress(data)
        start = min(int(t.min()) for t, _ in index.values())
        end = max(int(t.max()) for t, _ in index.values())
        head = (
            struct.pack("<QQQI", start, end, len(data), crc)
            + string(self._compression)
            + struct.pack("<Q", len(comp))
        )
        chunk_offset = self._pos
        self._write(struct.pack("<BQ", OP_CHUNK, len(head) + len(comp)))
        self._write(head)
        self._write(comp)
        chunk_length = self._pos - chunk_offset
        mi_offsets: dict[int, int] = {}
        mi_start = self._pos
        for cid, (times, offsets) in index.items():
            order = np.argsort(times, kind="stable")
            pairs = np.empty((len(times), 2), dtype="<u8")
            pairs[:, 0] = times[order]
            pairs[:, 1] = offsets[order]
            body = pairs.tobytes()
            mi_offsets[cid] = self._pos
            self._write(struct.pack("<BQHI", OP_MESSAGE_INDEX, 6 + len(body), cid, len(body)))
            self._write(body)
        self._chunks.append(
            _ChunkIndex(
                start=start,
                end=end,
                offset=chunk_offset,
                length=chunk_length,
                mi_offsets=mi_offsets,
                mi_length=self._pos - mi_start,
                compression=self._compression,
                compressed_size=len(comp),
                uncompressed_size=len(data),
            )
        )
        self._start = start if self._start is None else min(self._start, start)
        self._end = end if self._end is None else max(self._end, end)

    # finishing -----------------------------------------------------------------------------
    def close(self) -> None:
        """Flush every channel, write the summary and footer, and rename to the final path."""
        if self._closed:
            return
        try:
            for ch in self._channels.values():
                if ch.pending:
                    allr = np.concatenate([p[0] for p in ch.pending])
                    allt = np.concatenate([p[1] for p in ch.pending])
                    ch.pending, ch.pending_n = [], 0
                    self._flush_fixed(ch, allr, allt)
                self._flush_raw(ch)
            self._write(record(OP_DATA_END, struct.pack("<I", self._crc)))
            self._write_summary()
            assert self._f is not None
            self._f.close()
        except BaseException as exc:
            self.abort(type(exc), exc, exc.__traceback__)
            raise
        self._closed = True
        self._ctx.__exit__(None, None, None)

    def _write_summary(self) -> None:
        summary_start = self._pos
        self._crc = 0  # from here on: the summary CRC
        groups: list[tuple[int, int, int]] = []

        def group(opcode: int, records: list[bytes]) -> None:
            if not records:
                return
            start = self._pos
            for r in records:
                self._write(r)
            groups.append((opcode, start, self._pos - start))

        group(OP_SCHEMA, self._schema_records)
        group(OP_CHANNEL, self._channel_records)
        counts = b"".join(struct.pack("<HQ", ch.id, ch.count) for ch in self._channels.values())
        stats = (
            struct.pack(
                "<QHIIIIQQ",
                sum(ch.count for ch in self._channels.values()),
                len(self._schemas),
                len(self._channels),
                0,
                len(self._metadata_index),
                len(self._chunks),
                self._start or 0,
                self._end or 0,
            )
            + struct.pack("<I", len(counts))
            + counts
        )
        group(OP_STATISTICS, [record(OP_STATISTICS, stats)])
        chunk_records = []
        for c in self._chunks:
            mi = b"".join(struct.pack("<HQ", cid, off) for cid, off in c.mi_offsets.items())
            body = (
                struct.pack("<QQQQ", c.start, c.end, c.offset, c.length)
                + struct.pack("<I", len(mi))
                + mi
                + struct.pack("<Q", c.mi_length)
                + string(c.compression)
                + struct.pack("<QQ", c.compressed_size, c.uncompressed_size)
            )
            chunk_records.append(record(OP_CHUNK_INDEX, body))
        group(OP_CHUNK_INDEX, chunk_records)
        group(
            OP_METADATA_INDEX,
            [
                record(OP_METADATA_INDEX, struct.pack("<QQ", off, ln) + string(nm))
                for off, ln, nm in self._metadata_index
            ],
        )
        summary_offset_start = self._pos
        for opcode, start, length in groups:
            self._write(record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, start, length)))
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
        summary_crc = zlib.crc32(footer_head, self._crc)
        self._write(footer_head + struct.pack("<I", summary_crc))
        self._write(MAGIC)
