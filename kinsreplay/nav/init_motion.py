"""In-motion heading alignment from GNSS velocity (recordings without a magnetometer).

A 90 deg/h gyro cannot gyrocompass, so without a magnetometer the heading is unknown after the
stationary levelling.  For a ground vehicle (no sideslip, body x along the track) the heading
is the GNSS track angle ``atan2(v_E, v_N)`` once the horizontal speed exceeds a threshold
(Groves 2013, sec. 14.4.2, "in-motion alignment").  The reset rotates the attitude about the
navigation frame's down axis so that the INS heading equals the track, sets the INS velocity to
the GNSS velocity, and re-initialises the heading variance to a large value (the track/heading
difference from sideslip and the antenna lever arm) with its cross-covariances zeroed; the
Kalman filter refines it from there.

How the filter modes use it: an :class:`~kinsreplay.nav.interfaces.InitialState` whose
``method`` contains ``"heading-unknown"`` or ``"in-motion"`` (the replay engine's
``"stationary-level+gnss-velocity-in-motion"``), or whose ``att_std_rad[2]`` is NaN or above
``ins_gnss.heading_unknown_std_deg``) starts with the heading *pending*: the filter runs with
position and zero-velocity updates only touching level and position, and performs this reset at
the first GNSS epoch with speed above ``ins_gnss.init_motion_speed_mps``; the event
``(t, "init_motion", ...)`` records it and the run metadata says ``"heading: gnss-velocity-in-motion"``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._error_state import ATT, VEL
from kinsreplay.nav.attitude import quat_mul, quat_normalize, quat_to_euler


@njit(cache=True)
def track_heading(vn: float, ve: float) -> float:
    """Track angle of a horizontal NED velocity, rad in [0, 2 pi)."""
    psi = math.atan2(ve, vn)
    if psi < 0.0:
        psi += 2.0 * math.pi
    return psi


@njit(cache=True)
def heading_reset(nav: np.ndarray, P: np.ndarray, vel: np.ndarray, heading_std: float,
                  vel_std: float) -> float:
    """Align the heading of ``nav`` (strapdown float64[10], in place) to the GNSS track.

    ``vel`` is the GNSS NED velocity (m/s).  Rotates q_nb about the NED down axis by the
    difference between the track and the current heading, sets the velocity to ``vel``, resets
    the velocity and heading rows/columns of ``P`` (21 x 21) to ``vel_std^2`` and
    ``heading_std^2`` (rad).  Returns the applied heading change (rad, wrapped to (-pi, pi]).
    """
    _, _, psi = quat_to_euler(nav[0:4])
    d = track_heading(vel[0], vel[1]) - psi
    d = (d + math.pi) % (2.0 * math.pi) - math.pi
    dq = np.array([math.cos(0.5 * d), 0.0, 0.0, math.sin(0.5 * d)])
    nav[0:4] = quat_normalize(quat_mul(dq, nav[0:4]))
    for i in range(3):
        nav[4 + i] = vel[i]
    n = P.shape[0]
    for idx in (VEL, VEL + 1, VEL + 2, ATT + 2):
        for j in range(n):
            P[idx, j] = 0.0
            P[j, idx] = 0.0
    for i in range(3):
        P[VEL + i, VEL + i] = vel_std * vel_std
    P[ATT + 2, ATT + 2] = heading_std * heading_std
    return d
