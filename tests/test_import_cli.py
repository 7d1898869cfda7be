"""`kins-replay import ...` end to end: CSV -> MCAP -> read back, --into/--replace, --strict,
determinism, and every format through the CLI."""

from __future__ import annotations

import json
import math
from functools import reduce
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from kinsreplay import channels
from kinsreplay.cli import app
from kinsreplay.errors import KinsError
from kinsreplay.store import McapReader

runner = CliRunner()
PX4 = Path(__file__).parent / "data" / "px4" / "cubeorange_vtol_small_trimmed.ulg"


def _run(*args: str):
    return runner.invoke(app, ["import", *map(str, args)])


def _csvs(d: Path) -> dict[str, Path]:
    n = 250
    t = np.round(np.arange(n) * 0.005, 6)
    rng = np.random.default_rng(7)
    imu = rng.normal(size=(n, 6))
    (d / "imu.csv").write_text(
        "time_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,acc_z_mps2,temp_c\n"
        + "".join(f"{t[i]},{','.join(f'{x:.6f}' for x in imu[i])},25\n" for i in range(n))
    )
    (d / "gnss.csv").write_text(
        "time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,fix,sats,hdop,pos_std_m\n"
        "0.0,55.1,37.2,150,1,2,3,1,9,0.9,2\n1.0,55.2,37.3,151,1,2,3,1,9,0.9,2\n"
    )
    (d / "air.csv").write_text(
        "time_s,p_static_pa,p_total_pa,t_air_c\n0.0,101325,101400,15\n0.1,101320,101401,15\n"
    )
    (d / "mag.csv").write_text("time_s,mag_x_ut,mag_y_ut,mag_z_ut\n0.0,20,-1,45\n0.02,20,-1,45\n")
    (d / "ref.csv").write_text(
        "time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,vn_mps\n0.0,55.1,37.2,150,1,2,350,1.5\n"
    )
    np.save(d / "imu_values.npy", imu)
    return {
        "imu": d / "imu.csv",
        "gnss": d / "gnss.csv",
        "air": d / "air.csv",
        "mag": d / "mag.csv",
        "reference": d / "ref.csv",
    }


def _import_csv(d: Path, out: Path):
    f = _csvs(d)
    return _run(
        "csv",
        "--imu",
        f["imu"],
        "--gnss",
        f["gnss"],
        "--air",
        f["air"],
        "--mag",
        f["mag"],
        "--reference",
        f["reference"],
        "-o",
        out,
    )


def test_csv_round_trip(tmp_path):
    out = tmp_path / "drive.mcap"
    res = _import_csv(tmp_path, out)
    assert res.exit_code == 0, res.output
    assert "imu.csv: 250 lines read; imported 250 to /imu; 0 rejected" in res.output
    imu_in = np.round(np.load(tmp_path / "imu_values.npy"), 6)
    with McapReader(out) as r:
        topics = r.topics()
        assert {t: topics[t].count for t in topics} == {
            "/imu": 250,
            "/gnss": 2,
            "/air": 2,
            "/mag": 2,
            "/reference": 1,
        }
        imu = r.read(channels.IMU)
        np.testing.assert_allclose(imu["gyro_x"], np.radians(imu_in[:, 0]), rtol=1e-12)
        np.testing.assert_allclose(imu["acc_z"], imu_in[:, 5], rtol=1e-12)
        np.testing.assert_allclose(imu["dt_s"], 0.005, atol=1e-9)
        np.testing.assert_allclose(imu["temp_k"], 298.15)
        g = r.read(channels.GNSS)
        assert g["lat_rad"][1] == pytest.approx(math.radians(55.2)) and g["num_sats"][0] == 9
        ref = r.read(channels.REFERENCE)
        assert ref["heading_rad"][0] == pytest.approx(math.radians(350)) and math.isnan(ref["ve_mps"][0])
        assert r.read(channels.MAG)["mag_z_t"][0] == pytest.approx(45e-6)
        meta = r.metadata()
    rec = meta["import /air,/gnss,/imu,/mag,/reference"]
    assert rec["format"] == "csv" and rec["inputs"] == "imu.csv,gnss.csv,air.csv,mag.csv,ref.csv"


def test_same_input_same_file(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert _import_csv(tmp_path / "a", tmp_path / "a" / "x.mcap").exit_code == 0
    assert _import_csv(tmp_path / "b", tmp_path / "b" / "x.mcap").exit_code == 0
    assert (tmp_path / "a" / "x.mcap").read_bytes() == (tmp_path / "b" / "x.mcap").read_bytes()


def _nmea(body: str) -> str:
    return f"${body}*{reduce(lambda a, c: a ^ ord(c), body, 0):02X}"


def test_into_and_replace(tmp_path):
    out = tmp_path / "rec.mcap"
    f = _csvs(tmp_path)
    assert _run("csv", "--imu", f["imu"], "-o", out).exit_code == 0
    log = tmp_path / "mrk32.nmea"
    gga = "GPGGA,120000.00,5530.0000,N,03730.0000,E,4,12,0.6,150.0,M,14.0,M,,"
    log.write_text(f"0.50,{_nmea(gga)}\n0.51,{_nmea('GPHDT,45.0,T')}\n")
    res = _run("nmea", log, "--role", "reference", "--into", out)
    assert res.exit_code == 0, res.output
    with McapReader(out) as r:
        assert set(r.topics()) == {"/imu", "/reference"}
        ref = r.read(channels.REFERENCE)
        assert ref["heading_rad"][0] == pytest.approx(math.pi / 4) and ref["alt_m"][0] == pytest.approx(164.0)
        assert r.read(channels.IMU).size == 250
        assert r.metadata()["reference"]["kind"] == "independent"
    res = _run("nmea", log, "--role", "reference", "--into", out)
    assert isinstance(res.exception, KinsError) and "already has channel(s) /reference" in str(res.exception)
    log.write_text(f"0.70,{_nmea(gga)}\n0.71,{_nmea('GPHDT,90.0,T')}\n")
    assert _run("nmea", log, "--role", "reference", "--into", out, "--replace").exit_code == 0
    with McapReader(out) as r:
        ref = r.read(channels.REFERENCE)
        assert (
            ref.size == 1 and ref["time_s"][0] == 0.70 and ref["heading_rad"][0] == pytest.approx(math.pi / 2)
        )
        assert r.read(channels.IMU).size == 250


def test_strict_leaves_no_output(tmp_path):
    p = tmp_path / "mag.csv"
    p.write_text("time_s,mag_x_ut,mag_y_ut,mag_z_ut\n0,1,2,3\n0.1,1,bad,3\n")
    out = tmp_path / "m.mcap"
    res = _run("csv", "--mag", p, "--strict", "-o", out)
    assert isinstance(res.exception, KinsError) and "line 3: not a number in column mag_y_ut" in str(
        res.exception
    )
    assert not out.exists() and not list(tmp_path.glob(".m.mcap*"))
    res = _run("csv", "--mag", p, "-o", out, "--json")
    assert res.exit_code == 0
    report = json.loads(res.stdout)
    assert report["sources"][0]["rejected"] == {"not a number in column mag_y_ut": {"count": 1, "first": [3]}}


def test_ulog_gins_ros2_through_the_cli(tmp_path):
    res = _run("ulog", PX4, "-o", tmp_path / "px4.mcap")
    assert res.exit_code == 0, res.output
    assert _run("ulog", PX4, "-o", tmp_path / "px4b.mcap").exit_code == 0
    assert (tmp_path / "px4.mcap").read_bytes() == (tmp_path / "px4b.mcap").read_bytes()
    with McapReader(tmp_path / "px4.mcap") as r:
        assert r.topics()["/imu"].count == 1298
        assert r.metadata()["reference"]["kind"] == "onboard-estimate"
    imu = tmp_path / "imu.txt"
    imu.write_text("".join(f"{100.005 + i * 0.005:.3f} 0.001 0 0 0 0 -0.049\n" for i in range(50)))
    gnss = tmp_path / "gnss.pos"
    gnss.write_text("100.1 30.5 114.4 20.0 0.01 0.01 0.02\n")
    res = _run("gins", "--imu", imu, "--gnss", gnss, "-o", tmp_path / "g.mcap")
    assert res.exit_code == 0, res.output
    with McapReader(tmp_path / "g.mcap") as r:
        assert r.read(channels.GNSS)["time_s"][0] == pytest.approx(0.1)
        assert r.read(channels.IMU)["gyro_x"][0] == pytest.approx(0.2)
        assert r.metadata()["import /gnss,/imu"]["option.time_origin_gps_sow"] == "100.0"
    truth = tmp_path / "truth.nav"
    truth.write_text("2107 100.5 30.5 114.4 20.0 0 0 0 0 0 90\n")
    res = _run("gins", "--truth", truth, "--into", tmp_path / "g.mcap")
    assert res.exit_code == 0, res.output
    with McapReader(tmp_path / "g.mcap") as r:  # the earlier import's time origin is reused
        assert r.read(channels.REFERENCE)["time_s"][0] == pytest.approx(0.5)
    from test_import_ros2 import write_bag

    bag = tmp_path / "bag.mcap"
    write_bag(bag, n_imu=40)
    res = _run(
        "ros2",
        bag,
        "--topic-pressure",
        "/static",
        "--topic-total-pressure",
        "/pitot",
        "-o",
        tmp_path / "r.mcap",
    )
    assert res.exit_code == 0, res.output
    with McapReader(tmp_path / "r.mcap") as r:
        assert {t: i.count for t, i in r.topics().items()} == {"/imu": 40, "/gnss": 1, "/mag": 2, "/air": 4}


def test_values_the_store_would_refuse_are_rejected_with_line_numbers(tmp_path):
    p = tmp_path / "gnss.csv"
    p.write_text("time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,fix,sats\n"
                 "0,55,37,100,0,0,0,1,-3\n"
                 "1,55,37,100,0,0,0,1.5,9\n"
                 "1e12,55,37,100,0,0,0,1,9\n"
                 "2,55,37,100,0,0,0,1,9\n")
    out = tmp_path / "g.mcap"
    res = _run("csv", "--gnss", p, "-o", out, "--json")
    assert res.exit_code == 0, res.output
    rejected = json.loads(res.stdout)["sources"][0]["rejected"]
    assert rejected["sats is not a non-negative integer"]["first"] == [2]
    assert rejected["fix is not a non-negative integer"]["first"] == [3]
    assert rejected["time beyond 1e10 s (not representable as MCAP nanoseconds)"]["first"] == [4]
    with McapReader(out) as r:
        assert r.read(channels.GNSS)["time_s"].tolist() == [2.0]
