"""Compiled per-sample kernels of :mod:`kinsreplay.analysis.errors` (reference interpolation,
position errors in NED at the reference position through the earth module's ECEF, velocity and
attitude errors); the rules are documented there."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinsreplay.nav.earth import ecef_from_geodetic, ned_from_ecef_difference

TWO_PI = 2.0 * np.pi

#: column order of the reference value array (``kins.Reference`` without time_s)
REF_COLUMNS = ("lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad", "pitch_rad",
               "heading_rad")
#: per column: 0 linear, 1 wrapped to (−π, π] (lon, roll), 2 wrapped to [0, 2π) (heading)
REF_WRAP = np.array([0, 1, 0, 0, 0, 0, 1, 0, 2], dtype=np.int64)


@njit(cache=True)
def wrap_pi_scalar(x: float) -> float:
    """An angle (rad) wrapped to (−π, π]."""
    return x - TWO_PI * np.ceil((x - np.pi) / TWO_PI)


@njit(cache=True)
def wrap_2pi_scalar(x: float) -> float:
    """An angle (rad) wrapped to [0, 2π)."""
    y = x % TWO_PI
    if y >= TWO_PI:
        y = 0.0
    return y


@njit(cache=True)
def interpolate_kernel(rt: np.ndarray, rv: np.ndarray, t: np.ndarray, max_gap_s: float, wrap: np.ndarray,
                       out: np.ndarray) -> None:
    """Reference values ``rv`` (m, 9) at epochs ``rt`` (m,), strictly increasing, interpolated to
    the increasing times ``t`` (n,) into ``out`` (n, 9); NaN outside the span or across a gap."""
    m = rt.shape[0]
    ncol = rv.shape[1]
    j = 0                                     # number of reference epochs <= t[k]
    for k in range(t.shape[0]):
        tk = t[k]
        while j < m and rt[j] <= tk:
            j += 1
        i = j - 1
        exact_last = i == m - 1 and m > 0 and tk == rt[m - 1]
        valid = i >= 0 and (i < m - 1 or exact_last)
        if m == 1:
            i0 = 0
            i1 = 0
        else:
            i0 = min(max(i, 0), m - 2)
            i1 = i0 + 1
        span = rt[i1] - rt[i0] if m > 0 else 0.0
        if not valid or span > max_gap_s:
            for c in range(ncol):
                out[k, c] = np.nan
            continue
        w = (tk - rt[i0]) / span if span > 0.0 else 0.0
        if exact_last:
            w = 1.0
        for c in range(ncol):
            a0 = rv[i0, c]
            a1 = rv[i1, c]
            if w == 0.0:
                v = a0
            elif w == 1.0:
                v = a1
            else:
                d = a1 - a0
                if wrap[c] != 0:
                    d = wrap_pi_scalar(d)
                v = a0 + w * d
            if wrap[c] == 1:
                v = wrap_pi_scalar(v)
            elif wrap[c] == 2:
                v = wrap_2pi_scalar(v)
            out[k, c] = v


@njit(cache=True)
def motion_errors_kernel(sv: np.ndarray, ra: np.ndarray, out: np.ndarray) -> None:
    """Velocity and attitude errors: solution ``sv`` (n, 6) = vn, ve, vd, roll, pitch, heading
    minus the interpolated reference ``ra`` (n, 9, :data:`REF_COLUMNS`) into ``out`` (n, 6).

    Attitude: the wrapped Euler differences against whichever of the reference's two equivalent
    triples, (φ, θ, ψ) or (φ+π, ±π−θ, ψ+π), is nearer (smaller sum of squares)."""
    for k in range(sv.shape[0]):
        for c in range(3):
            out[k, c] = sv[k, c] - ra[k, 3 + c]
        rr, rp, rh = ra[k, 6], ra[k, 7], ra[k, 8]
        a0 = wrap_pi_scalar(sv[k, 3] - rr)
        a1 = wrap_pi_scalar(sv[k, 4] - rp)
        a2 = wrap_pi_scalar(sv[k, 5] - rh)
        alt_pitch = np.pi - rp if rp >= 0.0 else -np.pi - rp
        b0 = wrap_pi_scalar(sv[k, 3] - rr - np.pi)
        b1 = wrap_pi_scalar(sv[k, 4] - alt_pitch)
        b2 = wrap_pi_scalar(sv[k, 5] - rh - np.pi)
        if b0 * b0 + b1 * b1 + b2 * b2 < a0 * a0 + a1 * a1 + a2 * a2:
            out[k, 3], out[k, 4], out[k, 5] = b0, b1, b2
        else:
            out[k, 3], out[k, 4], out[k, 5] = a0, a1, a2


@njit(cache=True, inline="always")
def _ned_at(lat: float, lon: float, h: float, lat0: float, lon0: float,
            h0: float) -> tuple[float, float, float]:
    """North, east, down (m) of (lat, lon, h) in the NED frame at (lat0, lon0, h0): the exact
    ECEF difference resolved with C_e^n."""
    x, y, z = ecef_from_geodetic(lat, lon, h)
    x0, y0, z0 = ecef_from_geodetic(lat0, lon0, h0)
    return ned_from_ecef_difference(x - x0, y - y0, z - z0, lat0, lon0)


@njit(cache=True)
def ned_at_origins_kernel(lat: np.ndarray, lon: np.ndarray, h: np.ndarray, lat0: np.ndarray,
                          lon0: np.ndarray, h0: np.ndarray, out: np.ndarray) -> None:
    """North, east, down (m) of each point (lat, lon, h; rad, rad, m) in the NED frame at its own
    origin (lat0, lon0, h0) into ``out`` (n, 3)."""
    for k in range(lat.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = _ned_at(lat[k], lon[k], h[k], lat0[k], lon0[k], h0[k])


@njit(cache=True)
def position_errors_kernel(lat: np.ndarray, lon: np.ndarray, h: np.ndarray, ra: np.ndarray,
                           out: np.ndarray) -> None:
    """Position errors of the solution (lat, lon, h) against the interpolated reference ``ra``
    (n, 9, :data:`REF_COLUMNS`) into ``out`` (n, 4): north, east, down in NED at the reference
    position and the horizontal norm (m); NaN where the reference position is not finite."""
    for k in range(lat.shape[0]):
        la0, lo0, h0 = ra[k, 0], ra[k, 1], ra[k, 2]
        if not (math.isfinite(la0) and math.isfinite(lo0) and math.isfinite(h0)):
            out[k, 0] = out[k, 1] = out[k, 2] = out[k, 3] = np.nan
            continue
        n, e, d = _ned_at(lat[k], lon[k], h[k], la0, lo0, h0)
        out[k, 0] = n
        out[k, 1] = e
        out[k, 2] = d
        out[k, 3] = math.sqrt(n * n + e * e)
