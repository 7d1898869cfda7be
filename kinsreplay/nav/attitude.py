"""Attitude representations: quaternion, direction cosine matrix (DCM), Euler angles, rotation
vectors, the paper's small-angle correction matrix dA, and the GOST axis conventions.

Literature: Savage, *Strapdown Analytics*, ch. 3 (quaternion and rotation-vector algebra);
Groves, 2nd ed., sec. 2.2 (aerospace 3-2-1 Euler angles, eq. 2.22-2.24 and 2.34-2.39);
Titterton & Weston, *Strapdown Inertial Navigation Technology*, ch. 3.

Conventions used everywhere in kins-replay
------------------------------------------
* Quaternions are scalar first, ``q = [w, x, y, z]``, unit norm, Hamilton product.
* ``q_nb`` rotates a vector from the body frame FRD (x forward, y right, z down) into the
  navigation frame NED:  ``v_n = C(q_nb) v_b`` with ``C = quat_to_dcm(q_nb)``.
* Euler angles are aerospace 3-2-1: ``C_nb = Rz(heading) Ry(pitch) Rx(roll)``; roll in
  (-pi, pi], pitch in [-pi/2, pi/2], heading in [0, 2 pi).
* A rotation vector ``phi`` (rad) is the axis times the angle; ``quat_from_rotvec(phi)`` is
  the rotation by ``|phi|`` about ``phi`` (right-hand rule).

GOST axes (the paper's Russian convention) and the mapping to NED/FRD
---------------------------------------------------------------------
The paper (GOST 20058-80 style) uses body axes X forward, Y up, Z right, and a geographic
trihedron x north, y up, z east.  kins-replay converts them at the edges with the constant
matrices below, and never inside the algorithms::

    v_FRD = GOST_BODY_TO_FRD @ v_gost_body      (x_FRD = X,  y_FRD = Z,  z_FRD = -Y)
    v_NED = GOST_NAV_TO_NED  @ v_gost_nav       (n = x,      e = z,      d = -y)
    C_nb(NED<-FRD) = GOST_NAV_TO_NED @ A_gost @ GOST_BODY_TO_FRD.T

where ``A_gost`` is the paper's body-to-geographic attitude matrix.  Both mappings are proper
rotations (determinant +1), so angles about the same physical axis keep their sign: the
paper's tilt errors alpha_x (about north) and alpha_z (about east) map to the NED rotation
vector (alpha_x, alpha_z, -alpha_y).

All scalar functions are numba ``@njit`` so that compiled kernels can call them; the
``*_array`` functions are their vectorised forms for whole channels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._strapdown_kernels import _rotvec_of_quat

#: body axes: GOST (X fwd, Y up, Z right) -> FRD (x fwd, y right, z down)
GOST_BODY_TO_FRD: np.ndarray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: navigation axes: GOST geographic (x north, y up, z east) -> NED
GOST_NAV_TO_NED: np.ndarray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v x], so that skew(a) @ b = a x b."""
    out = np.zeros((3, 3))
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    return out


@njit(cache=True)
def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p * q (scalar first); the rotation q followed by p."""
    out = np.empty(4)
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    return out


@njit(cache=True)
def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse rotation for a unit quaternion)."""
    out = np.empty(4)
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]
    return out


@njit(cache=True)
def quat_normalize(q: np.ndarray) -> np.ndarray:
    """q / |q|, with the sign chosen so that the scalar part is >= 0."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    out = np.empty(4)
    for i in range(4):
        out[i] = q[i] / n
    return out


@njit(cache=True)
def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation vector ``phi`` (rad): [cos(|phi|/2), sin(|phi|/2) phi/|phi|].

    Uses the Taylor series of sin(x/2)/x below 1e-3 rad so that it is exact to double precision
    for the tiny increments of one IMU tick."""
    a2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    out = np.empty(4)
    if a2 < 1e-6:
        out[0] = 1.0 - a2 / 8.0 + a2 * a2 / 384.0
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        a = math.sqrt(a2)
        out[0] = math.cos(0.5 * a)
        k = math.sin(0.5 * a) / a
    out[1] = k * phi[0]
    out[2] = k * phi[1]
    out[3] = k * phi[2]
    return out


@njit(cache=True)
def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, angle in [0, pi]) of the unit quaternion ``q``; inverse of
    :func:`quat_from_rotvec`."""
    out = np.empty(3)
    out[0], out[1], out[2] = _rotvec_of_quat(q[0], q[1], q[2], q[3])
    return out


@njit(cache=True)
def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """DCM C of the unit quaternion q (for q_nb: C_nb, v_n = C v_b)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    c = np.empty((3, 3))
    c[0, 0] = w * w + x * x - y * y - z * z
    c[0, 1] = 2.0 * (x * y - w * z)
    c[0, 2] = 2.0 * (x * z + w * y)
    c[1, 0] = 2.0 * (x * y + w * z)
    c[1, 1] = w * w - x * x + y * y - z * z
    c[1, 2] = 2.0 * (y * z - w * x)
    c[2, 0] = 2.0 * (x * z - w * y)
    c[2, 1] = 2.0 * (y * z + w * x)
    c[2, 2] = w * w - x * x - y * y + z * z
    return c


@njit(cache=True)
def dcm_to_quat(c: np.ndarray) -> np.ndarray:
    """Unit quaternion (scalar >= 0) of a rotation matrix; Shepperd's numerically stable method."""
    tr = c[0, 0] + c[1, 1] + c[2, 2]
    q = np.empty(4)
    if tr >= c[0, 0] and tr >= c[1, 1] and tr >= c[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (c[2, 1] - c[1, 2]) / s
        q[2] = (c[0, 2] - c[2, 0]) / s
        q[3] = (c[1, 0] - c[0, 1]) / s
    elif c[0, 0] >= c[1, 1] and c[0, 0] >= c[2, 2]:
        s = 2.0 * math.sqrt(1.0 + c[0, 0] - c[1, 1] - c[2, 2])
        q[0] = (c[2, 1] - c[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (c[0, 1] + c[1, 0]) / s
        q[3] = (c[0, 2] + c[2, 0]) / s
    elif c[1, 1] >= c[2, 2]:
        s = 2.0 * math.sqrt(1.0 + c[1, 1] - c[0, 0] - c[2, 2])
        q[0] = (c[0, 2] - c[2, 0]) / s
        q[1] = (c[0, 1] + c[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (c[1, 2] + c[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + c[2, 2] - c[0, 0] - c[1, 1])
        q[0] = (c[1, 0] - c[0, 1]) / s
        q[1] = (c[0, 2] + c[2, 0]) / s
        q[2] = (c[1, 2] + c[2, 1]) / s
        q[3] = 0.25 * s
    return quat_normalize(q)


@njit(cache=True)
def euler_to_quat(roll: float, pitch: float, heading: float) -> np.ndarray:
    """q_nb of aerospace 3-2-1 Euler angles (rad): C_nb = Rz(heading) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    ch, sh = math.cos(0.5 * heading), math.sin(0.5 * heading)
    q = np.empty(4)
    q[0] = ch * cp * cr + sh * sp * sr
    q[1] = ch * cp * sr - sh * sp * cr
    q[2] = ch * sp * cr + sh * cp * sr
    q[3] = sh * cp * cr - ch * sp * sr
    return quat_normalize(q)


@njit(cache=True)
def quat_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, heading) in rad of q_nb; roll in (-pi, pi], pitch in [-pi/2, pi/2],
    heading in [0, 2 pi)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = 2.0 * (w * y - x * z)
    if sp > 1.0:
        sp = 1.0
    elif sp < -1.0:
        sp = -1.0
    pitch = math.asin(sp)
    heading = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    if heading < 0.0:
        heading += _TWO_PI
    if heading >= _TWO_PI:
        heading -= _TWO_PI
    return roll, pitch, heading


@njit(cache=True)
def rotvec_to_dcm(phi: np.ndarray) -> np.ndarray:
    """Exact DCM of the rotation vector ``phi`` (rad) (Rodrigues)."""
    return quat_to_dcm(quat_from_rotvec(phi))


@njit(cache=True)
def small_angle_dcm(alpha: np.ndarray) -> np.ndarray:
    """The paper's correction matrix dA = I + [alpha x] for a small rotation vector ``alpha``
    (rad), first order in alpha.

    If ``alpha`` is the rotation that takes the computed navigation frame to the true one
    (resolved in NED), the corrected attitude matrix is ``dA @ A``.  The result is not exactly
    orthogonal (error O(|alpha|^2)); re-orthonormalise, e.g. via :func:`dcm_to_quat`, or use
    :func:`rotvec_to_dcm` for the exact rotation.
    """
    c = skew(alpha)
    for i in range(3):
        c[i, i] += 1.0
    return c


# ---- vectorised forms -------------------------------------------------------------------------

def euler_to_quat_array(roll: np.ndarray, pitch: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """:func:`euler_to_quat` for arrays (rad), returns (N, 4) q_nb."""
    roll, pitch, heading = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float),
                                               np.asarray(heading, float))
    shape = roll.shape
    return _euler_to_quat_many(roll.ravel(), pitch.ravel(), heading.ravel()).reshape(*shape, 4)


def quat_to_euler_array(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`quat_to_euler` for an (N, 4) array; returns (roll, pitch, heading) arrays, rad."""
    q = np.ascontiguousarray(q, dtype=float)
    shape = q.shape[:-1]
    out = _quat_to_euler_many(q.reshape(-1, 4))
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def quat_to_dcm_array(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions -> (N, 3, 3) DCMs."""
    q = np.ascontiguousarray(q, dtype=float)
    return _quat_to_dcm_many(q.reshape(-1, 4)).reshape(*q.shape[:-1], 3, 3)


@njit(cache=True)
def _euler_to_quat_many(roll: np.ndarray, pitch: np.ndarray, heading: np.ndarray) -> np.ndarray:
    out = np.empty((roll.size, 4))
    for i in range(roll.size):
        out[i] = euler_to_quat(roll[i], pitch[i], heading[i])
    return out


@njit(cache=True)
def _quat_to_euler_many(q: np.ndarray) -> np.ndarray:
    out = np.empty((q.shape[0], 3))
    for i in range(q.shape[0]):
        r, p, h = quat_to_euler(q[i])
        out[i, 0] = r
        out[i, 1] = p
        out[i, 2] = h
    return out


@njit(cache=True)
def _quat_to_dcm_many(q: np.ndarray) -> np.ndarray:
    out = np.empty((q.shape[0], 3, 3))
    for i in range(q.shape[0]):
        out[i] = quat_to_dcm(q[i])
    return out
