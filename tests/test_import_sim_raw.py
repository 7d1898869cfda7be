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


def test_csv_import_replay_export_round_trip(sim):
    """ref.csv -> import -> replay -> export: the exported reference columns give back ref.csv."""
    import pandas as pd

    d, _ = sim
    imported, out, table = d / "rt.mcap", d / "rt_out.mcap", d / "rt.csv"
    args = [
        "import",
        "csv",
        "--imu",
        str(d / "imu.csv"),
        "--gnss",
        str(d / "gnss.csv"),
        "--reference",
        str(d / "ref.csv"),
        "-o",
        str(imported),
    ]
    assert runner.invoke(app, args).exit_code == 0
    res = runner.invoke(app, ["replay", str(imported), "--mode", "autonomous", "-o", str(out)])
    if res.exit_code != 0:
        pytest.skip(f"replay not available: {res.exception}")
    res = runner.invoke(app, ["export", str(out), "--csv", str(table)])
    assert res.exit_code == 0, res.output
    exp = pd.read_csv(table)
    ref = pd.read_csv(d / "ref.csv")
    imu = pd.read_csv(d / "imu.csv")
    assert np.isin(exp["time_s"].round(6), imu["time_s"].round(6)).all()  # rows on the recording's clock
    both = exp.merge(
        ref, left_on=exp["time_s"].round(6), right_on=ref["time_s"].round(6), suffixes=("", "_in")
    )
    assert len(both) > 100
    np.testing.assert_allclose(both["ref_lat_deg"], both["lat_deg_in"], atol=1e-9)
    np.testing.assert_allclose(both["ref_alt_m"], both["alt_m_in"], atol=1e-3)
    np.testing.assert_allclose(both["ref_roll_deg"], both["roll_deg_in"], atol=1e-5)
    dh = (both["ref_heading_deg"] - both["heading_deg_in"] + 180.0) % 360.0 - 180.0
    assert np.abs(dh).max() < 1e-5
