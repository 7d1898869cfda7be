"""The 15-state INS error model in the local NED frame (private numba kernels).

The **phi-angle formulation** (attitude error resolved in the navigation frame, Groves's
delta-psi^n_nb; not the psi-angle wander-frame form) of Groves (2013) sec. 14.2.4
(local-navigation-frame error equations 14.64-14.71, with the small position-coupling terms
dropped) and Titterton & Weston (2004) sec. 12.3.

Error state (all "estimated minus true" except the sensor terms), float64[15]:

====  =====================  ======  ======================================================
idx   quantity               unit    definition
====  =====================  ======  ======================================================
0-2   dr_N, dr_E, dr_D       m       position error in NED metres (dr_D = -dh)
3-5   dv_N, dv_E, dv_D       m/s     velocity error, NED
6-8   psi_N, psi_E, psi_D    rad     attitude error: C_est = (I + [psi x]) C_true (C = C_b^n)
9-11  b_g (FRD)              rad/s   residual gyro bias: true bias minus the bias written off
12-14 b_a (FRD)              m/s^2   residual accelerometer bias, same convention
====  =====================  ======  ======================================================

Continuous dynamics ``x' = F x + w``::

    dr'  = dv
    dv'  = -[(C f) x] psi - (2 w_ie + w_en) x dv + (2 g / R) dr_D e_D + C b_a
    psi' = -[w_in x] psi + F_psi_v dv + C b_g
    b'   = -b / tau + w_b                                (first-order Gauss-Markov)

with ``f`` the specific force in the body frame, ``w_in = w_ie + w_en`` and
``F_psi_v = [[0, -1/(R_N+h), 0], [1/(R_M+h), 0, 0], [0, tan(lat)/(R_N+h), 0]]``
(Groves eq. 14.65).  Noise spectral densities: velocity random walk and angle random walk on
dv and psi (isotropic, so rotating them through C changes nothing), ``2 sigma^2 / tau`` on the
Gauss-Markov biases.

Closed-loop feedback (:func:`apply_correction`): position and velocity minus their errors,
attitude ``q <- q(-psi) (x) q`` (left multiplication: a rotation of the navigation frame), the
sensor-error estimates added to the written-off biases.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav.attitude import quat_from_rotvec, quat_mul, quat_normalize, quat_to_dcm, skew
from kinsreplay.nav.earth import gravity, omega_en_ned, omega_ie_ned, radii

N_STATES = 15
POS, VEL, ATT, BG, BA = 0, 3, 6, 9, 12


@njit(cache=True)
def system_matrix(nav: np.ndarray, f_b: np.ndarray, tau_g: float, tau_a: float) -> np.ndarray:
    """F (15, 15) of the error model at navigation state ``nav`` (strapdown layout, float64[10])
    and mean body specific force ``f_b`` (m/s^2, FRD) over the propagation interval."""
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
        F[BG + i, BG + i] = -1.0 / tau_g
        F[BA + i, BA + i] = -1.0 / tau_a
    return F


@njit(cache=True)
def apply_correction(nav: np.ndarray, bias: np.ndarray, x: np.ndarray) -> None:
    """Feed the error estimate ``x`` back into ``nav`` (float64[10]) and ``bias`` (float64[6]:
    gyro rad/s then accel m/s^2, FRD, the amounts subtracted from the measurements), in place."""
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
