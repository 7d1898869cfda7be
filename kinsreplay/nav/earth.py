"""WGS-84 Earth model: radii of curvature, normal gravity, Earth and transport rates, and
geodetic <-> ECEF <-> local NED conversions.

Literature: NIMA TR8350.2 (WGS-84 constants, Somigliana normal gravity and its height
expansion, eq. 4-1 and 4-3); Groves, *Principles of GNSS, Inertial, and Multisensor Integrated
Navigation Systems*, 2nd ed., ch. 2 (eq. 2.105-2.106 radii, 2.112-2.113 ECEF, 5.41 transport
rate); Savage, *Strapdown Analytics*, ch. 5.

Frames and units: latitude and longitude geodetic in rad, height ellipsoidal in m; NED =
local north-east-down at the reference point; ECEF = WGS-84 Earth-centred Earth-fixed, m.

The scalar functions (``radii``, ``gravity``, ``omega_ie_ned``, ``omega_en_ned``) are numba
``@njit`` functions: they are called per sample from the compiled kernels (strapdown, filters)
and are equally callable from Python.  The conversions are vectorised numpy.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: semi-major axis, m
A: float = 6378137.0
#: flattening
F: float = 1.0 / 298.257223563
#: semi-minor axis, m
B: float = A * (1.0 - F)
#: first eccentricity squared
E2: float = F * (2.0 - F)
#: Earth rotation rate, rad/s
OMEGA_E: float = 7.292115e-5
#: Earth's gravitational constant GM (with atmosphere), m^3/s^2
GM: float = 3.986004418e14
#: normal gravity at the equator and at the poles, m/s^2 (TR8350.2 table 3.4)
GAMMA_E: float = 9.7803253359
GAMMA_P: float = 9.8321849378
#: Somigliana constant k = (b*gamma_p)/(a*gamma_e) - 1, as published (TR8350.2 table 3.4)
K_SOMIGLIANA: float = 0.00193185265241
#: m = omega^2 a^2 b / GM
M_RATIO: float = OMEGA_E * OMEGA_E * A * A * B / GM


@njit(cache=True)
def radii(lat: float) -> tuple[float, float]:
    """Meridian (north-south) radius R_M and prime-vertical (east-west) radius R_N, m, at
    geodetic latitude ``lat`` (rad)."""
    s = math.sin(lat)
    w2 = 1.0 - E2 * s * s
    w = math.sqrt(w2)
    r_n = A / w
    r_m = A * (1.0 - E2) / (w2 * w)
    return r_m, r_n


@njit(cache=True)
def gravity(lat: float, h: float) -> float:
    """Magnitude of WGS-84 normal gravity (gravitation plus centrifugal), m/s^2, positive down,
    at geodetic latitude ``lat`` (rad) and ellipsoidal height ``h`` (m).

    Somigliana's closed form on the ellipsoid, then the second-order height expansion of
    TR8350.2 eq. 4-3:  gamma_h = gamma [1 - 2/a (1 + f + m - 2 f sin^2 lat) h + 3 h^2 / a^2].
    """
    s2 = math.sin(lat) ** 2
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


@njit(cache=True)
def omega_ie_ned(lat: float) -> np.ndarray:
    """Earth rotation rate vector resolved in NED at latitude ``lat`` (rad), rad/s, shape (3,)."""
    out = np.empty(3)
    out[0] = OMEGA_E * math.cos(lat)
    out[1] = 0.0
    out[2] = -OMEGA_E * math.sin(lat)
    return out


@njit(cache=True)
def omega_en_ned(lat: float, h: float, vn: float, ve: float) -> np.ndarray:
    """Transport rate (rotation of NED relative to the Earth) resolved in NED, rad/s, shape (3,),
    for velocity north ``vn`` and east ``ve`` (m/s) at ``lat`` (rad), height ``h`` (m)
    (Groves eq. 5.44)."""
    r_m, r_n = radii(lat)
    out = np.empty(3)
    out[0] = ve / (r_n + h)
    out[1] = -vn / (r_m + h)
    out[2] = -ve * math.tan(lat) / (r_n + h)
    return out


@njit(cache=True, inline="always")
def ecef_from_geodetic(lat: float, lon: float, h: float) -> tuple[float, float, float]:
    """Geodetic (rad, rad, m) to ECEF x, y, z (m), one point, numba-callable (Groves eq. 2.112)."""
    s = math.sin(lat)
    c = math.cos(lat)
    r_n = A / math.sqrt(1.0 - E2 * s * s)
    return (r_n + h) * c * math.cos(lon), (r_n + h) * c * math.sin(lon), (r_n * (1.0 - E2) + h) * s


@njit(cache=True, inline="always")
def ned_from_ecef_difference(dx: float, dy: float, dz: float, lat0: float,
                             lon0: float) -> tuple[float, float, float]:
    """An ECEF vector (m) resolved in NED at (lat0, lon0) with C_e^n (Groves eq. 2.150)."""
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    return (-sl * co * dx - sl * so * dy + cl * dz,
            -so * dx + co * dy,
            -cl * co * dx - cl * so * dy - sl * dz)


@njit(cache=True)
def _ecef_many(lat: np.ndarray, lon: np.ndarray, h: np.ndarray) -> np.ndarray:
    out = np.empty((lat.size, 3))
    for i in range(lat.size):
        out[i, 0], out[i, 1], out[i, 2] = ecef_from_geodetic(lat[i], lon[i], h[i])
    return out


def geodetic_to_ecef(lat: np.ndarray | float, lon: np.ndarray | float,
                     h: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic (rad, rad, m) to ECEF x, y, z (m): :func:`ecef_from_geodetic` over broadcast arrays."""
    lat_b, lon_b, h_b = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float),
                                            np.asarray(h, dtype=float))
    out = _ecef_many(np.ascontiguousarray(lat_b).ravel(), np.ascontiguousarray(lon_b).ravel(),
                     np.ascontiguousarray(h_b).ravel())
    shape = lat_b.shape
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def ecef_to_geodetic(x: np.ndarray | float, y: np.ndarray | float,
                     z: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF (m) to geodetic latitude, longitude (rad) and ellipsoidal height (m), vectorised.

    Bowring's initial estimate refined by Newton-like fixed-point iterations on the latitude
    (converges to < 1e-12 rad in a few iterations anywhere above ~ -6000 km; poles handled)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    ep2 = E2 / (1.0 - E2)
    theta = np.arctan2(z * A, p * B)
    lat = np.arctan2(z + ep2 * B * np.sin(theta) ** 3, p - E2 * A * np.cos(theta) ** 3)
    for _ in range(3):
        s = np.sin(lat)
        r_n = A / np.sqrt(1.0 - E2 * s * s)
        lat = np.arctan2(z + E2 * r_n * s, p)
    s = np.sin(lat)
    # height by projection onto the normal: robust at both equator and poles
    h = p * np.cos(lat) + z * s - A * np.sqrt(1.0 - E2 * s * s)
    return lat, lon, h


def _ecef_to_ned_matrix(lat0: float, lon0: float) -> np.ndarray:
    """C_e^n: rotation resolving an ECEF vector in NED at (lat0, lon0) (Groves eq. 2.150)."""
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    return np.array([[-sl * co, -sl * so, cl],
                     [-so, co, 0.0],
                     [-cl * co, -cl * so, -sl]])


def geodetic_to_ned(lat: np.ndarray | float, lon: np.ndarray | float, h: np.ndarray | float,
                    lat0: float, lon0: float, h0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic points (rad, rad, m) to north, east, down (m) in the local NED frame whose
    origin is (lat0, lon0, h0), vectorised (exact, through ECEF)."""
    x, y, z = geodetic_to_ecef(lat, lon, h)
    x0, y0, z0 = geodetic_to_ecef(lat0, lon0, h0)
    d = np.stack([x - x0, y - y0, z - z0], axis=-1)
    ned = d @ _ecef_to_ned_matrix(float(lat0), float(lon0)).T
    return ned[..., 0], ned[..., 1], ned[..., 2]


def ned_to_geodetic(north: np.ndarray | float, east: np.ndarray | float, down: np.ndarray | float,
                    lat0: float, lon0: float, h0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED coordinates (m) about origin (lat0, lon0, h0) to geodetic (rad, rad, m),
    vectorised; the exact inverse of :func:`geodetic_to_ned`."""
    ned = np.stack(np.broadcast_arrays(np.asarray(north, float), np.asarray(east, float),
                                       np.asarray(down, float)), axis=-1)
    d = ned @ _ecef_to_ned_matrix(float(lat0), float(lon0))
    x0, y0, z0 = geodetic_to_ecef(lat0, lon0, h0)
    return ecef_to_geodetic(d[..., 0] + x0, d[..., 1] + y0, d[..., 2] + z0)


def gravity_array(lat: np.ndarray, h: np.ndarray) -> np.ndarray:
    """:func:`gravity` for arrays of latitude (rad) and height (m) of one shape, m/s^2."""
    lat_b, h_b = np.broadcast_arrays(np.asarray(lat, dtype=float), np.asarray(h, dtype=float))
    return _gravity_many(lat_b.ravel(), h_b.ravel()).reshape(lat_b.shape)


@njit(cache=True)
def _gravity_many(lat: np.ndarray, h: np.ndarray) -> np.ndarray:
    out = np.empty(lat.size)
    for i in range(lat.size):
        out[i] = gravity(lat[i], h[i])
    return out
