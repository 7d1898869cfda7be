"""MCAP store: verbatim chunk copies (copy_channels / reserve_channels) and the CRC option.

A verbatim copy must leave the source's chunk records byte for byte in the output, and the
copied channels must read back bit-identical through the mcap library's own reader and
protobuf decoder; chunks that cannot be copied verbatim (channel id taken, schema/channel
records inside the chunk, channels not copied in the same chunk) are decoded and re-encoded
with the same values.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.channels import empty_records, message_class
from kinsreplay.errors import KinsError
from kinsreplay.store import McapReader, McapWriter


def imu_records(n: int, t0: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(5)
    r = empty_records("/imu", n)
    r["time_s"] = t0 + np.arange(n) / 200.0
    r["dt_s"] = 0.005
    for k in ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"):
        r[k] = rng.normal(size=n)
    r["gyro_y"][3] = np.nan
    r["acc_x"][4] = -0.0
    return r


def gnss_records(n: int) -> np.ndarray:
    r = empty_records("/gnss", n)
    r["time_s"] = np.arange(n) * 0.1
    r["lat_rad"] = 0.97 + 1e-7 * np.arange(n)
    r["fix_type"] = 3
    r["num_sats"] = np.arange(n) % 13
    return r


def solution_records(n: int) -> np.ndarray:
    r = empty_records("/nav/solution", n)
    r["time_s"] = np.arange(n) / 200.0
    for k in r.dtype.names:
        if r.dtype[k].kind == "f" and k != "time_s":
            r[k] = 1.0
    r["mode"] = 2
    return r


def chunk_records(path: Path, topics: tuple[str, ...] | None = None) -> list[bytes]:
    """The whole Chunk records of a file (those holding only ``topics`` if given), in file order."""
    data = path.read_bytes()
    with McapReader(path) as r:
        ids = None if topics is None else {r._channel_for(t).id for t in topics}
        return [
            data[c.offset : c.offset + c.length]
            for c in sorted(r._chunks, key=lambda c: c.offset)
            if ids is None or (c.channels is not None and c.channels <= ids)
        ]


def library_messages(path: Path) -> dict[str, list[tuple[int, bytes, object]]]:
    """topic -> [(log_time, payload bytes, decoded protobuf)] with the mcap library's reader."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out: dict[str, list[tuple[int, bytes, object]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, proto in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, message.data, proto))
    return out


@pytest.fixture
def source(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    path = tmp_path / "src.mcap"
    imu, gnss = imu_records(4000), gnss_records(200)
    with McapWriter(path, chunk_size=16384, crc=True) as w:
        w.write_records("/imu", imu)
        w.write_records("/gnss", gnss)
        w.write_messages("/replay/events", [{"time_s": 1.5, "kind": "k", "detail": "d"}], [1.5])
    return path, imu, gnss


def test_reserved_channels_are_copied_chunk_for_chunk(source, tmp_path: Path) -> None:
    """reserve_channels, then other channels written, then copy_channels: every source chunk is
    in the output byte for byte, and the mcap library decodes the copy bit-identically."""
    src, imu, gnss = source
    dst = tmp_path / "dst.mcap"
    sol = solution_records(3000)
    with McapReader(src) as r, McapWriter(dst, chunk_size=16384) as w:
        w.reserve_channels(r, ["/imu", "/gnss", "/replay/events"])
        w.write_records("/nav/solution", sol)
        w.copy_channels(r, ["/imu", "/gnss", "/replay/events"])
    src_chunks = chunk_records(src)
    dst_chunks = set(chunk_records(dst))
    assert len(src_chunks) > 10 and all(c in dst_chunks for c in src_chunks)
    lib_src, lib_dst = library_messages(src), library_messages(dst)
    for topic in ("/imu", "/gnss", "/replay/events"):
        assert [(t, d) for t, d, _ in lib_dst[topic]] == [(t, d) for t, d, _ in lib_src[topic]], topic
    # values decoded by the library's protobuf decoder equal the written records bit for bit
    got = np.zeros(len(imu), dtype=imu.dtype)
    for i, (t, _, proto) in enumerate(lib_dst["/imu"]):
        assert t == round(imu["time_s"][i] * 1e9)
        for name in imu.dtype.names:
            got[name][i] = getattr(proto, name)
    assert got.tobytes() == imu.tobytes()
    assert [p.num_sats for _, _, p in lib_dst["/gnss"]] == list(gnss["num_sats"])
    with McapReader(dst) as r:
        assert r.read("/imu").tobytes() == imu.tobytes()
        assert r.read("/gnss").tobytes() == gnss.tobytes()
        assert r.read("/nav/solution").tobytes() == sol.tobytes()
        info = r.topics()
        assert (info["/imu"].count, info["/gnss"].count, info["/nav/solution"].count) == (4000, 200, 3000)
        assert info["/imu"].start_s == 0.0 and info["/imu"].end_s == pytest.approx(3999 / 200.0)
    # the library's summary agrees (statistics, chunk index)
    from mcap.reader import make_reader

    with open(dst, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == 4000 + 200 + 1 + 3000
    assert summary.statistics.message_end_time == round(3999 / 200.0 * 1e9)


def test_channel_ids_come_from_topic_names(source, tmp_path: Path) -> None:
    """Our writer numbers channels by topic (CRC-32 based): a copy into an output whose own
    channels were written first still keeps the source's ids, so its chunks copy verbatim."""
    import zlib

    src, imu, _ = source
    dst = tmp_path / "dst.mcap"
    with McapReader(src) as r, McapWriter(dst) as w:
        w.write_records("/nav/solution", solution_records(10))
        w.copy_channels(r, ["/imu", "/gnss"])
    with McapReader(dst) as r:
        ids = {c.topic: c.id for c in r.channels.values()}
        assert r.read("/imu").tobytes() == imu.tobytes()
    assert ids == {t: zlib.crc32(t.encode()) % 0xFFFF + 1 for t in ("/nav/solution", "/imu", "/gnss")}
    copied = chunk_records(src, ("/imu", "/gnss"))
    assert len(copied) > 10 and all(c in set(chunk_records(dst)) for c in copied)


def test_copy_with_taken_channel_ids_reencodes_same_values(tmp_path: Path) -> None:
    """A source channel whose id is taken in the output (here: a file whose /imu2 has the id our
    writer gives /nav/solution) is decoded and re-encoded, with identical bytes."""
    import zlib

    taken = zlib.crc32(b"/nav/solution") % 0xFFFF + 1
    imu = imu_records(600)
    src = tmp_path / "src.mcap"
    with McapWriter(src, chunk_size=4000) as w:
        w._channel("/imu2", "kins.Imu", channel_id=taken)  # as another writer might number it
        w.write_records("/imu2", imu, schema="kins.Imu")
    dst = tmp_path / "dst.mcap"
    with McapReader(src) as r, McapWriter(dst) as w:
        assert r._channel_for("/imu2").id == taken
        w.write_records("/nav/solution", solution_records(10))
        w.copy_channels(r, ["/imu2"])
        with pytest.raises(KinsError, match="already written; cannot copy"):
            w.copy_channels(r, ["/imu2"])
    assert not set(chunk_records(src)) & set(chunk_records(dst))
    with McapReader(dst) as r:
        assert r._channel_for("/imu2").id != taken
        assert r.read("/imu2").tobytes() == imu.tobytes()
    lib_src, lib_dst = library_messages(src), library_messages(dst)
    assert [(t, d) for t, d, _ in lib_dst["/imu2"]] == [(t, d) for t, d, _ in lib_src["/imu2"]]


def test_copy_of_library_file_with_definitions_inside_chunks(tmp_path: Path) -> None:
    """The mcap library's writer puts schema and channel records inside its first chunk: that
    chunk is decoded, the later ones (messages only) are copied verbatim."""
    from mcap.writer import Writer

    from kinsreplay.store.schemas import file_descriptor_set

    Imu = message_class("kins.Imu")
    imu = imu_records(1500)
    src = tmp_path / "lib.mcap"
    with open(src, "wb") as f:
        w = Writer(f, chunk_size=8000)
        w.start()
        sid = w.register_schema("kins.Imu", "protobuf", file_descriptor_set("kins.Imu"))
        cid = w.register_channel("/imu", "protobuf", sid)
        for rec in imu:
            ns = round(float(rec["time_s"]) * 1e9)
            w.add_message(cid, log_time=ns, data=Imu(**{k: float(rec[k]) for k in imu.dtype.names})
                          .SerializeToString(), publish_time=ns)
        w.finish()
    dst = tmp_path / "dst.mcap"
    with McapReader(src) as r, McapWriter(dst) as w:
        w.copy_channels(r, ["/imu"])
    src_chunks = chunk_records(src)
    dst_chunks = set(chunk_records(dst))
    copied = [c in dst_chunks for c in src_chunks]
    assert not copied[0] and all(copied[1:]) and len(copied) > 5
    with McapReader(dst) as r:
        got = r.read("/imu")
    assert got.tobytes() == imu.tobytes()  # the library drops zero fields; our reader restores them
    lib_src, lib_dst = library_messages(src), library_messages(dst)
    assert [(t, d) for t, d, _ in lib_dst["/imu"]] == [(t, d) for t, d, _ in lib_src["/imu"]]


def test_copy_from_recovering_reader_leaves_out_damaged_chunks(source, tmp_path: Path) -> None:
    src, imu, _ = source
    with McapReader(src) as r:
        imu_id = r._channel_for("/imu").id
        bad = sorted((c for c in r._chunks if c.channels == frozenset({imu_id})), key=lambda c: c.offset)[2]
    data = bytearray(src.read_bytes())
    mid = bad.offset + bad.length // 2
    data[mid : mid + 32] = bytes(32)
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    dst = tmp_path / "dst.mcap"
    with McapReader(broken, recover=True) as r, McapWriter(dst) as w:
        w.copy_channels(r, ["/imu"])
    t_ns = np.rint(imu["time_s"] * 1e9)
    keep = (t_ns < bad.start) | (t_ns > bad.end)
    with McapReader(dst) as r:
        assert r.read("/imu").tobytes() == imu[keep].tobytes()


def test_crc_option(tmp_path: Path) -> None:
    """Default: chunk and data-section CRCs 0 ("not computed"), zstd frames with a checksum;
    crc=True: both CRCs present and correct (the library's validating reader checks them);
    both files decode the same in the library's validating stream reader."""
    import zstandard
    from mcap.records import Chunk, DataEnd
    from mcap.stream_reader import StreamReader

    imu = imu_records(2000)
    paths = {}
    for crc in (False, True):
        paths[crc] = tmp_path / f"crc_{crc}.mcap"
        with McapWriter(paths[crc], chunk_size=8192, crc=crc) as w:
            w.write_records("/imu", imu)
    for crc, path in paths.items():
        with open(path, "rb") as f:
            records = list(StreamReader(f, validate_crcs=True, emit_chunks=True).records)
        chunks = [r for r in records if isinstance(r, Chunk)]
        (end,) = [r for r in records if isinstance(r, DataEnd)]
        assert len(chunks) > 3
        assert all((c.uncompressed_crc != 0) == crc for c in chunks)
        assert (end.data_section_crc != 0) == crc
        assert all(zstandard.get_frame_parameters(c.data).has_checksum for c in chunks)
        with open(path, "rb") as f:
            n = sum(1 for r in StreamReader(f, validate_crcs=True).records if type(r).__name__ == "Message")
        assert n == len(imu)
    # a flipped byte inside a compressed chunk is caught by the frame checksum (no CRC needed)
    with McapReader(paths[False]) as r:
        c = sorted(r._chunks, key=lambda c: c.offset)[1]
    data = bytearray(paths[False].read_bytes())
    written = {x.tobytes() for x in imu}
    for k in range(c.offset + 60, c.offset + c.length - 8, 97):
        bad = data.copy()
        bad[k] ^= 0x01
        p = tmp_path / "flip.mcap"
        p.write_bytes(bytes(bad))
        with McapReader(p, recover=True) as r:
            got = r.read("/imu")
        assert all(row.tobytes() in written for row in got)  # damage drops messages, never alters them
        assert len(got) < len(imu) or got.tobytes() == imu.tobytes()
    # uncompressed chunks always carry their CRC
    plain = tmp_path / "plain.mcap"
    with McapWriter(plain, compression="", chunk_size=8192) as w:
        w.write_records("/imu", imu)
    with open(plain, "rb") as f:
        stream = StreamReader(f, validate_crcs=True, emit_chunks=True).records
        chunks = [r for r in stream if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 and c.compression == "" for c in chunks)


def test_data_end_crc_covers_the_data_section(tmp_path: Path) -> None:
    """crc=True: data_section_crc = CRC-32 of every byte from the magic up to the DataEnd record."""
    import zlib

    path = tmp_path / "d.mcap"
    with McapWriter(path, crc=True, metadata={"m": {"k": "v"}}) as w:
        w.write_records("/imu", imu_records(100))
    data = path.read_bytes()
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    data_end = summary_start - 13
    assert data[data_end] == 0x0F
    (crc,) = struct.unpack_from("<I", data, data_end + 9)
    assert crc == zlib.crc32(data[:data_end])


# bulk foxglove.LocationFix ------------------------------------------------------------------


def _fix_dicts(t, lat, lon, alt, cov, ctype, frame="wgs84"):
    sec = np.floor(t)
    nanos = np.minimum(np.round((t - sec) * 1e9), 999_999_999)
    out = []
    for i in range(len(t)):
        d = {"timestamp": {"seconds": int(sec[i]), "nanos": int(nanos[i])}, "frame_id": frame,
             "latitude": float(lat[i]), "longitude": float(lon[i]), "altitude": float(alt[i]),
             "position_covariance_type": int(ctype[i])}
        if cov is not None:
            d["position_covariance"] = [float(x) for x in cov[i]]
        out.append(d)
    return out


special = st.sampled_from([0.0, -0.0, float("nan"), float("inf"), 1e-300, 55.75, -37.6])
coords = st.one_of(special, st.floats(allow_nan=True, allow_infinity=True, width=64))


@given(
    rows=st.lists(
        st.tuples(
            st.one_of(st.sampled_from([0.0, 1.0, 0.5, 1e-9, 2**33 + 0.25, 3599.9999999996]),
                      st.floats(0, 1e10)),
            coords, coords, coords,
            st.lists(coords, min_size=9, max_size=9),
            st.integers(0, 3),
        ),
        min_size=1,
        max_size=12,
    ),
    with_cov=st.booleans(),
    frame=st.sampled_from(["wgs84", "", "map"]),
)
def test_location_fix_encoder_equals_protobuf_serializer(rows, with_cov, frame) -> None:
    """The bulk encoder's bytes equal the protobuf library's serialization of the same messages
    (default-valued fields left out, -0.0 and NaN kept, timestamps split and varint-coded)."""
    from kinsreplay.store._location_fix import encode_location_fixes

    t = np.array([r[0] for r in rows])
    lat, lon, alt = (np.array([r[k] for r in rows]) for k in (1, 2, 3))
    cov = np.array([r[4] for r in rows]) if with_cov else None
    ctype = np.array([r[5] for r in rows])
    data, offsets = encode_location_fixes(t, lat, lon, alt, cov, ctype, frame)
    cls = message_class("foxglove.LocationFix")
    expected = [cls(**d).SerializeToString() for d in _fix_dicts(t, lat, lon, alt, cov, ctype, frame)]
    got = [data[offsets[i] : offsets[i + 1]].tobytes() for i in range(len(rows))]
    assert got == expected


def test_write_location_fixes_same_file_content_as_write_messages(tmp_path: Path) -> None:
    """Columns through write_location_fixes and the equivalent dicts through write_messages give
    the same messages (bytes and log times, mcap library reader); bad columns are refused."""
    rng = np.random.default_rng(2)
    n = 700
    t = np.arange(n) * 0.2 + 0.01
    lat, lon, alt = 55.0 + rng.normal(size=n), 37.0 + rng.normal(size=n), rng.normal(100, 5, size=n)
    cov = np.zeros((n, 9))
    cov[:, 0], cov[:, 4], cov[:, 8] = rng.uniform(0, 4, size=(3, n))
    ctype = np.where(np.arange(n) % 7 == 0, 0, 2)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    with McapWriter(a, chunk_size=8192) as w:
        for s in range(0, n, 50):
            w.write_location_fixes("/nav/location", t[s : s + 50], lat[s : s + 50], lon[s : s + 50],
                                   alt[s : s + 50], cov[s : s + 50], ctype[s : s + 50])
        with pytest.raises(KinsError, match="covariance must have shape"):
            w.write_location_fixes("/nav/location", t[:2], lat[:2], lon[:2], alt[:2], cov[:1])
        with pytest.raises(KinsError, match="covariance_type"):
            w.write_location_fixes("/nav/location", t[:2], lat[:2], lon[:2], alt[:2], None, [0, 7])
        with pytest.raises(KinsError, match="times must be finite"):
            w.write_location_fixes("/nav/location", [-1.0], [0.0], [0.0], [0.0])
        w.write_records("/imu", imu_records(10))
        with pytest.raises(KinsError, match="not foxglove.LocationFix"):
            w.write_location_fixes("/imu", [1.0], [0.0], [0.0], [0.0])
    with McapWriter(b, chunk_size=8192) as w:
        w.write_messages("/nav/location", _fix_dicts(t, lat, lon, alt, cov, ctype), t)
        w.write_records("/imu", imu_records(10))
    la, lb = library_messages(a), library_messages(b)
    assert [(x, d) for x, d, _ in la["/nav/location"]] == [(x, d) for x, d, _ in lb["/nav/location"]]
    assert len(la["/nav/location"]) == n
    with McapReader(a) as r:
        msgs = r.read_messages("/nav/location")
    assert msgs[3]["latitude"] == lat[3] and msgs[3]["position_covariance"][4] == cov[3, 4]


def test_channel_id_collisions_probe_to_the_next_free_id(tmp_path: Path, source) -> None:
    """A topic whose name-derived id is taken gets the next free one; reserving a written
    channel is refused."""
    import zlib

    src, _, _ = source
    want = zlib.crc32(b"/gnss") % 0xFFFF + 1
    path = tmp_path / "ids.mcap"
    with McapWriter(path) as w:
        w._channel("/imu", "kins.Imu", channel_id=want)
        w.write_records("/gnss", gnss_records(3))
        with McapReader(src) as r, pytest.raises(KinsError, match="cannot reserve"):
            w.reserve_channels(r, ["/gnss"])
    with McapReader(path) as r:
        assert r._channel_for("/imu").id == want and r._channel_for("/gnss").id == want % 0xFFFF + 1
        assert len(r.read("/gnss")) == 3
