"""Synthetic still-unit IMU and magnetometer records shared by the navigation tests."""

from __future__ import annotations

import math

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.nav import attitude as att
from kinsreplay.nav import earth


def still_imu(q_nb: np.ndarray, lat: float, h: float, seconds: float, rate_hz: float = 200.0,
              gyro_bias: np.ndarray | None = None, acc_noise: float = 0.0, gyro_noise: float = 0.0,
              seed: int = 1, t0: float = 0.0) -> np.ndarray:
    """``kins.Imu`` records of a unit standing still with attitude ``q_nb``: Earth rate and
    gravity reaction in body axes, plus a gyro bias and white noise (rad/s, m/s^2)."""
    n = int(round(seconds * rate_hz))
    rec = empty_records("/imu", n)
    dt = 1.0 / rate_hz
    rec["time_s"] = t0 + np.arange(1, n + 1) * dt
    rec["dt_s"] = dt
    c_bn = att.quat_to_dcm(q_nb).T
    w = c_bn @ earth.omega_ie_ned(lat) + (np.zeros(3) if gyro_bias is None else gyro_bias)
    f = c_bn @ np.array([0.0, 0.0, -earth.gravity(lat, h)])
    rng = np.random.default_rng(seed)
    for i, axis in enumerate("xyz"):
        rec["gyro_" + axis] = w[i] + gyro_noise * rng.standard_normal(n)
        rec["acc_" + axis] = f[i] + acc_noise * rng.standard_normal(n)
    return rec


def mag_records(t: np.ndarray, q_nb: np.ndarray | None, field_ned: np.ndarray,
                hard_iron: np.ndarray | None = None, quats: np.ndarray | None = None) -> np.ndarray:
    """``kins.Magnetometer`` records: the NED field resolved in body axes (constant attitude
    ``q_nb`` or one quaternion per time in ``quats``), plus a hard-iron offset (T)."""
    rec = empty_records("/mag", t.size)
    rec["time_s"] = t
    if quats is None:
        m = np.tile(att.quat_to_dcm(q_nb).T @ field_ned, (t.size, 1))
    else:
        m = np.einsum("nji,j->ni", att.quat_to_dcm_array(quats), field_ned)
    if hard_iron is not None:
        m = m + hard_iron
    rec["mag_x_t"], rec["mag_y_t"], rec["mag_z_t"] = m[:, 0], m[:, 1], m[:, 2]
    return rec


def field_with_declination(decl: float, horizontal: float = 17e-6, down: float = 50e-6) -> np.ndarray:
    """A geomagnetic field vector (NED, T) with declination ``decl`` (rad, east positive)."""
    return np.array([horizontal * math.cos(decl), horizontal * math.sin(decl), down])
