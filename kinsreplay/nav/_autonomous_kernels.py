"""Compiled per-sample loop of the autonomous mode: strapdown step, relay correction of the
vertical, magnetic heading correction (equations in :mod:`kinsreplay.nav.relay`).

State arrays are owned by :class:`kinsreplay.nav.autonomous.AutonomousMode` and updated in
place, so consecutive blocks continue seamlessly:

* ``state`` float64[10]: the strapdown state (see :mod:`kinsreplay.nav._strapdown_kernels`);
* ``prev`` float64[6]: the previous interval's dtheta (rad) and dv (m/s);
* ``filt`` float64[3]: the low-passed specific force in NED (m/s^2);
* ``ctrl`` float64[5]: [relay hold-off end time s, time of the last magnetic sample used s,
  reference |m| T (NaN until the first sample), filter initialised flag, unused];
* ``params`` float64[12]: see ``P_*`` indices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._strapdown_kernels import _rotate, strapdown_step
from kinsreplay.nav.attitude import quat_to_euler
from kinsreplay.nav.earth import gravity
from kinsreplay.nav.magnetic import tilt_compensated_heading
from kinsreplay.nav.relay import (
    apparent_tilt,
    heading_correction,
    relay_vertical_step,
    rotate_heading,
    wrap_pi,
)

P_RELAY_RATE = 0        # rad/s
P_ACC_TAU = 1           # s
P_MAX_DEV = 2           # rad
P_MAX_ACC_DEV = 3       # m/s^2
P_RESUME_DELAY = 4      # s
P_HEADING_LAW = 5       # 0 linear, 1 relay
P_HEADING_TAU = 6       # s
P_HEADING_RATE = 7      # rad/s
P_MAG_NORM_TOL = 8      # fraction
P_MAG_MAX_TILT = 9      # rad
P_DECLINATION = 10      # rad
P_MAX_MAG_DT = 11       # s: longest interval one magnetic correction may integrate over
N_PARAMS = 12

FLAG_RELAY = 1
FLAG_MAG = 2


@njit(cache=True)
def autonomous_block(state: np.ndarray, prev: np.ndarray, filt: np.ndarray, ctrl: np.ndarray,
                     t: np.ndarray, dt: np.ndarray, gyro: np.ndarray, acc: np.ndarray, b0: np.ndarray,
                     tm: np.ndarray, mag: np.ndarray, params: np.ndarray, out_states: np.ndarray,
                     out_flags: np.ndarray) -> tuple[int, int]:
    """Run the autonomous mode over one block of N IMU samples (``t`` s, ``dt`` s, ``gyro``
    rad/s and ``acc`` m/s^2 (N, 3) FRD, start-up bias ``b0`` rad/s) and the M magnetometer
    samples in it (``tm`` s, ``mag`` (M, 3) T, iron-corrected, FRD).  Writes the state after
    each sample into ``out_states`` (N, 10) and flags into ``out_flags`` (N,).  Returns
    (magnetic samples used, magnetic samples rejected)."""
    n = t.shape[0]
    m_count = tm.shape[0]
    j = 0
    used = 0
    rejected = 0
    dth = np.empty(3)
    dvv = np.empty(3)
    tp = prev[0:3].copy()
    vp = prev[3:6].copy()
    q = np.empty(4)
    for k in range(n):
        h = dt[k]
        for i in range(3):
            dth[i] = (gyro[k, i] - b0[i]) * h
            dvv[i] = acc[k, i] * h
        strapdown_step(state, dth, dvv, tp, vp, h)
        for i in range(3):
            tp[i] = dth[i]
            vp[i] = dvv[i]
        for i in range(4):
            q[i] = state[i]

        # apparent vertical: specific force in the computed NED frame, low-passed
        fn, fe, fd = _rotate(q[0], q[1], q[2], q[3], acc[k, 0], acc[k, 1], acc[k, 2])
        if ctrl[3] == 0.0:
            filt[0], filt[1], filt[2] = fn, fe, fd
            ctrl[3] = 1.0
        else:
            a = h / (params[P_ACC_TAU] + h)
            filt[0] += a * (fn - filt[0])
            filt[1] += a * (fe - filt[1])
            filt[2] += a * (fd - filt[2])
        g = gravity(state[7], state[9])
        psi_n, psi_e, dev = apparent_tilt(filt[0], filt[1], filt[2], g)
        fnorm = math.sqrt(filt[0] * filt[0] + filt[1] * filt[1] + filt[2] * filt[2])
        flags = 0
        if dev > params[P_MAX_DEV] or abs(fnorm - g) > params[P_MAX_ACC_DEV]:
            ctrl[0] = t[k] + params[P_RESUME_DELAY]
        elif t[k] >= ctrl[0]:
            relay_vertical_step(q, psi_n, psi_e, params[P_RELAY_RATE], h)
            flags |= FLAG_RELAY

        # magnetic heading
        while j < m_count and tm[j] <= t[k]:
            mx, my, mz = mag[j, 0], mag[j, 1], mag[j, 2]
            norm = math.sqrt(mx * mx + my * my + mz * mz)
            ok = math.isfinite(norm) and norm > 0.0
            if ok and not math.isfinite(ctrl[2]):
                ctrl[2] = norm
            roll, pitch, heading = quat_to_euler(q)
            if ok:
                ok = abs(norm - ctrl[2]) <= params[P_MAG_NORM_TOL] * ctrl[2]
            if ok:
                ok = abs(roll) <= params[P_MAG_MAX_TILT] and abs(pitch) <= params[P_MAG_MAX_TILT]
            if ok:
                psi_m = tilt_compensated_heading(mx, my, mz, roll, pitch) + params[P_DECLINATION]
                err = wrap_pi(psi_m - heading)
                dt_m = tm[j] - ctrl[1] if math.isfinite(ctrl[1]) else 0.0
                if dt_m > params[P_MAX_MAG_DT]:
                    dt_m = params[P_MAX_MAG_DT]
                if dt_m > 0.0:
                    rotate_heading(q, heading_correction(err, dt_m, int(params[P_HEADING_LAW]),
                                                         params[P_HEADING_TAU], params[P_HEADING_RATE]))
                ctrl[1] = tm[j]
                used += 1
                flags |= FLAG_MAG
            else:
                rejected += 1
            j += 1

        for i in range(4):
            state[i] = q[i]
        for i in range(10):
            out_states[k, i] = state[i]
        out_flags[k] = flags
    prev[0:3] = tp
    prev[3:6] = vp
    return used, rejected
