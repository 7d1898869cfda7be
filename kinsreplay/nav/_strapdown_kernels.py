"""Compiled strapdown mechanization kernels (NED local-level, WGS-84), and their exact inverse.

Literature: Savage, *Strapdown Analytics*, 2nd ed., ch. 7 (attitude update from the body
rotation vector with the two-sample coning term, ch. 7.1.1; velocity update with rotation
compensation and two-sample sculling, ch. 7.2.2; position, ch. 7.3); Groves, 2nd ed., sec. 5.4
and 5.5 (NED mechanization, Coriolis and transport terms); Ignagni, "Efficient class of
optimized coning compensation algorithms", JGCD 1996 (the 1/12 two-sample coefficients).

State vector (float64[10]):  [q_w, q_x, q_y, q_z, vn, ve, vd, lat, lon, h]
    q = q_nb (body FRD -> NED), v NED in m/s, lat/lon in rad, h ellipsoidal in m.

One step from t_{k-1} to t_k = t_{k-1} + dt, given the increments of this interval
(``dtheta`` = integral of the body angular rate w.r.t. inertial space, rad; ``dv`` = integral
of the specific force, m/s, both FRD) and those of the previous interval:

1. velocity (old attitude and position):
       dv_b   = dv + 1/2 dtheta x dv + 1/6 dtheta x (dtheta x dv)                (rotation)
                   + 1/12 (dtheta_prev x dv + dv_prev x dtheta)                   (sculling)
       u      = C_nb(q_{k-1}) dv_b
       dv_n   = u - 1/2 zeta_v x u,          zeta_v = (w_ie + w_en)(lat, h, v)_{k-1} dt
       v_k    = v_{k-1} + dv_n + (g_n - (2 w_ie + w_en) x v_{k-1}) dt,   g_n = [0, 0, gamma(lat, h)]
2. position (trapezoidal in velocity, radii at the mid-point):
       h_k   = h - (vd_{k-1} + vd_k) dt / 2
       lat_k = lat + (vn_{k-1} + vn_k) dt / 2 / (R_M(lat_mid) + h_mid)
       lon_k = lon + (ve_{k-1} + ve_k) dt / 2 / ((R_N(lat_mid) + h_mid) cos(lat_mid))
3. attitude:
       phi   = dtheta + 1/12 dtheta_prev x dtheta                         (body rotation vector)
       zeta  = (w_ie + w_en)(mid-point of steps 1-2) dt                  (navigation-frame rotation)
       q_k   = q(-zeta) * q_{k-1} * q(phi),  normalised

The inverse (``_increments_kernel``) solves these same equations for ``dtheta`` and ``dv``
given consecutive states: two 3x3 linear systems per sample, so a trajectory turned into
increments and integrated again reproduces its attitude and velocity to rounding error.

The second-order rotation term 1/6 dtheta x (dtheta x dv) (the next term of the exact
compensation for a constant rate over the interval) matters under angular vibration in gravity:
without it a 1 deg, 10 Hz roll vibration at 200 Hz rectifies to 3e-5 m/s^2 (3 micro-g).

The hot path uses scalar arithmetic only (no temporary arrays) to reach > 1e6 samples/s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav.earth import OMEGA_E, gravity, radii


@njit(cache=True, inline="always")
def _nav_rate(lat: float, h: float, vn: float, ve: float) -> tuple[float, float, float, float, float, float]:
    """(w_ie + w_en) and (2 w_ie + w_en) in NED, rad/s, as six scalars."""
    r_m, r_n = radii(lat)
    sl = math.sin(lat)
    cl = math.cos(lat)
    ie_n = OMEGA_E * cl
    ie_d = -OMEGA_E * sl
    en_n = ve / (r_n + h)
    en_e = -vn / (r_m + h)
    en_d = -ve * sl / cl / (r_n + h)
    return (ie_n + en_n, en_e, ie_d + en_d, 2.0 * ie_n + en_n, en_e, 2.0 * ie_d + en_d)


@njit(cache=True, inline="always")
def _position_update(lat: float, lon: float, h: float, vn0: float, ve0: float, vd0: float,
                     vn1: float, ve1: float, vd1: float, dt: float) -> tuple[float, float, float]:
    """Trapezoidal position update (lat, lon rad; h m) for velocities vn/ve/vd at both ends."""
    h1 = h - 0.5 * (vd0 + vd1) * dt
    h_mid = 0.5 * (h + h1)
    r_m, _ = radii(lat)
    dlat = 0.5 * (vn0 + vn1) * dt / (r_m + h_mid)
    r_m, _ = radii(lat + 0.5 * dlat)
    dlat = 0.5 * (vn0 + vn1) * dt / (r_m + h_mid)
    lat1 = lat + dlat
    lat_mid = lat + 0.5 * dlat
    _, r_n = radii(lat_mid)
    lon1 = lon + 0.5 * (ve0 + ve1) * dt / ((r_n + h_mid) * math.cos(lat_mid))
    if lon1 > math.pi:
        lon1 -= 2.0 * math.pi
    elif lon1 <= -math.pi:
        lon1 += 2.0 * math.pi
    return lat1, lon1, h1


@njit(cache=True, inline="always")
def _quat_of_rotvec(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    a2 = x * x + y * y + z * z
    if a2 < 1e-6:
        w = 1.0 - a2 / 8.0 + a2 * a2 / 384.0
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        a = math.sqrt(a2)
        w = math.cos(0.5 * a)
        k = math.sin(0.5 * a) / a
    return w, k * x, k * y, k * z


@njit(cache=True, inline="always")
def _qnormalize(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """Unit quaternion with a non-negative scalar part (the sign convention of the state)."""
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        norm = -norm
    return w / norm, x / norm, y / norm, z / norm


@njit(cache=True, inline="always")
def _rotvec_of_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Rotation vector (rad, angle in [0, pi]) of a unit quaternion; inverse of _quat_of_rotvec."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-8:
        # angle = 2 atan2(s, w); angle / s = (2 / w) (1 - s^2 / (3 w^2) + ...)
        k = 2.0 / w * (1.0 - s * s / (3.0 * w * w))
    else:
        k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


@njit(cache=True, inline="always")
def _qmul(aw: float, ax: float, ay: float, az: float,
          bw: float, bx: float, by: float, bz: float) -> tuple[float, float, float, float]:
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True, inline="always")
def _rotate(w: float, x: float, y: float, z: float,
            vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """C(q) v for a unit quaternion q = [w, x, y, z]."""
    c00 = w * w + x * x - y * y - z * z
    c01 = 2.0 * (x * y - w * z)
    c02 = 2.0 * (x * z + w * y)
    c10 = 2.0 * (x * y + w * z)
    c11 = w * w - x * x + y * y - z * z
    c12 = 2.0 * (y * z - w * x)
    c20 = 2.0 * (x * z - w * y)
    c21 = 2.0 * (y * z + w * x)
    c22 = w * w - x * x - y * y + z * z
    return (c00 * vx + c01 * vy + c02 * vz, c10 * vx + c11 * vy + c12 * vz,
            c20 * vx + c21 * vy + c22 * vz)


@njit(cache=True)
def strapdown_step(state: np.ndarray, dtheta: np.ndarray, dv: np.ndarray,
                   dtheta_prev: np.ndarray, dv_prev: np.ndarray, dt: float) -> None:
    """Advance ``state`` (float64[10], see module docstring) in place by one IMU interval.

    ``dtheta``/``dv``: this interval's angle (rad) and velocity (m/s) increments, body FRD;
    ``dtheta_prev``/``dv_prev``: the previous interval's (zeros at the first sample);
    ``dt``: interval length, s.
    """
    qw, qx, qy, qz = state[0], state[1], state[2], state[3]
    vn, ve, vd = state[4], state[5], state[6]
    lat, lon, h = state[7], state[8], state[9]
    tx, ty, tz = dtheta[0], dtheta[1], dtheta[2]
    ux, uy, uz = dv[0], dv[1], dv[2]
    px, py, pz = dtheta_prev[0], dtheta_prev[1], dtheta_prev[2]
    wx, wy, wz = dv_prev[0], dv_prev[1], dv_prev[2]

    # 1. velocity: rotation compensation and two-sample sculling (Savage 7.2.2.2)
    tu = tx * ux + ty * uy + tz * uz
    tt = tx * tx + ty * ty + tz * tz
    bx = (ux + 0.5 * (ty * uz - tz * uy) + (tx * tu - ux * tt) / 6.0
          + ((py * uz - pz * uy) + (wy * tz - wz * ty)) / 12.0)
    by = (uy + 0.5 * (tz * ux - tx * uz) + (ty * tu - uy * tt) / 6.0
          + ((pz * ux - px * uz) + (wz * tx - wx * tz)) / 12.0)
    bz = (uz + 0.5 * (tx * uy - ty * ux) + (tz * tu - uz * tt) / 6.0
          + ((px * uy - py * ux) + (wx * ty - wy * tx)) / 12.0)
    an, ae, ad = _rotate(qw, qx, qy, qz, bx, by, bz)
    zn, ze, zd, cn, ce, cd = _nav_rate(lat, h, vn, ve)
    zn *= dt
    ze *= dt
    zd *= dt
    dvn = an - 0.5 * (ze * ad - zd * ae)
    dve = ae - 0.5 * (zd * an - zn * ad)
    dvd = ad - 0.5 * (zn * ae - ze * an)
    g = gravity(lat, h)
    vn1 = vn + dvn - (ce * vd - cd * ve) * dt
    ve1 = ve + dve - (cd * vn - cn * vd) * dt
    vd1 = vd + dvd + (g - (cn * ve - ce * vn)) * dt

    # 2. position
    lat1, lon1, h1 = _position_update(lat, lon, h, vn, ve, vd, vn1, ve1, vd1, dt)

    # 3. attitude: body rotation vector with two-sample coning, nav-frame rotation at mid-point
    fx = tx + (py * tz - pz * ty) / 12.0
    fy = ty + (pz * tx - px * tz) / 12.0
    fz = tz + (px * ty - py * tx) / 12.0
    mn, me, md, _, _, _ = _nav_rate(0.5 * (lat + lat1), 0.5 * (h + h1), 0.5 * (vn + vn1), 0.5 * (ve + ve1))
    bw_, bx_, by_, bz_ = _quat_of_rotvec(fx, fy, fz)
    nw_, nx_, ny_, nz_ = _quat_of_rotvec(-mn * dt, -me * dt, -md * dt)
    rw, rx, ry, rz = _qmul(qw, qx, qy, qz, bw_, bx_, by_, bz_)
    rw, rx, ry, rz = _qmul(nw_, nx_, ny_, nz_, rw, rx, ry, rz)
    state[0], state[1], state[2], state[3] = _qnormalize(rw, rx, ry, rz)
    state[4] = vn1
    state[5] = ve1
    state[6] = vd1
    state[7] = lat1
    state[8] = lon1
    state[9] = h1


@njit(cache=True)
def _integrate_kernel(state0: np.ndarray, dtheta: np.ndarray, dv: np.ndarray, dt: np.ndarray,
                      dtheta_prev: np.ndarray, dv_prev: np.ndarray) -> np.ndarray:
    n = dtheta.shape[0]
    out = np.empty((n, 10))
    state = state0.copy()
    tp = dtheta_prev.copy()
    vp = dv_prev.copy()
    for k in range(n):
        strapdown_step(state, dtheta[k], dv[k], tp, vp, dt[k])
        out[k] = state
        tp = dtheta[k]
        vp = dv[k]
    return out


@njit(cache=True, inline="always")
def _solve3(a: np.ndarray, b0: float, b1: float, b2: float) -> tuple[float, float, float]:
    """Solve the 3x3 system a x = b by Cramer's rule (a is near identity here)."""
    det = (a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
           - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
           + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]))
    x0 = (b0 * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
          - a[0, 1] * (b1 * a[2, 2] - a[1, 2] * b2)
          + a[0, 2] * (b1 * a[2, 1] - a[1, 1] * b2)) / det
    x1 = (a[0, 0] * (b1 * a[2, 2] - a[1, 2] * b2)
          - b0 * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
          + a[0, 2] * (a[1, 0] * b2 - b1 * a[2, 0])) / det
    x2 = (a[0, 0] * (a[1, 1] * b2 - b1 * a[2, 1])
          - a[0, 1] * (a[1, 0] * b2 - b1 * a[2, 0])
          + b0 * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])) / det
    return x0, x1, x2


@njit(cache=True)
def _increments_kernel(t: np.ndarray, q: np.ndarray, v: np.ndarray, lat: np.ndarray,
                       lon: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact inverse of :func:`strapdown_step` over a trajectory of N states: (N-1) increments.

    The first interval is solved with zero previous increments, as ``integrate`` assumes by
    default."""
    n = t.shape[0]
    dtheta = np.zeros((max(n - 1, 0), 3))
    dvel = np.zeros((max(n - 1, 0), 3))
    px = py = pz = 0.0
    wx = wy = wz = 0.0
    m = np.empty((3, 3))
    for k in range(1, n):
        dt = t[k] - t[k - 1]
        qw0, qx0, qy0, qz0 = q[k - 1, 0], q[k - 1, 1], q[k - 1, 2], q[k - 1, 3]
        vn, ve, vd = v[k - 1, 0], v[k - 1, 1], v[k - 1, 2]
        vn1, ve1, vd1 = v[k, 0], v[k, 1], v[k, 2]
        la, hh = lat[k - 1], h[k - 1]

        # attitude: q(phi) = q_{k-1}^* q(-zeta)^* q_k
        mn, me, md, _, _, _ = _nav_rate(0.5 * (la + lat[k]), 0.5 * (hh + h[k]), 0.5 * (vn + vn1),
                                        0.5 * (ve + ve1))
        nw_, nx_, ny_, nz_ = _quat_of_rotvec(mn * dt, me * dt, md * dt)  # = q(-zeta)^*
        rw, rx, ry, rz = _qmul(nw_, nx_, ny_, nz_, q[k, 0], q[k, 1], q[k, 2], q[k, 3])
        rw, rx, ry, rz = _qmul(qw0, -qx0, -qy0, -qz0, rw, rx, ry, rz)
        fx, fy, fz = _rotvec_of_quat(rw, rx, ry, rz)
        # (I + [dtheta_prev x] / 12) dtheta = phi
        m[0, 0] = 1.0
        m[0, 1] = -pz / 12.0
        m[0, 2] = py / 12.0
        m[1, 0] = pz / 12.0
        m[1, 1] = 1.0
        m[1, 2] = -px / 12.0
        m[2, 0] = -py / 12.0
        m[2, 1] = px / 12.0
        m[2, 2] = 1.0
        tx, ty, tz = _solve3(m, fx, fy, fz)

        # velocity: dv_n, then u = (I - [zeta_v x] / 2)^-1 dv_n, dv_b = C^T u
        zn, ze, zd, cn, ce, cd = _nav_rate(la, hh, vn, ve)
        zn *= dt
        ze *= dt
        zd *= dt
        g = gravity(la, hh)
        dvn = vn1 - vn + (ce * vd - cd * ve) * dt
        dve = ve1 - ve + (cd * vn - cn * vd) * dt
        dvd = vd1 - vd - (g - (cn * ve - ce * vn)) * dt
        m[0, 0] = 1.0
        m[0, 1] = 0.5 * zd
        m[0, 2] = -0.5 * ze
        m[1, 0] = -0.5 * zd
        m[1, 1] = 1.0
        m[1, 2] = 0.5 * zn
        m[2, 0] = 0.5 * ze
        m[2, 1] = -0.5 * zn
        m[2, 2] = 1.0
        an, ae, ad = _solve3(m, dvn, dve, dvd)
        bx, by, bz = _rotate(qw0, -qx0, -qy0, -qz0, an, ae, ad)
        # (I + [dtheta x]/2 + [dtheta x]^2/6 + [dtheta_prev x]/12) dv = dv_b - dv_prev x dtheta / 12
        rx_ = bx - (wy * tz - wz * ty) / 12.0
        ry_ = by - (wz * tx - wx * tz) / 12.0
        rz_ = bz - (wx * ty - wy * tx) / 12.0
        sx = 0.5 * tx + px / 12.0
        sy = 0.5 * ty + py / 12.0
        sz = 0.5 * tz + pz / 12.0
        tt = (tx * tx + ty * ty + tz * tz) / 6.0
        m[0, 0] = 1.0 + tx * tx / 6.0 - tt
        m[0, 1] = -sz + tx * ty / 6.0
        m[0, 2] = sy + tx * tz / 6.0
        m[1, 0] = sz + ty * tx / 6.0
        m[1, 1] = 1.0 + ty * ty / 6.0 - tt
        m[1, 2] = -sx + ty * tz / 6.0
        m[2, 0] = -sy + tz * tx / 6.0
        m[2, 1] = sx + tz * ty / 6.0
        m[2, 2] = 1.0 + tz * tz / 6.0 - tt
        ux, uy, uz = _solve3(m, rx_, ry_, rz_)

        dtheta[k - 1, 0] = tx
        dtheta[k - 1, 1] = ty
        dtheta[k - 1, 2] = tz
        dvel[k - 1, 0] = ux
        dvel[k - 1, 1] = uy
        dvel[k - 1, 2] = uz
        px, py, pz = tx, ty, tz
        wx, wy, wz = ux, uy, uz
    return dtheta, dvel


@njit(cache=True)
def _positions_kernel(t: np.ndarray, v: np.ndarray, lat0: float, lon0: float,
                      h0: float) -> np.ndarray:
    n = t.shape[0]
    out = np.empty((n, 3))
    out[0, 0] = lat0
    out[0, 1] = lon0
    out[0, 2] = h0
    for k in range(1, n):
        la, lo, hh = _position_update(out[k - 1, 0], out[k - 1, 1], out[k - 1, 2], v[k - 1, 0],
                                      v[k - 1, 1], v[k - 1, 2], v[k, 0], v[k, 1], v[k, 2],
                                      t[k] - t[k - 1])
        out[k, 0] = la
        out[k, 1] = lo
        out[k, 2] = hh
    return out
