"""Autonomous mode: the relay regulator's time constant, its switch-off in a coordinated turn,
the magnetic heading correction, and the NavigationMode contract."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_synthetic import field_with_declination, mag_records, still_imu

from kinsreplay.channels import channel_dtype, empty_records
from kinsreplay.config import load_config
from kinsreplay.nav import attitude as att
from kinsreplay.nav import strapdown as sd
from kinsreplay.nav.autonomous import AutonomousMode
from kinsreplay.nav.interfaces import InitialState
from kinsreplay.nav.relay import wrap_pi

LAT, LON, H = math.radians(55.75), math.radians(37.6), 180.0


def _cfg(**autonomous: object):
    return load_config(overrides={"alignment": {"declination_deg": 0.0}, "autonomous": dict(autonomous)})


def _initial(q: np.ndarray, v: np.ndarray | None = None, lat: float = LAT, lon: float = LON,
             h: float = H, t0: float = 0.0) -> InitialState:
    return InitialState(t0, lat, lon, h, np.zeros(3) if v is None else v, q, np.zeros(3), "test")


def _tilt_deg(sol: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """Angle between the computed and the true down axes, deg."""
    q = att.euler_to_quat_array(sol["roll_rad"], sol["pitch_rad"], sol["heading_rad"])
    d = att.quat_to_dcm_array(q)[:, 2, :]     # third row of C_nb: the body axes' down components
    d_true = att.quat_to_dcm(q_true)[2, :]
    return np.degrees(np.arccos(np.clip(d @ d_true, -1.0, 1.0)))


@pytest.mark.parametrize("heading_deg", [0.0, 40.0])
def test_relay_removes_a_2_degree_tilt_within_its_time_constant(heading_deg: float) -> None:
    """Fixed-rate correction: tilt(t) = 2 deg - rate t on the axis carrying it, so the tilt is
    gone by 2 deg / rate = 20 s (0.1 deg/s); with the tilt split over north and east, both axes
    run at once and it is gone sooner, by max(|psi_N|, |psi_E|) / rate.  (The Earth rate
    resolved through the 2 deg error adds < 0.003 deg over the 20 s.)"""
    q_true = att.euler_to_quat(0.0, 0.0, math.radians(heading_deg))
    imu = still_imu(q_true, LAT, H, 30.0)
    q0 = att.euler_to_quat(math.radians(2.0), 0.0, math.radians(heading_deg))   # 2 deg roll error
    mode = AutonomousMode(_cfg(relay_rate_dps=0.1), _initial(q0))
    sol = mode.step_block(imu, {}).records["/nav/solution"]
    tilt = _tilt_deg(sol, q_true)
    t = sol["time_s"]
    tau = 2.0 / 0.1 * max(abs(math.cos(math.radians(heading_deg))), abs(math.sin(math.radians(heading_deg))))
    assert tilt[0] == pytest.approx(2.0, abs=0.01)
    if heading_deg == 0.0:
        k = np.searchsorted(t, 10.0)
        assert tilt[k] == pytest.approx(1.0, abs=0.02)           # linear, not exponential
    assert tilt[np.searchsorted(t, 0.9 * tau)] > 0.1
    # the 0.2 s low-pass on the specific force lets the relay run on past zero for about its
    # lag: an overshoot below rate x 0.2 s = 0.02 deg, itself corrected within a second or two
    assert np.all(tilt[t >= tau] < 0.025)
    assert np.all(tilt[t >= tau + 2.0] < 0.002)
    assert mode.metadata()["relay_active_fraction"] == 1.0
    assert mode.metadata()["position"] == "free-inertial"


def _coordinated_turn(bank_deg: float = 25.0, speed: float = 60.0):
    """Straight and level 10 s, roll-in over 3 s, a sustained coordinated turn 60 s, roll-out
    3 s, level 14 s; exact IMU from the inverse mechanization."""
    dt = 0.005
    t = np.arange(0.0, 90.0 + dt / 2, dt)
    ramp = np.clip((t - 10.0) / 3.0, 0, 1) - np.clip((t - 73.0) / 3.0, 0, 1)
    smooth = 0.5 - 0.5 * np.cos(np.pi * ramp)
    bank = math.radians(bank_deg) * smooth
    psi_rate = 9.80665 * np.tan(bank) / speed
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (psi_rate[1:] + psi_rate[:-1]) * dt)])
    v = np.stack([speed * np.cos(psi), speed * np.sin(psi), np.zeros_like(t)], axis=1)
    q = att.euler_to_quat_array(bank, np.zeros_like(t), np.mod(psi, 2 * np.pi))
    lat, lon, h = sd.positions_from_velocity(t, v, LAT, LON, 1000.0)
    dth, dv = sd.increments_from_trajectory(t, q, v, lat, lon, h)
    imu = empty_records("/imu", t.size - 1)
    imu["time_s"] = t[1:]
    imu["dt_s"] = dt
    for i, axis in enumerate("xyz"):
        imu["gyro_" + axis] = dth[:, i] / dt
        imu["acc_" + axis] = dv[:, i] / dt
    return t, q, v, imu


def test_relay_stays_off_in_a_sustained_coordinated_turn() -> None:
    t, q, v, imu = _coordinated_turn()
    init = InitialState(0.0, LAT, LON, 1000.0, v[0], q[0], np.zeros(3), "test")
    mode = AutonomousMode(_cfg(), init)
    sol = mode.step_block(imu, {}).records["/nav/solution"]
    active = mode.relay_active()
    ts = sol["time_s"]
    in_turn = (ts > 13.0) & (ts < 73.0)
    assert not active[in_turn].any()                      # apparent vertical 25 deg off, |f| = 1.10 g
    assert active[ts < 10.0].all()                        # on while straight and level
    assert active[ts > 78.5].all()                        # back on after roll-out + resume delay
    # with the correction off and a perfect IMU the attitude error is frozen through the turn
    # (before it, the relay held the vertical on the apparent one, which in straight flight at
    # 60 m/s leans by the Coriolis acceleration 2 Omega v / g ~ 0.9 mrad: the baseline's own error)
    q_sol = att.euler_to_quat_array(sol["roll_rad"], sol["pitch_rad"], sol["heading_rad"])
    d = att.quat_to_dcm_array(q_sol)[:, 2, :]
    d_true = att.quat_to_dcm_array(q[1:])[:, 2, :]
    tilt = np.arccos(np.clip(np.sum(d * d_true, axis=1), -1, 1))
    assert tilt[ts < 10.0].max() < 2e-3
    # (it moves only through the transport rate of the velocity error that tilt causes,
    # g 1.3e-3 x 60 s / R ~ 1e-7 rad/s: < 1e-5 rad over the minute)
    frozen = tilt[in_turn]
    assert np.abs(frozen - frozen[0]).max() < 1e-5
    # forced on (limits wide open), the relay drags the vertical toward the apparent one, which
    # leans by the bank angle: the vertical error grows by degrees within the turn
    forced = AutonomousMode(_cfg(max_vertical_dev_deg=90.0, max_accel_dev_mps2=100.0), init)
    sol_f = forced.step_block(imu, {}).records["/nav/solution"]
    q_f = att.euler_to_quat_array(sol_f["roll_rad"], sol_f["pitch_rad"], sol_f["heading_rad"])
    d_f = att.quat_to_dcm_array(q_f)[:, 2, :]
    tilt_f = np.arccos(np.clip(np.sum(d_f * d_true, axis=1), -1, 1))
    assert math.degrees(tilt_f[in_turn].max()) > 1.0
    assert forced.metadata()["relay_active_fraction"] == 1.0


@pytest.mark.parametrize("law", ["linear", "relay"])
def test_magnetic_heading_correction(law: str) -> None:
    """A 5 deg initial heading error decays as 5 exp(-t / tau) (linear law, tau = 20 s) or
    falls at the fixed rate (relay law, 0.05 deg/s: gone at 100 s)."""
    heading = math.radians(130.0)
    q_true = att.euler_to_quat(0.01, -0.02, heading)
    imu = still_imu(q_true, LAT, H, 120.0)
    tm = np.arange(0.0, 120.0, 0.02)
    mag = mag_records(tm, q_true, field_with_declination(0.0))
    q0 = att.euler_to_quat(0.01, -0.02, heading + math.radians(5.0))
    mode = AutonomousMode(_cfg(heading_law=law), _initial(q0))
    sol = []
    for k0 in range(0, imu.size, 2000):                   # 10 s blocks
        blk = imu[k0:k0 + 2000]
        sel = (tm > blk["time_s"][0] - 0.005) & (tm <= blk["time_s"][-1] + 0.005)
        sol.append(mode.step_block(blk, {"/mag": mag[sel]}).records["/nav/solution"])
    s = np.concatenate(sol)
    err = np.degrees([wrap_pi(x) for x in s["heading_rad"] - heading])
    t = s["time_s"]
    for tt in (20.0, 40.0, 60.0):
        k = np.searchsorted(t, tt)
        expect = 5.0 * math.exp(-tt / 20.0) if law == "linear" else 5.0 - 0.05 * tt
        assert err[k] == pytest.approx(expect, abs=0.03)
    meta = mode.metadata()
    assert meta["magnetometer_samples_used"] > 5900 and meta["heading"] == "magnetic-corrected"


def test_disturbed_magnetometer_rejected_and_no_mag_warning() -> None:
    q = att.euler_to_quat(0.0, 0.0, 1.0)
    imu = still_imu(q, LAT, H, 10.0)
    tm = np.arange(0.0, 10.0, 0.02)
    mag = mag_records(tm, q, field_with_declination(0.0))
    mag["mag_x_t"][200:300] += 40e-6                      # a truck passing: |m| way off
    mode = AutonomousMode(_cfg(), _initial(q))
    res = mode.step_block(imu, {"/mag": mag})
    assert mode.metadata()["magnetometer_samples_rejected"] == 100
    assert abs(wrap_pi(res.records["/nav/solution"]["heading_rad"][-1] - 1.0)) < 1e-6
    assert res.events == []
    free = AutonomousMode(_cfg(), _initial(q))
    res2 = free.step_block(imu, {})
    assert res2.events and res2.events[0][1] == "warning" and "without a magnetometer" in res2.events[0][2]
    assert free.metadata()["heading"] == "free-gyro"


def test_solution_records_and_blocks() -> None:
    q = att.euler_to_quat(0.01, 0.02, 3.0)
    imu = still_imu(q, LAT, H, 5.0, t0=100.0)
    whole = AutonomousMode(_cfg(), _initial(q, t0=100.0)).step_block(imu, {}).records["/nav/solution"]
    mode = AutonomousMode(_cfg(), _initial(q, t0=100.0))
    parts = np.concatenate([mode.step_block(imu[:333], {}).records["/nav/solution"],
                            mode.step_block(imu[333:], {}).records["/nav/solution"]])
    assert whole.dtype == channel_dtype("/nav/solution")
    for name in ("time_s", "lat_rad", "roll_rad", "heading_rad", "vd_mps"):
        np.testing.assert_array_equal(parts[name], whole[name])
    assert np.all(whole["mode"] == 0) and np.all(np.isnan(whole["pos_std_n_m"]))
    assert np.all((whole["heading_rad"] >= 0) & (whole["heading_rad"] < 2 * np.pi))
    assert mode.finish() is None
    # samples at or before the start of navigation are not integrated twice
    again = mode.step_block(imu[-10:], {}).records["/nav/solution"]
    assert again.size == 0
