"""Short simulated drives for the filter tests (no tests here; imported by tests/test_filter_*.py).

A ground-vehicle trajectory (stand still, accelerate, S-turns, constant-speed legs) turned into a
perfect IMU with B's exact inverse mechanization (``increments_from_trajectory``), then given
stated constant biases and white noise; GNSS fixes at 10 Hz from the truth plus white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.nav.attitude import euler_to_quat_array
from kinsreplay.nav.interfaces import InitialState
from kinsreplay.nav.strapdown import increments_from_trajectory, positions_from_velocity

DEG = math.pi / 180.0
DPH = DEG / 3600.0
MG = 9.80665e-3


@dataclass
class SimRun:
    truth: np.ndarray          # (N, 10): t, lat, lon, h, vn, ve, vd, roll, pitch, heading
    imu: np.ndarray            # kins.Imu records
    gnss: np.ndarray           # kins.GnssFix records
    gyro_bias: np.ndarray      # rad/s
    acc_bias: np.ndarray       # m/s^2


def drive(duration_s: float = 240.0, rate_hz: float = 200.0, seed: int = 1,
          gyro_bias_dph=(30.0, -20.0, 25.0), acc_bias_mg=(0.8, -0.6, 0.5),
          arw_dpsh: float = 0.3, vrw_mpsh: float = 0.05, gnss_pos_std: float = 1.5,
          gnss_vel_std: float = 0.05, still_s: float = 20.0, gyro_scale_ppm=(0.0, 0.0, 0.0),
          pitch_per_g_deg: float = 0.0) -> SimRun:
    """``pitch_per_g_deg``: body pitch on the suspension per g of longitudinal acceleration
    (squat and dive; the velocity keeps the road's direction, so the body-vertical velocity is
    no longer zero while the speed changes)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    t = np.arange(0.0, duration_s + dt / 2, dt)
    tm = np.clip(t - still_s, 0.0, None)
    speed = 12.0 * (1.0 - np.exp(-tm / 8.0)) * (1.0 + 0.25 * np.sin(2 * math.pi * tm / 47.0))
    speed[t <= still_s] = 0.0
    yaw_rate = np.where(t > still_s + 10.0, 0.12 * np.sin(2 * math.pi * tm / 30.0), 0.0)
    heading = 0.7 + np.cumsum(yaw_rate) * dt
    pitch = 0.02 * np.sin(2 * math.pi * tm / 40.0) * (t > still_s)
    roll = 0.3 * yaw_rate * speed / 9.81 * 0.2 + 0.01 * np.sin(2 * math.pi * tm / 23.0) * (t > still_s)
    v = np.column_stack([speed * np.cos(heading) * np.cos(pitch), speed * np.sin(heading) * np.cos(pitch),
                         -speed * np.sin(pitch)])
    lat0, lon0, h0 = 55.4 * DEG, 43.8 * DEG, 150.0
    lat, lon, h = positions_from_velocity(t, v, lat0, lon0, h0)
    body_pitch = pitch + pitch_per_g_deg * DEG * np.gradient(speed, dt) / 9.80665
    q = euler_to_quat_array(roll, body_pitch, heading)
    dth, dv = increments_from_trajectory(t, q, v, lat, lon, h)
    bg = np.asarray(gyro_bias_dph) * DPH
    ba = np.asarray(acc_bias_mg) * MG
    n = len(t) - 1
    gyro = (dth / dt) * (1.0 + np.asarray(gyro_scale_ppm) * 1e-6) + bg + \
        rng.normal(0.0, arw_dpsh * DEG / 60.0 / math.sqrt(dt), (n, 3))
    acc = dv / dt + ba + rng.normal(0.0, vrw_mpsh / 60.0 / math.sqrt(dt), (n, 3))
    imu = channels.empty_records(channels.IMU, n)
    imu["time_s"] = t[1:]
    imu["dt_s"] = dt
    for i, ax in enumerate("xyz"):
        imu[f"gyro_{ax}"] = gyro[:, i]
        imu[f"acc_{ax}"] = acc[:, i]
    step = int(round(rate_hz / 10.0))
    idx = np.arange(step, len(t), step)
    g = channels.empty_records(channels.GNSS, len(idx))
    g["time_s"] = t[idx]
    from kinsreplay.nav.earth import radii

    RM = np.array([radii(x)[0] for x in lat[idx]])
    RN = np.array([radii(x)[1] for x in lat[idx]])
    noise = rng.normal(0.0, 1.0, (len(idx), 3))
    g["lat_rad"] = lat[idx] + gnss_pos_std * noise[:, 0] / (RM + h[idx])
    g["lon_rad"] = lon[idx] + gnss_pos_std * noise[:, 1] / ((RN + h[idx]) * np.cos(lat[idx]))
    g["alt_m"] = h[idx] + 2.0 * gnss_pos_std * noise[:, 2]
    vel_noise = rng.normal(0.0, gnss_vel_std, (len(idx), 3))
    g["vn_mps"] = v[idx, 0] + vel_noise[:, 0]
    g["ve_mps"] = v[idx, 1] + vel_noise[:, 1]
    g["vd_mps"] = v[idx, 2] + vel_noise[:, 2]
    g["pos_std_n_m"] = gnss_pos_std
    g["pos_std_e_m"] = gnss_pos_std
    g["pos_std_d_m"] = 2.0 * gnss_pos_std
    g["vel_std_mps"] = gnss_vel_std
    g["fix_type"] = 1
    g["num_sats"] = 12
    truth = np.column_stack([t, lat, lon, h, v, roll, body_pitch, heading])
    return SimRun(truth, imu, g, bg, ba)


def initial_state(run: SimRun, heading_err_deg: float = 2.0, level_err_deg: float = 0.1,
                  method: str = "configured", pos_err_m: float = 3.0) -> InitialState:
    tr = run.truth[0]
    q = euler_to_quat_array(np.array([tr[7] + level_err_deg * DEG]), np.array([tr[8] - level_err_deg * DEG]),
                            np.array([tr[9] + heading_err_deg * DEG]))[0]
    return InitialState(time_s=float(tr[0]), lat_rad=float(tr[1] + pos_err_m / 6.37e6), lon_rad=float(tr[2]),
                        alt_m=float(tr[3]), v_ned_mps=tr[4:7].copy(), q_nb=q, gyro_bias_rps=np.zeros(3),
                        method=method, att_std_rad=np.array([0.2, 0.2, 3.0]) * DEG)


def config(**ins_gnss):
    return load_config(overrides={"ins_gnss": ins_gnss} if ins_gnss else None)


def run_mode(mode, run: SimRun, block_s: float = 10.0, drop: tuple[float, float] | None = None,
             air: np.ndarray | None = None):
    """Feed ``run`` to ``mode`` in blocks; ``drop`` = (start, end) s removes GNSS epochs;
    ``air``: ``/air`` records to pass as well."""
    imu, gnss = run.imu, run.gnss
    if drop is not None:
        gnss = gnss[(gnss["time_s"] < drop[0]) | (gnss["time_s"] >= drop[1])]
    t0 = imu["time_s"][0]
    edges = np.arange(t0 - 1e-9, imu["time_s"][-1] + block_s, block_s)
    sols, inns, biases, events = [], [], [], []
    for a, b in zip(edges[:-1], edges[1:], strict=False):
        sel = (imu["time_s"] > a) & (imu["time_s"] <= b)
        if not sel.any():
            continue
        gs = gnss[(gnss["time_s"] > a) & (gnss["time_s"] <= b)]
        aids = {channels.GNSS: gs}
        if air is not None:
            aids[channels.AIR] = air[(air["time_s"] > a) & (air["time_s"] <= b)]
        res = mode.step_block(imu[sel], aids)
        sols.append(res.records[channels.NAV_SOLUTION])
        inns.append(res.records[channels.NAV_INNOVATION])
        if channels.NAV_SENSOR_BIAS in res.records:
            biases.append(res.records[channels.NAV_SENSOR_BIAS])
        events.extend(res.events)
    mode.finish()
    return (np.concatenate(sols), np.concatenate(inns),
            np.concatenate(biases) if biases else None, events)


def errors(sol: np.ndarray, run: SimRun) -> dict[str, np.ndarray]:
    """Solution minus truth at the solution epochs: north/east/down m, v m/s, attitude rad."""
    from kinsreplay.nav.earth import radii

    tr = run.truth
    idx = np.searchsorted(tr[:, 0], sol["time_s"] - 1e-9)
    tr = tr[idx]
    RM = np.array([radii(x)[0] for x in tr[:, 1]])
    RN = np.array([radii(x)[1] for x in tr[:, 1]])
    dn = (sol["lat_rad"] - tr[:, 1]) * (RM + tr[:, 3])
    de = (sol["lon_rad"] - tr[:, 2]) * (RN + tr[:, 3]) * np.cos(tr[:, 1])
    dd = -(sol["alt_m"] - tr[:, 3])
    dhead = (sol["heading_rad"] - tr[:, 9] + math.pi) % (2 * math.pi) - math.pi
    return {"t": sol["time_s"], "n": dn, "e": de, "d": dd, "hor": np.hypot(dn, de),
            "vn": sol["vn_mps"] - tr[:, 4], "ve": sol["ve_mps"] - tr[:, 5], "vd": sol["vd_mps"] - tr[:, 6],
            "roll": sol["roll_rad"] - tr[:, 7], "pitch": sol["pitch_rad"] - tr[:, 8], "heading": dhead}


def flight(duration_s: float = 300.0, rate_hz: float = 200.0, seed: int = 3,
           gyro_bias_dph=(30.0, -25.0, 20.0), acc_bias_mg=(0.5, -0.5, 0.5), aoa_deg: float = 0.0,
           air_noise_pa: float = 2.0, wind_ne: tuple[float, float] = (0.0, 0.0)) -> tuple[SimRun, np.ndarray]:
    """A maneuvering flight at 70 m/s TAS: banked turns up to 40 deg, climbs and descents; body
    x along the air velocity (plus ``aoa_deg`` of pitch); a constant horizontal wind ``wind_ne``
    (N, E m/s; default none) added to the air velocity gives the ground velocity.  Returns the run and
    its ``/air`` records (static and total pressure from C's standard atmosphere, total temperature)."""
    from kinsreplay.nav.airdata import total_pressure
    from kinsreplay.nav.atmosphere import geometric_to_geopotential, pressure, speed_of_sound, temperature

    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    t = np.arange(0.0, duration_s + dt / 2, dt)
    V = 70.0
    bank = 40.0 * DEG * np.sin(2 * math.pi * t / 60.0) * np.clip((t - 10.0) / 10.0, 0.0, 1.0)
    yaw_rate = 9.81 * np.tan(bank) / V
    heading = 1.0 + np.cumsum(yaw_rate) * dt
    gamma = 5.0 * DEG * np.sin(2 * math.pi * t / 45.0) * np.clip((t - 5.0) / 10.0, 0.0, 1.0)
    v = np.column_stack([V * np.cos(gamma) * np.cos(heading) + wind_ne[0],
                         V * np.cos(gamma) * np.sin(heading) + wind_ne[1], -V * np.sin(gamma)])
    lat, lon, h = positions_from_velocity(t, v, 55.4 * DEG, 43.8 * DEG, 800.0)
    q = euler_to_quat_array(bank, gamma + aoa_deg * DEG, heading)
    dth, dv = increments_from_trajectory(t, q, v, lat, lon, h)
    bg = np.asarray(gyro_bias_dph) * DPH
    ba = np.asarray(acc_bias_mg) * MG
    n = len(t) - 1
    imu = channels.empty_records(channels.IMU, n)
    imu["time_s"] = t[1:]
    imu["dt_s"] = dt
    gyro = dth / dt + bg + rng.normal(0.0, 0.3 * DEG / 60.0 / math.sqrt(dt), (n, 3))
    acc = dv / dt + ba + rng.normal(0.0, 0.05 / 60.0 / math.sqrt(dt), (n, 3))
    for i, ax in enumerate("xyz"):
        imu[f"gyro_{ax}"] = gyro[:, i]
        imu[f"acc_{ax}"] = acc[:, i]
    step = int(round(rate_hz / 50.0))
    idx = np.arange(0, len(t), step)
    H = geometric_to_geopotential(h[idx])
    ps = pressure(H)
    Ts = temperature(H)
    mach = V / speed_of_sound(Ts)
    air = channels.empty_records(channels.AIR, len(idx))
    air["time_s"] = t[idx]
    air["p_static_pa"] = ps + rng.normal(0.0, air_noise_pa, len(idx))
    air["p_total_pa"] = total_pressure(mach, ps) + rng.normal(0.0, air_noise_pa, len(idx))
    air["t_air_k"] = Ts * (1.0 + 0.2 * mach**2)
    truth = np.column_stack([t, lat, lon, h, v, bank, gamma + aoa_deg * DEG, heading])
    return SimRun(truth, imu, channels.empty_records(channels.GNSS, 0), bg, ba), air
