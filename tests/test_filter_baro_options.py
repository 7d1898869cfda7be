"""The optional states of the baro-inertial filter (not in the paper, default off): the
wind-shear random walk of the wind states, and the residual gyro / accelerometer bias states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_filter_support import errors, flight, initial_state, run_mode

from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.errors import ConfigError
from kinsreplay.nav._error_state import BG, WIND
from kinsreplay.nav.attitude import euler_to_quat_array
from kinsreplay.nav.baro_inertial import BaroInertialMode
from kinsreplay.nav.interfaces import InitialState
from kinsreplay.nav.strapdown import increments_from_trajectory, positions_from_velocity

DEG = math.pi / 180.0
DPH = DEG / 3600.0


def _climb(duration_s: float, v_ned=(70.0, 0.0, -5.0), rate_hz: float = 200.0):
    """A perfect IMU on a straight, wings-level climb at constant velocity ``v_ned`` (m/s)."""
    t = np.arange(0.0, duration_s + 0.5 / rate_hz, 1.0 / rate_hz)
    v = np.tile(np.asarray(v_ned, float), (len(t), 1))
    lat, lon, h = positions_from_velocity(t, v, 55.4 * DEG, 43.8 * DEG, 500.0)
    gamma = math.atan2(-v_ned[2], math.hypot(v_ned[0], v_ned[1]))
    q = euler_to_quat_array(np.zeros(len(t)), np.full(len(t), gamma), np.zeros(len(t)))
    dth, dv = increments_from_trajectory(t, q, v, lat, lon, h)
    imu = channels.empty_records(channels.IMU, len(t) - 1)
    imu["time_s"] = t[1:]
    imu["dt_s"] = np.diff(t)
    for i, ax in enumerate("xyz"):
        imu[f"gyro_{ax}"] = dth[:, i] / imu["dt_s"]
        imu[f"acc_{ax}"] = dv[:, i] / imu["dt_s"]
    init = InitialState(time_s=0.0, lat_rad=float(lat[0]), lon_rad=float(lon[0]), alt_m=float(h[0]),
                        v_ned_mps=v[0].copy(), q_nb=q[0], gyro_bias_rps=np.zeros(3), method="configured",
                        att_std_rad=np.array([0.2, 0.2, 3.0]) * DEG)
    return imu, init


@pytest.mark.parametrize("shear", [0.0, 0.5])
def test_wind_variance_grows_with_the_height_change(shear: float) -> None:
    # no air data: the wind states (F = 0, not coupled) only accumulate process noise, so after
    # T seconds P_ww = P0 + q_t T + sigma_h^2 |dh| exactly (Qd = q dt for a state with Phi = 1)
    T, vd = 100.0, -5.0
    imu, init = _climb(T, v_ned=(70.0, 0.0, vd))
    over = {"estimate_wind": True, "wind_shear_mps_per_sqrtm": shear, "wind_rw_mps_per_sqrth": 10.0,
            "init_wind_std_mps": 5.0}
    mode = BaroInertialMode(load_config(overrides={"baro_inertial": over}), init)
    for a in range(0, len(imu), 2000):
        mode.step_block(imu[a:a + 2000], {})
    expected = 5.0 ** 2 + (10.0 / 60.0) ** 2 * T + shear ** 2 * abs(vd) * T   # 25 + 2.78 + 0 or 125 m^2/s^2
    for i in range(2):
        assert mode.P[WIND + i, WIND + i] == pytest.approx(expected, rel=2e-3)
    assert mode.metadata()["estimated_states"][-2:] == ["w_N", "w_E"]


def test_wind_shear_needs_a_non_negative_value() -> None:
    imu, init = _climb(1.0)
    with pytest.raises(ConfigError, match="wind_shear_mps_per_sqrtm"):
        BaroInertialMode(load_config(overrides={"baro_inertial": {"wind_shear_mps_per_sqrtm": -1.0}}), init)


def test_gyro_bias_states_estimate_the_horizontal_gyro_biases_in_turns() -> None:
    # 300 s at 70 m/s with banked turns up to 40 deg; gyro biases (30, -25, 20) deg/h and accel
    # biases 0.5 mg not written off
    run, air = flight(300.0, seed=3)
    init = initial_state(run, heading_err_deg=0.0, level_err_deg=0.3, pos_err_m=0.0)
    rms = {}
    for key, over in (("paper", {}), ("bias", {"estimate_gyro_bias": True, "estimate_accel_bias": True})):
        mode = BaroInertialMode(load_config(overrides={"baro_inertial": over} if over else None), init)
        sol, _inn, _bias, _events = run_mode(mode, run, air=air)
        e = errors(sol, run)
        late = e["t"] > 150.0
        rms[key] = [float(np.sqrt(np.mean(e[ax][late] ** 2))) / DEG for ax in ("roll", "pitch")]
        if key == "bias":
            est = np.asarray(mode.metadata()["gyro_bias_final_dph"])
            sig = np.sqrt(np.diag(mode.P)[BG:BG + 3]) / DPH
            # measured: (23.6, -19.8, 4.5) +- (10.1, 10.3, 13.5) deg/h against (30, -25, 20)
            assert np.all(sig < 15.0)
            assert np.all(np.abs(est - run.gyro_bias / DPH) < 2.0 * sig)
            assert abs(est[0] - 30.0) < 10.0 and abs(est[1] + 25.0) < 10.0
            assert mode.metadata()["estimated_states"][-2:] == ["b_g", "b_a"]
    # measured: roll / pitch RMS 0.13 / 0.12 deg without, 0.048 / 0.064 deg with the bias states
    assert rms["paper"][0] > 0.1 and rms["paper"][1] > 0.1
    for i in range(2):
        assert rms["bias"][i] < 0.6 * rms["paper"][i]



def test_optional_gust_follow_moves_the_flight_by_the_lagged_gusts() -> None:
    # simulation.flight.gust_follow_s (a benchmark sensitivity row; absent = the shipped frozen
    # path, so every recording is unchanged)
    from kinsreplay.sim.flight import flight_trajectory
    from kinsreplay.sim.noise import first_order_lag

    cfg = load_config()
    c = cfg["simulation"]["flight"]
    assert "gust_follow_s" not in c
    c["wind_speed_mps"] = 0.0            # the air mass is then the gusts alone (times the boundary layer)
    frozen = flight_trajectory(cfg, 200.0)
    assert "gust_follow_s" not in frozen.info
    c["gust_follow_s"] = [10.0, 0.5]
    moved = flight_trajectory(cfg, 200.0)
    assert np.array_equal(moved.angles, frozen.angles) and np.array_equal(moved.wind_ned, frozen.wind_ned)
    rate = cfg["simulation"]["knot_rate_hz"]
    expected = np.column_stack([first_order_lag(frozen.wind_ned[:, i], tau, 1.0 / rate)
                                for i, tau in ((0, 10.0), (1, 10.0), (2, 0.5))])
    dv = moved.v_design - frozen.v_design
    assert np.max(np.abs(dv - expected)) < 1e-12
    aloft = slice(int(150 * rate), None)
    # heave (0.5 s) follows most of the 1 m/s, 3 s gusts; the horizontal response (10 s) less
    assert 0.6 < np.std(dv[aloft, 2]) / np.std(frozen.wind_ned[aloft, 2]) < 1.0
    assert np.std(dv[aloft, 0]) < 0.6 * np.std(frozen.wind_ned[aloft, 0])
    with pytest.raises(ValueError, match="gust_follow_s"):
        c["gust_follow_s"] = [0.0, 1.0]
        flight_trajectory(cfg, 200.0)
