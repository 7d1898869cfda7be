"""The compiled per-block loop shared by the INS/GNSS and baro-inertial filters (private).

One kernel call integrates a block of IMU samples with B's ``strapdown_step`` (bias-corrected
increments), propagates the 23-state error covariance at a decimated rate (the transition
matrix built from the mean specific force of the interval, :func:`kinsreplay.nav.kalman.discretize`),
applies the due measurement updates (models of :mod:`kinsreplay.nav.measurements`, chi-square
gated, sequential scalar Joseph updates), feeds the estimate back (closed loop) and writes one
solution row per IMU sample.  The order of operations per IMU sample k (time t_k):

1. strapdown step over (t_{k-1}, t_k];
2. covariance propagation when ``prop_dt`` has accumulated or an update is due;
3. GNSS fixes with time of validity <= t_k (position then velocity; the INS is moved back to
   the fix time by ``v (t_k - t_fix)``); in-motion heading reset while the heading is pending
   (coasting, without GNSS updates, from the first fix above the coast speed to the reset);
4. air velocity and barometric altitude (mode 1 only), non-holonomic constraint and zero
   velocity (when enabled) at their own rates;
5. feedback of the error estimate, smoother storage, GNSS-timeout mode switching;
6. the output row.

The estimators differ only in which error states are *active* (mask; an inactive state has
zero covariance, zero process noise and is never updated) and in their process noise:
``full`` the first 21 (or 15 with the optional scale-factor and GNSS-error states off),
``paper`` = [dr_N, dr_E, dv, psi] (the paper's X = [phi, lambda, dV, alpha]),
``baro`` = [dv_N, dv_E, psi_N, psi_E] (the paper's Algorithm 2) + [dr_D, dv_D] (vertical channel)
(+ the wind [w_N, w_E] with ``baro_inertial.estimate_wind``).

Layouts of the persistent arrays (``misc``) and configuration vector (``cfg``) are the ``M_*``
and ``C_*`` indices below.  Event codes: 1 mode switch (a = new mode, b = old mode),
2 rejected measurement (a = source, b = NIS), 3 in-motion heading alignment (a = heading change,
rad; the position is also moved onto the fix when the vehicle coasted), 4 gate bypassed after
a streak of rejections (a = source), 5 heading still unknown and the vehicle moving: coasting,
GNSS withheld until the alignment (a = GNSS speed, m/s), 6 coasting ended without the alignment,
position and velocity put back onto the fix (a = its duration s, b = 0 stopped, 1 too long),
7 after an alignment that ended a coasting: what its dead reckoning, turned to the track,
missed at the fix (a = north, b = east, m).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._error_state import (
    ATT,
    BA,
    BG,
    GB,
    N_STATES,
    POS,
    SG,
    VEL,
    WIND,
    apply_correction,
    system_matrix,
)
from kinsreplay.nav._strapdown_kernels import strapdown_step
from kinsreplay.nav.attitude import quat_to_euler
from kinsreplay.nav.earth import gravity, radii
from kinsreplay.nav.init_motion import heading_reset, position_reset, velocity_reset
from kinsreplay.nav.kalman import (
    discretize_diag,
    propagate,
    scalar_update,
    solve_spd_small,
    sparse_left_multiply,
)
from kinsreplay.nav.measurements import (
    SRC_AIR_VEL,
    SRC_BARO,
    SRC_GNSS_POS,
    SRC_GNSS_VEL,
    SRC_NHC,
    SRC_ZUPT,
    air_velocity,
    angle_of_attack,
    baro_altitude,
    gnss_position,
    gnss_velocity,
    nonholonomic,
    zero_velocity,
)

# cfg indices
C_PROP_DT = 0
C_TAU_G = 1
C_TAU_A = 2
C_Q_VEL = 3
C_Q_ATT = 4
C_Q_BG = 5
C_Q_BA = 6
C_POS_STD_H = 7
C_POS_STD_V = 8
C_VEL_STD = 9
C_LEVER = 10  # 10, 11, 12
C_USE_POS = 13
C_USE_VEL = 14
C_GNSS_TIMEOUT = 15
C_OUTAGE_AIR = 16
C_AIR_STD = 17
C_BARO_STD = 18
C_AIR_DT = 19
C_NHC = 20
C_NHC_STD = 21
C_ZUPT = 22
C_ZUPT_STD = 23
C_AUX_DT = 24
C_STILL_GYRO = 25
C_STILL_ACC = 26
C_STILL_TIME = 27
C_INIT_SPEED = 28
C_INIT_HEAD_STD = 29
C_INIT_VEL_STD = 30
C_GATING = 31
C_NORMAL_MODE = 32
C_SMOOTH = 33
C_MIN_TAS = 34
C_Q_POS = 35
C_MAX_STREAK = 36
C_ZUPT_SPEED = 37
C_NHC_MIN_SPEED = 38
C_SM_DT = 39
C_Q_SG = 40
C_Q_GB_H = 41
C_Q_GB_V = 42
C_TAU_GB = 43
C_AOA0 = 44
C_AOA_PER_G = 45
C_AOA_VREF = 46
C_Q_WIND = 47
C_Q_WIND_H = 48  # wind random walk per metre of height change, m^2/s^2 per m (wind shear)
C_NHC_PITCH_G = 49  # suspension pitch per g of longitudinal acceleration, rad (NHC vertical noise)
C_INIT_COAST_SPEED = 50  # heading pending: above this GNSS speed the filter coasts until the alignment
C_INIT_COAST_MAX = 51    # longest coasting, s (then updates resume with the heading still pending)
N_CFG = 52

# misc indices
M_T_LAST_GNSS = 0
M_MODE = 1
M_HEADING_PENDING = 2
M_DT_ACC = 3
M_T_LAST_AIR = 4
M_T_LAST_AUX = 5
M_STILL_TIMER = 6
M_N_GNSS_POS = 7
M_N_REJ_POS = 8
M_N_REJ_VEL = 9
M_STREAK = 10
M_N_GNSS_VEL = 11
M_HAVE_GNSS = 12
M_N_AIR = 13
M_N_REJ_AIR = 14
M_N_NHC = 15
M_N_ZUPT = 16
M_FSUM = 18  # 18, 19, 20
M_WSUM = 21  # 21, 22, 23
M_N_BARO = 24
M_N_REJ_OTHER = 25
M_LAST_OMEGA = 26  # 26, 27, 28
M_AIR_SEEN = 30
M_T_LAST_STORE = 31
M_GRAVITY = 17
M_AIR_T = 32
M_AIR_TAS = 33
M_AIR_H = 34
M_AIR_USED = 35
M_LAST_FZ = 36
M_LAST_FX = 37
M_PEND_MOVING = 38  # heading pending and the vehicle has moved: coasting until the alignment
M_N_COAST = 39      # GNSS epochs withheld while coasting to the in-motion alignment
M_COAST_T0 = 40     # time the coasting began, s
M_COAST_POS = 41    # 41, 42, 43: INS lat, lon (rad), h (m) when the coasting began
N_MISC = 45

SOL_COLS = 21  # time, lat, lon, h, v(3), roll, pitch, heading, pos std(3), vel std(3), att std(3), mode, used
INN_COLS = 8   # time, source, dim, nis, rejected, r0, r1, r2
BIAS_COLS = 13
EV_COLS = 4    # time, code, a, b


@njit(cache=True)
def _event(ev, n_ev, t, code, a, b):
    """Append event (t, code, a, b) to ``ev`` if there is room; returns the new count."""
    if n_ev < ev.shape[0]:
        ev[n_ev, 0] = t
        ev[n_ev, 1] = code
        ev[n_ev, 2] = a
        ev[n_ev, 3] = b
        n_ev += 1
    return n_ev


@njit(cache=True)
def _pending_heading(nav, P, vel, fix, tg, tk, std, dstd, lever, bias, y, H, r, active, misc, cfg, ev, n_ev):
    """One GNSS fix while the heading is unknown: in-motion alignment, or the coasting states
    ``misc[M_PEND_MOVING]`` 0 (still or slow: updates as usual, heading inactive), 1 (moving:
    coasting without updates), 2 (coasted longer than ``C_INIT_COAST_MAX``: updates resume).
    Leaving coasting without the alignment puts the dead-reckoned position and velocity back
    onto the fix.  Returns ``n_ev``."""
    if not (math.isfinite(vel[0]) and math.isfinite(vel[1])):
        return n_ev
    speed = math.sqrt(vel[0] ** 2 + vel[1] ** 2)
    state = misc[M_PEND_MOVING]
    if speed >= cfg[C_INIT_SPEED]:
        d = heading_reset(nav, P, vel, cfg[C_INIT_HEAD_STD], cfg[C_INIT_VEL_STD])
        gap_n = 0.0
        gap_e = 0.0
        if state == 1.0:
            # what the coasting's dead reckoning, turned to the track, misses at the fix
            # (N, E m), for the smoother's bridge over the coasting interval
            RM, RN = radii(misc[M_COAST_POS])
            kn = RM + misc[M_COAST_POS + 2]
            ke = (RN + misc[M_COAST_POS + 2]) * math.cos(misc[M_COAST_POS])
            dn = (nav[7] - misc[M_COAST_POS]) * kn
            de = (nav[8] - misc[M_COAST_POS + 1]) * ke
            _onto_fix(nav, P, fix, tg, tk, std, dstd, lever, bias, y, H, r)
            gap_n = (nav[7] - misc[M_COAST_POS]) * kn - (math.cos(d) * dn - math.sin(d) * de)
            gap_e = (nav[8] - misc[M_COAST_POS + 1]) * ke - (math.sin(d) * dn + math.cos(d) * de)
        active[ATT + 2] = 1.0
        misc[M_HEADING_PENDING] = 0.0
        misc[M_PEND_MOVING] = 0.0
        n_ev = _event(ev, n_ev, tg, 3.0, d, 0.0)
        if state == 1.0:
            n_ev = _event(ev, n_ev, tg, 7.0, gap_n, gap_e)
        return n_ev
    if speed >= cfg[C_INIT_COAST_SPEED]:
        if state == 0.0:
            misc[M_PEND_MOVING] = 1.0
            misc[M_COAST_T0] = tg
            for i in range(3):
                misc[M_COAST_POS + i] = nav[7 + i]
            return _event(ev, n_ev, tg, 5.0, speed, 0.0)
        if state == 1.0 and tg - misc[M_COAST_T0] > cfg[C_INIT_COAST_MAX]:
            misc[M_PEND_MOVING] = 2.0
            velocity_reset(nav, P, vel, cfg[C_INIT_VEL_STD])
            _onto_fix(nav, P, fix, tg, tk, std, dstd, lever, bias, y, H, r)
            return _event(ev, n_ev, tg, 6.0, tg - misc[M_COAST_T0], 1.0)
        return n_ev
    if state == 1.0:
        velocity_reset(nav, P, vel, cfg[C_INIT_VEL_STD])
        _onto_fix(nav, P, fix, tg, tk, std, dstd, lever, bias, y, H, r)
        misc[M_PEND_MOVING] = 0.0
        return _event(ev, n_ev, tg, 6.0, tg - misc[M_COAST_T0], 0.0)
    misc[M_PEND_MOVING] = 0.0
    return n_ev


@njit(cache=True)
def _onto_fix(nav, P, fix, tg, tk, std, dstd, lever, bias, y, H, r):
    """Move the INS position onto the fix (row of the GNSS array), lever arm included."""
    for i in range(3):
        std[i] = fix[7 + i]
    m = gnss_position(nav, fix[1], fix[2], fix[3], std, dstd, lever, tk - tg, bias[9:12], y, H, r)
    if m > 0:
        position_reset(nav, P, y, r)


@njit(cache=True)
def _propagate(nav, P, Phi_acc, misc, cfg, active):
    dt = misc[M_DT_ACC]
    if dt <= 0.0:
        return
    f = misc[M_FSUM:M_FSUM + 3] / dt
    w = misc[M_WSUM:M_WSUM + 3] / dt
    misc[M_LAST_FZ] = f[2]
    misc[M_LAST_FX] = f[0]
    F = system_matrix(nav, f, w, cfg[C_TAU_G], cfg[C_TAU_A], cfg[C_TAU_GB])
    for i in range(N_STATES):
        if active[i] == 0.0:
            F[i, :] = 0.0
            F[:, i] = 0.0
    qc = np.empty(N_STATES)
    for i in range(3):
        qc[POS + i] = cfg[C_Q_POS] * active[POS + i]
        qc[VEL + i] = cfg[C_Q_VEL] * active[VEL + i]
        qc[ATT + i] = cfg[C_Q_ATT] * active[ATT + i]
        qc[BG + i] = cfg[C_Q_BG] * active[BG + i]
        qc[BA + i] = cfg[C_Q_BA] * active[BA + i]
        qc[SG + i] = cfg[C_Q_SG] * active[SG + i]
        qc[GB + i] = (cfg[C_Q_GB_H] if i < 2 else cfg[C_Q_GB_V]) * active[GB + i]
    for i in range(2):
        qc[WIND + i] = (cfg[C_Q_WIND] + cfg[C_Q_WIND_H] * abs(nav[6])) * active[WIND + i]
    Phi, Qd = discretize_diag(F, qc, dt)
    misc[M_GRAVITY] = gravity(nav[7], nav[9])
    propagate(P, Phi, Qd)
    if cfg[C_SMOOTH] != 0.0:
        T = np.empty((N_STATES, N_STATES))
        sparse_left_multiply(Phi, Phi_acc, T)
        Phi_acc[:, :] = T
    misc[M_DT_ACC] = 0.0
    for i in range(3):
        misc[M_FSUM + i] = 0.0
        misc[M_WSUM + i] = 0.0


@njit(cache=True)
def _update(t, src, m, y, H, r, x, P, active, gates, cfg, misc, gated, inn, n_inn, ev, n_ev, i_ok, i_rej):
    """Gate and apply one vector measurement (rows 0..m-1); returns (accepted, n_inn, n_ev) and
    counts it in ``misc[i_ok]`` (accepted) or ``misc[i_rej]`` (rejected, or observing nothing)."""
    # drop the columns of inactive states and rows that then observe nothing
    rows = np.zeros(m, dtype=np.int64)
    k = 0
    for i in range(m):
        nz = False
        for j in range(N_STATES):
            if active[j] == 0.0:
                H[i, j] = 0.0
            elif H[i, j] != 0.0:
                nz = True
        if nz:
            rows[k] = i
            k += 1
    if k == 0:
        misc[i_rej] += 1.0
        return False, n_inn, n_ev
    Hk = np.empty((k, N_STATES))
    yk = np.empty(k)
    rk = np.empty(k)
    for a in range(k):
        Hk[a] = H[rows[a]]
        yk[a] = y[rows[a]] - Hk[a] @ x   # innovation against the current (not yet fed back) estimate
        rk[a] = r[rows[a]]
    PHt = np.zeros((N_STATES, k))
    for a in range(k):
        for j in range(N_STATES):
            hj = Hk[a, j]
            if hj != 0.0:
                for i in range(N_STATES):
                    PHt[i, a] += P[i, j] * hj
    S = np.empty((k, k))
    for a in range(k):
        for b in range(k):
            v = 0.0
            for i in range(N_STATES):
                v += Hk[a, i] * PHt[i, b]
            S[a, b] = v
        S[a, a] += rk[a]
    sol = solve_spd_small(S, yk)
    nis = 0.0
    for a in range(k):
        nis += yk[a] * sol[a]
    rejected = False
    if gated and cfg[C_GATING] != 0.0 and nis > gates[k]:
        if misc[M_STREAK] >= cfg[C_MAX_STREAK] and src <= SRC_GNSS_VEL:
            n_ev = _event(ev, n_ev, t, 4.0, src, nis)
        else:
            rejected = True
    if n_inn < inn.shape[0]:
        inn[n_inn, 0] = t
        inn[n_inn, 1] = src
        inn[n_inn, 2] = k
        inn[n_inn, 3] = nis
        inn[n_inn, 4] = 1.0 if rejected else 0.0
        for a in range(3):
            inn[n_inn, 5 + a] = yk[a] if a < k else np.nan
        n_inn += 1
    if rejected:
        n_ev = _event(ev, n_ev, t, 2.0, src, nis)
        misc[i_rej] += 1.0
        return False, n_inn, n_ev
    x0 = x.copy()
    for a in range(k):
        nu = yk[a]
        for j in range(N_STATES):
            nu -= Hk[a, j] * (x[j] - x0[j])
        scalar_update(x, P, Hk[a], rk[a], nu)
    misc[i_ok] += 1.0
    return True, n_inn, n_ev


@njit(cache=True)
def _switch(t, new_mode, misc, ev, n_ev):
    old = misc[M_MODE]
    if old != new_mode:
        misc[M_MODE] = new_mode
        n_ev = _event(ev, n_ev, t, 1.0, new_mode, old)
    return n_ev


@njit(cache=True)
def filter_block(t, dt, gyro, acc, gnss, air, nav, prev, P, bias, active, misc, cfg, gates,
                 Phi_acc, P_minus, sol, inn, bias_out, ev, sm_t, sm_phi, sm_pm, sm_pp, sm_x, counts):
    """Run one block.  Inputs: IMU ``t, dt`` (N,), ``gyro`` (N,3) rad/s, ``acc`` (N,3) m/s^2;
    ``gnss`` (M, 12): t, lat, lon, alt, vn, ve, vd, std_n, std_e, std_d, vel_std, unused;
    ``air`` (A, 3): t, TAS (m/s), barometric height (m, ellipsoidal-referred).  Persistent
    state (in place): ``nav`` (10), ``prev`` (6: previous dtheta, dv), ``P`` (23,23), ``bias``
    (14), ``misc``, ``Phi_acc``/``P_minus`` (smoother bookkeeping).  Outputs: ``sol`` (N, 21),
    ``inn``, ``bias_out``, ``ev`` and the smoother arrays ``sm_*``; ``counts`` receives the
    rows written: [inn, bias, ev, smoother]."""
    n = t.shape[0]
    n_inn = 0
    n_bias = 0
    n_ev = 0
    n_sm = 0
    ig = 0
    ia = 0
    ng = gnss.shape[0]
    na = air.shape[0]
    x = np.zeros(N_STATES)
    y = np.zeros(6)
    H = np.zeros((6, N_STATES))
    r = np.zeros(6)
    dth = np.zeros(3)
    dvb = np.zeros(3)
    omega = np.zeros(3)
    std = np.zeros(3)
    dstd = np.array([cfg[C_POS_STD_H], cfg[C_POS_STD_H], cfg[C_POS_STD_V]])
    lever = cfg[C_LEVER:C_LEVER + 3].copy()
    vel = np.zeros(3)
    if na > 0:
        misc[M_AIR_SEEN] = 1.0
    for k in range(n):
        tk = t[k]
        dtk = dt[k]
        for i in range(3):
            omega[i] = (gyro[k, i] - bias[i]) / (1.0 + bias[6 + i])
            dth[i] = omega[i] * dtk
            dvb[i] = (acc[k, i] - bias[3 + i]) * dtk
        if not math.isnan(nav[7]):
            strapdown_step(nav, dth, dvb, prev[0:3], prev[3:6], dtk)
        for i in range(3):
            prev[i] = dth[i]
            prev[3 + i] = dvb[i]
            misc[M_FSUM + i] += dvb[i]
            misc[M_WSUM + i] += dth[i]
            misc[M_LAST_OMEGA + i] = omega[i]
        misc[M_DT_ACC] += dtk
        # stillness: angular rate and specific-force magnitude both close to rest
        wn = math.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
        fn = math.sqrt(acc[k, 0] ** 2 + acc[k, 1] ** 2 + acc[k, 2] ** 2)
        if wn < cfg[C_STILL_GYRO] and abs(fn - misc[M_GRAVITY]) < cfg[C_STILL_ACC]:
            misc[M_STILL_TIMER] += dtk
        else:
            misc[M_STILL_TIMER] = 0.0
        used = 0.0
        updated = False
        gnss_due = ig < ng and gnss[ig, 0] <= tk
        # the air, auxiliary and smoother-storage ticks ride on the regular propagation ticks
        # (so they add no propagation of their own); GNSS epochs force one
        prop_due = misc[M_DT_ACC] >= cfg[C_PROP_DT] - 1e-9
        half = 0.5 * cfg[C_PROP_DT]
        # the newest air-data record up to t_k (used at most once, within 0.2 s of t_k)
        while ia < na and air[ia, 0] <= tk:
            misc[M_AIR_T] = air[ia, 0]
            misc[M_AIR_TAS] = air[ia, 1]
            misc[M_AIR_H] = air[ia, 2]
            ia += 1
        air_due = (prop_due and misc[M_MODE] == 1.0 and misc[M_AIR_T] > misc[M_AIR_USED]
                   and tk - misc[M_AIR_T] < 0.2 and tk - misc[M_T_LAST_AIR] >= cfg[C_AIR_DT] - half)
        aux_due = (prop_due and tk - misc[M_T_LAST_AUX] >= cfg[C_AUX_DT] - half
                   and (cfg[C_NHC] != 0.0 or cfg[C_ZUPT] != 0.0))
        store_due = prop_due and cfg[C_SMOOTH] != 0.0 and tk - misc[M_T_LAST_STORE] >= cfg[C_SM_DT] - half
        due = gnss_due or air_due or aux_due or store_due
        if prop_due or gnss_due:
            if active[GB] != 0.0 and misc[M_DT_ACC] > 0.0:
                # the GNSS error is a zero-mean Gauss-Markov process: its running estimate decays
                # with it (so the error state obeys d(beta)/dt = -beta / tau exactly)
                decay = math.exp(-misc[M_DT_ACC] / cfg[C_TAU_GB])
                for i in range(3):
                    bias[9 + i] *= decay
            _propagate(nav, P, Phi_acc, misc, cfg, active)
        if cfg[C_SMOOTH] != 0.0 and due:
            P_minus[:, :] = P
        # ---- GNSS
        while ig < ng and gnss[ig, 0] <= tk:
            tg = gnss[ig, 0]
            if math.isnan(nav[7]):
                # no initial position: start from the first usable fix
                if math.isfinite(gnss[ig, 1]) and math.isfinite(gnss[ig, 3]):
                    nav[7] = gnss[ig, 1]
                    nav[8] = gnss[ig, 2]
                    nav[9] = gnss[ig, 3]
                    for i in range(3):
                        nav[4 + i] = gnss[ig, 4 + i] if math.isfinite(gnss[ig, 4 + i]) else 0.0
                    misc[M_HAVE_GNSS] = 1.0
                    misc[M_T_LAST_GNSS] = tg
                ig += 1
                continue
            misc[M_HAVE_GNSS] = 1.0
            for i in range(3):
                vel[i] = gnss[ig, 4 + i]
            pending = misc[M_HEADING_PENDING] != 0.0
            if pending:
                n_ev = _pending_heading(nav, P, vel, gnss[ig], tg, tk, std, dstd, lever, bias, y, H, r,
                                        active, misc, cfg, ev, n_ev)
                pending = misc[M_HEADING_PENDING] != 0.0
            if pending and misc[M_PEND_MOVING] == 1.0:
                # moving with a wrong heading, the INS velocity points the wrong way: GNSS updates
                # would push that into the level and the biases, so the fix waits for the alignment
                misc[M_N_COAST] += 1.0
                ig += 1
                continue
            any_ok = False
            bad = False
            if cfg[C_USE_POS] != 0.0:
                for i in range(3):
                    std[i] = gnss[ig, 7 + i]
                m = gnss_position(nav, gnss[ig, 1], gnss[ig, 2], gnss[ig, 3], std, dstd, lever,
                                  tk - tg, bias[9:12], y, H, r)
                if m > 0:
                    ok, n_inn, n_ev = _update(tg, SRC_GNSS_POS, m, y, H, r, x, P, active, gates, cfg, misc,
                                              not pending, inn, n_inn, ev, n_ev, M_N_GNSS_POS, M_N_REJ_POS)
                    any_ok = any_ok or ok
                    bad = bad or not ok
            if cfg[C_USE_VEL] != 0.0:
                m = gnss_velocity(nav, vel, gnss[ig, 10], cfg[C_VEL_STD], lever, omega, y, H, r)
                if m > 0:
                    ok, n_inn, n_ev = _update(tg, SRC_GNSS_VEL, m, y, H, r, x, P, active, gates, cfg, misc,
                                              not pending, inn, n_inn, ev, n_ev, M_N_GNSS_VEL, M_N_REJ_VEL)
                    any_ok = any_ok or ok
                    bad = bad or not ok
            if bad and not any_ok:
                misc[M_STREAK] += 1.0
            else:
                misc[M_STREAK] = 0.0
            if any_ok:
                used = 1.0
                updated = True
                misc[M_T_LAST_GNSS] = tg
                if cfg[C_NORMAL_MODE] == 2.0:
                    n_ev = _switch(tg, 2.0, misc, ev, n_ev)
            ig += 1
        # ---- air velocity and barometric height (baro-inertial mode)
        if air_due and not math.isnan(nav[7]):
            misc[M_T_LAST_AIR] = tk
            misc[M_AIR_USED] = misc[M_AIR_T]
            ta = misc[M_AIR_T]
            if misc[M_AIR_TAS] >= cfg[C_MIN_TAS]:
                aoa = angle_of_attack(misc[M_LAST_FZ], misc[M_AIR_TAS], cfg[C_AOA0], cfg[C_AOA_PER_G],
                                      cfg[C_AOA_VREF])
                m = air_velocity(nav, misc[M_AIR_TAS], aoa, cfg[C_AIR_STD], bias[12:14], y, H, r)
                if m > 0:
                    ok, n_inn, n_ev = _update(ta, SRC_AIR_VEL, m, y, H, r, x, P, active, gates,
                                              cfg, misc, True, inn, n_inn, ev, n_ev, M_N_AIR, M_N_REJ_AIR)
                    updated = updated or ok
            m = baro_altitude(nav, misc[M_AIR_H], cfg[C_BARO_STD], y, H, r)
            if m > 0:
                ok, n_inn, n_ev = _update(ta, SRC_BARO, m, y, H, r, x, P, active, gates,
                                          cfg, misc, True, inn, n_inn, ev, n_ev, M_N_BARO, M_N_REJ_OTHER)
                updated = updated or ok
        # ---- non-holonomic constraint and zero-velocity update
        if aux_due and not math.isnan(nav[7]):
            misc[M_T_LAST_AUX] = tk
            speed = math.sqrt(nav[4] ** 2 + nav[5] ** 2 + nav[6] ** 2)
            still = misc[M_STILL_TIMER] >= cfg[C_STILL_TIME] and speed < cfg[C_ZUPT_SPEED]
            if cfg[C_ZUPT] != 0.0 and still:
                m = zero_velocity(nav, cfg[C_ZUPT_STD], y, H, r)
                ok, n_inn, n_ev = _update(tk, SRC_ZUPT, m, y, H, r, x, P, active, gates, cfg, misc, True,
                                          inn, n_inn, ev, n_ev, M_N_ZUPT, M_N_REJ_OTHER)
                updated = updated or ok
            elif cfg[C_NHC] != 0.0 and speed >= cfg[C_NHC_MIN_SPEED] and misc[M_HEADING_PENDING] == 0.0:
                m = nonholonomic(nav, cfg[C_NHC_STD], y, H, r)
                if cfg[C_NHC_PITCH_G] != 0.0:
                    # braking and accelerating pitch the body on its suspension: the body-vertical
                    # velocity is then V * pitch_per_g * a_x / g, not 0 -- added to its noise
                    # (a_x = f_x + g C[2, 0]: body-x acceleration from the last interval's f)
                    c20 = 2.0 * (nav[1] * nav[3] - nav[0] * nav[2])
                    a_x = misc[M_LAST_FX] + misc[M_GRAVITY] * c20
                    dv_nhc = speed * cfg[C_NHC_PITCH_G] * abs(a_x) / 9.80665
                    r[1] += dv_nhc * dv_nhc
                ok, n_inn, n_ev = _update(tk, SRC_NHC, m, y, H, r, x, P, active, gates, cfg, misc, True,
                                          inn, n_inn, ev, n_ev, M_N_NHC, M_N_REJ_OTHER)
                updated = updated or ok
        # ---- feedback, bias output, smoother storage
        if cfg[C_SMOOTH] != 0.0 and (updated or store_due) and n_sm < sm_t.shape[0]:
            sm_t[n_sm] = tk
            sm_phi[n_sm] = Phi_acc
            sm_pm[n_sm] = P_minus
            sm_pp[n_sm] = P
            sm_x[n_sm] = x
            n_sm += 1
            Phi_acc[:, :] = np.eye(N_STATES)
            misc[M_T_LAST_STORE] = tk
        if updated:
            apply_correction(nav, bias, x)
            x[:] = 0.0
            if used != 0.0 and active[BG] != 0.0 and n_bias < bias_out.shape[0]:
                bias_out[n_bias, 0] = tk
                for i in range(6):
                    bias_out[n_bias, 1 + i] = bias[i]
                    bias_out[n_bias, 7 + i] = math.sqrt(max(P[BG + i, BG + i], 0.0))
                n_bias += 1
        # ---- GNSS timeout: free-inertial (3) or baro-inertial (1)
        if cfg[C_NORMAL_MODE] == 2.0 and misc[M_MODE] == 2.0 \
                and tk - misc[M_T_LAST_GNSS] > cfg[C_GNSS_TIMEOUT]:
            new_mode = 1.0 if (cfg[C_OUTAGE_AIR] != 0.0 and misc[M_AIR_SEEN] != 0.0) else 3.0
            if new_mode == 1.0:
                misc[M_T_LAST_AIR] = -1e300
            n_ev = _switch(tk, new_mode, misc, ev, n_ev)
        # ---- solution row
        sol[k, 0] = tk
        for i in range(3):
            sol[k, 1 + i] = nav[7 + i]
            sol[k, 4 + i] = nav[4 + i]
        roll, pitch, head = quat_to_euler(nav[0:4])
        sol[k, 7] = roll
        sol[k, 8] = pitch
        sol[k, 9] = head
        for i in range(3):
            sol[k, 10 + i] = math.sqrt(max(P[POS + i, POS + i], 0.0)) if active[POS + i] != 0.0 else np.nan
            sol[k, 13 + i] = math.sqrt(max(P[VEL + i, VEL + i], 0.0)) if active[VEL + i] != 0.0 else np.nan
        # roll/pitch errors: the level tilt psi_N, psi_E rotated into the heading frame
        ch = math.cos(head)
        sh = math.sin(head)
        pnn = P[ATT, ATT]
        pee = P[ATT + 1, ATT + 1]
        pne = P[ATT, ATT + 1]
        var_r = ch * ch * pnn + 2.0 * ch * sh * pne + sh * sh * pee
        var_p = sh * sh * pnn - 2.0 * ch * sh * pne + ch * ch * pee
        sol[k, 16] = math.sqrt(max(var_r, 0.0))
        sol[k, 17] = math.sqrt(max(var_p, 0.0))
        sol[k, 18] = math.sqrt(max(P[ATT + 2, ATT + 2], 0.0)) if active[ATT + 2] != 0.0 and \
            misc[M_HEADING_PENDING] == 0.0 else np.nan
        sol[k, 19] = misc[M_MODE]
        sol[k, 20] = used
    counts[0] = n_inn
    counts[1] = n_bias
    counts[2] = n_ev
    counts[3] = n_sm
