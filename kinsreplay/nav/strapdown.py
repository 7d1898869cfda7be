"""Strapdown inertial mechanization in the local geographic (NED) frame: the Python face of the
compiled kernel in :mod:`kinsreplay.nav._strapdown_kernels`.

Literature: Savage, *Strapdown Analytics*, 2nd ed., ch. 7; Groves, 2nd ed., ch. 5.  The
equations (two-sample coning and sculling, rotation compensation, Coriolis, normal gravity,
transport rate, trapezoidal position) are written out in the kernel module's docstring.

State layout, float64[10]: ``[q_w, q_x, q_y, q_z, vn, ve, vd, lat, lon, h]`` -- q_nb body FRD
to NED (scalar first), velocity NED m/s, geodetic lat/lon rad, ellipsoidal height m.  The
``STATE_*`` slices name the parts.

IMU records (``kins.Imu``) hold the mean rate and specific force over (t - dt, t]; their
increments are rate x dt (:func:`imu_increments`).  Any IMU rate is accepted: dt is per sample.

Other numba kernels (the filters, the autonomous mode) call
``kinsreplay.nav._strapdown_kernels.strapdown_step(state, dtheta, dv, dtheta_prev, dv_prev, dt)``
per sample; Python code calls :func:`integrate`.
"""

from __future__ import annotations

import numpy as np

from kinsreplay.nav._strapdown_kernels import _increments_kernel, _integrate_kernel, _positions_kernel
from kinsreplay.nav.attitude import quat_normalize

STATE_Q = slice(0, 4)
STATE_V = slice(4, 7)
STATE_POS = slice(7, 10)
STATE_SIZE = 10


def make_state(q_nb: np.ndarray, v_ned: np.ndarray, lat: float, lon: float, h: float) -> np.ndarray:
    """The float64[10] state from its parts (quaternion normalised)."""
    state = np.empty(STATE_SIZE)
    state[STATE_Q] = quat_normalize(np.asarray(q_nb, dtype=float))
    state[STATE_V] = np.asarray(v_ned, dtype=float)
    state[7] = lat
    state[8] = lon
    state[9] = h
    return state


def integrate(state0: np.ndarray, dtheta: np.ndarray, dv: np.ndarray, dt: np.ndarray | float,
              dtheta_prev: np.ndarray | None = None, dv_prev: np.ndarray | None = None) -> np.ndarray:
    """Integrate N IMU intervals from ``state0`` (float64[10]); returns the (N, 10) states at
    the end of each interval.

    ``dtheta`` (N, 3) rad and ``dv`` (N, 3) m/s are the body-FRD increments of each interval;
    ``dt`` (N,) or a scalar, s.  ``dtheta_prev``/``dv_prev`` (3,) are the increments of the
    interval before the first one (zeros if None) -- pass the last increments of the previous
    block to continue a block-wise integration seamlessly.
    """
    dtheta = np.ascontiguousarray(dtheta, dtype=float).reshape(-1, 3)
    dv = np.ascontiguousarray(dv, dtype=float).reshape(-1, 3)
    n = dtheta.shape[0]
    if dv.shape[0] != n:
        raise ValueError(f"dtheta has {n} rows, dv {dv.shape[0]}")
    dt_arr = np.ascontiguousarray(np.broadcast_to(np.asarray(dt, dtype=float), (n,)))
    tp = np.zeros(3) if dtheta_prev is None else np.asarray(dtheta_prev, dtype=float).reshape(3)
    vp = np.zeros(3) if dv_prev is None else np.asarray(dv_prev, dtype=float).reshape(3)
    s0 = np.ascontiguousarray(state0, dtype=float).reshape(STATE_SIZE)
    return _integrate_kernel(s0, dtheta, dv, dt_arr, tp, vp)


def integrate_rates(state0: np.ndarray, gyro: np.ndarray, acc: np.ndarray, dt: np.ndarray | float,
                    dtheta_prev: np.ndarray | None = None, dv_prev: np.ndarray | None = None) -> np.ndarray:
    """:func:`integrate` for mean rates (rad/s) and specific forces (m/s^2) over each interval."""
    dt_col = np.asarray(dt, dtype=float).reshape(-1, 1) if np.ndim(dt) else float(dt)
    return integrate(state0, np.asarray(gyro, float) * dt_col, np.asarray(acc, float) * dt_col, dt,
                     dtheta_prev, dv_prev)


def imu_increments(imu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dtheta (N, 3) rad, dv (N, 3) m/s, dt (N,) s) from ``kins.Imu`` records (rate x dt_s)."""
    dt = np.ascontiguousarray(imu["dt_s"], dtype=float)
    gyro = np.stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]], axis=1)
    acc = np.stack([imu["acc_x"], imu["acc_y"], imu["acc_z"]], axis=1)
    return (np.ascontiguousarray(gyro * dt[:, None]), np.ascontiguousarray(acc * dt[:, None]), dt)


def increments_from_trajectory(t: np.ndarray, q_nb: np.ndarray, v_ned: np.ndarray, lat: np.ndarray,
                               lon: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The perfect-IMU increments that make :func:`integrate` follow a given trajectory.

    ``t`` (N,) s strictly increasing; ``q_nb`` (N, 4); ``v_ned`` (N, 3) m/s; ``lat``, ``lon``
    (rad), ``h`` (m), each (N,).  Returns ``dtheta`` (N-1, 3) rad and ``dv`` (N-1, 3) m/s, body
    FRD, for the intervals (t[k-1], t[k]] -- the exact inverse of the discrete mechanization
    (coning and sculling solved as 3x3 linear systems, zero increments before the first one).

    ``integrate(state(t[0]), dtheta, dv, diff(t))`` then reproduces ``q_nb`` and ``v_ned`` to
    rounding error.  Its position is the trapezoidal integral of ``v_ned``; it matches the given
    positions exactly when they were built with :func:`positions_from_velocity` (otherwise to the
    trapezoid rule's O(dt^2) error, sub-micrometre per minute for vehicle motion at 200 Hz).
    Mean rates for ``kins.Imu`` records are ``dtheta / dt`` and ``dv / dt``.
    """
    t = np.ascontiguousarray(t, dtype=float)
    if t.ndim != 1 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be a strictly increasing 1-D array")
    q = np.ascontiguousarray(q_nb, dtype=float).reshape(-1, 4)
    v = np.ascontiguousarray(v_ned, dtype=float).reshape(-1, 3)
    lat = np.ascontiguousarray(lat, dtype=float)
    lon = np.ascontiguousarray(lon, dtype=float)
    h = np.ascontiguousarray(h, dtype=float)
    n = t.shape[0]
    for name, arr in (("q_nb", q), ("v_ned", v), ("lat", lat), ("lon", lon), ("h", h)):
        if arr.shape[0] != n:
            raise ValueError(f"{name} has {arr.shape[0]} rows, t has {n}")
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return _increments_kernel(t, q, v, lat, lon, h)


def positions_from_velocity(t: np.ndarray, v_ned: np.ndarray, lat0: float, lon0: float,
                            h0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic positions (lat, lon rad; h m) at times ``t`` from NED velocities, integrated with
    the mechanization's own position rule (so a simulator's truth agrees with :func:`integrate`
    to rounding error)."""
    t = np.ascontiguousarray(t, dtype=float)
    v = np.ascontiguousarray(v_ned, dtype=float).reshape(-1, 3)
    out = _positions_kernel(t, v, float(lat0), float(lon0), float(h0))
    return out[:, 0], out[:, 1], out[:, 2]
