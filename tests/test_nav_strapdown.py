"""Strapdown mechanization: exact inverse round trips, stationary behaviour, coning, sculling,
Schuler error growth, and a circle drive with an independently generated exact IMU."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.nav import attitude as att
from kinsreplay.nav import earth
from kinsreplay.nav import strapdown as sd
from kinsreplay.nav._strapdown_kernels import strapdown_step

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


# ---- exact increments of analytic motions by Gauss-Legendre quadrature -------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _quadrature(func, t: np.ndarray) -> np.ndarray:
    """Integral of the (M, 3)-valued ``func`` over each interval [t[k-1], t[k]], (N-1, 3)."""
    a, b = t[:-1], t[1:]
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    out = np.zeros((t.size - 1, 3))
    for x, w in zip(_GL_X, _GL_W, strict=True):
        out += w * half[:, None] * func(mid + half * x)
    return out


def _rotate_rows(c: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("nij,nj->ni", c, v)


def _stationary_imu(lat: float, h: float, q: np.ndarray, n: int):
    c_bn = att.quat_to_dcm(q).T
    gyro = c_bn @ earth.omega_ie_ned(lat)
    acc = c_bn @ np.array([0.0, 0.0, -earth.gravity(lat, h)])
    return np.tile(gyro * DT, (n, 1)), np.tile(acc * DT, (n, 1))


@pytest.mark.parametrize("lat_deg", [0.0, 35.0, 56.3, 85.0])
def test_stationary_perfect_imu_does_not_drift(lat_deg: float) -> None:
    lat, h, n = math.radians(lat_deg), 120.0, 120_000     # 600 s
    q = att.euler_to_quat(0.03, -0.02, 2.0)
    dth, dv = _stationary_imu(lat, h, q, n)
    states = sd.integrate(sd.make_state(q, np.zeros(3), lat, 0.3, h), dth, dv, DT)
    r_m, r_n = earth.radii(lat)
    # what remains is the O(dt^3) truncation of the rotation compensation, Omega^2 g dt^3 / 6
    # ~ 1e-15 m/s per step (1e-13 m/s^2, 1e-14 g): < 1e-9 m/s in 600 s, a few times that
    # after Coriolis and the Schuler and vertical loops pass it between the axes
    assert np.abs(states[:, 4:7]).max() < 1e-8
    assert np.abs(states[:, 7] - lat).max() * r_m < 1e-6
    assert np.abs(states[:, 8] - 0.3).max() * r_n < 1e-6
    assert np.abs(states[:, 9] - h).max() < 1e-6
    assert _att_err(np.tile(q, (n, 1)), states[:, :4]).max() < 1e-10


@pytest.mark.parametrize("lat_deg", [10.0, 50.0])
def test_accelerometer_bias_schuler_closed_form(lat_deg: float) -> None:
    """A north accelerometer bias b on a still, level, north-facing unit: the Schuler loop gives
    dN(t) = b (1 - cos ws t) / ws^2, ws^2 = g / (R_M + h) (Titterton & Weston sec. 12.3.2)."""
    lat, h, n = math.radians(lat_deg), 0.0, 120_000        # 600 s, ~0.3 Schuler periods
    bias = 1e-3 * 9.80665                                    # 1 mg
    q = att.euler_to_quat(0.0, 0.0, 0.0)
    dth, dv = _stationary_imu(lat, h, q, n)
    dv[:, 0] += bias * DT
    states = sd.integrate(sd.make_state(q, np.zeros(3), lat, 0.0, h), dth, dv, DT)
    r_m, _ = earth.radii(lat)
    ws = math.sqrt(earth.gravity(lat, h) / (r_m + h))
    t = np.arange(1, n + 1) * DT
    d_north = (states[:, 7] - lat) * r_m
    expect = bias * (1 - np.cos(ws * t)) / ws**2
    # Earth-rate (Foucault) coupling moves 1 - cos(Omega sin L t) ~ 2e-4 of it at 600 s
    np.testing.assert_allclose(d_north[::2000], expect[::2000], rtol=3e-3, atol=1e-3)
    assert d_north[-1] == pytest.approx(1690.0, rel=0.01)  # b / ws^2 (1 - cos 0.745) for 1 mg


def test_gyro_bias_schuler_closed_form() -> None:
    """An east gyro bias eps: dN(t) = -R eps (t - sin(ws t) / ws) (Titterton & Weston 12.3.2)."""
    lat, h, n = math.radians(45.0), 0.0, 60_000          # 300 s
    eps = math.radians(10.0) / 3600.0                     # 10 deg/h about body y = east
    q = att.euler_to_quat(0.0, 0.0, 0.0)
    dth, dv = _stationary_imu(lat, h, q, n)
    dth[:, 1] += eps * DT
    states = sd.integrate(sd.make_state(q, np.zeros(3), lat, 0.0, h), dth, dv, DT)
    r_m, _ = earth.radii(lat)
    ws2 = earth.gravity(lat, h) / (r_m + h)
    ws = math.sqrt(ws2)
    t = np.arange(1, n + 1) * DT
    d_north = (states[:, 7] - lat) * r_m
    expect = -(r_m + h) * eps * (t - np.sin(ws * t) / ws)
    np.testing.assert_allclose(d_north[5999::6000], expect[5999::6000], rtol=1e-2)


def _cone_q(t: np.ndarray, beta: float, w: float) -> np.ndarray:
    s, c = math.sin(beta / 2), math.cos(beta / 2)
    return np.stack([np.full_like(t, c), np.zeros_like(t), s * np.cos(w * t), s * np.sin(w * t)], axis=1)


def _cone_rate(t: np.ndarray, beta: float, w: float) -> np.ndarray:
    """Body rate of the classic coning motion (Savage 7.1.1.1): [-2 w sin^2(b/2), -w sin b sin wt,
    w sin b cos wt]."""
    return np.stack([np.full_like(t, -2 * w * math.sin(beta / 2) ** 2), -w * math.sin(beta) * np.sin(w * t),
                     w * math.sin(beta) * np.cos(w * t)], axis=1)


def _coning_run(two_sample: bool) -> tuple[float, float]:
    """Classic coning in inertial space on a still unit at 45 deg: return the attitude error after
    T = 10 s and the analytic drift rate Omega (1 - cos beta) times T."""
    lat, h = math.radians(45.0), 0.0
    beta, w = math.radians(2.0), 2 * math.pi * 10.0
    n = 2001
    t = np.arange(n) * DT
    w_ie = earth.omega_ie_ned(lat)
    q_in = np.array([att.quat_from_rotvec(w_ie * tk) for tk in t])
    q_ib = _cone_q(t, beta, w)
    q_nb = np.array([att.quat_mul(att.quat_conj(a), b) for a, b in zip(q_in, q_ib, strict=True)])
    dth = _quadrature(lambda tt: _cone_rate(tt, beta, w), t)

    def f_body(tt: np.ndarray) -> np.ndarray:
        q_in_t = np.array([att.quat_from_rotvec(w_ie * x) for x in tt])
        c_nb = np.array([att.quat_to_dcm(att.quat_mul(att.quat_conj(a), b))
                         for a, b in zip(q_in_t, _cone_q(tt, beta, w), strict=True)])
        return np.einsum("nji,j->ni", c_nb, np.array([0.0, 0.0, -earth.gravity(lat, h)]))

    dv = _quadrature(f_body, t)
    state = sd.make_state(q_nb[0], np.zeros(3), lat, 0.0, h)
    zero = np.zeros(3)
    if two_sample:
        states = sd.integrate(state, dth, dv, DT)
        q_end = states[-1, :4]
    else:
        for k in range(n - 1):
            strapdown_step(state, dth[k], dv[k], zero, zero, DT)
        q_end = state[:4]
    err = _att_err(q_nb[-1:], q_end[None, :])[0]
    return err, w * (1 - math.cos(beta)) * t[-1]


def test_coning_drift_matches_analytic_error_coefficients() -> None:
    """Single-sample integration of classic coning drifts at Omega (1 - cos b)(1 - sin x / x),
    x = Omega dt (Savage 7.1.1.1).  The previous-sample algorithm phi = dth + dth_prev x dth / 12
    adds per interval (b^2/3) sin^2(x/2) sin x about the cone axis against the exact
    (b^2/2)(x - sin x); expanding both, the leading x^3/12 terms cancel and the residual is
    b^2 x^5 / 60 per interval, i.e. a drift of Omega (1 - cos b) x^4 / 30."""
    x = 2 * math.pi * 10.0 * DT
    err1, scale = _coning_run(two_sample=False)
    assert err1 == pytest.approx(scale * (1 - math.sin(x) / x), rel=0.02)
    err2, _ = _coning_run(two_sample=True)
    assert err2 == pytest.approx(scale * x**4 / 30, rel=0.05)
    assert err2 < err1 / 40


def _sculling_run(with_sculling: bool) -> tuple[float, float, float]:
    """Classic sculling on a still unit at 45 deg: heading oscillation psi(t) = A sin(Wt) about
    body z (down, so gravity stays fixed in body axes and adds no pseudo-sculling) and a
    specific-force oscillation B sin(Wt) along body x, in phase.  Resolved in NED the east
    component is B sin(Wt) sin(A sin Wt), whose mean is B J1(A) (Bessel): over whole periods the
    east velocity gains exactly B J1(A) T.  The start velocity -B/W north makes the north
    velocity -B/W cos(Wt), zero-mean, so Coriolis adds nothing on average.

    Returns (ve(T), B J1(A) T, x = W dt)."""
    from scipy.special import j1

    lat, h = math.radians(45.0), 0.0
    amp, force, w = 0.02, 2.0, 2 * math.pi * 10.0
    n = int(round(10.0 / DT)) + 1                     # T = 10 s = 100 periods
    t = np.arange(n) * DT
    g0 = earth.gravity(lat, h)
    w_ie = earth.omega_ie_ned(lat)

    def c_bn(tt: np.ndarray) -> np.ndarray:
        psi = amp * np.sin(w * tt)
        c, s = np.cos(psi), np.sin(psi)
        out = np.zeros((tt.size, 3, 3))
        out[:, 2, 2] = 1.0
        out[:, 0, 0] = c
        out[:, 0, 1] = s
        out[:, 1, 0] = -s
        out[:, 1, 1] = c
        return out

    def rate(tt: np.ndarray) -> np.ndarray:
        r = np.zeros((tt.size, 3))
        r[:, 2] = amp * w * np.cos(w * tt)
        return r + np.einsum("nij,j->ni", c_bn(tt), w_ie)

    def force_b(tt: np.ndarray) -> np.ndarray:
        f = np.zeros((tt.size, 3))
        f[:, 0] = force * np.sin(w * tt)
        return f + np.einsum("nij,j->ni", c_bn(tt), np.array([0.0, 0.0, -g0]))

    dth, dv = _quadrature(rate, t), _quadrature(force_b, t)
    state = sd.make_state(att.euler_to_quat(0.0, 0.0, 0.0), np.array([-force / w, 0.0, 0.0]), lat, 0.0, h)
    if with_sculling:
        ve = sd.integrate(state, dth, dv, DT)[-1, 5]
    else:  # rotation compensation only: previous increments withheld
        zero = np.zeros(3)
        for k in range(n - 1):
            strapdown_step(state, dth[k], dv[k], zero, zero, DT)
        ve = state[5]
    return ve, force * j1(amp) * t[-1], w * DT


def test_sculling_rectification_matches_bessel_closed_form() -> None:
    """Averaged over the phase, per interval the algorithm's east increment is (AB/W) times
    sin(x)/2 (old attitude) + 0 (rotation term 1/2 dth x dv) + (2 sin x - sin 2x)/12 (the
    two-sample term), against the exact AB x / (2W): the relative residual is
    1 - sin x / x - (2 sin x - sin 2x) / (6x) = x^4/30 + O(x^6) with the sculling term and
    1 - sin x / x = x^2/6 without it."""
    ve, expect, x = _sculling_run(with_sculling=True)
    assert expect == pytest.approx(0.2, rel=1e-3)
    resid = 1 - math.sin(x) / x - (2 * math.sin(x) - math.sin(2 * x)) / (6 * x)
    assert ve - expect == pytest.approx(-resid * expect, rel=0.15)
    ve0, _, _ = _sculling_run(with_sculling=False)
    assert ve0 - expect == pytest.approx(-(1 - math.sin(x) / x) * expect, rel=0.05)


def test_roll_vibration_in_gravity_does_not_rectify() -> None:
    """A still unit rolling A sin(Wt) (1.15 deg, 10 Hz) sees gravity swing in body axes: its true
    velocity stays zero.  The rotation terms to second order (1/2 dth x dv + 1/6 dth x (dth x dv))
    and sculling keep the rectified error near (A W dt)^2 g A^2 x^2-type residuals, a few 1e-6 m/s^2;
    the first-order term alone would leave 3e-5 m/s^2 (3e-4 m/s in 10 s)."""
    lat, h, amp, w = math.radians(45.0), 0.0, 0.02, 2 * math.pi * 10.0
    n = 2001
    t = np.arange(n) * DT
    g0 = earth.gravity(lat, h)
    w_ie = earth.omega_ie_ned(lat)

    def c_bn(tt: np.ndarray) -> np.ndarray:
        th = amp * np.sin(w * tt)
        c, s = np.cos(th), np.sin(th)
        out = np.zeros((tt.size, 3, 3))
        out[:, 0, 0] = 1.0
        out[:, 1, 1] = c
        out[:, 1, 2] = s
        out[:, 2, 1] = -s
        out[:, 2, 2] = c
        return out

    def rate(tt: np.ndarray) -> np.ndarray:
        r = np.zeros((tt.size, 3))
        r[:, 0] = amp * w * np.cos(w * tt)
        return r + np.einsum("nij,j->ni", c_bn(tt), w_ie)

    dth = _quadrature(rate, t)
    dv = _quadrature(lambda tt: np.einsum("nij,j->ni", c_bn(tt), np.array([0.0, 0.0, -g0])), t)
    states = sd.integrate(sd.make_state(att.euler_to_quat(0.0, 0.0, 0.0), np.zeros(3), lat, 0.0, h),
                          dth, dv, DT)
    assert np.abs(states[-1, 4:7]).max() < 5e-5


def _circle_truth(lat0: float, lon0: float, h0: float, speed: float, period: float, t_end: float):
    """Analytic circle drive (level turn, constant speed, banked by the centripetal force) with
    the position integrated by a high-order ODE solver: returns callables for the exact body
    rate and specific force, and the truth at the end."""
    from scipy.integrate import solve_ivp

    w = 2 * math.pi / period
    bank = math.atan(speed * w / 9.8)

    def vel(tt: np.ndarray) -> np.ndarray:
        return np.stack([speed * np.cos(w * tt), speed * np.sin(w * tt), np.zeros_like(tt)], axis=-1)

    def rhs(tt: float, y: np.ndarray) -> list[float]:
        v = vel(np.array(tt))
        r_m, r_n = earth.radii(y[0])
        return [v[0] / (r_m + y[2]), v[1] / ((r_n + y[2]) * math.cos(y[0])), -v[2]]

    sol = solve_ivp(rhs, (0.0, t_end), [lat0, lon0, h0], method="DOP853", rtol=1e-13, atol=1e-15,
                    dense_output=True)

    def c_nb(tt: np.ndarray) -> np.ndarray:
        q = att.euler_to_quat_array(np.full_like(tt, bank), np.zeros_like(tt), np.mod(w * tt, 2 * np.pi))
        return att.quat_to_dcm_array(q)

    def nav_rates(tt: np.ndarray):
        lat, _, h = sol.sol(tt)
        v = vel(tt)
        w_ie = np.array([earth.omega_ie_ned(x) for x in lat])
        w_en = np.array([earth.omega_en_ned(x, y, a, b) for x, y, a, b in zip(lat, h, v[:, 0], v[:, 1],
                                                                               strict=True)])
        return lat, h, v, w_ie, w_en

    def rate(tt: np.ndarray) -> np.ndarray:
        _, _, _, w_ie, w_en = nav_rates(tt)
        c = c_nb(tt)
        # heading rate w about NED down, resolved in body axes of a banked, level-pitch vehicle
        w_nb_b = np.stack([np.zeros_like(tt), w * np.sin(bank) * np.ones_like(tt),
                           w * np.cos(bank) * np.ones_like(tt)], axis=1)
        return w_nb_b + np.einsum("nji,nj->ni", c, w_ie + w_en)

    def force(tt: np.ndarray) -> np.ndarray:
        lat, h, v, w_ie, w_en = nav_rates(tt)
        acc = np.stack([-speed * w * np.sin(w * tt), speed * w * np.cos(w * tt), np.zeros_like(tt)], axis=1)
        g = np.stack([np.zeros_like(tt), np.zeros_like(tt), earth.gravity_array(lat, h)], axis=1)
        f_n = acc + np.cross(2 * w_ie + w_en, v) - g
        return np.einsum("nji,nj->ni", c_nb(tt), f_n)

    return rate, force, sol, vel, c_nb


def test_circle_drive_free_inertial_error_bound() -> None:
    """60 s of a 10 m/s, 30 s-period circle at 200 Hz with an exact IMU (increments by 8-point
    Gauss-Legendre quadrature of the analytic body rate and specific force; position truth by a
    1e-13 ODE solver: independent of the mechanization and of its inverse).

    Error bound, derived from the terms the discrete algorithm truncates: the Coriolis term with
    the old velocity errs by 2 Omega |a dt| dt / 2 = 2.7e-9 m/s a step (a = 2.1 m/s^2), < 3.3e-5 m/s
    over 12000 steps even if all added up (they rotate with the turn and mostly cancel); the
    trapezoid position rule errs by dt^3 |v''| / 12 = 4.6e-9 m a step, < 5.5e-5 m in all; the
    coning and sculling residuals of a steady turn are O((w dt)^4) of the turn rate, < 1e-12 rad.
    So: velocity < 5e-5 m/s, position < 2e-3 m (the velocity bound times 60 s), attitude < 1e-8 rad.
    """
    lat0, lon0, h0 = math.radians(55.7), math.radians(37.6), 150.0
    t = np.arange(12001) * DT
    rate, force, sol, vel, c_nb = _circle_truth(lat0, lon0, h0, 10.0, 30.0, t[-1])
    dth, dv = _quadrature(rate, t), _quadrature(force, t)
    q0 = att.dcm_to_quat(c_nb(np.zeros(1))[0])
    states = sd.integrate(sd.make_state(q0, vel(np.zeros(1))[0], lat0, lon0, h0), dth, dv, DT)
    lat, lon, h = sol.sol(t[1:])
    north, east, down = earth.geodetic_to_ned(states[:, 7], states[:, 8], states[:, 9], 0, 0, 0)
    tn, te, td = earth.geodetic_to_ned(lat, lon, h, 0, 0, 0)
    pos_err = np.sqrt((north - tn) ** 2 + (east - te) ** 2 + (down - td) ** 2)
    assert pos_err.max() < 2e-3
    assert np.abs(states[:, 4:7] - vel(t[1:])).max() < 5e-5
    q_true = np.array([att.dcm_to_quat(c) for c in c_nb(t[1:])])
    assert _att_err(q_true, states[:, :4]).max() < 1e-8
    print(f"circle 60 s: max position error {pos_err.max():.2e} m, velocity "
          f"{np.abs(states[:, 4:7] - vel(t[1:])).max():.2e} m/s, attitude "
          f"{_att_err(q_true, states[:, :4]).max():.2e} rad")


@given(st.integers(0, 2**32 - 1), st.floats(0.001, 0.02), st.floats(-80.0, 80.0), st.floats(0.0, 0.05),
       st.floats(0.0, 0.5))
def test_property_inverse_recovers_any_increments(seed: int, dt: float, lat_deg: float, rot: float,
                                                 acc: float) -> None:
    """For random increments (up to 0.05 rad and 0.5 m/s a step, any rate from 50 Hz to 1 kHz,
    any latitude within 80 deg), integrate then invert gives the increments back."""
    rng = np.random.default_rng(seed)
    n = 200
    dth = rng.normal(0.0, rot, (n, 3)) + 1e-3 * rng.normal(0.0, 1.0, 3)
    dv = rng.normal(0.0, acc, (n, 3)) + np.array([0.0, 0.0, -9.8 * dt])
    dts = dt * (1.0 + 0.1 * rng.random(n))
    q0 = att.quat_normalize(rng.normal(size=4))
    s0 = sd.make_state(q0, rng.normal(0.0, 20.0, 3), math.radians(lat_deg), 1.0, rng.uniform(-100, 5000))
    states = sd.integrate(s0, dth, dv, dts)
    full = np.vstack([s0, states])
    t = np.concatenate([[0.0], np.cumsum(dts)])
    dth2, dv2 = sd.increments_from_trajectory(t, full[:, :4], full[:, 4:7], full[:, 7], full[:, 8],
                                              full[:, 9])
    np.testing.assert_allclose(dth2, dth, atol=1e-11)
    np.testing.assert_allclose(dv2, dv, atol=1e-9)


def test_rate_records_and_increment_helpers() -> None:
    from kinsreplay.channels import empty_records

    imu = empty_records("/imu", 3)
    imu["dt_s"] = [0.005, 0.01, 0.005]
    imu["gyro_x"], imu["gyro_y"], imu["gyro_z"] = 1.0, 2.0, 3.0
    imu["acc_x"], imu["acc_y"], imu["acc_z"] = 0.0, 0.0, -9.8
    dth, dv, dt = sd.imu_increments(imu)
    np.testing.assert_allclose(dth[1], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(dv[0], [0.0, 0.0, -0.049])
    s0 = sd.make_state(att.euler_to_quat(0.0, 0.0, 0.0), np.zeros(3), 0.5, 0.5, 0.0)
    gyro = np.stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]], axis=1)
    acc = np.stack([imu["acc_x"], imu["acc_y"], imu["acc_z"]], axis=1)
    np.testing.assert_array_equal(sd.integrate_rates(s0, gyro, acc, dt), sd.integrate(s0, dth, dv, dt))
    with pytest.raises(ValueError, match="strictly increasing"):
        sd.increments_from_trajectory(np.array([0.0, 0.0]), np.tile(s0[:4], (2, 1)), np.zeros((2, 3)),
                                      np.zeros(2), np.zeros(2), np.zeros(2))
