"""Simulated trajectories with exact, consistently differentiated position, velocity and attitude.

A scenario generator (:mod:`kinsreplay.sim.drive`, :mod:`kinsreplay.sim.flight`,
:mod:`kinsreplay.sim.static`) describes the motion on a uniform grid of knots (20 Hz by
default) by

* the velocity in a local NED design frame, m/s, and
* five attitude angles, rad: the *path axes* ``heading``, ``pitch``, ``roll`` (aerospace 3-2-1:
  the direction of the air-relative or road velocity and the bank about it) and the body's
  ``sideslip`` beta and angle of attack ``aoa`` alpha relative to the path axes.

:class:`Trajectory` turns them into the truth, evaluated at any times:

* the attitude angles and the geodetic position rates are quintic interpolating B-splines
  (C4) of the knot values; the geodetic position is the spline's exact antiderivative, so the
  NED velocity ``v_n = (R_M + h) dlat/dt``, ``v_e = (R_N + h) cos(lat) dlon/dt``,
  ``v_d = -dh/dt`` is the exact time derivative of the position (WGS-84 radii from
  :mod:`kinsreplay.nav.earth`).  The latitude the radii depend on is found by a fixed-point
  iteration that converges to rounding error in a few steps (the radii change by 1e-3 per
  degree of latitude);
* the attitude is ``q_nb = q(heading, pitch, roll) * q(-sideslip about z) * q(aoa about y)``, so
  the air velocity in body axes FRD is ``V [cos a cos b, sin b, sin a cos b]`` (the usual
  flight-mechanics convention, e.g. Stevens & Lewis, *Aircraft Control and Simulation*, 3rd
  ed., sec. 1.3); the body angular rate relative to NED follows from the angle splines'
  derivatives with the Euler-rate relations (Groves, 2nd ed., eq. 2.58; Titterton & Weston,
  2nd ed., eq. 3.62), composed through the intermediate frames.

Frames and units: NED navigation frame, FRD body frame, SI units (rad, m, m/s, rad/s); heading
in [0, 2 pi) in the sampled output.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline

from kinsreplay.nav.attitude import euler_to_quat_array, quat_to_euler_array
from kinsreplay.sim._kernels import quat_mul_many, radii_many

#: order of the five attitude angles in ``Trajectory.angles``
ANGLE_NAMES: tuple[str, ...] = ("heading", "pitch", "roll", "sideslip", "aoa")


@dataclass
class TrajectoryStates:
    """The truth at times ``t`` (s): geodetic WGS-84 position (rad, rad, m ellipsoidal),
    NED velocity (m/s), body FRD -> NED attitude, body angular rate relative to NED
    ``omega_nb_b`` (rad/s, FRD) and the wind (air-mass velocity, NED m/s)."""

    t: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    h: np.ndarray
    v_ned: np.ndarray
    q_nb: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    heading: np.ndarray
    omega_nb_b: np.ndarray
    wind_ned: np.ndarray

    @property
    def air_velocity_ned(self) -> np.ndarray:
        """Velocity relative to the air mass, NED m/s (N, 3)."""
        return self.v_ned - self.wind_ned

    @property
    def tas_mps(self) -> np.ndarray:
        """True airspeed |v - wind|, m/s (N,)."""
        return np.linalg.norm(self.air_velocity_ned, axis=1)


@dataclass
class Trajectory:
    """A continuous-time truth built from knots (see the module docstring).

    ``t_knots`` (K,) s uniform; ``v_design`` (K, 3) NED m/s; ``angles`` (K, 5) rad in the order
    of :data:`ANGLE_NAMES` (heading unwrapped, i.e. continuous); ``lat0``, ``lon0`` rad and
    ``h0`` m ellipsoidal: the position at ``t_knots[0]``; ``wind_ned`` (K, 3) m/s or None (calm).
    ``name`` and ``info`` describe the scenario (recorded in the MCAP metadata).
    """

    t_knots: np.ndarray
    v_design: np.ndarray
    angles: np.ndarray
    lat0: float
    lon0: float
    h0: float
    wind_ned: np.ndarray | None = None
    name: str = ""
    info: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t_knots, dtype=float)
        v = np.ascontiguousarray(self.v_design, dtype=float)
        a = np.ascontiguousarray(self.angles, dtype=float)
        if t.ndim != 1 or t.size < 8 or np.any(np.diff(t) <= 0.0):
            raise ValueError("t_knots must be strictly increasing with at least 8 knots")
        if v.shape != (t.size, 3) or a.shape != (t.size, len(ANGLE_NAMES)):
            raise ValueError(f"v_design must be (K, 3) and angles (K, 5); got {v.shape}, {a.shape}")
        self.t_knots, self.v_design, self.angles = t, v, a
        wind = np.zeros((t.size, 3)) if self.wind_ned is None else np.asarray(self.wind_ned, float)
        self.wind_ned = wind
        self._angles = make_interp_spline(t, a, k=5, axis=0)
        self._angle_rates = self._angles.derivative()
        self._wind = make_interp_spline(t, wind, k=5, axis=0)
        self._rates, self._position = self._fit_position(t, v)

    def __repr__(self) -> str:
        return (f"Trajectory({self.name!r}, {self.start_s:.2f}..{self.end_s:.2f} s, "
                f"{self.t_knots.size} knots)")

    @property
    def start_s(self) -> float:
        return float(self.t_knots[0])

    @property
    def end_s(self) -> float:
        return float(self.t_knots[-1])

    def _fit_position(self, t: np.ndarray, v: np.ndarray) -> tuple[BSpline, BSpline]:
        """Splines of (dlat/dt, dlon/dt, dh/dt) and of their antiderivative (lat, lon, h)."""
        h = self.h0 + _cumulative(t, -v[:, 2])
        lat = np.full(t.size, self.lat0)
        for _ in range(6):
            r = radii_many(lat)
            f = np.column_stack([v[:, 0] / (r[:, 0] + h),
                                 v[:, 1] / ((r[:, 1] + h) * np.cos(lat)),
                                 -v[:, 2]])
            rates = make_interp_spline(t, f, k=5, axis=0)
            position = rates.antiderivative()
            pos = position(t) - position(t[0]) + np.array([self.lat0, self.lon0, self.h0])
            converged = np.max(np.abs(pos[:, 0] - lat)) < 1e-15
            lat, h = pos[:, 0], pos[:, 2]
            if converged:
                break
        offset = np.array([self.lat0, self.lon0, self.h0]) - position(t[0])
        coeffs = position.c + offset  # a constant added to every B-spline coefficient
        return rates, BSpline(position.t, coeffs, position.k)

    def states(self, t: np.ndarray) -> TrajectoryStates:
        """The truth at times ``t`` (s), inside [start_s, end_s]."""
        t = np.ascontiguousarray(t, dtype=float)
        if t.size and (t[0] < self.start_s - 1e-9 or t[-1] > self.end_s + 1e-9):
            raise ValueError(f"times outside the trajectory [{self.start_s}, {self.end_s}] s")
        pos = self._position(t)
        lat, lon, h = pos[:, 0], pos[:, 1], pos[:, 2]
        rates = self._rates(t)
        r = radii_many(np.ascontiguousarray(lat))
        v_ned = np.column_stack([(r[:, 0] + h) * rates[:, 0],
                                 (r[:, 1] + h) * np.cos(lat) * rates[:, 1],
                                 -rates[:, 2]])
        ang = self._angles(t)
        dang = self._angle_rates(t)
        q_nb = attitude_quaternion(ang)
        roll, pitch, heading = quat_to_euler_array(q_nb)
        return TrajectoryStates(t=t, lat=lat, lon=lon, h=h, v_ned=v_ned, q_nb=q_nb, roll=roll,
                                pitch=pitch, heading=heading, omega_nb_b=body_rate(ang, dang),
                                wind_ned=self._wind(t))


def _cumulative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal cumulative integral of ``y`` over ``t``, starting at 0 (first guess only)."""
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def attitude_quaternion(angles: np.ndarray) -> np.ndarray:
    """q_nb (N, 4) of angles (N, 5) = (heading, pitch, roll, sideslip, aoa), rad, with a
    continuous sign (consecutive quaternions in the same hemisphere)."""
    psi, theta, phi, beta, alpha = (angles[:, i] for i in range(5))
    q_nw = euler_to_quat_array(phi, theta, psi)
    q_wb = euler_to_quat_array(np.zeros_like(alpha), alpha, -beta)
    q = quat_mul_many(np.ascontiguousarray(q_nw), np.ascontiguousarray(q_wb))
    if q.shape[0] > 1:
        flips = np.sum(q[1:] * q[:-1], axis=1) < 0.0
        sign = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
        q *= sign[:, None]
    return q


def body_rate(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Body angular rate relative to NED, omega_nb_b (N, 3) rad/s FRD, from the angles (N, 5)
    and their time derivatives (N, 5) (order of :data:`ANGLE_NAMES`)."""
    psi, theta, phi, beta, alpha = (angles[:, i] for i in range(5))
    dpsi, dtheta, dphi, dbeta, dalpha = (rates[:, i] for i in range(5))
    sphi, cphi = np.sin(phi), np.cos(phi)
    sth, cth = np.sin(theta), np.cos(theta)
    # path-axes rate from the 3-2-1 Euler-angle rates
    wx = dphi - dpsi * sth
    wy = dtheta * cphi + dpsi * sphi * cth
    wz = -dtheta * sphi + dpsi * cphi * cth
    # into the intermediate frame k (after the sideslip rotation Rz(-beta)), plus its own rate
    cb, sb = np.cos(beta), np.sin(beta)
    kx = cb * wx - sb * wy
    ky = sb * wx + cb * wy
    kz = wz - dbeta
    # into the body (after Ry(alpha)), plus the angle-of-attack rate
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.column_stack([ca * kx - sa * kz, ky + dalpha, sa * kx + ca * kz])
