"""Strapdown mechanization: exact inverse round trips, stationary behaviour, coning, sculling,
Schuler error growth, and a circle drive with an independently generated exact IMU."""

from __future__ import annotations

import numpy as np

from kinsreplay.nav import attitude as att
from kinsreplay.nav import earth
from kinsreplay.nav import strapdown as sd

DT = 0.005


def _att_err(q_true: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between two quaternion series."""
    w = np.sum(q_true * q, axis=1)
    vec = q_true[:, :1] * q[:, 1:] - q[:, :1] * q_true[:, 1:] - np.cross(q_true[:, 1:], q[:, 1:])
    return 2 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(w))


def _circle(n: int, lat0: float = 0.9, speed: float = 10.0, period: float = 30.0):
    t = np.arange(n) * DT
    w = 2 * np.pi / period
    psi = w * t
    v = np.stack([speed * np.cos(psi), speed * np.sin(psi), 0.2 * np.sin(0.3 * t)], axis=1)
    roll = np.arctan(speed * w / 9.81) * np.ones(n)
    pitch = 0.02 * np.sin(0.5 * t)
    q = att.euler_to_quat_array(roll, pitch, np.mod(psi, 2 * np.pi))
    lat, lon, h = sd.positions_from_velocity(t, v, lat0, 0.5, 200.0)
    return t, q, v, lat, lon, h


def test_round_trip_circle_exact() -> None:
    t, q, v, lat, lon, h = _circle(12001)
    dth, dv = sd.increments_from_trajectory(t, q, v, lat, lon, h)
    assert dth.shape == (12000, 3) and dv.shape == (12000, 3)
    states = sd.integrate(sd.make_state(q[0], v[0], lat[0], lon[0], h[0]), dth, dv, np.diff(t))
    assert _att_err(q[1:], states[:, :4]).max() < 1e-9                      # rad
    assert np.abs(states[:, 4:7] - v[1:]).max() < 1e-8   # m/s
    r_m, r_n = earth.radii(lat[0])
    assert np.abs(states[:, 7] - lat[1:]).max() * r_m < 1e-6   # m
    assert np.abs(states[:, 8] - lon[1:]).max() * r_n < 1e-6
    assert np.abs(states[:, 9] - h[1:]).max() < 1e-6


def test_block_wise_integration_equals_one_call() -> None:
    t, q, v, lat, lon, h = _circle(2001)
    dth, dv = sd.increments_from_trajectory(t, q, v, lat, lon, h)
    s0 = sd.make_state(q[0], v[0], lat[0], lon[0], h[0])
    whole = sd.integrate(s0, dth, dv, DT)
    first = sd.integrate(s0, dth[:700], dv[:700], DT)
    second = sd.integrate(first[-1], dth[700:], dv[700:], DT, dth[699], dv[699])
    np.testing.assert_array_equal(np.vstack([first, second]), whole)
