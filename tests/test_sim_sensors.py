"""Simulator sensor error models produce the configured statistics (closed forms, published
models: the Allan variance of white noise plus a first-order Gauss-Markov process, the WMM
field from pygeomag, the standard atmosphere from ``ambiance``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinsreplay.channels import AIR, GNSS, IMU, MAG, REFERENCE, TRUTH
from kinsreplay.config import load_config
from kinsreplay.nav.attitude import quat_to_dcm_array
from kinsreplay.sim.noise import first_order_lag, gauss_markov, quantize
from kinsreplay.sim.recording import simulate

DPH = math.pi / 180.0 / 3600.0


def _overlapping_adev(rate: np.ndarray, dt: float, taus_s: list[float]) -> np.ndarray:
    theta = np.concatenate([[0.0], np.cumsum(rate) * dt])
    out = []
    for tau in taus_s:
        m = int(round(tau / dt))
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[: -2 * m]
        out.append(math.sqrt(np.mean(d**2) / (2.0 * (m * dt) ** 2)))
    return np.array(out)


def _gm_avar(sigma: float, T: float, tau: np.ndarray) -> np.ndarray:
    """Allan variance of a first-order Gauss-Markov process (q_c^2 = 2 sigma^2 / T)."""
    qc2 = 2.0 * sigma**2 / T
    x = tau / T
    return qc2 * T**2 / tau * (1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x))


def test_gauss_markov_statistics() -> None:
    rng = np.random.default_rng(5)
    x = gauss_markov(rng, 400_000, [2.0, 0.5], tau_s=3.0, dt_s=0.1, dims=2)
    assert np.std(x[:, 0]) == pytest.approx(2.0, rel=0.03)
    assert np.std(x[:, 1]) == pytest.approx(0.5, rel=0.03)
    lag1 = np.corrcoef(x[1:, 0], x[:-1, 0])[0, 1]
    assert lag1 == pytest.approx(math.exp(-0.1 / 3.0), abs=0.003)
    lag30 = np.corrcoef(x[30:, 1], x[:-30, 1])[0, 1]
    assert lag30 == pytest.approx(math.exp(-1.0), abs=0.03)


def test_first_order_lag_step_response() -> None:
    u = np.ones(200)
    u[0] = 0.0
    y = first_order_lag(u, tau_s=0.02, dt_s=0.005)
    k = np.arange(1, 200)
    np.testing.assert_allclose(y[1:], 1.0 - np.exp(-k * 0.005 / 0.02), rtol=1e-12)


def test_quantize_to_binary_lsb() -> None:
    x = np.random.default_rng(1).normal(0.0, 1e-3, 1000)
    q = quantize(x, 1.5e-5)                 # nearest power of two: 2^-16
    lsb = 2.0**-16
    assert np.all(np.abs(q - x) <= lsb / 2 + 1e-18)
    np.testing.assert_array_equal(q / lsb, np.round(q / lsb))


@pytest.fixture(scope="module")
def static_run():
    cfg = load_config(overrides={
        "sensors": {"gyro": {"bias_corr_time_s": 10.0, "bias_instability_dph": 200.0},
                    "reference": {"corr_time_s": 2.0}},
        "simulation": {"thermal": {"warmup_rise_c": 0.0}},
    })
    return cfg, simulate("static", cfg, seed=11, duration_s=1200.0)


@pytest.fixture(scope="module")
def static_perfect(static_run):
    cfg, _ = static_run
    return simulate("static", cfg, seed=11, duration_s=1200.0, perfect=True)


def test_gyro_allan_deviation_shows_arw_and_bias_instability(static_run, static_perfect) -> None:
    cfg, rec = static_run
    g = cfg["sensors"]["gyro"]
    imu, ideal = rec.channels[IMU], static_perfect.channels[IMU]
    taus = np.array([0.05, 0.2, 1.0, 5.0, 10.0, 30.0])
    arw = math.radians(g["arw_dpsh"]) / 60.0
    expected = np.sqrt(arw**2 / taus + _gm_avar(g["bias_instability_dph"] * DPH, g["bias_corr_time_s"], taus))
    for ax in "xyz":
        err = imu[f"gyro_{ax}"] - ideal[f"gyro_{ax}"]
        adev = _overlapping_adev(err, 0.005, list(taus))
        np.testing.assert_allclose(adev[:3], expected[:3], rtol=0.06)    # ARW slope -1/2
        np.testing.assert_allclose(adev[3:], expected[3:], rtol=0.3)     # the Gauss-Markov hump
    # the ARW read off at tau = 1 s, in deg/sqrt(h)
    err = imu["gyro_x"] - ideal["gyro_x"]
    n_at_1s = _overlapping_adev(err, 0.005, [0.1])[0] * math.sqrt(0.1) * 60.0 * 180.0 / math.pi
    assert n_at_1s == pytest.approx(g["arw_dpsh"], rel=0.06)


def test_errors_match_the_metadata(static_run, static_perfect) -> None:
    cfg, rec = static_run
    errors = rec.metadata["simulation.errors"]
    imu, ideal = rec.channels[IMU], static_perfect.channels[IMU]
    b0 = np.array([float(v) for v in errors["gyro_bias_at_start_dph"].split(",")])
    mean_err = np.array([np.mean(imu[f"gyro_{ax}"] - ideal[f"gyro_{ax}"]) for ax in "xyz"]) / DPH
    # the in-run Gauss-Markov part (200 deg/h, 10 s) averages down to ~ 200 sqrt(2 * 10 / 1200)
    np.testing.assert_allclose(mean_err, b0, atol=90.0)
    assert np.max(np.abs(b0)) > 10.0
    ba = np.array([float(v) for v in errors["accel_bias_mg"].split(",")]) * 9.80665e-3
    scale = np.array([float(v) for v in errors["accel_scale_error_ppm"].split(",")]) * 1e-6
    mis = np.array([float(v) for v in errors["accel_misalignment_mrad"].split(",")]).reshape(3, 3) * 1e-3
    f_true = np.column_stack([ideal[f"acc_{ax}"] for ax in "xyz"])
    predicted = f_true @ (np.eye(3) + np.diag(scale) + mis).T + ba
    measured = np.column_stack([imu[f"acc_{ax}"] for ax in "xyz"])
    # up to the in-run Gauss-Markov bias (0.05 mg, 300 s: barely averaged over 20 min)
    np.testing.assert_allclose(measured.mean(axis=0), predicted.mean(axis=0), atol=2e-3)
    assert np.max(np.abs(ba)) > 3e-3
    vrw = cfg["sensors"]["accel"]["vrw_mpsh"] / 60.0
    assert np.std(np.diff(measured[:, 0])) / math.sqrt(2) == pytest.approx(vrw / math.sqrt(0.005), rel=0.03)


def test_gnss_errors_have_the_configured_std(static_run) -> None:
    cfg, rec = static_run
    c = cfg["sensors"]["gnss"]
    g, truth = rec.channels[GNSS], rec.channels[TRUTH]
    assert np.all(np.diff(g["time_s"]) == pytest.approx(1.0 / c["rate_hz"]))
    k = np.searchsorted(truth["time_s"], g["time_s"])
    dn = (g["lat_rad"] - truth["lat_rad"][k]) * 6_362_000.0
    dd = -(g["alt_m"] - truth["alt_m"][k])
    assert np.std(dn) == pytest.approx(math.hypot(c["pos_noise_h_m"], c["pos_corr_sigma_m"]), rel=0.06)
    assert np.std(dd) == pytest.approx(math.hypot(c["pos_noise_v_m"], c["pos_corr_sigma_m"]), rel=0.06)
    assert np.std(g["ve_mps"]) == pytest.approx(c["vel_noise_mps"], rel=0.05)
    np.testing.assert_allclose(g["pos_std_n_m"], math.hypot(c["pos_noise_h_m"], c["pos_corr_sigma_m"]))


def test_reference_has_the_stated_two_sigma_errors(static_run) -> None:
    cfg, rec = static_run
    c = cfg["sensors"]["reference"]
    ref, truth = rec.channels[REFERENCE], rec.channels[TRUTH]
    k = np.searchsorted(truth["time_s"], ref["time_s"])
    arcmin = math.pi / 180.0 / 60.0
    d_head = np.angle(np.exp(1j * (ref["heading_rad"] - truth["heading_rad"][k])))
    d_roll = ref["roll_rad"] - truth["roll_rad"][k]
    assert 2 * np.std(d_head) / arcmin == pytest.approx(c["heading_2sigma_arcmin"], rel=0.08)
    assert 2 * np.std(d_roll) / arcmin == pytest.approx(c["roll_pitch_2sigma_arcmin"], rel=0.08)
    dn = (ref["lat_rad"] - truth["lat_rad"][k]) * 6_362_000.0
    de = (ref["lon_rad"] - truth["lon_rad"][k]) * 6_394_000.0 * math.cos(truth["lat_rad"][0])
    assert 2 * math.sqrt(np.mean(dn**2 + de**2)) == pytest.approx(c["pos_h_2sigma_m"], rel=0.08)
    dh = ref["alt_m"] - truth["alt_m"][k]
    assert 2 * np.std(dh) == pytest.approx(c["pos_v_2sigma_m"], rel=0.08)


def test_magnetometer_reads_the_wmm_field(static_perfect) -> None:
    from pygeomag import GeoMag

    rec = static_perfect
    mag, truth = rec.channels[MAG], rec.channels[TRUTH]
    m_b = np.column_stack([mag[f"mag_{ax}_t"] for ax in "xyz"])[:100]
    from kinsreplay.nav.attitude import euler_to_quat_array

    q = euler_to_quat_array(truth["roll_rad"][:100], truth["pitch_rad"][:100], truth["heading_rad"][:100])
    m_n = np.einsum("nij,nj->ni", quat_to_dcm_array(q), m_b)
    year = float(rec.metadata["simulation.errors"]["mag_model_year"])
    r = GeoMag().calculate(math.degrees(truth["lat_rad"][0]), math.degrees(truth["lon_rad"][0]),
                           truth["alt_m"][0] / 1000.0, year)
    np.testing.assert_allclose(np.linalg.norm(m_b, axis=1), r.f * 1e-9, rtol=1e-6)
    np.testing.assert_allclose(np.degrees(np.arctan2(m_n[:, 1], m_n[:, 0])), r.d, atol=1e-4)
    np.testing.assert_allclose(np.degrees(np.arctan2(m_n[:, 2], np.hypot(m_n[:, 0], m_n[:, 1]))), r.i,
                               atol=1e-4)


def test_magnetometer_errors(static_run, static_perfect) -> None:
    cfg, rec = static_run
    c = cfg["sensors"]["mag"]
    meas = np.column_stack([rec.channels[MAG][f"mag_{ax}_t"] for ax in "xyz"])
    ideal = np.column_stack([static_perfect.channels[MAG][f"mag_{ax}_t"] for ax in "xyz"])
    soft_text = rec.metadata["simulation.errors"]["mag_soft_iron"]
    soft = np.array([float(v) for v in soft_text.split(",")]).reshape(3, 3)
    resid = meas - ideal @ (np.eye(3) + soft).T
    np.testing.assert_allclose(resid.mean(axis=0), np.array(c["hard_iron_ut"]) * 1e-6, atol=2e-9)
    assert np.std(resid[:, 0]) == pytest.approx(c["noise_ut"] * 1e-6, rel=0.05)
    np.testing.assert_allclose(soft, soft.T)


def test_static_pressure_is_the_standard_atmosphere(static_perfect) -> None:
    from ambiance import Atmosphere

    rec = static_perfect
    air, truth = rec.channels[AIR], rec.channels[TRUTH]
    h_msl = truth["alt_m"][0] - float(rec.metadata["simulation"]["geoid_undulation_m"])
    expected = Atmosphere(h_msl).pressure[0]              # ambiance takes geometric height
    np.testing.assert_allclose(air["p_static_pa"], expected, rtol=1e-6)
    assert np.all(np.isnan(air["p_total_pa"]))            # no pitot on the bench


def test_flight_total_pressure_from_true_airspeed() -> None:
    from ambiance import Atmosphere

    rec = simulate("flight", seed=2, duration_s=260.0, perfect=True)
    air, traj = rec.channels[AIR], rec.trajectory
    k = np.arange(0, air.size, 97)
    s = traj.states(air["time_s"][k])
    atm = Atmosphere(s.h - float(rec.metadata["simulation"]["geoid_undulation_m"]))
    np.testing.assert_allclose(air["p_static_pa"][k], atm.pressure, rtol=1e-6)
    mach = s.tas_mps / atm.speed_of_sound
    np.testing.assert_allclose(air["p_total_pa"][k], atm.pressure * (1.0 + 0.2 * mach**2) ** 3.5, rtol=1e-6)
    np.testing.assert_allclose(air["t_air_k"][k], atm.temperature * (1.0 + 0.2 * mach**2), rtol=1e-6)
    assert mach.max() > 0.25


def test_gnss_dropouts_and_latency() -> None:
    cfg = load_config(overrides={"sensors": {"gnss": {"dropout_rate_per_h": 60.0, "dropout_mean_s": 8.0,
                                                      "latency_s": 0.05, "rate_hz": 5.0}}})
    rec = simulate("drive", cfg, seed=4, duration_s=900.0)
    g = rec.channels[GNSS]
    text = rec.metadata["simulation.errors"]["gnss_dropouts_s"]
    drops = [tuple(map(float, d.split("-"))) for d in text.split(";")]
    assert len(drops) >= 5
    for a, b in drops:
        assert not np.any((g["time_s"] >= a) & (g["time_s"] < b))
    assert int(rec.metadata["simulation.errors"]["gnss_epochs_dropped"]) > 0
    assert np.all(np.diff(g["time_s"]) >= 0.2 - 1e-9)
    # the recorded time is 50 ms after the time of validity
    s = rec.trajectory.states(g["time_s"] - 0.05)
    dn = (g["lat_rad"] - s.lat) * 6_362_000.0
    assert np.std(dn) < 2.0 and abs(np.mean(dn)) < 0.3


@pytest.mark.parametrize(("qnh", "d_t"), [(99_500.0, 15.0), (103_000.0, -20.0), (101_325.0, 0.0)])
def test_non_standard_day_is_hydrostatic(qnh: float, d_t: float) -> None:
    """Static pressure of a non-standard day against an independent integration of
    dp/dH = -p g0 / (R (T_std(H) + dT)) from p(0) = QNH."""
    from scipy.integrate import solve_ivp

    from kinsreplay.nav import atmosphere as atm
    from kinsreplay.sim.pressure import static_pressure

    H = np.array([0.0, 150.0, 1500.0, 6000.0])
    sol = solve_ivp(lambda h, y: -y * atm.G0 / (atm.R_AIR * (atm.temperature(h) + d_t)), (0.0, 6000.0), [qnh],
                    t_eval=H, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(static_pressure(H, qnh, d_t), sol.y[0], atol=1e-6)
