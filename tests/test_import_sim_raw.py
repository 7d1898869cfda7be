"""The simulator's raw files (``simulate drive --raw-dir``, engineer G's writer) imported back
agree with the channels the simulator wrote directly: an independent check of the CSV and NMEA
importers' units, frames, epochs and times."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from kinsreplay import channels
from kinsreplay.cli import app
from kinsreplay.store import McapReader

runner = CliRunner()


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    res = runner.invoke(
        app,
        [
            "simulate",
            "drive",
            "--duration",
            "20",
            "--seed",
            "3",
            "-o",
            str(d / "sim.mcap"),
            "--raw-dir",
            str(d),
        ],
    )
    if res.exit_code != 0:
        pytest.skip(f"simulator not available: {res.output} {res.exception}")
    with McapReader(d / "sim.mcap") as r:
        truth = {
            t: r.read(t)
            for t in (channels.IMU, channels.GNSS, channels.AIR, channels.MAG, channels.REFERENCE)
        }
    return d, truth


def test_csv_files_match_the_simulator(sim):
    d, want = sim
    out = d / "csv.mcap"
    res = runner.invoke(
        app,
        [
            "import",
            "csv",
            "--imu",
            str(d / "imu.csv"),
            "--gnss",
            str(d / "gnss.csv"),
            "--air",
            str(d / "air.csv"),
            "--mag",
            str(d / "mag.csv"),
            "--reference",
            str(d / "ref.csv"),
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    with McapReader(out) as r:
        imu, w = r.read(channels.IMU), want[channels.IMU]
        assert imu.size == w.size
        np.testing.assert_allclose(imu["time_s"], w["time_s"], atol=1e-6)
        np.testing.assert_allclose(imu["dt_s"], w["dt_s"], atol=2e-6)
        for k in ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "gyro_freq_x", "temp_k"):
            np.testing.assert_allclose(imu[k], w[k], rtol=1e-9, atol=1e-12)
        g, w = r.read(channels.GNSS), want[channels.GNSS]
        assert g.size == w.size
        np.testing.assert_allclose(g["lat_rad"], w["lat_rad"], atol=1e-12)
        np.testing.assert_allclose(g["alt_m"], w["alt_m"], atol=1e-4)
        np.testing.assert_allclose(g["pos_std_d_m"], w["pos_std_d_m"], atol=1e-4)
        assert (g["fix_type"] == w["fix_type"]).all() and (g["num_sats"] == w["num_sats"]).all()
        m, w = r.read(channels.MAG), want[channels.MAG]
        np.testing.assert_allclose(m["mag_z_t"], w["mag_z_t"], atol=1e-12)
        ref, w = r.read(channels.REFERENCE), want[channels.REFERENCE]
        dh = np.angle(np.exp(1j * (ref["heading_rad"] - w["heading_rad"])))
        assert np.abs(dh).max() < 1e-7 and np.abs(ref["roll_rad"] - w["roll_rad"]).max() < 1e-7
        a, w = r.read(channels.AIR), want[channels.AIR]
        np.testing.assert_allclose(a["p_static_pa"], w["p_static_pa"], atol=1e-4)


def test_nmea_files_match_the_simulator(sim):
    d, want = sim
    out = d / "nmea.mcap"
    assert (
        runner.invoke(
            app, ["import", "nmea", str(d / "gnss.nmea"), "--role", "gnss", "-o", str(out)]
        ).exit_code
        == 0
    )
    res = runner.invoke(
        app, ["import", "nmea", str(d / "ref.nmea"), "--role", "reference", "--into", str(out)]
    )
    assert res.exit_code == 0, res.output
    with McapReader(out) as r:
        g, w = r.read(channels.GNSS), want[channels.GNSS]
        assert g.size == w.size
        np.testing.assert_allclose(g["time_s"], w["time_s"], atol=1e-6)
        np.testing.assert_allclose(g["lat_rad"], w["lat_rad"], atol=1e-10)
        np.testing.assert_allclose(g["lon_rad"], w["lon_rad"], atol=1e-10)
        np.testing.assert_allclose(g["alt_m"], w["alt_m"], atol=2e-3)
        np.testing.assert_allclose(g["vn_mps"], w["vn_mps"], atol=2e-3)
        np.testing.assert_allclose(g["ve_mps"], w["ve_mps"], atol=2e-3)
        np.testing.assert_allclose(g["pos_std_n_m"], w["pos_std_n_m"], atol=2e-3)
        ref, w = r.read(channels.REFERENCE), want[channels.REFERENCE]
        assert ref.size == w.size
        dh = np.degrees(np.angle(np.exp(1j * (ref["heading_rad"] - w["heading_rad"]))))
        assert np.abs(dh).max() < 2e-3
        np.testing.assert_allclose(np.degrees(ref["roll_rad"]), np.degrees(w["roll_rad"]), atol=2e-3)
        np.testing.assert_allclose(np.degrees(ref["pitch_rad"]), np.degrees(w["pitch_rad"]), atol=2e-3)
        np.testing.assert_allclose(ref["alt_m"], w["alt_m"], atol=2e-3)
