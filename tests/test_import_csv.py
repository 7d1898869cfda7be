"""CSV telemetry importer: units, axes, column order, rejections, streaming blocks, properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers.csv_telemetry import read_csv, wrap_2pi, wrap_pi
from kinsreplay.importers.report import SourceReport


def _read(path, kind, axes="frd", block_bytes=1 << 20, strict=False):
    rep = SourceReport(str(path), strict=strict)
    blocks = list(read_csv(path, kind, rep, axes=axes, block_bytes=block_bytes))
    recs = np.concatenate(blocks) if blocks else channels.empty_records(channels.CHANNEL_SCHEMAS[
        {"imu": channels.IMU, "gnss": channels.GNSS, "air": channels.AIR, "mag": channels.MAG,
         "ref": channels.REFERENCE}[kind]], 0)
    return recs, rep


def test_imu_units_column_order_and_dt(tmp_path):
    p = tmp_path / "imu.csv"
    p.write_text(
        "acc_z_mps2,extra,time_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,temp_c\n"
        "-9.81,a,0.000,1,2,3,0.1,0.2,20\n"
        "-9.80,b,0.005,180,0,-90,0.1,0.2,21\n"
        "-9.79,c,0.010,0,0,0,0.1,0.2,\n"
        "-9.78,d,0.020,0,0,0,0.1,0.2,22\n"
    )
    r, rep = _read(p, "imu")
    assert r.dtype == channels.channel_dtype(channels.IMU)
    np.testing.assert_allclose(r["time_s"], [0, 0.005, 0.01, 0.02])
    # first dt: median interval of the block (0.005, 0.005, 0.01 -> 0.005)
    np.testing.assert_allclose(r["dt_s"], [0.005, 0.005, 0.005, 0.01], atol=1e-15)
    np.testing.assert_allclose(r["gyro_x"][:2], [math.radians(1), math.pi])
    np.testing.assert_allclose(r["gyro_z"][1], -math.pi / 2)
    np.testing.assert_allclose(r["acc_z"], [-9.81, -9.80, -9.79, -9.78])
    np.testing.assert_allclose(r["temp_k"], [293.15, 294.15, np.nan, 295.15])
    assert np.isnan(r["gyro_freq_x"]).all()
    assert rep.read == 4 and rep.rejected_total == 0


def test_gost_axes_map_to_frd(tmp_path):
    p = tmp_path / "imu.csv"
    p.write_text("time_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,acc_z_mps2,"
                 "gyro_freq_x_hz,gyro_freq_y_hz,gyro_freq_z_hz\n"
                 "0.0,10,20,30,1,9.81,3,5000,5001,5002\n0.005,10,20,30,1,9.81,3,5000,5001,5002\n")
    r, _ = _read(p, "imu", axes="gost")
    # GOST body X fwd, Y up, Z right -> FRD: x = X, y = Z, z = -Y
    np.testing.assert_allclose([r["gyro_x"][0], r["gyro_y"][0], r["gyro_z"][0]],
                               np.radians([10, 30, -20]))
    np.testing.assert_allclose([r["acc_x"][0], r["acc_y"][0], r["acc_z"][0]], [1, 3, -9.81])
    assert (r["gyro_freq_y"][0], r["gyro_freq_z"][0]) == (5002, 5001)
    m = tmp_path / "mag.csv"
    m.write_text("time_s,mag_x_ut,mag_y_ut,mag_z_ut\n0,10,-40,5\n")
    rm, _ = _read(m, "mag", axes="gost")
    np.testing.assert_allclose([rm["mag_x_t"][0], rm["mag_y_t"][0], rm["mag_z_t"][0]],
                               [10e-6, 5e-6, 40e-6])


def test_gnss_air_mag_ref_conversions(tmp_path):
    g = tmp_path / "gnss.csv"
    g.write_text("time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,fix,sats,hdop,pos_std_m\n"
                 "1.0,55.75,37.6,150.5,1,2,-0.5,1,9,0.8,2.5\n"
                 "2.0,55.75,37.6,150.5,1,2,-0.5,0,0,,\n"
                 "3.0,95,37.6,150.5,1,2,-0.5,1,9,0.8,2.5\n"
                 "4.0,55.76,37.61,151,,,,2,12,0.7,1.5\n")
    r, rep = _read(g, "gnss")
    assert r.size == 2
    np.testing.assert_allclose(r["lat_rad"], np.radians([55.75, 55.76]))
    np.testing.assert_allclose(r["pos_std_d_m"], [2.5, 1.5])
    assert list(r["fix_type"]) == [1, 2] and list(r["num_sats"]) == [9, 12]
    assert np.isnan(r["vn_mps"][1])
    assert rep.rejected["no fix (fix = 0)"].first_lines == [3]
    assert rep.rejected["lat_deg outside [-90, 90]"].first_lines == [4]
    a = tmp_path / "air.csv"
    a.write_text("time_s,p_static_pa,p_total_pa,t_air_c\n0.5,101325,101500,-55\n")
    ra, _ = _read(a, "air")
    assert ra["p_total_pa"][0] == 101500 and ra["t_air_k"][0] == pytest.approx(218.15)
    f = tmp_path / "ref.csv"
    f.write_text("time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg\n"
                 "0,10,20,30,180,-10,-90\n1,10,20,30,-190,5,360\n")
    rr, _ = _read(f, "ref")
    np.testing.assert_allclose(rr["roll_rad"], [math.pi, math.radians(170)])
    np.testing.assert_allclose(rr["heading_rad"], [math.radians(270), 0.0])
    assert np.isnan(rr["vn_mps"]).all()


def test_rejections_with_line_numbers_and_strict(tmp_path):
    p = tmp_path / "mag.csv"
    p.write_text("time_s,mag_x_ut,mag_y_ut,mag_z_ut\n"
                 "0.0,1,2,3\n"      # 2
                 "0.1,1,x,3\n"      # 3 not a number
                 "\n"               # 4 blank: ignored
                 "0.2,1,2\n"        # 5 wrong field count
                 "0.0,1,2,3\n"      # 6 time not after previous
                 "-1,1,2,3\n"       # 7 negative time
                 "0.3,1,,3\n"       # 8 empty value
                 "0.4,1,2,3\n")     # 9
    r, rep = _read(p, "mag")
    np.testing.assert_allclose(r["time_s"], [0.0, 0.4])
    assert rep.read == 8 and rep.ignored == 1
    got = {k: v.first_lines for k, v in rep.rejected.items()}
    assert got == {"not a number in column mag_y_ut": [3], "wrong number of fields (expected 4)": [5],
                   "time not after the previous sample": [6], "negative time_s": [7],
                   "empty value in column mag_y_ut": [8]}
    with pytest.raises(InputError, match=r"mag.csv: line 3: not a number"):
        _read(p, "mag", strict=True)


def test_missing_columns_and_empty_file(tmp_path):
    p = tmp_path / "imu.csv"
    p.write_text("time_s,gyro_x_dps\n0,1\n")
    with pytest.raises(InputError, match="missing column"):
        _read(p, "imu")
    e = tmp_path / "empty.csv"
    e.write_text("")
    with pytest.raises(InputError, match="empty file"):
        _read(e, "mag")
    with pytest.raises(InputError, match="no such file"):
        _read(tmp_path / "nope.csv", "mag")
    d = tmp_path / "dup.csv"
    d.write_text("time_s,note,mag_x_ut,note,,mag_y_ut,mag_z_ut\n0,a,1,b,,2,3\n")
    r, _ = _read(d, "mag")  # repeated or unnamed extra columns are fine
    assert r["mag_y_t"][0] == pytest.approx(2e-6)
    d.write_text("time_s,mag_x_ut,mag_x_ut,mag_y_ut,mag_z_ut\n0,1,1,2,3\n")
    with pytest.raises(InputError, match="mag_x_ut appear more than once"):
        _read(d, "mag")


def test_small_blocks_give_the_same_records(tmp_path):
    n = 2000
    t = np.arange(n) * 0.005
    rng = np.random.default_rng(1)
    vals = rng.normal(size=(n, 6))
    p = tmp_path / "imu.csv"
    body = "\n".join(",".join(f"{x:.9g}" for x in (t[i], *vals[i])) for i in range(n))
    p.write_text("time_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,acc_z_mps2\n" + body)
    big, _ = _read(p, "imu")
    small, rep = _read(p, "imu", block_bytes=997)
    assert rep.read == n and big.size == n
    assert big.tobytes() == small.tobytes()
    np.testing.assert_allclose(big["gyro_y"], np.radians(vals[:, 1]), rtol=1e-8)


def test_wrap_angles():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -0.1, np.nan])
    np.testing.assert_allclose(wrap_pi(a), [np.pi, np.pi, np.pi, -0.1, np.nan])
    np.testing.assert_allclose(wrap_2pi(np.array([-0.1, 2 * np.pi, 7.0])),
                               [2 * np.pi - 0.1, 0.0, 7.0 - 2 * np.pi])


_line = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6),
                           st.just("")), min_size=0, max_size=6).map(",".join)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=40)
@given(lines=st.lists(st.one_of(_line, st.binary(max_size=20).map(lambda b: b.decode("latin-1"))),
                      max_size=12))
def test_random_lines_never_crash(tmp_path, lines):
    p = tmp_path / "mag.csv"
    p.write_bytes(("time_s,mag_x_ut,mag_y_ut,mag_z_ut\n" + "\n".join(lines)).encode("utf-8", "replace"))
    try:
        r, rep = _read(p, "mag")
    except InputError:
        return
    assert rep.read >= r.size
    assert np.isfinite(r["time_s"]).all() and (np.diff(r["time_s"]) > 0).all()
    assert rep.read == rep.ignored + rep.rejected_total + r.size or "\r" in "".join(lines)


@given(values=st.lists(st.one_of(st.none(), st.floats(allow_nan=False)), max_size=40),
       start=st.integers(0, 10), chunks=st.integers(1, 3))
def test_float_column_matches_pyarrow(values, start, chunks):
    import pyarrow as pa

    from kinsreplay.importers._columns import float_column

    arr = pa.array(values, type=pa.float64())[min(start, len(values)):]
    parts = [arr[i::chunks] for i in range(chunks)] if len(arr) else [arr]
    col = pa.chunked_array(parts, type=pa.float64())
    want = [np.nan if v is None else v for part in parts for v in part.to_pylist()]
    np.testing.assert_array_equal(float_column(col), np.asarray(want, dtype=np.float64))


def test_gzip_input_and_damaged_gzip(tmp_path):
    import gzip

    text = "time_s,mag_x_ut,mag_y_ut,mag_z_ut\n" + "".join(f"{i * 0.1:.1f},1,2,3\n" for i in range(500))
    p = tmp_path / "mag.csv.gz"
    p.write_bytes(gzip.compress(text.encode()))
    r, rep = _read(p, "mag", block_bytes=1000)
    assert r.size == 500 and rep.read == 500
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2])
    with pytest.raises(InputError, match="bad.csv.gz: cannot read"):
        _read(bad, "mag", block_bytes=1000)


_num = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-5, 2**40).map(str),
                 st.just(""), st.text(alphabet="0123456789.-e", max_size=5))


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=40)
@given(rows=st.lists(st.lists(_num, min_size=9, max_size=9).map(",".join), max_size=8))
def test_whatever_the_gnss_parser_yields_the_store_accepts(tmp_path, rows):
    from kinsreplay.store import McapWriter

    p = tmp_path / "gnss.csv"
    p.write_text("time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,fix,sats\n" + "\n".join(rows) + "\n")
    r, rep = _read(p, "gnss")
    with McapWriter(tmp_path / "g.mcap") as w:
        if r.size:
            w.write_records(channels.GNSS, r)
    assert r.size + rep.rejected_total + rep.ignored == rep.read
