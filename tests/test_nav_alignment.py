"""Stationary alignment: level, heading, b0 and stillness against the synthetic truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_synthetic import field_with_declination, mag_records, still_imu

from kinsreplay.config import load_config
from kinsreplay.errors import InputError
from kinsreplay.nav import attitude as att
from kinsreplay.nav import magnetic
from kinsreplay.nav.alignment import align_stationary, first_reference_heading

LAT, LON, H = math.radians(55.75), math.radians(37.6), 180.0
DPH = math.radians(1.0) / 3600.0


def _euler(q: np.ndarray) -> np.ndarray:
    return np.array(att.quat_to_euler(q))


def test_level_heading_and_b0_exact_without_noise() -> None:
    truth = np.array([math.radians(3.0), math.radians(-2.0), math.radians(140.0)])
    q = att.euler_to_quat(*truth)
    bias = np.array([50.0, -30.0, 90.0]) * DPH
    imu = still_imu(q, LAT, H, 60.0, gyro_bias=bias)
    decl = math.radians(10.0)
    mag = mag_records(np.arange(0, 60, 0.02), q, field_with_declination(decl))
    cfg = load_config(overrides={"alignment": {"declination_deg": 10.0}})
    init = align_stationary(imu, mag, LAT, LON, H, cfg)
    np.testing.assert_allclose(_euler(init.q_nb), truth, atol=1e-9)
    np.testing.assert_allclose(init.gyro_bias_rps / DPH, bias / DPH, atol=1e-6)
    assert init.stationary and init.method == "stationary-level+magnetic(declination configured)"
    assert init.time_s == imu["time_s"][0]
    np.testing.assert_array_equal(init.v_ned_mps, 0.0)
    # level 1-sigma from the configured 1 mg accelerometer bias: 1e-3 g / g = 1 mrad
    assert init.att_std_rad[0] == pytest.approx(9.80665e-3 / 9.8156, rel=1e-3)


def test_noisy_level_within_the_averaging_bound() -> None:
    truth = np.array([math.radians(-1.0), math.radians(4.0), math.radians(300.0)])
    q = att.euler_to_quat(*truth)
    sigma = 0.02                                  # m/s^2 per sample, 12000 samples
    imu = still_imu(q, LAT, H, 60.0, acc_noise=sigma, gyro_noise=1e-3, seed=7)
    cfg = load_config(overrides={"alignment": {"initial_heading_deg": 300.0}})
    init = align_stationary(imu, None, LAT, LON, H, cfg)
    bound = 4 * sigma / math.sqrt(12000) / 9.8   # 4-sigma of the mean, rad
    err = _euler(init.q_nb) - truth
    assert abs(err[0]) < bound and abs(err[1]) < bound
    assert init.stationary
    assert init.method == "stationary-level+configured-heading"
    assert any("no magnetometer" in note for note in init.notes)
    # b0: noise of the mean 1e-3/sqrt(12000) rad/s = 1.9 deg/h at 1 sigma
    assert np.all(np.abs(init.gyro_bias_rps) < 4 * 1e-3 / math.sqrt(12000))


def test_wmm_declination_and_iron_correction() -> None:
    date = "2026-06-15"
    truth_heading = math.radians(75.0)
    q = att.euler_to_quat(0.02, -0.01, truth_heading)
    imu = still_imu(q, LAT, H, 30.0)
    field = magnetic.field_ned(LAT, LON, H, date)
    hard = np.array([2e-6, -1.5e-6, 1e-6])
    mag = mag_records(np.arange(0, 30, 0.02), q, field, hard_iron=hard)
    cfg = load_config(overrides={"alignment": {"mag_hard_iron_t": hard.tolist()}})
    init = align_stationary(imu, mag, LAT, LON, H, cfg, date=date)
    assert _euler(init.q_nb)[2] == pytest.approx(truth_heading, abs=1e-9)
    assert init.method == "stationary-level+magnetic(declination WMM)"
    assert init.declination_rad == pytest.approx(magnetic.declination(LAT, LON, H, date), abs=1e-12)
    # the autonomous mode goes on with the alignment's declination (the recording's date)
    from kinsreplay.nav.autonomous import AutonomousMode

    assert AutonomousMode(cfg, init).declination_rad == init.declination_rad
    # without the hard-iron correction the heading is off by degrees
    init2 = align_stationary(imu, mag, LAT, LON, H, load_config(), date=date)
    assert abs(_euler(init2.q_nb)[2] - truth_heading) > math.radians(2.0)


def test_motion_detected() -> None:
    q = att.euler_to_quat(0.0, 0.0, 1.0)
    imu = still_imu(q, LAT, H, 60.0, gyro_bias=np.full(3, 90 * DPH))
    t = imu["time_s"]
    imu["acc_x"] += 0.5 * np.sin(2 * np.pi * 0.1 * t)  # driving off and braking
    imu["gyro_z"] += math.radians(3.0) * np.sin(2 * np.pi * 0.05 * t)
    cfg = load_config(overrides={"alignment": {"initial_heading_deg": 57.3}})
    init = align_stationary(imu, None, LAT, LON, H, cfg)
    assert not init.stationary
    np.testing.assert_array_equal(init.gyro_bias_rps, 0.0)
    assert any("not still" in note for note in init.notes)


def test_heading_sources() -> None:
    q = att.euler_to_quat(0.0, 0.0, 2.0)
    imu = still_imu(q, LAT, H, 10.0)
    with pytest.raises(InputError, match="initial_heading_deg"):
        align_stationary(imu, None, LAT, LON, H, load_config())
    init = align_stationary(imu, None, LAT, LON, H, load_config(), initial_heading_rad=2.0)
    assert _euler(init.q_nb)[2] == pytest.approx(2.0, abs=1e-9)
    assert init.method == "stationary-level+given-heading"
    cfg = load_config(overrides={"alignment": {"heading_source": "reference"}})
    with pytest.raises(InputError, match="reference"):
        align_stationary(imu, None, LAT, LON, H, cfg)
    with pytest.raises(InputError, match="/mag"):
        align_stationary(imu, None, LAT, LON, H,
                         load_config(overrides={"alignment": {"heading_source": "magnetic"}}))
    ref = np.zeros(3, dtype=[("heading_rad", "<f8")])
    ref["heading_rad"] = [np.nan, 1.25, 1.3]
    assert first_reference_heading(ref) == 1.25
