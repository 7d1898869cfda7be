"""Measurement models of the KINS fusion filters, as small numba kernels.

Each model maps the navigation state (strapdown layout float64[10]: q_nb [w,x,y,z] body FRD to
NED, v NED m/s, lat, lon rad, h m) and one aiding record to

- the residual ``y = predicted - measured`` ("INS minus aid", the sign of the paper's
  baro-inertial Z; the INS/GNSS Z of the paper is its negative),
- the rows ``H`` mapping the 23-element error state of :mod:`kinsreplay.nav._error_state`
  (estimated minus true) to ``y`` (so ``y = H x + noise``),
- the noise variances ``r`` (diagonal R),

and returns the number of rows filled (0 when the record is not usable).  The filter engine
(:mod:`kinsreplay.nav._filter_kernels`) owns gating and the update; a new aid is a new model
here.  Innovation source codes are those of ``kins.Innovation``.  Error models follow Groves
(2013) sec. 14.3 (GNSS position/velocity with lever arm), 15.4.1 (non-holonomic and zero
velocity) and the paper's Algorithm 2 (air velocity ``V_air = A [V_true, 0, 0]^T``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._error_state import ATT, BG, GB, POS, SG, VEL, WIND
from kinsreplay.nav.attitude import quat_to_dcm, skew
from kinsreplay.nav.earth import radii

SRC_GNSS_POS = 0
SRC_GNSS_VEL = 1
SRC_AIR_VEL = 2
SRC_NHC = 3
SRC_ZUPT = 4
SRC_BARO = 5
SRC_MAG_HEADING = 6


@njit(cache=True)
def gnss_position(nav: np.ndarray, lat: float, lon: float, alt: float, std: np.ndarray,
                  default_std: np.ndarray, lever: np.ndarray, back_dt: float, gnss_err: np.ndarray,
                  y: np.ndarray, H: np.ndarray, r: np.ndarray) -> int:
    """GNSS antenna position (geodetic, rad, m) against the INS position plus lever arm.

    ``lever`` is the antenna position in the body frame (FRD, m); ``std`` the fix's own 1-sigma
    N, E, D (m, NaN when unknown -> ``default_std``); ``back_dt`` (s) is how far the IMU epoch
    lies after the fix's time of validity (the INS position is moved back by ``v * back_dt``).
    ``gnss_err`` (N, E, D m) is the running estimate of the time-correlated GNSS error, removed
    from the fix.  Residual in NED metres; ``H = [I, 0, -[(C l) x], 0 ..., -I]`` (the last block
    on the GNSS error states).
    """
    if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
        return 0
    C = quat_to_dcm(nav[0:4])
    cl = C @ lever
    h = nav[9]
    RM, RN = radii(nav[7])
    y[0] = (nav[7] - lat) * (RM + h) + cl[0] - nav[4] * back_dt + gnss_err[0]
    y[1] = (nav[8] - lon) * (RN + h) * math.cos(nav[7]) + cl[1] - nav[5] * back_dt + gnss_err[1]
    y[2] = -(nav[9] - alt) + cl[2] - nav[6] * back_dt + gnss_err[2]
    H[:3, :] = 0.0
    S = skew(cl)
    for i in range(3):
        H[i, POS + i] = 1.0
        H[i, GB + i] = -1.0
        for j in range(3):
            H[i, ATT + j] = -S[i, j]
        s = std[i] if (math.isfinite(std[i]) and std[i] > 0.0) else default_std[i]
        r[i] = s * s
    return 3


@njit(cache=True)
def gnss_velocity(nav: np.ndarray, vel: np.ndarray, std: float, default_std: float,
                  lever: np.ndarray, omega_b: np.ndarray, y: np.ndarray, H: np.ndarray,
                  r: np.ndarray) -> int:
    """GNSS antenna velocity (NED, m/s) against ``v + C (omega x l)``.

    ``omega_b`` is the body angular rate (rad/s, FRD, bias-corrected).  ``H`` has I on the
    velocity error, ``-[(C (omega x l)) x]`` on the attitude error, ``-C [l x]`` on the gyro
    bias and ``-C [l x] diag(omega)`` on the gyro scale-factor error.
    """
    if not (math.isfinite(vel[0]) and math.isfinite(vel[1]) and math.isfinite(vel[2])):
        return 0
    C = quat_to_dcm(nav[0:4])
    wl = np.cross(omega_b, lever)
    cwl = C @ wl
    s = std if (math.isfinite(std) and std > 0.0) else default_std
    H[:3, :] = 0.0
    S = skew(cwl)
    CL = C @ skew(lever)
    for i in range(3):
        y[i] = nav[4 + i] + cwl[i] - vel[i]
        H[i, VEL + i] = 1.0
        for j in range(3):
            H[i, ATT + j] = -S[i, j]
            H[i, BG + j] = -CL[i, j]
            H[i, SG + j] = -CL[i, j] * omega_b[j]
        r[i] = s * s
    return 3


@njit(cache=True)
def air_velocity(nav: np.ndarray, tas: float, aoa: float, std: float, wind: np.ndarray, y: np.ndarray,
                 H: np.ndarray, r: np.ndarray) -> int:
    """The paper's Algorithm 2: ``Z = V_ins - A [V_true, 0, 0]^T`` on the horizontal axes (N, E).

    ``aoa`` (rad) optionally rotates the air velocity into the body x-z plane,
    ``t = V_true [cos aoa, 0, sin aoa]`` (FRD; 0 = the paper's model).  ``wind`` (N, E m/s) is
    the running wind estimate (zeros = the paper's model, wind as measurement error): the ground
    velocity predicted from the air data is ``A t + w``, so ``Z = V_ins - A t - w``.  Sideslip
    is not modelled: it enters as measurement error (``std``, m/s, tuned in
    ``baro_inertial.toml``).  ``H = [0, I_h, [(C t) x]_h, 0, ..., I_h]`` (the wind state, like
    the sensor terms, is "true minus estimated").
    """
    if not (math.isfinite(tas) and tas > 0.0):
        return 0
    C = quat_to_dcm(nav[0:4])
    ca = math.cos(aoa)
    sa = math.sin(aoa)
    va = (C[:, 0] * ca + C[:, 2] * sa) * tas
    S = skew(va)
    H[:2, :] = 0.0
    for i in range(2):
        y[i] = nav[4 + i] - va[i] - wind[i]
        H[i, VEL + i] = 1.0
        H[i, WIND + i] = 1.0
        for j in range(3):
            H[i, ATT + j] = S[i, j]
        r[i] = std * std
    return 2


@njit(cache=True)
def angle_of_attack(f_z: float, tas: float, aoa0: float, aoa_per_g: float, ref_speed: float) -> float:
    """Angle of attack (rad) from the normal load factor ``n = -f_z / g0`` (f_z: body-z specific
    force, m/s^2) by the linear lift curve ``aoa = aoa0 + aoa_per_g n (V_ref / V)^2`` (lift
    proportional to aoa times dynamic pressure), clipped to [-10, 20] deg."""
    if aoa_per_g == 0.0 and aoa0 == 0.0:
        return 0.0
    n = -f_z / 9.80665
    v = max(tas, 1.0)
    a = aoa0 + aoa_per_g * n * (ref_speed / v) ** 2
    return min(max(a, -0.1745), 0.349)


@njit(cache=True)
def nonholonomic(nav: np.ndarray, std: float, y: np.ndarray, H: np.ndarray, r: np.ndarray) -> int:
    """Zero lateral and vertical body velocity (ground vehicle): ``y = (C^T v)[1:3]``.

    With ``C_est = (I + [psi x]) C``: ``d(C^T v) = C^T dv + C^T [v x] psi``.
    """
    C = quat_to_dcm(nav[0:4])
    v = nav[4:7].copy()
    Ct = C.T
    vb = Ct @ v
    CtV = Ct @ skew(v)
    H[:2, :] = 0.0
    for k in range(2):
        i = k + 1
        y[k] = vb[i]
        for j in range(3):
            H[k, VEL + j] = Ct[i, j]
            H[k, ATT + j] = CtV[i, j]
        r[k] = std * std
    return 2


@njit(cache=True)
def zero_velocity(nav: np.ndarray, std: float, y: np.ndarray, H: np.ndarray, r: np.ndarray) -> int:
    """Zero-velocity update while standing still: ``y = v`` (NED, m/s), ``H = [0, I, 0...]``."""
    H[:3, :] = 0.0
    for i in range(3):
        y[i] = nav[4 + i]
        H[i, VEL + i] = 1.0
        r[i] = std * std
    return 3


@njit(cache=True)
def baro_altitude(nav: np.ndarray, h_baro: float, std: float, y: np.ndarray, H: np.ndarray,
                  r: np.ndarray) -> int:
    """Barometric altitude (m, referred to the start height) against the INS height:
    ``y = h_ins - h_baro``, ``H[dr_D] = -1`` (the baro-inertial vertical channel)."""
    if not math.isfinite(h_baro):
        return 0
    H[:1, :] = 0.0
    y[0] = nav[9] - h_baro
    H[0, POS + 2] = -1.0
    r[0] = std * std
    return 1
