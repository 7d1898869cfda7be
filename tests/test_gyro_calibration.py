"""Round trip: gyro model -> simulated rate-table session -> least-squares tables -> compensation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from kinsreplay.calibration.gyro_fit import SegmentAccumulator, fit_gyro_calibration, hat_basis
from kinsreplay.cli import app
from kinsreplay.config import load_config
from kinsreplay.errors import InputError
from kinsreplay.nav.gyrocomp import DPH, GyroCompensator, load_gyro_calibration
from kinsreplay.sim.gyro_calibration import CalibrationSchedule, simulate_gyro_calibration
from kinsreplay.sim.gyro_model import WaveGyroModel


def _model(seed: int, **changes: float) -> WaveGyroModel:
    c = dict(load_config()["sensors"]["gyro"])
    c.update(changes)
    return WaveGyroModel(c, np.random.default_rng(seed))


QUIET = {"arw_dpsh": 0.0, "bias_instability_dph": 0.0, "freq_noise_hz": 0.0, "misalignment_mrad": 0.0}


def test_noise_free_round_trip_recovers_the_model_at_the_grid_points() -> None:
    model = _model(11, **QUIET)
    sched = CalibrationSchedule.quick()
    imu, segs = simulate_gyro_calibration(model, sched)
    cal, report = fit_gyro_calibration(imu, segs)
    temps = np.sort(np.array(sched.temps_c))[::-1]          # f decreases with temperature
    f_true = model.frequency_hz(temps)
    b_true = model.bias_rps(temps)
    for k, ax in enumerate(cal.axes):
        np.testing.assert_allclose(ax.freq_hz, f_true[:, k], atol=1e-9)
        # within 0.01 deg/h: the Earth rate in the static intervals is scaled with the RC0
        # scale factor, which misses the 0.75 ppm of rate nonlinearity between 0 and 20 deg/s
        np.testing.assert_allclose(ax.bias_rps, b_true[:, k], atol=0.01 * DPH)
        np.testing.assert_allclose(ax.rate_rps, np.radians(sched.rates_dps))
        for tab, sign in ((ax.scale_pos, 1.0), (ax.scale_neg, -1.0)):
            for j, r in enumerate(np.radians(sched.rates_dps)):
                w = np.zeros((len(temps), 3))
                w[:, k] = sign * r
                e = model.scale_error(temps, w)[:, k]
                # the points sit at |r| (1 + e) off the nodes: a few 1e-9 of interpolation error
                np.testing.assert_allclose(tab[:, j], 1.0 / (1.0 + e), atol=1e-6)
        assert report["xyz"[k]]["bias_max_dph"] < 1e-6          # one point per node: interpolated
    # sign asymmetry made it into the tables
    assert np.all(np.abs(cal.axes[0].scale_pos - cal.axes[0].scale_neg) > 1e-7)


def test_noisy_round_trip_within_the_stated_standard_errors() -> None:
    model = _model(12, bias_instability_dph=0.0)
    sched = CalibrationSchedule(temps_c=[-50.0, 0.0, 55.0], rates_dps=[30.0, 250.0], static_s=30.0,
                                rate_s=6.0, transition_s=5.0)
    imu, segs = simulate_gyro_calibration(model, sched)
    cal, report = fit_gyro_calibration(imu, segs)
    temps = np.sort(np.array(sched.temps_c))[::-1]
    # bias known to the white-noise standard error of a 28-s mean (~3.4 deg/h), plus the
    # misalignment pick-up of the horizontal Earth rate (0.5 mrad x 8 deg/h)
    for k, ax in enumerate(cal.axes):
        se = report["xyz"[k]]["bias_stderr_dph"]
        assert 2.0 < se < 6.0
        err = (ax.bias_rps - model.bias_rps(temps)[:, k]) / DPH
        assert np.all(np.abs(err) < 4.5 * se + 0.1)
        w = np.zeros((len(temps), 3))
        w[:, k] = np.radians(250.0)
        e = model.scale_error(temps, w)[:, k]
        # scale factor at 250 deg/s: noise ~ 20 ppm, misalignment cross-coupling is on other axes
        assert np.all(np.abs(ax.scale_pos[:, 1] * (1.0 + e) - 1.0) < 1e-4)


def test_coarse_grid_least_squares_residuals_reported() -> None:
    model = _model(13, **QUIET)
    sched = CalibrationSchedule(temps_c=[-55.0, -20.0, 20.0, 60.0], rates_dps=[20.0, 200.0], static_s=6.0,
                                rate_s=3.0, transition_s=2.0, lat_deg=0.0)   # no vertical Earth rate
    imu, segs = simulate_gyro_calibration(model, sched)
    cal, report = fit_gyro_calibration(imu, segs, freq_points=2)
    assert cal.axes[0].freq_hz.size == 2
    # 4 plateaus on a 2-point grid: the nonlinear bias leaves a residual, reported
    for k in range(3):
        assert report["xyz"[k]]["bias_rms_dph"] > 0.1
    # the LS solution is the best straight line through the 4 static points
    ax = cal.axes[0]
    st_ = [s for s in segs if s["axis"] == "x" and s["kind"] == "static"]
    t0 = [s["t0_s"] for s in st_]
    idx = [int(np.searchsorted(imu["time_s"], t + 2.0)) for t in t0]
    f = np.array([imu["gyro_freq_x"][i] for i in idx])
    y = np.array([imu["gyro_x"][i] - s["true_rate_rps"] for i, s in zip(idx, st_, strict=True)])
    A = hat_basis(ax.freq_hz, f)
    np.testing.assert_allclose(ax.bias_rps, np.linalg.lstsq(A, y, rcond=None)[0], rtol=1e-6)


def test_missing_segments_refused() -> None:
    model = _model(14, **QUIET)
    imu, segs = simulate_gyro_calibration(model, CalibrationSchedule.quick())
    with pytest.raises(InputError, match="no static segments for gyro axis y"):
        fit_gyro_calibration(imu, [s for s in segs if not (s["axis"] == "y" and s["kind"] == "static")])
    with pytest.raises(InputError, match="both directions"):
        fit_gyro_calibration(imu, [s for s in segs if s["true_rate_rps"] >= 0 or s["axis"] != "z"])


def test_cli_simulate_calibrate_compensate(tmp_path: Path) -> None:
    runner = CliRunner()
    cal_mcap = tmp_path / "cal.mcap"
    res = runner.invoke(app, ["simulate", "gyro-calibration", "-o", str(cal_mcap), "--quick", "--seed", "3"])
    assert res.exit_code == 0, res.output
    toml = tmp_path / "gyro-cal.toml"
    res = runner.invoke(app, ["calibrate", "gyro", str(cal_mcap), "-o", str(toml), "--json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout[res.stdout.index("{"):])
    assert set(report) == {"x", "y", "z"}
    cal = load_gyro_calibration(toml)
    from kinsreplay.channels import IMU
    from kinsreplay.store import McapReader

    with McapReader(cal_mcap) as r:
        imu = r.read(IMU)
        segs = json.loads(r.metadata()["gyro_calibration"]["segments"])
    out = GyroCompensator(cal).process(imu)
    # compensated static segments of each axis: their mean is the Earth rate again
    for s in segs:
        if s["kind"] != "static":
            continue
        sel = (imu["time_s"] > s["t0_s"] + 1.0) & (imu["time_s"] <= s["t1_s"] - 1.0)
        mean = out[f"gyro_{s['axis']}"][sel].mean()
        # (the per-sample sign choice on noise of 0.07 deg/s with 100 ppm asymmetry: ~0.03 deg/h)
        assert abs(mean - s["true_rate_rps"]) < 0.1 * DPH
    # a recording without the session log is refused
    plain = tmp_path / "plain.toml"
    from kinsreplay.store import McapWriter

    bare = tmp_path / "bare.mcap"
    with McapWriter(bare) as w:
        w.write_records(IMU, imu[:10])
    res = runner.invoke(app, ["calibrate", "gyro", str(bare), "-o", str(plain)])
    assert res.exit_code != 0 and not plain.exists()


def test_segment_accumulator_blockwise_equals_direct_means() -> None:
    model = _model(15)
    imu, segs = simulate_gyro_calibration(model, CalibrationSchedule.quick())
    imu["gyro_y"][1000:1010] = np.nan                     # skipped samples
    acc = SegmentAccumulator(segs, 1.0)
    cuts = np.sort(np.random.default_rng(1).choice(len(imu), 25, replace=False))
    for part in np.split(imu, cuts):
        acc.add(part)
    got = acc.result()
    assert len(got) == len(segs)
    t = imu["time_s"]
    for g in got:
        sel = (t > g["t0_s"] + 1.0) & (t <= g["t1_s"] - 1.0)
        u = np.column_stack([imu[f"gyro_{a}"][sel] for a in "xyz"])
        f = np.column_stack([imu[f"gyro_freq_{a}"][sel] for a in "xyz"])
        ok = np.all(np.isfinite(u), axis=1)
        assert g["n"] == ok.sum()
        np.testing.assert_allclose(g["u"], u[ok].mean(axis=0), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(g["f"], f[ok].mean(axis=0), rtol=1e-13)
        np.testing.assert_allclose(g["u_std"], u[ok].std(axis=0), rtol=1e-7)


def test_raw_files_import_and_segments_file(tmp_path: Path) -> None:
    runner = CliRunner()
    raw = tmp_path / "raw"
    raw.mkdir()
    res = runner.invoke(app, ["simulate", "gyro-calibration", "-o", str(tmp_path / "c.mcap"), "--quick",
                              "--raw-dir", str(raw)])
    assert res.exit_code == 0, res.output
    assert (raw / "imu.csv").exists() and (raw / "segments.json").exists()
    res = runner.invoke(app, ["import", "csv", "--imu", str(raw / "imu.csv"), "-o", str(tmp_path / "i.mcap")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["calibrate", "gyro", str(tmp_path / "i.mcap"), "-o", str(tmp_path / "x.toml")])
    # (CliRunner calls the Typer app, not main(): the one-line KinsError is the exception)
    assert isinstance(res.exception, InputError) and "give the log with --segments" in str(res.exception)
    for src, out in ((["--segments", str(raw / "segments.json")], "i.toml"), ([], "c.toml")):
        mcap = "i.mcap" if src else "c.mcap"
        res = runner.invoke(app, ["calibrate", "gyro", str(tmp_path / mcap), "-o", str(tmp_path / out), *src])
        assert res.exit_code == 0, res.output
    a, b = load_gyro_calibration(tmp_path / "c.toml"), load_gyro_calibration(tmp_path / "i.toml")
    for x, y in zip(a.axes, b.axes, strict=True):
        # the CSV holds 12 significant digits: the tables agree to ~1e-9 deg/h and 1e-12
        np.testing.assert_allclose(x.bias_rps, y.bias_rps, atol=1e-6 * DPH)
        np.testing.assert_allclose(x.scale_pos, y.scale_pos, atol=1e-10)
        np.testing.assert_allclose(x.scale_neg, y.scale_neg, atol=1e-10)
    (raw / "bad.json").write_text('[{"axis": "x"}]')
    res = runner.invoke(app, ["calibrate", "gyro", str(tmp_path / "i.mcap"), "-o", str(tmp_path / "y.toml"),
                              "--segments", str(raw / "bad.json")])
    assert isinstance(res.exception, InputError) and "segment 0 lacks 'kind'" in str(res.exception)
