"""MCAP store: round trips, conformance with the mcap library and Rerun, block reads, refusal of
records that break their schema, damaged files."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.channels import _SCHEMA_MODULES, CHANNEL_SCHEMAS, empty_records, message_class, record_dtype
from kinsreplay.errors import InputError, KinsError
from kinsreplay.store import McapReader, McapWriter

FIXED_SCHEMAS = sorted(s for s in _SCHEMA_MODULES if record_dtype(s) is not None)
TOPIC_OF = {s: t for t, s in reversed(list(CHANNEL_SCHEMAS.items()))}


def random_records(schema: str, n: int, rng: np.random.Generator, t0: float = 0.0, dt: float = 0.005):
    dtype = record_dtype(schema)
    assert dtype is not None
    r = np.zeros(n, dtype=dtype)
    for name in dtype.names:
        if dtype[name].kind == "f":
            r[name] = rng.normal(scale=10.0, size=n)
        else:
            r[name] = rng.integers(0, 2**32, size=n, dtype=np.uint64).astype(np.uint32)
    r["time_s"] = t0 + dt * np.arange(n)
    if n > 3 and len(dtype.names) > 2:
        name = dtype.names[1]
        if dtype[name].kind == "f":
            r[name][1] = np.nan
            r[name][2] = 0.0
            r[name][3] = -0.0
    return r


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def imu_records(n: int, rate: float = 200.0, t0: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(1)
    r = empty_records("/imu", n)
    r["time_s"] = t0 + np.arange(n) / rate
    r["dt_s"] = 1.0 / rate
    for k in ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"):
        r[k] = rng.normal(size=n)
    return r


# round trips ---------------------------------------------------------------------------------


@pytest.mark.parametrize("schema", FIXED_SCHEMAS)
def test_round_trip_every_fixed_schema(tmp_path: Path, schema: str) -> None:
    rng = np.random.default_rng(7)
    recs = random_records(schema, 257, rng)
    topic = TOPIC_OF[schema]
    path = tmp_path / "x.mcap"
    with McapWriter(path, chunk_size=4096) as w:
        w.write_records(topic, recs[:100])
        w.write_records(topic, recs[100:])
    with McapReader(path) as r:
        got = r.read(topic)
        info = r.topics()[topic]
    assert same_bits(got, recs)
    assert info.schema_name == schema and info.count == 257
    assert info.start_s == 0.0 and info.end_s == pytest.approx(256 * 0.005)


def test_round_trip_variable_schemas(tmp_path: Path) -> None:
    events = [
        {"time_s": 1.5, "kind": "outage_start", "detail": '{"duration_s": 60}'},
        {"time_s": 0.5, "kind": "alignment", "detail": "héading 12°"},
    ]
    fixes = [
        {
            "timestamp": {"seconds": 10, "nanos": 500},
            "frame_id": "wgs84",
            "latitude": 55.75,
            "longitude": 37.62,
            "altitude": 150.0,
            "position_covariance": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 4.0],
            "position_covariance_type": 2,
        },
        message_class("foxglove.LocationFix")(latitude=-33.9, longitude=151.2),
    ]
    path = tmp_path / "v.mcap"
    with McapWriter(path) as w:
        w.write_messages("/replay/events", events, [e["time_s"] for e in events])
        w.write_messages("/nav/location", fixes, [10.0, 11.0])
    with McapReader(path) as r:
        got_events = r.read_messages("/replay/events")
        got_fixes = r.read_messages("/nav/location")
        assert r.topics()["/nav/location"].schema_name == "foxglove.LocationFix"
    assert got_events == sorted(events, key=lambda e: e["time_s"])  # time order
    assert got_fixes[0]["latitude"] == 55.75 and got_fixes[0]["timestamp"] == {"seconds": 10, "nanos": 500}
    assert got_fixes[0]["position_covariance"][8] == 4.0 and got_fixes[0]["position_covariance_type"] == 2
    assert got_fixes[1]["latitude"] == -33.9 and got_fixes[1]["altitude"] == 0.0


def test_dict_columns_fill_nan_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "d.mcap"
    meta = {"kins-replay": {"version": "0.1.0", "command": "kins-replay import csv"}}
    with McapWriter(path, metadata=meta) as w:
        w.write_records(
            "/gnss",
            {
                "time_s": [0.0, 0.1],
                "lat_rad": [0.9, 0.9],
                "fix_type": [3, 3],
                "num_sats": np.array([9, 10], dtype=np.int64),
            },
        )
        w.add_metadata("input", {"sha256": "ab" * 32})
    with McapReader(path) as r:
        g = r.read("/gnss")
        assert r.metadata() == {**meta, "input": {"sha256": "ab" * 32}}
    assert np.isnan(g["alt_m"]).all() and list(g["num_sats"]) == [9, 10] and g["lat_rad"][1] == 0.9


_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


@given(
    values=st.lists(
        st.tuples(st.floats(0, 1e6, allow_nan=False), _float, _float, st.integers(0, 2**32 - 1)),
        min_size=1,
        max_size=40,
    ),
)
def test_fixed_layout_round_trip_property(tmp_path_factory: pytest.TempPathFactory, values) -> None:
    """Any doubles (NaN, inf, -0.0, subnormals) and fixed32 values come back bit for bit."""
    path = tmp_path_factory.mktemp("p") / "p.mcap"
    recs = empty_records("/nav/innovation", len(values))
    for i, (t, a, b, k) in enumerate(values):
        recs[i]["time_s"], recs[i]["nis"], recs[i]["r2"], recs[i]["dim"] = t, a, b, k
    recs = recs[np.argsort(recs["time_s"], kind="stable")]
    with McapWriter(path) as w:
        w.write_records("/nav/innovation", recs)
    with McapReader(path) as r:
        assert same_bits(r.read("/nav/innovation"), recs)


# conformance ---------------------------------------------------------------------------------


def test_mcap_library_decodes_same_values_bit_for_bit(tmp_path: Path) -> None:
    """Our fast decode equals the mcap library's reader + protobuf decoder, for every schema."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    rng = np.random.default_rng(3)
    path = tmp_path / "all.mcap"
    expected = {}
    with McapWriter(path, chunk_size=2048) as w:
        for schema in FIXED_SCHEMAS:
            topic = TOPIC_OF[schema]
            expected[topic] = random_records(schema, 50, rng, t0=rng.uniform(0, 1))
            w.write_records(topic, expected[topic])
    decoded: dict[str, list] = {t: [] for t in expected}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 50 * len(expected)
        assert len(summary.chunk_indexes) > len(expected)  # several chunks per channel
        for _, channel, message, proto in reader.iter_decoded_messages(log_time_order=True):
            decoded[channel.topic].append((message.log_time, proto))
    with McapReader(path) as r:
        for topic, recs in expected.items():
            ours = r.read(topic)
            lib = np.zeros(len(decoded[topic]), dtype=recs.dtype)
            for i, (log_time, proto) in enumerate(decoded[topic]):
                assert log_time == round(recs["time_s"][i] * 1e9)
                for name in recs.dtype.names:
                    lib[name][i] = getattr(proto, name)
            assert same_bits(ours, lib), topic
            assert same_bits(ours, recs), topic


def test_rerun_reader_gets_same_values(tmp_path: Path) -> None:
    """Rerun's own MCAP reader decodes /imu into the same numbers and /nav/location into GeoPoints."""
    rc = pytest.importorskip("rerun.chunk")
    path = tmp_path / "rr.mcap"
    imu = imu_records(300)
    with McapWriter(path, chunk_size=8192) as w:
        w.write_records("/imu", imu)
        w.write_messages(
            "/nav/location", [{"latitude": 55.0 + i, "longitude": 37.0} for i in range(3)], [0.0, 0.5, 1.0]
        )
    reader = rc.McapReader(path, timeline_type="duration_ns", decoders=["protobuf", "foxglove"])
    info = reader.info()
    assert info.message_count == 303 and info.summary_source == "embedded"
    got: dict[str, list] = {n: [] for n in imu.dtype.names}
    log_times: list[int] = []
    geo = []
    for chunk in reader.stream().to_chunks():
        rb = chunk.to_record_batch()
        if chunk.entity_path == "/imu" and "kins.Imu:message" in rb.schema.names:
            structs = rb.column("kins.Imu:message").flatten()
            for n in imu.dtype.names:
                got[n].extend(structs.field(n).to_numpy(zero_copy_only=False))
            log_times.extend(rb.column("message_log_time").cast("int64").to_numpy())
        if chunk.entity_path == "/nav/location" and "GeoPoints:positions" in rb.schema.names:
            geo.extend(rb.column("GeoPoints:positions").to_pylist())
    order = np.argsort(log_times, kind="stable")
    assert np.array_equal(np.asarray(log_times)[order], np.rint(imu["time_s"] * 1e9).astype(np.int64))
    for n in imu.dtype.names:
        assert np.array_equal(np.asarray(got[n])[order], imu[n], equal_nan=True), n
    lats = sorted(p[0][0] for p in geo)
    assert lats == [55.0, 56.0, 57.0]


def test_reads_files_from_other_writers(tmp_path: Path) -> None:
    """A file from the mcap library's protobuf writer (zero fields omitted, channels mixed in one
    chunk) decodes through the protobuf fallback with the same values."""
    from mcap_protobuf.writer import Writer

    Imu = message_class("kins.Imu")
    Gnss = message_class("kins.GnssFix")
    path = tmp_path / "lib.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        for i in range(40):
            t = i * 0.01
            w.write_message(
                "/imu",
                Imu(time_s=t, dt_s=0.01, gyro_x=0.0 if i % 2 else 1.5, acc_z=-9.8),
                log_time=round(t * 1e9),
                publish_time=round(t * 1e9),
            )
            if i % 10 == 0:
                w.write_message(
                    "/gnss",
                    Gnss(time_s=t, lat_rad=0.5, num_sats=7),
                    log_time=round(t * 1e9),
                    publish_time=round(t * 1e9),
                )
        w.finish()
    with McapReader(path) as r:
        imu = r.read("/imu")
        gnss = r.read("/gnss")
        blocks = list(r.iter_blocks(["/imu", "/gnss"], block_s=0.1))
    assert len(imu) == 40 and np.allclose(imu["time_s"], np.arange(40) * 0.01)
    assert list(imu["gyro_x"][:4]) == [1.5, 0.0, 1.5, 0.0] and (imu["acc_z"] == -9.8).all()
    assert (imu["gyro_freq_x"] == 0.0).all()  # proto3: an omitted field is zero
    assert list(gnss["num_sats"]) == [7] * 4 and (gnss["lat_rad"] == 0.5).all()
    assert sum(len(b["/imu"]) for _, _, b in blocks) == 40


def test_copy_channels(tmp_path: Path) -> None:
    src = tmp_path / "src.mcap"
    imu = imu_records(1000)
    with McapWriter(src, chunk_size=8192) as w:
        w.write_records("/imu", imu)
        w.write_messages("/replay/events", [{"time_s": 2.0, "kind": "k", "detail": "d"}], [2.0])
    dst = tmp_path / "dst.mcap"
    with McapReader(src) as r, McapWriter(dst) as w:
        w.copy_channels(r, ["/imu", "/replay/events"])
        w.write_records("/gnss", {"time_s": [1.0], "fix_type": [3], "num_sats": [8]})
    with McapReader(dst) as r:
        assert same_bits(r.read("/imu"), imu)
        assert r.read_messages("/replay/events") == [{"time_s": 2.0, "kind": "k", "detail": "d"}]
        assert set(r.topics()) == {"/imu", "/replay/events", "/gnss"}


# block reads -----------------------------------------------------------------------------------


def test_iter_blocks_time_order_across_overlapping_channels(tmp_path: Path, monkeypatch) -> None:
    """/gnss is written after /imu and its chunks overlap every /imu chunk; blocks still come out
    complete and time ordered, and chunks are decoded only as the windows reach them."""
    path = tmp_path / "b.mcap"
    imu = imu_records(4000, rate=200.0, t0=0.25)  # 0.25 .. 20.245 s
    rng = np.random.default_rng(5)
    gnss = random_records("kins.GnssFix", 200, rng, t0=0.0, dt=0.1)  # 0 .. 19.9 s
    with McapWriter(path, chunk_size=16384) as w:
        for s in range(0, len(imu), 333):
            w.write_records("/imu", imu[s : s + 333])
        w.write_records("/gnss", gnss)
    with McapReader(path) as r:
        chunks = r._chunks
        assert len(chunks) > 10
        loaded: list[int] = []
        orig = r._load

        def spy(i: int):
            loaded.append(i)
            return orig(i)

        monkeypatch.setattr(r, "_load", spy)
        out_imu, out_gnss, windows = [], [], []
        for t0, t1, block in r.iter_blocks(["/imu", "/gnss"], block_s=1.0):
            windows.append((t0, t1))
            for key, acc in (("/imu", out_imu), ("/gnss", out_gnss)):
                ts = block[key]["time_s"]
                assert np.all(np.diff(ts) >= 0)
                assert np.all(ts >= t0 - 1e-12) and np.all(ts < t1)
                acc.append(block[key])
            # every chunk decoded so far starts before the window's end
            assert all(chunks[i].start < round(t1 * 1e9) for i in loaded)
        assert sorted(loaded) == list(range(len(chunks)))  # each chunk decoded exactly once
    assert windows[0][0] == 0.0 and windows[1][0] == 1.0 and windows[-1][1] > 20.245
    assert same_bits(np.concatenate(out_imu), imu)
    assert same_bits(np.concatenate(out_gnss), gnss)


def test_read_time_range_and_unsorted_writes(tmp_path: Path) -> None:
    path = tmp_path / "u.mcap"
    imu = imu_records(500)
    perm = np.random.default_rng(2).permutation(500)
    with McapWriter(path, chunk_size=4096) as w:
        w.write_records("/imu", imu[perm])
    with McapReader(path) as r:
        assert same_bits(r.read("/imu"), imu)
        part = r.read("/imu", start_s=0.5, end_s=1.0)
    assert same_bits(part, imu[(imu["time_s"] >= 0.5) & (imu["time_s"] < 1.0 - 1e-12)])


def test_unknown_topics_name_the_file_and_its_channels(tmp_path: Path) -> None:
    path = tmp_path / "k.mcap"
    with McapWriter(path) as w:
        w.write_records("/imu", imu_records(10))
    with McapReader(path) as r:
        with pytest.raises(InputError, match=r"k\.mcap: no channel /gnss; the file has /imu"):
            r.read("/gnss")
        with pytest.raises(InputError, match="/air"):
            list(r.iter_blocks(["/imu", "/air"]))


# refusal on write ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("records", "message"),
    [
        (np.zeros(3, dtype=[("time_s", "<f8"), ("gyro_x", "<f4")]), "do not match the channel schema"),
        ({"gyro_x": [1.0]}, "missing required columns"),
        ({"time_s": [0.0], "gyro_q": [1.0]}, "unknown columns"),
        ({"time_s": [0.0], "gyro_x": ["fast"]}, "must be numeric"),
        ({"time_s": [0.0, 1.0], "gyro_x": [1.0]}, "has 1 values, expected 2"),
        ({"time_s": [-1.0]}, "times must be finite and >= 0"),
        ({"time_s": [np.nan]}, "times must be finite and >= 0"),
        ([1, 2, 3], "must be a numpy structured array or a dict"),
    ],
)
def test_records_breaking_the_schema_are_refused(tmp_path: Path, records, message: str) -> None:
    path = tmp_path / "bad.mcap"
    with pytest.raises(KinsError, match=message), McapWriter(path) as w:
        w.write_records("/imu", records)
    assert not path.exists()  # the partial file was removed
    assert not list(tmp_path.iterdir())


def test_other_schema_violations_are_refused(tmp_path: Path) -> None:
    with McapWriter(tmp_path / "b.mcap") as w:
        with pytest.raises(KinsError, match="fixed32"):
            w.write_records("/gnss", {"time_s": [0.0], "fix_type": [-1], "num_sats": [3]})
        with pytest.raises(KinsError, match="must be integer"):
            w.write_records("/gnss", {"time_s": [0.0], "fix_type": [1.5], "num_sats": [3]})
        with pytest.raises(KinsError, match="unknown channel"):
            w.write_records("/nope", {"time_s": [0.0]})
        with pytest.raises(KinsError, match="no fixed layout"):
            w.write_records("/replay/events", {"time_s": [0.0]})
        with pytest.raises(KinsError, match="does not fit schema kins.ReplayEvent"):
            w.write_messages("/replay/events", [{"time_s": 0.0, "kind": 3}], [0.0])
        with pytest.raises(KinsError, match="does not fit schema"):
            w.write_messages("/replay/events", [{"when": 0.0}], [0.0])
        with pytest.raises(KinsError, match="1 messages but 2 times"):
            w.write_messages("/replay/events", [{"time_s": 0.0}], [0.0, 1.0])


# damaged files -----------------------------------------------------------------------------------


@pytest.fixture
def good_file(tmp_path: Path) -> tuple[Path, np.ndarray]:
    path = tmp_path / "good.mcap"
    imu = imu_records(3000)
    with McapWriter(path, chunk_size=32768) as w:
        w.write_records("/imu", imu)
    return path, imu


def test_missing_and_non_mcap_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"nothere\.mcap: no such file"):
        McapReader(tmp_path / "nothere.mcap")
    txt = tmp_path / "notes.mcap"
    txt.write_text("time_s,lat\n0,1\n")
    with pytest.raises(InputError, match=r"notes\.mcap: not an MCAP file"):
        McapReader(txt)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match=r"empty\.mcap: truncated"):
        McapReader(empty)


def test_truncated_file_errors_and_recovers(good_file, tmp_path: Path) -> None:
    path, imu = good_file
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(InputError, match=r"cut\.mcap: truncated .*--recover"):
        McapReader(cut)
    with McapReader(cut, recover=True) as r:
        got = r.read("/imu")
        n = r.recovered_messages
        assert r.damage
    assert 0 < len(got) == n < len(imu)
    assert same_bits(got, imu[:n])  # exactly the intact leading part


def test_corrupted_chunk_errors_and_recover_skips_it(good_file, tmp_path: Path) -> None:
    path, imu = good_file
    with McapReader(path) as r:
        chunks = sorted(r._chunks, key=lambda c: c.offset)
    assert len(chunks) >= 4
    bad = chunks[1]
    data = bytearray(path.read_bytes())
    mid = bad.offset + bad.length // 2
    data[mid : mid + 64] = bytes(64)
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    with (
        McapReader(broken) as r,
        pytest.raises(InputError, match=r"broken\.mcap: chunk at byte \d+ is corrupted"),
    ):
        r.read("/imu")
    with McapReader(broken, recover=True) as r:
        got = r.read("/imu")
        assert r.recovered_messages == len(got) and any("corrupted" in d for d in r.damage)
    t_ns = np.rint(imu["time_s"] * 1e9)
    keep = (t_ns < bad.start) | (t_ns > bad.end)  # everything but the messages of the bad chunk
    assert 0 < (~keep).sum() < len(imu)
    assert same_bits(got, imu[keep])


def test_bad_length_field_in_summary_area(good_file, tmp_path: Path) -> None:
    path, _ = good_file
    data = bytearray(path.read_bytes())
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    data[summary_start + 1 : summary_start + 9] = struct.pack("<Q", 2**40)
    p = tmp_path / "s.mcap"
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"s\.mcap: corrupted"):
        McapReader(p)
    with McapReader(p, recover=True) as r:  # falls back to scanning the data section
        assert r.topics()["/imu"].count == 3000


def test_interrupted_write_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError), McapWriter(path) as w:
        w.write_records("/imu", imu_records(100))
        raise RuntimeError("boom")
    assert not path.exists() and not list(tmp_path.iterdir())


def _library_file(path: Path, n: int, **writer_options) -> np.ndarray:
    """Write n kins.Imu messages with the mcap library's own writer; return the records."""
    from mcap.writer import Writer

    from kinsreplay.store.schemas import file_descriptor_set

    Imu = message_class("kins.Imu")
    imu = imu_records(n)
    with open(path, "wb") as f:
        w = Writer(f, **writer_options)
        w.start()
        sid = w.register_schema("kins.Imu", "protobuf", file_descriptor_set("kins.Imu"))
        cid = w.register_channel("/imu", "protobuf", sid)
        for rec in imu:
            ns = round(float(rec["time_s"]) * 1e9)
            msg = Imu(**{k: float(rec[k]) for k in imu.dtype.names})
            w.add_message(cid, log_time=ns, data=msg.SerializeToString(), publish_time=ns)
        w.finish()
    return imu


def test_unchunked_file_without_indexes(tmp_path: Path) -> None:
    from mcap.writer import IndexType

    path = tmp_path / "flat.mcap"
    imu = _library_file(path, 120, use_chunking=False, index_types=IndexType.NONE)
    with McapReader(path) as r:
        assert r.topics()["/imu"].count == 120
        assert same_bits(r.read("/imu"), imu)


def test_truncated_library_file_recovers_leading_chunks(tmp_path: Path) -> None:
    path = tmp_path / "lib.mcap"
    imu = _library_file(path, 2000, chunk_size=20000)
    cut = tmp_path / "libcut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(InputError, match="truncated"):
        McapReader(cut)
    with McapReader(cut, recover=True) as r:
        got = r.read("/imu")
    assert 0 < len(got) == r.recovered_messages < 2000
    assert same_bits(got, imu[: len(got)])


def test_writer_without_with_block_and_empty_file(tmp_path: Path) -> None:
    w = McapWriter(tmp_path / "plain.mcap")
    w.write_records("/imu", imu_records(5))
    assert not (tmp_path / "plain.mcap").exists()  # still under its temporary name
    w.close()
    with McapWriter(tmp_path / "empty.mcap"):
        pass
    with McapReader(tmp_path / "plain.mcap") as r:
        assert len(r.read("/imu")) == 5
    with McapReader(tmp_path / "empty.mcap") as r:
        assert r.topics() == {} and r.metadata() == {}
        assert list(r.iter_blocks([])) == []
    with pytest.raises(KinsError, match="output folder"):
        McapWriter(tmp_path / "no" / "such" / "dir.mcap").open()


def test_library_stream_reader_validates_our_crcs(good_file) -> None:
    """The mcap library's stream reader with CRC validation (chunks and data section) accepts the file."""
    from mcap.records import Chunk, DataEnd, Footer
    from mcap.stream_reader import StreamReader

    path, imu = good_file
    with open(path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True, emit_chunks=False).records)
    assert sum(1 for r in records if type(r).__name__ == "Message") == len(imu)
    with open(path, "rb") as f:
        kinds = {type(r) for r in StreamReader(f, validate_crcs=True, emit_chunks=True).records}
    assert {Chunk, DataEnd, Footer} <= kinds


_FUZZ_SOURCE: dict[str, bytes] = {}


def _fuzz_bytes() -> tuple[bytes, np.ndarray]:
    if not _FUZZ_SOURCE:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "f.mcap"
            with McapWriter(p, chunk_size=2048, metadata={"m": {"k": "v"}}) as w:
                w.write_records("/imu", imu_records(60))
                w.write_messages("/replay/events", [{"time_s": 0.1, "kind": "k", "detail": "d"}], [0.1])
            _FUZZ_SOURCE["data"] = p.read_bytes()
    return _FUZZ_SOURCE["data"], imu_records(60)


@given(
    edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), min_size=1, max_size=6),
    cut=st.one_of(st.none(), st.floats(0, 1)),
    recover=st.booleans(),
)
def test_damaged_files_give_input_error_or_intact_data(tmp_path_factory, edits, cut, recover) -> None:
    """Random byte damage and truncation: the reader returns correct messages or raises
    a one-line KinsError/InputError naming the file; never another exception, never wrong values."""
    data, imu = _fuzz_bytes()
    buf = bytearray(data)
    for where, value in edits:
        buf[min(int(where * len(buf)), len(buf) - 1)] = value
    if cut is not None:
        buf = buf[: int(cut * len(buf))]
    path = tmp_path_factory.mktemp("fz") / "fz.mcap"
    path.write_bytes(bytes(buf))
    try:
        with McapReader(path, recover=recover) as r:
            r.topics()
            r.metadata()
            if "/imu" in r.topics():
                got = r.read("/imu")
                # every record read back is one that was written: damage drops messages (chunk
                # CRCs), never alters them
                written = {row.tobytes() for row in imu}
                assert all(row.tobytes() in written for row in got)
                list(r.iter_blocks(["/imu"], block_s=0.1))
            if "/replay/events" in r.topics():
                r.read_messages("/replay/events")
    except KinsError as exc:
        assert "fz.mcap" in str(exc)


def test_copy_channels_keeps_foreign_channels_byte_for_byte(tmp_path: Path) -> None:
    """A JSON channel from another tool is copied with its schema, log times and bytes."""
    import json

    from mcap.reader import make_reader
    from mcap.writer import Writer

    src = tmp_path / "foreign.mcap"
    payloads = [json.dumps({"v": i}).encode() for i in range(30)]
    with open(src, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Counter", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/counter", "json", sid)
        for i, p in enumerate(payloads):
            w.add_message(cid, log_time=10**9 * i, data=p, publish_time=10**9 * i)
        w.finish()
    dst = tmp_path / "copy.mcap"
    with McapReader(src) as r, McapWriter(dst) as w:
        with pytest.raises(InputError, match="encoded as 'json'"):
            r.read("/counter")
        w.copy_channels(r, ["/counter"])
        with pytest.raises(KinsError, match="not a kins-replay schema"):
            w.write_messages("/counter", [{"v": 1}], [0.0], schema="Counter")
    with open(dst, "rb") as f:
        got = [
            (s.name, s.encoding, c.message_encoding, m.log_time, m.data)
            for s, c, m in make_reader(f).iter_messages()
        ]
    assert got == [("Counter", "jsonschema", "json", 10**9 * i, p) for i, p in enumerate(payloads)]


def test_summary_crc_follows_the_spec(good_file) -> None:
    """Footer summary_crc = CRC-32 of the bytes from summary start through the footer's
    summary_offset_start field (MCAP spec); summary offsets point at their record groups."""
    import zlib

    path, _ = good_file
    data = path.read_bytes()
    footer = len(data) - 8 - 29
    assert data[footer] == 0x02 and data[-8:] == b"\x89MCAP0\r\n"
    summary_start, offsets_start, crc = struct.unpack_from("<QQI", data, footer + 9)
    assert crc == zlib.crc32(data[summary_start : footer + 9 + 16])
    pos = offsets_start
    groups = {}
    while pos < footer:
        op, length = struct.unpack_from("<BQ", data, pos)
        assert op == 0x0E
        group_op, start, glen = struct.unpack_from("<BQQ", data, pos + 9)
        groups[group_op] = (start, glen)
        assert data[start] == group_op
        pos += 9 + length
    assert {0x03, 0x04, 0x0B, 0x08} <= set(groups)  # schemas, channels, statistics, chunk indexes


def test_reordered_or_padded_record_arrays_are_repacked(tmp_path: Path) -> None:
    imu = imu_records(20)
    names = list(imu.dtype.names)[::-1]
    reordered = np.empty(20, dtype=[(n, "<f8") for n in names])
    padded = np.empty(
        20,
        dtype=np.dtype(
            {
                "names": list(imu.dtype.names),
                "formats": ["<f8"] * len(names),
                "offsets": [16 * i for i in range(len(names))],
            }
        ),
    )
    for n in names:
        reordered[n] = imu[n]
        padded[n] = imu[n]
    with McapWriter(tmp_path / "r.mcap") as w:
        w.write_records("/imu", reordered)
        w.write_records("/imu/compensated", padded)
    with McapReader(tmp_path / "r.mcap") as r:
        assert same_bits(r.read("/imu"), imu) and same_bits(r.read("/imu/compensated"), imu)
