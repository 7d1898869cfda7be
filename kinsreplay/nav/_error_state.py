"""The 23-state INS error model in the local NED frame (private numba kernels).

The **phi-angle formulation** (attitude error resolved in the navigation frame, Groves's
delta-psi^n_nb; not the psi-angle wander-frame form) of Groves (2013) sec. 14.2.4
(local-navigation-frame error equations 14.64-14.71, with the small position-coupling terms
dropped) and Titterton & Weston (2004) sec. 12.3.

Error state (all "estimated minus true" except the sensor, GNSS-error and wind terms, which are
"true minus estimated"), float64[23]:

====  =====================  ======  ======================================================
idx   quantity               unit    definition
====  =====================  ======  ======================================================
0-2   dr_N, dr_E, dr_D       m       position error in NED metres (dr_D = -dh)
3-5   dv_N, dv_E, dv_D       m/s     velocity error, NED
6-8   psi_N, psi_E, psi_D    rad     attitude error: C_est = (I + [psi x]) C_true (C = C_b^n)
9-11  b_g (FRD)              rad/s   residual gyro bias: true bias minus the bias written off
12-14 b_a (FRD)              m/s^2   residual accelerometer bias, same convention
15-17 s_g (FRD)              1       residual gyro scale-factor error (measured = (1+s) true + b)
18-20 beta_N, beta_E, beta_D m       time-correlated GNSS position error (Gauss-Markov)
21-22 w_N, w_E               m/s     horizontal wind (baro-inertial air-velocity model)
====  =====================  ======  ======================================================

States 15-22 are optional (``ins_gnss.estimate_gyro_scale``, ``estimate_gnss_bias``,
``baro_inertial.estimate_wind``); an estimator switches states off with its mask (see
``_filter_kernels``).

Continuous dynamics ``x' = F x + w``::

    dr'  = dv
    dv'  = -[(C f) x] psi - (2 w_ie + w_en) x dv + (2 g / R) dr_D e_D + C b_a
    psi' = -[w_in x] psi + F_psi_v dv + C b_g + C diag(w_b) s_g
    b'   = -b / tau + w_b                                (first-order Gauss-Markov)
    s_g' = w_s                                           (random constant, small noise)
    beta' = -beta / tau_gnss + w_beta                     (Gauss-Markov)
    w'   = w_w                                           (random walk: the wind drifts slowly)

with ``f`` the specific force in the body frame, ``w_in = w_ie + w_en`` and
``F_psi_v = [[0, -1/(R_N+h), 0], [1/(R_M+h), 0, 0], [0, tan(lat)/(R_N+h), 0]]``
(Groves eq. 14.65).  Noise spectral densities: velocity random walk and angle random walk on
dv and psi (isotropic, so rotating them through C changes nothing), ``2 sigma^2 / tau`` on the
Gauss-Markov terms.

Closed-loop feedback (:func:`apply_correction`): position and velocity minus their errors,
attitude ``q <- q(-psi) (x) q`` (left multiplication: a rotation of the navigation frame), the
sensor-error, GNSS-error and wind estimates added to their running estimates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav.attitude import quat_from_rotvec, quat_mul, quat_normalize, quat_to_dcm, skew
from kinsreplay.nav.earth import gravity, omega_en_ned, omega_ie_ned, radii

N_STATES = 23
POS, VEL, ATT, BG, BA, SG, GB, WIND = 0, 3, 6, 9, 12, 15, 18, 21
N_SENSOR = 14  # running estimates: gyro bias, accel bias, gyro scale, GNSS position error, wind N/E


@njit(cache=True)
def system_matrix(nav: np.ndarray, f_b: np.ndarray, w_b: np.ndarray, tau_g: float, tau_a: float,
                  tau_gnss: float) -> np.ndarray:
    """F (23, 23) of the error model at navigation state ``nav`` (strapdown layout, float64[10]),
    mean body specific force ``f_b`` (m/s^2, FRD) and angular rate ``w_b`` (rad/s) over the
    propagation interval; ``tau_*`` the Gauss-Markov correlation times (s)."""
    F = np.zeros((N_STATES, N_STATES))
    lat = nav[7]
    h = nav[9]
    vn = nav[4]
    ve = nav[5]
    C = quat_to_dcm(nav[0:4])
    RM, RN = radii(lat)
    w_ie = omega_ie_ned(lat)
    w_en = omega_en_ned(lat, h, vn, ve)
    f_n = C @ f_b
    for i in range(3):
        F[POS + i, VEL + i] = 1.0
    F[VEL:VEL + 3, ATT:ATT + 3] = -skew(f_n)
    F[VEL:VEL + 3, VEL:VEL + 3] = -skew(2.0 * w_ie + w_en)
    Re = math.sqrt(RM * RN)
    F[VEL + 2, POS + 2] = 2.0 * gravity(lat, h) / (Re + h)
    F[VEL:VEL + 3, BA:BA + 3] = C
    F[ATT:ATT + 3, ATT:ATT + 3] = -skew(w_ie + w_en)
    F[ATT + 0, VEL + 1] = -1.0 / (RN + h)
    F[ATT + 1, VEL + 0] = 1.0 / (RM + h)
    F[ATT + 2, VEL + 1] = math.tan(lat) / (RN + h)
    F[ATT:ATT + 3, BG:BG + 3] = C
    for i in range(3):
        for j in range(3):
            F[ATT + i, SG + j] = C[i, j] * w_b[j]
        F[BG + i, BG + i] = -1.0 / tau_g
        F[BA + i, BA + i] = -1.0 / tau_a
        F[GB + i, GB + i] = -1.0 / tau_gnss
    return F


@njit(cache=True)
def apply_correction(nav: np.ndarray, bias: np.ndarray, x: np.ndarray) -> None:
    """Feed the error estimate ``x`` back into ``nav`` (float64[10]) and ``bias`` (float64[12]:
    gyro bias rad/s, accel bias m/s^2 (FRD, subtracted from the measurements), gyro scale-factor
    error (1), GNSS position error N, E, D (m); float64[14] adds the wind N, E (m/s)), in place."""
    lat = nav[7]
    h = nav[9]
    RM, RN = radii(lat)
    nav[7] = lat - x[POS] / (RM + h)
    nav[8] = nav[8] - x[POS + 1] / ((RN + h) * math.cos(lat))
    nav[9] = h + x[POS + 2]
    for i in range(3):
        nav[4 + i] -= x[VEL + i]
    dq = quat_from_rotvec(-x[ATT:ATT + 3])
    q = quat_normalize(quat_mul(dq, nav[0:4]))
    nav[0:4] = q
    for i in range(3):
        bias[i] += x[BG + i]
        bias[3 + i] += x[BA + i]
        bias[6 + i] += x[SG + i]
        bias[9 + i] += x[GB + i]
    if bias.shape[0] >= N_SENSOR:
        bias[12] += x[WIND]
        bias[13] += x[WIND + 1]
