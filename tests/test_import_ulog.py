"""PX4 ULog importer on two real (trimmed) logs: old and new field formats, units, frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers.report import SourceReport
from kinsreplay.importers.ulog import _imu, _MessageCounter, load_ulog

DATA = Path(__file__).parent / "data" / "px4"
SMALL = DATA / "cubeorange_vtol_small_trimmed.ulg"
SITL = DATA / "px4_sitl_events_trimmed.ulg"


@pytest.fixture(scope="module")
def small():
    rep = SourceReport(str(SMALL), unit="messages")
    return load_ulog(SMALL, rep), rep


@pytest.fixture(scope="module")
def sitl():
    rep = SourceReport(str(SITL), unit="messages")
    return load_ulog(SITL, rep), rep


def _tilt_from_acc(imu: np.ndarray) -> tuple[float, float]:
    """Roll and pitch (rad) of a still FRD IMU from its mean specific force (f = -g in body)."""
    ax, ay, az = (float(np.mean(imu[k])) for k in ("acc_x", "acc_y", "acc_z"))
    return float(np.arctan2(-ay, -az)), float(np.arctan2(ax, np.hypot(ay, az)))


def test_old_format_log(small):
    data, rep = small
    ch = data.channels
    assert set(ch) == {channels.IMU, channels.MAG, channels.AIR, channels.GNSS, channels.REFERENCE}
    assert ch[channels.IMU].size == 1298 and ch[channels.GNSS].size == 32
    t_first = min(float(r["time_s"][0]) for r in ch.values())
    assert t_first == 0.0 and all((np.diff(r["time_s"]) > 0).all() for r in ch.values())
    g = ch[channels.GNSS]
    # int32 1e-7 deg and mm in this old format
    assert np.degrees(g["lat_rad"][0]) == pytest.approx(63.4170622, abs=1e-9)
    assert np.degrees(g["lon_rad"][0]) == pytest.approx(10.4082151, abs=1e-9)
    assert g["alt_m"][0] == pytest.approx(106.766, abs=1e-6)
    assert g["pos_std_n_m"][0] == pytest.approx(3.26, abs=1e-5) and set(g["fix_type"]) == {1}
    imu = ch[channels.IMU]
    assert np.median(imu["dt_s"]) == pytest.approx(4.888e-3, abs=2e-6)  # gyro_integral_dt in microseconds
    f0 = np.linalg.norm([np.mean(imu[k][:100]) for k in ("acc_x", "acc_y", "acc_z")])
    assert f0 == pytest.approx(9.8, abs=0.3)
    mag = ch[channels.MAG]
    norm_ut = np.linalg.norm(np.column_stack([mag["mag_x_t"], mag["mag_y_t"], mag["mag_z_t"]]), axis=1) * 1e6
    assert 35 < np.median(norm_ut) < 70  # Earth's field near Trondheim is about 52 uT
    air = ch[channels.AIR]
    assert 95_000 < np.median(air["p_static_pa"]) < 105_000
    ok = np.isfinite(air["p_total_pa"])
    assert ok.sum() > 50 and (air["p_total_pa"][ok] >= air["p_static_pa"][ok]).all()
    assert data.metadata["reference"]["kind"] == "onboard-estimate"
    assert rep.rejected_total == 0 and rep.read == 4310


def test_onboard_attitude_matches_accelerometer_tilt(small):
    data, _ = small
    imu, ref = data.channels[channels.IMU], data.channels[channels.REFERENCE]
    first = imu[imu["time_s"] < 0.5]
    roll, pitch = _tilt_from_acc(first)
    r0 = ref[ref["time_s"] < 0.5]
    assert np.degrees(np.median(r0["roll_rad"])) == pytest.approx(np.degrees(roll), abs=1.5)
    assert np.degrees(np.median(r0["pitch_rad"])) == pytest.approx(np.degrees(pitch), abs=1.5)
    assert ((ref["heading_rad"] >= 0) & (ref["heading_rad"] < 2 * np.pi)).all()


def test_new_format_sitl_log(sitl):
    data, rep = sitl
    g = data.channels[channels.GNSS]
    # float degrees in the new format; SITL's default home is Zurich, 488 m ellipsoidal
    assert np.degrees(g["lat_rad"]).mean() == pytest.approx(47.3977, abs=1e-3)
    assert g["alt_m"].mean() == pytest.approx(488.0, abs=2.0)
    assert rep.rejected["vehicle_gps_position: no 3D fix (PX4 fix_type 0)"].count == 146
    assert data.origin_us == 1710773350318000
    ref = data.channels[channels.REFERENCE]
    good = np.isfinite(ref["lat_rad"])
    assert good.sum() > 50
    assert np.degrees(ref["lat_rad"][good]).mean() == pytest.approx(47.3977, abs=1e-3)
    imu = data.channels[channels.IMU]
    assert np.median(imu["dt_s"]) == pytest.approx(4.0e-3, abs=1e-9)
    air = data.channels[channels.AIR]
    # ISA pressure at ~488 m is about 95.5 kPa
    assert np.median(air["p_static_pa"]) == pytest.approx(95_500, abs=700)


def test_old_float_seconds_integral_dt():
    n = 4
    d = {f"gyro_rad[{i}]": np.zeros(n, np.float32) for i in range(3)}
    d.update({f"accelerometer_m_s2[{i}]": np.full(n, -9.8 if i == 2 else 0.0, np.float32) for i in range(3)})
    d["gyro_integral_dt"] = np.full(n, 0.004, np.float32)
    d["timestamp"] = np.arange(n) * 4000
    rep = SourceReport("synthetic", unit="messages")
    rec = _imu(d, np.arange(n) * 0.004, rep, _MessageCounter(None, {}))
    np.testing.assert_allclose(rec["dt_s"], 0.004, rtol=1e-6)


def test_not_a_ulog(tmp_path):
    p = tmp_path / "x.ulg"
    p.write_bytes(b"not a ulog at all" * 10)
    with pytest.raises(InputError, match="x.ulg"):
        load_ulog(p, SourceReport(str(p)))
    with pytest.raises(InputError, match="no such file"):
        load_ulog(tmp_path / "none.ulg", SourceReport("none"))


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=12, deadline=None)
@given(cut=st.integers(min_value=0, max_value=SMALL.stat().st_size),
       flips=st.lists(st.tuples(st.integers(min_value=0, max_value=SMALL.stat().st_size - 1),
                                st.integers(min_value=1, max_value=255)), max_size=6))
def test_corrupted_ulog_gives_records_or_input_error(tmp_path, cut, flips):
    data = bytearray(SMALL.read_bytes()[:cut])
    for pos, x in flips:
        if pos < len(data):
            data[pos] ^= x
    p = tmp_path / "bad.ulg"
    p.write_bytes(bytes(data))
    try:
        out = load_ulog(p, SourceReport(str(p), unit="messages"))
    except InputError:
        return
    for recs in out.channels.values():
        assert (np.diff(recs["time_s"]) > 0).all() and (recs["time_s"] >= 0).all()


def test_sensor_baro_fallback_in_hpa():
    from kinsreplay.importers.ulog import _air

    t_us = np.arange(5, dtype=np.uint64) * 50_000
    data = {"sensor_baro": {"timestamp": t_us, "pressure": np.full(5, 1013.25, np.float32)}}
    rep = SourceReport("synthetic", unit="messages")
    counter = _MessageCounter(None, {})
    rec = _air(data, lambda d, key=None: d["timestamp"].astype(np.int64) * 1e-6, rep, counter)
    np.testing.assert_allclose(rec["p_static_pa"], 101325.0, rtol=1e-6)
    assert np.isnan(rec["p_total_pa"]).all() and "hPa" in counter.sources[channels.AIR]
