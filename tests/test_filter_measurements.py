"""Measurement models: every H is the Jacobian of its residual with respect to the error state.

Property test (hypothesis): for a random navigation state, lever arm, angular rate and a small
random error x (position, velocity, attitude, gyro bias, scale factor, GNSS error), the residual
of the state corrupted by x minus the residual of the true state equals H x to second order.
Corrupting is the inverse of the filter's feedback: ``apply_correction(nav, bias, -x)``.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from kinsreplay.nav._error_state import ATT, BG, GB, N_SENSOR, N_STATES, POS, SG, VEL, WIND, apply_correction
from kinsreplay.nav.attitude import euler_to_quat
from kinsreplay.nav.measurements import (
    air_velocity,
    baro_altitude,
    gnss_position,
    gnss_velocity,
    nonholonomic,
    zero_velocity,
)

angles = st.floats(min_value=-1.2, max_value=1.2)


def _state(roll: float, pitch: float, heading: float, speed: float, lat: float) -> np.ndarray:
    nav = np.empty(10)
    nav[0:4] = euler_to_quat(roll, pitch, heading * 2.5)
    nav[4:7] = [speed * math.cos(heading), speed * math.sin(heading), 0.1 * speed]
    nav[7], nav[8], nav[9] = lat, 0.7, 300.0
    return nav


def _error(seed: int, scale: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = np.zeros(N_STATES)
    x[POS:POS + 3] = rng.normal(0, 2.0, 3) * scale
    x[VEL:VEL + 3] = rng.normal(0, 0.3, 3) * scale
    x[ATT:ATT + 3] = rng.normal(0, 2e-3, 3) * scale
    x[BG:BG + 3] = rng.normal(0, 1e-4, 3) * scale
    x[SG:SG + 3] = rng.normal(0, 1e-3, 3) * scale
    x[GB:GB + 3] = rng.normal(0, 0.5, 3) * scale
    x[WIND:WIND + 2] = rng.normal(0, 3.0, 2) * scale
    return x


def _corrupt(nav: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    est = nav.copy()
    bias = np.zeros(N_SENSOR)
    apply_correction(est, bias, -x)      # est = true (+) x; bias = -x (estimate minus true)
    return est, bias


def _check(f, nav, x, rows, tol_lin=2e-3):
    """f(nav_est, bias_est) -> (y, H, m); checks y(est) - y(true) = H x."""
    est, bias = _corrupt(nav, x)
    y0, H0, m0 = f(nav, np.zeros(N_SENSOR))
    y1, _H1, m1 = f(est, bias)
    assert m0 == m1 == rows
    pred = H0[:rows] @ x
    diff = y1[:rows] - y0[:rows]
    scale = np.abs(pred).max() + 1e-9
    assert np.allclose(diff, pred, atol=tol_lin * scale + 1e-6), (diff, pred)


def _buffers():
    return np.zeros(6), np.zeros((6, N_STATES)), np.zeros(6)


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, st.floats(min_value=0.0, max_value=60.0),
       st.floats(min_value=-1.3, max_value=1.3), st.integers(min_value=0, max_value=10_000))
def test_gnss_position_and_velocity_jacobians(roll, pitch, heading, speed, lat, seed) -> None:
    nav = _state(roll, pitch * 0.8, heading, speed, lat)
    lever = np.array([1.3, -0.4, -0.9])
    omega = np.array([0.2, -0.1, 0.3])
    x = _error(seed, 1e-2)
    lat_g, lon_g, alt_g = nav[7] + 1e-7, nav[8] - 2e-7, nav[9] + 1.0

    def pos(n, b):
        y, H, r = _buffers()
        m = gnss_position(n, lat_g, lon_g, alt_g, np.full(3, np.nan), np.ones(3), lever, 0.0, b[9:12],
                          y, H, r)
        return y, H, m

    def vel(n, b):
        y, H, r = _buffers()
        # the filter's rate: (measured - bias estimate) / (1 + scale estimate); bias = -x here
        w = (omega * (1.0 + 0.0) - b[0:3]) / (1.0 + b[6:9])
        m = gnss_velocity(n, np.array([1.0, 2.0, 0.1]), np.nan, 0.1, lever, w, y, H, r)
        return y, H, m

    _check(pos, nav, x, 3)
    _check(vel, nav, x, 3)


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, st.floats(min_value=25.0, max_value=250.0),
       st.integers(min_value=0, max_value=10_000))
def test_air_velocity_nonholonomic_zupt_baro_jacobians(roll, pitch, heading, tas, seed) -> None:
    nav = _state(roll, pitch * 0.8, heading, 20.0, 0.9)
    x = _error(seed, 1e-2)

    def air(n, b):
        y, H, r = _buffers()
        return y, H, air_velocity(n, tas, 0.05, 3.0, b[12:14], y, H, r)

    def nhc(n, b):
        y, H, r = _buffers()
        return y, H, nonholonomic(n, 0.1, y, H, r)

    def zupt(n, b):
        y, H, r = _buffers()
        return y, H, zero_velocity(n, 0.02, y, H, r)

    def baro(n, b):
        y, H, r = _buffers()
        return y, H, baro_altitude(n, 250.0, 3.0, y, H, r)

    _check(air, nav, x, 2)
    _check(nhc, nav, x, 2)
    _check(zupt, nav, x, 3)
    _check(baro, nav, x, 1)


def test_invalid_records_give_no_rows() -> None:
    nav = _state(0.1, 0.0, 0.3, 10.0, 0.9)
    y, H, r = _buffers()
    assert gnss_position(nav, math.nan, 0.7, 300.0, np.ones(3), np.ones(3), np.zeros(3), 0.0, np.zeros(3),
                         y, H, r) == 0
    bad_vel = np.array([1.0, math.nan, 0.0])
    assert gnss_velocity(nav, bad_vel, 0.1, 0.1, np.zeros(3), np.zeros(3), y, H, r) == 0
    assert air_velocity(nav, math.nan, 0.0, 3.0, np.zeros(2), y, H, r) == 0
    assert baro_altitude(nav, math.nan, 3.0, y, H, r) == 0
    # the fix's own sigma wins over the default; a NaN sigma falls back to it
    m = gnss_position(nav, nav[7], nav[8], nav[9], np.array([0.5, np.nan, 2.0]), np.array([9.0, 8.0, 7.0]),
                      np.zeros(3), 0.0, np.zeros(3), y, H, r)
    assert m == 3 and np.allclose(r[:3], [0.25, 64.0, 4.0])
