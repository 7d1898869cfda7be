"""Relay-regulator correction of the computed vertical toward the accelerometers' apparent
vertical, and the magnetic heading correction: the paper's baseline (autonomous mode).

Literature: the paper (Kornilov et al., Trudy MAI 117, 2021: "relay correction of the
computed vertical", switched off while the apparent vertical departs from the computed one by
more than a limit); Titterton & Weston, 2nd ed., sec. 10.2.2 and 10.5 (attitude and heading
reference systems, erection loops); Groves, 2nd ed., eq. 5.91 (small attitude errors).

Error model.  With the computed body-to-NED matrix C~ = (I - [psi x]) C (psi: the small
rotation of the computed navigation frame away from the true one, NED, rad) and a vehicle not
accelerating, the specific force resolved with C~ is f~_n = [g psi_E, -g psi_N, -g], hence

    psi_N = -f~_E / g,     psi_E = f~_N / g.

Relay law: each IMU interval dt the attitude is rotated on the navigation side by
delta = rate dt sign(psi) per horizontal axis (clipped at |psi| so that it never overshoots),
q <- q(delta_N, delta_E, 0) * q, i.e. a fixed correction rate whatever the size of the error:
an initial tilt e0 is removed in e0 / rate seconds.  The correction is switched off while the
apparent vertical departs from the computed one by more than ``max_dev`` or while | |f| - g |
exceeds ``max_acc_dev`` (manoeuvres: turns, acceleration), and stays off ``resume_delay`` s after
both conditions hold again.

Heading: a magnetic heading psi_m (tilt compensated, plus declination) corrects the computed
heading psi by a rotation about NED down of either ``dt_m / tau * wrap(psi_m - psi)`` (linear,
first order with time constant tau) or ``sign(err) min(rate dt_m, |err|)`` (relay), dt_m being
the time since the previous magnetic sample.

These are numba functions called per sample by :mod:`kinsreplay.nav._autonomous_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._strapdown_kernels import _qmul, _qnormalize, _quat_of_rotvec

HEADING_LINEAR = 0
HEADING_RELAY = 1


@njit(cache=True)
def apparent_tilt(fn: float, fe: float, fd: float, g: float) -> tuple[float, float, float]:
    """(psi_N, psi_E, deviation) in rad from the specific force resolved in the computed NED
    frame (m/s^2): the small-angle tilt error and the angle between the apparent vertical
    (-f) and the computed down axis."""
    dev = math.atan2(math.sqrt(fn * fn + fe * fe), -fd)
    return -fe / g, fn / g, dev


@njit(cache=True)
def relay_vertical_step(q: np.ndarray, psi_n: float, psi_e: float, rate: float, dt: float) -> None:
    """Rotate q_nb (in place) on the navigation side by the relay correction of one interval."""
    step = rate * dt
    dn = math.copysign(min(step, abs(psi_n)), psi_n)
    de = math.copysign(min(step, abs(psi_e)), psi_e)
    cw, cx, cy, cz = _quat_of_rotvec(dn, de, 0.0)
    rw, rx, ry, rz = _qmul(cw, cx, cy, cz, q[0], q[1], q[2], q[3])
    q[0], q[1], q[2], q[3] = _qnormalize(rw, rx, ry, rz)


@njit(cache=True)
def heading_correction(err: float, dt_m: float, law: int, tau: float, rate: float) -> float:
    """The heading correction (rad) for a heading error ``err`` (rad, wrapped to (-pi, pi])
    after ``dt_m`` seconds, by the linear (first-order) or relay law."""
    if law == HEADING_RELAY:
        return math.copysign(min(rate * dt_m, abs(err)), err)
    k = dt_m / tau
    if k > 1.0:
        k = 1.0
    return k * err


@njit(cache=True)
def rotate_heading(q: np.ndarray, delta: float) -> None:
    """Rotate q_nb (in place) about the NED down axis by ``delta`` rad (heading += delta)."""
    half = 0.5 * delta
    cw, cz = math.cos(half), math.sin(half)
    rw, rx, ry, rz = _qmul(cw, 0.0, 0.0, cz, q[0], q[1], q[2], q[3])
    if rw < 0.0:
        rw, rx, ry, rz = -rw, -rx, -ry, -rz
    q[0] = rw
    q[1] = rx
    q[2] = ry
    q[3] = rz


@njit(cache=True)
def wrap_pi(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    two_pi = 2.0 * math.pi
    a = a - two_pi * math.floor((a + math.pi) / two_pi)   # [-pi, pi)
    if a <= -math.pi:
        a += two_pi
    return a
