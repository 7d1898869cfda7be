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

Moving off before that speed, the INS velocity points the wrong way; updates would push it into
the level and the biases.  So from the first fix above ``ins_gnss.init_motion_coast_speed_mps``
the filter coasts (no GNSS or NHC updates) and the alignment also puts the dead-reckoned position
onto the fix (:func:`position_reset`); stopping again, or coasting longer than
``ins_gnss.init_motion_coast_max_s``, puts position and velocity onto the fix and resumes the
updates with the heading still pending.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav._error_state import ATT, POS, VEL
from kinsreplay.nav.attitude import quat_mul, quat_normalize, quat_to_euler
from kinsreplay.nav.earth import radii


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
    velocity_reset(nav, P, vel, vel_std)
    _reset_rows(P, ATT + 2, np.array([heading_std * heading_std]))
    return d


@njit(cache=True)
def _reset_rows(P: np.ndarray, first: int, variances: np.ndarray) -> None:
    """Zero the rows/columns ``first .. first + len(variances) - 1`` of ``P`` and put
    ``variances`` on their diagonal (the states are re-initialised, uncorrelated)."""
    n = P.shape[0]
    for i in range(variances.shape[0]):
        for j in range(n):
            P[first + i, j] = 0.0
            P[j, first + i] = 0.0
    for i in range(variances.shape[0]):
        P[first + i, first + i] = variances[i]


@njit(cache=True)
def velocity_reset(nav: np.ndarray, P: np.ndarray, vel: np.ndarray, vel_std: float) -> None:
    """Set the INS velocity of ``nav`` (in place) to the GNSS NED velocity ``vel`` (m/s) and the
    velocity rows/columns of ``P`` to ``vel_std^2`` (m^2/s^2) on the diagonal."""
    for i in range(3):
        nav[4 + i] = vel[i]
    _reset_rows(P, VEL, np.full(3, vel_std * vel_std))


@njit(cache=True)
def position_reset(nav: np.ndarray, P: np.ndarray, y: np.ndarray, r: np.ndarray) -> None:
    """Move the INS position of ``nav`` (in place) onto a GNSS fix, after the heading reset.

    ``y`` is the fix's residual INS minus fix (NED m, lever arm and time of validity already
    accounted for, as :func:`kinsreplay.nav.measurements.gnss_position` gives it) and ``r`` its
    variances (m^2): the position rows/columns of ``P`` are reset to ``diag(r)``.  Used when the
    vehicle moved before the alignment: the position was dead-reckoned along the wrong heading.
    """
    lat = nav[7]
    h = nav[9]
    RM, RN = radii(lat)
    nav[7] = lat - y[0] / (RM + h)
    nav[8] = nav[8] - y[1] / ((RN + h) * math.cos(lat))
    nav[9] = h + y[2]
    _reset_rows(P, POS, r[:3].copy())
