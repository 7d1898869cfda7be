"""MCAP writer: chunked, zstd-compressed, with message indexes, chunk indexes, statistics and
metadata indexes in the summary (MCAP specification, https://mcap.dev/spec).

Each channel buffers its messages and emits a chunk of its own when the buffer reaches
``chunk_size`` uncompressed bytes (so memory stays bounded however long the recording);
chunks of different channels overlap in time, which MCAP readers resolve through the chunk
index.  Fixed-layout channels (``kinsreplay.channels.record_dtype`` not None) are encoded in
bulk by :mod:`kinsreplay.store._fixed_layout`, straight into a reused per-channel chunk
buffer; other schemas are serialized by the protobuf library.

Integrity: by default each zstd (or lz4) chunk carries its compressor's frame checksum
(XXH64 / XXH32 of the uncompressed records, checked by every decompressor), and the chunk's
``uncompressed_crc`` and the data-end ``data_section_crc`` are 0, which the MCAP spec defines
as "not computed" (saves a CRC-32 pass over every byte written, ~0.1 s per 300 MB).
``crc=True`` computes both CRCs as well; uncompressed chunks always get their CRC.  The
summary CRC is always written.

:meth:`McapWriter.copy_channels` copies the source's compressed chunk records byte for byte
(no decompression, no re-encoding) when a chunk holds only channels being copied, under the
channel ids the source used (see :meth:`McapWriter.reserve_channels`), and rebuilds nothing
but the chunk index; other chunks are decoded and re-encoded.

Schemas are FileDescriptorSets (schema encoding ``protobuf``), message encoding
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
from kinsreplay.store.schemas import (
    MESSAGE_HEADER_SIZE,
    FixedLayout,
    file_descriptor_set,
    fixed_layout,
    message_to_dict,
)

#: default chunk size, uncompressed bytes
DEFAULT_CHUNK_SIZE = 4 * 1024 * 1024
#: default zstd level of recorded (sensor) channels: written once, kept
RECORDED_LEVEL = 1
#: default zstd level of derived channels (``/nav/...``, ``/replay/...``: computed by a
#: replay, written at the IMU rate, re-computable): zstd's fast mode, ~1.7x faster to
#: compress than level 1 for ~4 % larger chunks (benchmarks/store_bench.py)
DERIVED_LEVEL = -3
#: topic prefixes of derived channels
DERIVED_PREFIXES = ("/nav/", "/replay/")


@dataclass
class _Channel:
    id: int
    topic: str
    schema_id: int
    schema_name: str
    layout: FixedLayout | None
    sequence: int = 0
    count: int = 0
    # fixed-layout chunk buffer: encoded message records (rows) and their log times
    buf: np.ndarray | None = None
    times: np.ndarray | None = None
    offsets: np.ndarray | None = None
    n_buf: int = 0
    # pending raw messages (log_time ns, payload)
    raw: list[tuple[int, bytes]] = field(default_factory=list)
    raw_bytes: int = 0
    # declared by reserve_channels / created by copy_channels, not yet written to otherwise
    copy_target: bool = False
    # zstd level of the channel's chunks
    level: int = 1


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
        level: zstd compression level of every channel (negative levels are zstd's fast
            modes); default: :data:`DERIVED_LEVEL` for derived channels (topics starting
            with :data:`DERIVED_PREFIXES`), :data:`RECORDED_LEVEL` for the others.
        crc: also compute the chunk CRC-32s and the data-section CRC-32 (default False: the
            compressor's frame checksum protects each chunk; see the module docstring).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: dict[str, dict[str, str]] | None = None,
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        level: int | None = None,
        crc: bool = False,
    ) -> None:
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"unsupported compression {compression!r}")
        self.path = os.fspath(path)
        self._chunk_size = max(1024, int(chunk_size))
        self._compression = compression
        self._level = level
        self._crc_on = bool(crc)
        self._crc_running = self._crc_on  # accumulate self._crc over written bytes
        self._initial_metadata = dict(metadata or {})
        self._f: BinaryIO | None = None
        self._ctx: Any = None
        self._pos = 0
        self._crc = 0
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._schema_records: list[bytes] = []
        self._channels: dict[str, _Channel] = {}
        self._channel_ids: set[int] = set()
        self._channel_records: list[bytes] = []
        self._chunks: list[_ChunkIndex] = []
        self._metadata_index: list[tuple[int, int, str]] = []
        self._start = None
        self._end = None
        self._closed = False
        if compression == "zstd":
            import zstandard

            self._zstd_of: dict[int, Any] = {}
            self._zstandard = zstandard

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
        if self._crc_running:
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

    def _auto_channel_id(self, topic: str) -> int:
        """A channel id from the topic name (CRC-32 mod 65535, + 1; the next free one on a
        collision): the same topic gets the same id in every file this writer makes, and
        different topics rarely share one, so channels copied from another file usually keep
        their ids (and their chunks can be copied verbatim) whatever was written before."""
        if len(self._channel_ids) >= 0xFFFF:
            raise KinsError(f"{self.path}: too many channels (MCAP channel ids are 16-bit)")
        cid = zlib.crc32(topic.encode()) % 0xFFFF + 1
        while cid in self._channel_ids:
            cid = cid % 0xFFFF + 1
        return cid

    def _channel(
        self,
        topic: str,
        schema: str | None,
        *,
        schema_data: tuple[str, bytes] | None = None,
        message_encoding: str = "protobuf",
        channel_id: int | None = None,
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
            ch.copy_target = False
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
        if channel_id is None or channel_id in self._channel_ids or not 0 < channel_id <= 0xFFFF:
            channel_id = self._auto_channel_id(topic)
        cid = channel_id
        self._channel_ids.add(cid)
        rec = record(
            OP_CHANNEL,
            struct.pack("<HH", cid, sid) + string(topic) + string(message_encoding) + string_map({}),
        )
        self._channel_records.append(rec)
        self._write(rec)
        ours = encoding == "protobuf" and message_encoding == "protobuf" and name in _SCHEMA_MODULES
        layout = fixed_layout(name) if ours else None
        level = self._level
        if level is None:
            level = DERIVED_LEVEL if topic.startswith(DERIVED_PREFIXES) else RECORDED_LEVEL
        ch = _Channel(id=cid, topic=topic, schema_id=sid, schema_name=name, layout=layout, level=level)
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

    def write_location_fixes(
        self,
        topic: str,
        time_s: Any,
        latitude_deg: Any,
        longitude_deg: Any,
        altitude_m: Any,
        covariance: Any = None,
        covariance_type: Any = None,
        frame_id: str = "wgs84",
    ) -> None:
        """Append ``foxglove.LocationFix`` messages to ``topic`` from columns, in bulk (the
        same bytes as ``write_messages`` with the equivalent dicts, without building them).

        Args:
            topic: channel, e.g. ``"/nav/location"`` (schema ``foxglove.LocationFix``).
            time_s: (N,) s >= 0: the log time and the message ``timestamp``.
            latitude_deg, longitude_deg: (N,) WGS-84 degrees; altitude_m: (N,) metres above
                the ellipsoid.
            covariance: (N, 9) position covariance, m², ENU, row-major, or None (left out).
            covariance_type: (N,) 0 unknown, 1 approximated, 2 diagonal known, 3 known
                (default 0).
            frame_id: the messages' frame.
        """
        from kinsreplay.store._location_fix import encode_location_fixes

        ch = self._channel(topic, "foxglove.LocationFix")
        if ch.schema_name != "foxglove.LocationFix":
            raise KinsError(f"{topic}: channel has schema {ch.schema_name}, not foxglove.LocationFix")
        t = np.asarray(time_s, dtype=np.float64).reshape(-1)
        n = len(t)
        t = check_times(topic, t, n)
        cols = {}
        for name, v in (("latitude_deg", latitude_deg), ("longitude_deg", longitude_deg),
                        ("altitude_m", altitude_m)):
            a = np.asarray(v, dtype=np.float64).reshape(-1)
            if len(a) != n:
                raise KinsError(f"{topic}: {name} has {len(a)} values, time_s has {n}")
            cols[name] = a
        cov = None
        if covariance is not None:
            cov = np.asarray(covariance, dtype=np.float64)
            if cov.shape != (n, 9):
                raise KinsError(f"{topic}: covariance must have shape ({n}, 9), got {cov.shape}")
        ctype = np.zeros(n, dtype=np.int64) if covariance_type is None else np.asarray(covariance_type)
        bad_type = ctype.shape != (n,) or ctype.dtype.kind not in "iub"
        if bad_type or (n and (ctype.min() < 0 or ctype.max() > 3)):
            raise KinsError(f"{topic}: covariance_type must be {n} integers in 0..3")
        if n == 0:
            return
        try:
            data, offsets = encode_location_fixes(
                t, cols["latitude_deg"], cols["longitude_deg"], cols["altitude_m"], cov, ctype, frame_id
            )
        except ValueError as exc:
            raise KinsError(f"{topic}: {exc}") from None
        raw = data.tobytes()
        bounds = offsets.tolist()
        payloads = [raw[bounds[i] : bounds[i + 1]] for i in range(n)]
        self._append_raw(ch, log_times_ns(t).tolist(), payloads)

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """Write a metadata record ``name`` with string keys and values."""
        bad = [k for k, v in values.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise KinsError(f"metadata {name!r}: keys and values must be strings (bad: {bad})")
        rec = record(OP_METADATA, string(name) + string_map(values))
        self._metadata_index.append((self._pos, len(rec), name))
        self._write(rec)

    def reserve_channels(self, reader: Any, topics: Iterable[str]) -> None:
        """Declare channels that :meth:`copy_channels` will copy later from ``reader``, under
        the channel ids the source file uses, so that their chunks can be copied byte for byte
        even when other channels are written first.  Call it before writing other channels
        (ids already taken fall back to new ids, and those chunks to decoding)."""
        for topic in topics:
            if topic in self._channels:
                raise KinsError(
                    f"{self.path}: channel {topic} is already written; cannot reserve it for a copy"
                )
            self._copy_target(reader, topic)

    def _copy_target(self, reader: Any, topic: str) -> _Channel:
        src = reader._channel_for(topic)
        schema = reader._schema_of(src)
        ch = self._channel(
            topic,
            schema.name,
            schema_data=(schema.encoding, schema.data),
            message_encoding=src.message_encoding,
            channel_id=src.id,
        )
        ch.copy_target = True
        return ch

    def copy_channels(self, reader: Any, topics: Iterable[str], verbatim: bool = True) -> None:
        """Copy whole channels from an open :class:`~kinsreplay.store.McapReader`, chunk by
        chunk (bounded memory), keeping their schemas, log times and message bytes.

        A source chunk that holds only channels being copied, each under the same channel id
        here (the source's ids are kept when free; :meth:`reserve_channels` keeps them free),
        and no schema or channel records, is copied as it is in the file: compressed bytes,
        message index records; nothing decompressed.  Other chunks are decoded and their
        messages written again with the same bytes (fixed-layout messages re-encoded, any
        other payload as it was).  ``verbatim=False`` decodes every chunk (to recompress the
        channels at this writer's settings).  Damaged chunks that the reader skips when
        recovering are left out.
        """
        plan: dict[int, _Channel] = {}
        for topic in topics:
            ch = self._channels.get(topic)
            if ch is None:
                ch = self._copy_target(reader, topic)
            elif not ch.copy_target:
                raise KinsError(f"{self.path}: channel {topic} is already written; cannot copy it again")
            plan[reader._channel_for(topic).id] = ch
        for ch in plan.values():
            ch.copy_target = False
        same_ids = frozenset(cid for cid, ch in plan.items() if ch.id == cid and verbatim)
        for i in reader._chunk_order(set(plan)):
            c = reader._chunks[i]
            as_is = bool(not c.raw and same_ids)
            if as_is and reader._plain_chunks and c.channels is not None and c.channels <= same_ids:
                if self._copy_chunk(reader, c, plan, None):
                    continue
            cm = reader._load(i)
            if cm is None:
                continue
            chans = {int(x) for x in np.unique(cm.chans)}
            if not chans:
                continue
            plain = not cm.definitions and chans <= same_ids
            if as_is and plain and self._copy_chunk(reader, c, plan, cm):
                continue
            for cid in sorted(chans & set(plan)):
                ch = plan[cid]
                log_time, records, payloads = reader._copy_messages(cm, cid)
                if records is not None and ch.layout is not None and records.dtype == ch.layout.dtype:
                    self._append_fixed(ch, records, log_time)
                else:
                    self._append_raw(ch, log_time.tolist(), payloads)

    def _copy_chunk(self, reader: Any, c: Any, plan: dict[int, _Channel], cm: Any) -> bool:
        """Write source chunk ``c`` as it is, with its message index records (from the file,
        or built from the decoded chunk ``cm``); False when its records look wrong (the
        caller then decodes it)."""
        raw = reader._raw_chunk_record(c)
        if raw is None:
            return False
        rec, start, end, compression, csize, usize = raw
        if cm is None:
            mi = reader._message_index_records(c)
            if mi is None:
                return False
            mi_bytes, mi_rel, counts = mi
        else:
            index = {}
            for cid in sorted({int(x) for x in np.unique(cm.chans)}):
                idx = cm.select(cid)
                index[cid] = (cm.times[idx], (cm.starts[idx] - MESSAGE_HEADER_SIZE).astype(np.uint64))
            mi_bytes, mi_rel = _message_index_bytes(index)
            counts = {cid: len(t) for cid, (t, _) in index.items()}
        chunk_offset = self._pos
        self._write(rec)
        mi_start = self._pos
        self._write(mi_bytes)
        for cid, n in counts.items():
            plan[cid].count += n
            plan[cid].sequence += n
        self._add_chunk_index(
            _ChunkIndex(
                start=start,
                end=end,
                offset=chunk_offset,
                length=len(rec),
                mi_offsets={cid: mi_start + rel for cid, rel in mi_rel.items()},
                mi_length=len(mi_bytes),
                compression=compression,
                compressed_size=csize,
                uncompressed_size=usize,
            )
        )
        return True

    # chunking ------------------------------------------------------------------------------
    def _append_fixed(self, ch: _Channel, recs: np.ndarray, log_time: np.ndarray) -> None:
        """Encode ``recs`` straight into the channel's chunk buffer; a full buffer is a chunk."""
        layout = ch.layout
        assert layout is not None
        if ch.buf is None:
            size = MESSAGE_HEADER_SIZE + layout.payload_size
            per_chunk = max(1, self._chunk_size // size)
            ch.buf = np.empty((per_chunk, size), dtype=np.uint8)
            ch.times = np.empty(per_chunk, dtype=np.uint64)
            ch.offsets = np.arange(per_chunk, dtype=np.uint64) * np.uint64(size)
        assert ch.times is not None
        cap = len(ch.buf)
        n = len(recs)
        pos = 0
        while pos < n:
            k = min(n - pos, cap - ch.n_buf)
            encode_messages(
                layout,
                recs[pos : pos + k],
                log_time[pos : pos + k],
                ch.id,
                ch.sequence,
                out=ch.buf[ch.n_buf : ch.n_buf + k],
            )
            ch.times[ch.n_buf : ch.n_buf + k] = log_time[pos : pos + k]
            ch.sequence += k
            ch.n_buf += k
            pos += k
            if ch.n_buf == cap:
                self._flush_fixed(ch)

    def _flush_fixed(self, ch: _Channel) -> None:
        n = ch.n_buf
        if not n:
            return
        assert ch.buf is not None and ch.times is not None and ch.offsets is not None
        ch.count += n
        ch.n_buf = 0
        self._write_chunk(ch.buf[:n].reshape(-1), {ch.id: (ch.times[:n], ch.offsets[:n])}, ch.level)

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
        self._write_chunk(np.frombuffer(b"".join(parts), dtype=np.uint8), {ch.id: (times, offsets)}, ch.level)

    def _compress(self, data: np.ndarray, level: int) -> bytes | memoryview:
        if self._compression == "zstd":
            comp = self._zstd_of.get(level)
            if comp is None:
                comp = self._zstd_of[level] = self._zstandard.ZstdCompressor(level=level, write_checksum=True)
            return comp.compress(data)
        if self._compression == "lz4":
            import lz4.frame

            return lz4.frame.compress(data, content_checksum=True)
        return memoryview(data)

    def _write_chunk(
        self, data: np.ndarray, index: dict[int, tuple[np.ndarray, np.ndarray]], level: int
    ) -> None:
        crc = zlib.crc32(data) if self._crc_on or not self._compression else 0
        comp = self._compress(data, level)
        start = min(int(t.min()) for t, _ in index.values())
        end = max(int(t.max()) for t, _ in index.values())
        head = (
            struct.pack("<QQQI", start, end, len(data), crc)
            + string(self._compression)
            + struct.pack("<Q", len(comp))
        )
        chunk_offset = self._pos
        self._write(struct.pack("<BQ", OP_CHUNK, len(head) + len(comp)) + head)
        self._write(comp)
        chunk_length = self._pos - chunk_offset
        mi_bytes, mi_rel = _message_index_bytes(index)
        mi_start = self._pos
        self._write(mi_bytes)
        self._add_chunk_index(
            _ChunkIndex(
                start=start,
                end=end,
                offset=chunk_offset,
                length=chunk_length,
                mi_offsets={cid: mi_start + rel for cid, rel in mi_rel.items()},
                mi_length=len(mi_bytes),
                compression=self._compression,
                compressed_size=len(comp),
                uncompressed_size=len(data),
            )
        )

    def _add_chunk_index(self, c: _ChunkIndex) -> None:
        self._chunks.append(c)
        self._start = c.start if self._start is None else min(self._start, c.start)
        self._end = c.end if self._end is None else max(self._end, c.end)

    # finishing -----------------------------------------------------------------------------
    def close(self) -> None:
        """Flush every channel, write the summary and footer, and rename to the final path."""
        if self._closed:
            return
        try:
            for ch in self._channels.values():
                self._flush_fixed(ch)
                self._flush_raw(ch)
                ch.buf = ch.times = ch.offsets = None
            self._write(record(OP_DATA_END, struct.pack("<I", self._crc if self._crc_on else 0)))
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
        self._crc = 0  # from here on: the summary CRC (always computed)
        self._crc_running = True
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


def _message_index_bytes(index: dict[int, tuple[np.ndarray, np.ndarray]]) -> tuple[bytes, dict[int, int]]:
    """Message Index records (one per channel: (log time, offset) pairs in log-time order) of
    one chunk, and each record's offset within the returned bytes."""
    parts = []
    rel: dict[int, int] = {}
    pos = 0
    for cid, (times, offsets) in index.items():
        pairs = np.empty((len(times), 2), dtype="<u8")
        if len(times) > 1 and np.any(times[1:] < times[:-1]):
            order = np.argsort(times, kind="stable")
            pairs[:, 0] = times[order]
            pairs[:, 1] = offsets[order]
        else:
            pairs[:, 0] = times
            pairs[:, 1] = offsets
        body = pairs.tobytes()
        rec = struct.pack("<BQHI", OP_MESSAGE_INDEX, 6 + len(body), cid, len(body)) + body
        rel[cid] = pos
        parts.append(rec)
        pos += len(rec)
    return b"".join(parts), rel
