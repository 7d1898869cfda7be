"""Simulated recordings: the MCAP file, determinism (same seed -> same bytes), the CLI, and the
raw files (CSV and NMEA with recorder timestamps) read back by independent parsers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pynmea2
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from kinsreplay.channels import AIR, GNSS, IMU, MAG, REFERENCE, TRUTH, channel_dtype
from kinsreplay.cli import app
from kinsreplay.sim import nmea
from kinsreplay.sim.raw_files import write_raw_files
from kinsreplay.sim.recording import simulate, write_mcap
from kinsreplay.store import McapReader

TOPICS = (IMU, GNSS, AIR, MAG, REFERENCE, TRUTH)


@pytest.fixture(scope="module")
def drive_rec():
    return simulate("drive", seed=7, duration_s=150.0)


def test_mcap_holds_every_channel_and_the_drawn_errors(tmp_path: Path, drive_rec) -> None:
    path = tmp_path / "d.mcap"
    write_mcap(drive_rec, path)
    with McapReader(path) as r:
        topics = r.topics()
        assert set(TOPICS) <= set(topics)
        for topic in TOPICS:
            back = r.read(topic)
            assert back.dtype == channel_dtype(topic)
            for name in back.dtype.names:      # field by field: NaN compares equal there
                np.testing.assert_array_equal(back[name], drive_rec.channels[topic][name])
        meta = r.metadata()
    assert topics[IMU].count == 30_000 and topics[TRUTH].count == 7501
    assert meta["simulation"]["seed"] == "7" and meta["simulation"]["scenario"] == "drive"
    assert len(meta["simulation.errors"]["gyro_bias_at_start_dph"].split(",")) == 3
    assert "accel_bias_mg" in meta["simulation.errors"] and "mag_soft_iron" in meta["simulation.errors"]


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    paths = []
    for i, seed in enumerate((3, 3, 4)):
        p = tmp_path / f"s{i}.mcap"
        write_mcap(simulate("flight", seed=seed, duration_s=40.0), p)
        paths.append(p.read_bytes())
    assert paths[0] == paths[1]
    assert paths[0] != paths[2]


def test_imu_records(drive_rec) -> None:
    imu = drive_rec.channels[IMU]
    np.testing.assert_allclose(np.diff(imu["time_s"]), 0.005, atol=1e-12)
    assert imu["time_s"][0] == pytest.approx(0.005)
    assert np.all(np.isfinite(imu["gyro_freq_x"])) and abs(np.mean(imu["gyro_freq_x"]) - 5000.0) < 100.0
    assert np.all((imu["temp_k"] > 280.0) & (imu["temp_k"] < 320.0))
    # standing still: specific force ~ -g along z, the gyro bias of the 90 deg/h class
    still = imu["time_s"] < 100.0
    assert np.mean(imu["acc_z"][still]) == pytest.approx(-9.815, abs=0.05)
    assert np.max(np.abs(np.degrees(np.mean(imu["gyro_z"][still])) * 3600.0)) < 600.0


def test_cli_simulate_with_raw_dir(tmp_path: Path) -> None:
    raw = tmp_path / "raw"
    raw.mkdir()
    out = tmp_path / "f.mcap"
    res = CliRunner().invoke(app, ["simulate", "static", "-o", str(out), "--duration", "20", "--seed", "2",
                                   "--raw-dir", str(raw)])
    assert res.exit_code == 0, res.output
    assert out.exists()
    for name in ("imu.csv", "air.csv", "mag.csv", "gnss.csv", "ref.csv", "gnss.nmea", "ref.nmea"):
        assert (raw / name).stat().st_size > 0
    bad = CliRunner().invoke(app, ["simulate", "drive", "-o", str(tmp_path / "x.mcap"), "--raw-dir",
                                   str(tmp_path / "missing")])
    assert bad.exit_code != 0
    assert not (tmp_path / "x.mcap").exists()


def test_raw_csv_files_match_the_channels(tmp_path: Path, drive_rec) -> None:
    import pandas as pd

    write_raw_files(drive_rec, tmp_path)
    imu = pd.read_csv(tmp_path / "imu.csv")
    rec = drive_rec.channels[IMU]
    assert list(imu.columns[:7]) == ["time_s", "gyro_x_dps", "gyro_y_dps", "gyro_z_dps", "acc_x_mps2",
                                     "acc_y_mps2", "acc_z_mps2"]
    np.testing.assert_allclose(np.radians(imu["gyro_y_dps"]), rec["gyro_y"], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(imu["temp_c"] + 273.15, rec["temp_k"], atol=1e-9)
    air = pd.read_csv(tmp_path / "air.csv")
    assert air["p_total_pa"].isna().all()                 # the car has no pitot: empty cells
    mag = pd.read_csv(tmp_path / "mag.csv")
    np.testing.assert_allclose(mag["mag_x_ut"] * 1e-6, drive_rec.channels[MAG]["mag_x_t"], atol=1e-12)
    ref = pd.read_csv(tmp_path / "ref.csv")
    np.testing.assert_allclose(np.radians(ref["heading_deg"]), drive_rec.channels[REFERENCE]["heading_rad"],
                               atol=1e-8)
    gnss = pd.read_csv(tmp_path / "gnss.csv")
    np.testing.assert_allclose(np.radians(gnss["lat_deg"]), drive_rec.channels[GNSS]["lat_rad"], atol=1e-12)


def test_raw_nmea_files_parse_with_valid_checksums(tmp_path: Path, drive_rec) -> None:
    write_raw_files(drive_rec, tmp_path)
    sep = float(drive_rec.metadata["simulation"]["geoid_undulation_m"])
    g = drive_rec.channels[GNSS]
    kinds: dict[str, int] = {}
    gga = []
    for line in (tmp_path / "gnss.nmea").read_text().splitlines():
        stamp, text = line.split(",", 1)
        msg = pynmea2.parse(text, check=True)
        kinds[type(msg).__name__] = kinds.get(type(msg).__name__, 0) + 1
        if type(msg).__name__ == "GGA":
            gga.append((float(stamp), msg.latitude, msg.longitude, float(msg.altitude) + float(msg.geo_sep)))
    assert kinds == {"GGA": g.size, "RMC": g.size, "VTG": g.size, "GST": g.size}
    arr = np.array(gga)
    np.testing.assert_allclose(arr[:, 0], g["time_s"], atol=1e-6)
    np.testing.assert_allclose(arr[:, 1], np.degrees(g["lat_rad"]), atol=2e-9)
    np.testing.assert_allclose(arr[:, 2], np.degrees(g["lon_rad"]), atol=2e-9)
    np.testing.assert_allclose(arr[:, 3], g["alt_m"], atol=1e-3)
    assert sep != 0.0
    ref = drive_rec.channels[REFERENCE]
    heads = []
    for line in (tmp_path / "ref.nmea").read_text().splitlines():
        _, text = line.split(",", 1)
        msg = pynmea2.parse(text, check=True)
        if type(msg).__name__ == "HDT":
            heads.append(float(msg.heading))
    np.testing.assert_allclose(heads, np.degrees(ref["heading_rad"]) % 360.0, atol=1e-3)


@given(lat=st.floats(-89.999, 89.999), lon=st.floats(-179.999, 179.999), alt=st.floats(-100.0, 9000.0),
       speed=st.floats(0.0, 300.0), course=st.floats(0.0, 359.999))
def test_nmea_sentences_round_trip(lat: float, lon: float, alt: float, speed: float, course: float) -> None:
    hms, dmy = "123456.78", "150626"
    msg = pynmea2.parse(nmea.gga("GP", hms, lat, lon, alt, 14.0, 1, 9, 0.9), check=True)
    assert msg.latitude == pytest.approx(lat, abs=2e-9)
    assert msg.longitude == pytest.approx(lon, abs=2e-9)
    assert float(msg.altitude) == pytest.approx(alt, abs=6e-4)
    rmc = pynmea2.parse(nmea.rmc("GP", hms, dmy, lat, lon, speed, course), check=True)
    assert float(rmc.spd_over_grnd) * 1852.0 / 3600.0 == pytest.approx(speed, abs=1e-4)
    assert float(rmc.true_course) == pytest.approx(course, abs=6e-4)
    vtg = pynmea2.parse(nmea.vtg("GP", speed, course), check=True)
    assert float(vtg.spd_over_grnd_kmph) == pytest.approx(speed * 3.6, abs=1e-4)


def test_utc_fields_round_hundredths() -> None:
    import datetime as dt

    when = dt.datetime(2026, 12, 31, 23, 59, 59, 996000, tzinfo=dt.UTC)
    assert nmea.utc_fields(when) == ("000000.00", "010127")
    # the classic GGA example of the NMEA literature, checksum 47
    assert nmea.checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,") == "47"
    assert float(pynmea2.parse(nmea.hdt("GP", 361.5), check=True).heading) == 1.5
    assert math.isclose(nmea.course_deg(-1.0, 0.0), 180.0)


def test_raw_files_import_end_to_end(tmp_path: Path, drive_rec) -> None:
    """The raw files read back through ``kins-replay import`` give the simulated channels."""
    write_raw_files(drive_rec, tmp_path)
    out = tmp_path / "imported.mcap"
    args = ["import", "csv", "--imu", str(tmp_path / "imu.csv"), "--gnss", str(tmp_path / "gnss.csv"),
            "--air", str(tmp_path / "air.csv"), "--mag", str(tmp_path / "mag.csv"),
            "--reference", str(tmp_path / "ref.csv"), "-o", str(out)]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    nm = tmp_path / "nmea.mcap"
    res = CliRunner().invoke(app, ["import", "nmea", str(tmp_path / "ref.nmea"), "--role", "reference",
                                   "-o", str(nm)])
    assert res.exit_code == 0, res.output
    ch = drive_rec.channels
    with McapReader(out) as r:
        imu, gnss, air, ref = r.read(IMU), r.read(GNSS), r.read(AIR), r.read(REFERENCE)
    assert imu.size == ch[IMU].size and gnss.size == ch[GNSS].size
    np.testing.assert_allclose(imu["gyro_z"], ch[IMU]["gyro_z"], atol=1e-12)
    np.testing.assert_allclose(imu["acc_x"], ch[IMU]["acc_x"], atol=1e-9)
    np.testing.assert_allclose(gnss["lat_rad"], ch[GNSS]["lat_rad"], atol=1e-12)
    np.testing.assert_allclose(air["p_static_pa"], ch[AIR]["p_static_pa"], atol=1e-4)
    np.testing.assert_allclose(ref["heading_rad"], ch[REFERENCE]["heading_rad"], atol=1e-7)
    with McapReader(nm) as r:
        ref_n = r.read(REFERENCE)
    assert ref_n.size == ch[REFERENCE].size
    np.testing.assert_allclose(ref_n["time_s"], ch[REFERENCE]["time_s"], atol=1e-6)
    np.testing.assert_allclose(ref_n["alt_m"], ch[REFERENCE]["alt_m"], atol=1e-3)
    np.testing.assert_allclose(ref_n["roll_rad"], ch[REFERENCE]["roll_rad"], atol=1e-4)
    np.testing.assert_allclose(ref_n["lat_rad"], ch[REFERENCE]["lat_rad"], atol=1e-10)


def test_nmea_reports_no_fix_in_dropouts(tmp_path: Path) -> None:
    from kinsreplay.config import load_config

    cfg = load_config(overrides={"sensors": {"gnss": {"dropout_rate_per_h": 200.0, "dropout_mean_s": 4.0}}})
    rec = simulate("static", cfg, seed=5, duration_s=300.0)
    write_raw_files(rec, tmp_path)
    qualities, stamps = [], []
    for line in (tmp_path / "gnss.nmea").read_text().splitlines():
        stamp, text = line.split(",", 1)
        msg = pynmea2.parse(text, check=True)
        if type(msg).__name__ == "GGA":
            qualities.append(int(msg.gps_qual))
            stamps.append(float(stamp))
    dropped = int(rec.metadata["simulation.errors"]["gnss_epochs_dropped"])
    assert dropped > 20
    assert qualities.count(0) == dropped
    assert qualities.count(1) == rec.channels[GNSS].size
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-6)      # the receiver never stops talking


@pytest.mark.parametrize(("overrides", "key"), [
    ({"sensors": {"gnss": {"rate_hz": 0.0}}}, "sensors.gnss.rate_hz"),
    ({"sensors": {"gnss": {"latency_s": -0.1}}}, "sensors.gnss.latency_s"),
    ({"sensors": {"reference": {"white_fraction": 1.5}}}, "sensors.reference.white_fraction"),
    ({"simulation": {"truth_rate_hz": -1.0}}, "simulation.truth_rate_hz"),
])
def test_bad_simulator_configuration_is_a_one_line_error(overrides: dict, key: str) -> None:
    from kinsreplay.config import load_config
    from kinsreplay.errors import ConfigError

    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        simulate("static", load_config(overrides=overrides), duration_s=5.0)
