"""Standard atmosphere (GOST 4401-81 = ICAO 1993 = ISO 2533 up to 51 km) and its inverse.

Altitudes are **geopotential** metres H (what a barometric altimeter shows), from -2,000 m to
51,000 m.  The layers, with the temperature linear in H inside each (lapse rate beta, K/m):

    base H, m   base T, K   beta, K/m
    -2000       301.15      -0.0065   (the troposphere, continued down to -2 km as in GOST 4401)
    11000       216.65       0.0      (tropopause: isothermal to 20 km)
    20000       216.65      +0.0010
    32000       228.65      +0.0028
    47000       270.65       0.0      (to 51 km)

and the hydrostatic equation with g0 = 9.80665 m/s^2, R = 287.05287 J/(kg K):

    p = p_b (T / T_b)^(-g0 / (beta R))          (beta != 0)
    p = p_b exp(-g0 (H - H_b) / (R T_b))        (beta == 0)

with p = 101325 Pa at H = 0; the base pressures are computed from these, so every layer is
exact (no extrapolation of a fitted polynomial).  Density rho = p / (R T), speed of sound
a = sqrt(kappa R T) with kappa = 1.4.  Geometric height h and geopotential H are related by
H = r0 h / (r0 + h), r0 = 6,356,766 m (GOST 4401-81, ICAO Doc 7488).

All functions take and return numpy arrays (or scalars) in SI units.
"""

from __future__ import annotations

import numpy as np

G0 = 9.80665                  #: standard gravity, m/s^2
R_AIR = 287.05287             #: specific gas constant of dry air, J/(kg K)
KAPPA = 1.4                   #: ratio of specific heats
P0 = 101325.0                 #: sea-level standard pressure, Pa
T0 = 288.15                   #: sea-level standard temperature, K
RHO0 = P0 / (R_AIR * T0)      #: sea-level standard density, kg/m^3 (1.2250)
A0 = float(np.sqrt(KAPPA * R_AIR * T0))  #: sea-level standard speed of sound, m/s (340.294)
R_EARTH_GOST = 6356766.0      #: Earth radius of the geopotential conversion, m

H_MIN_M = -2000.0             #: lowest geopotential altitude of the table, m
H_MAX_M = 51000.0             #: highest geopotential altitude of the table, m

_H_BASE = np.array([-2000.0, 11000.0, 20000.0, 32000.0, 47000.0])
_BETA = np.array([-0.0065, 0.0, 0.0010, 0.0028, 0.0])


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    """Base temperatures and pressures of the layers, from T0, P0 at H = 0 (layer 0)."""
    t_base = np.empty(len(_H_BASE))
    p_base = np.empty(len(_H_BASE))
    t_base[0] = T0 + _BETA[0] * (_H_BASE[0] - 0.0)
    p_base[0] = P0 * (t_base[0] / T0) ** (-G0 / (_BETA[0] * R_AIR))
    for i in range(1, len(_H_BASE)):
        dh = _H_BASE[i] - _H_BASE[i - 1]
        t_base[i] = t_base[i - 1] + _BETA[i - 1] * dh
        if _BETA[i - 1] == 0.0:
            p_base[i] = p_base[i - 1] * np.exp(-G0 * dh / (R_AIR * t_base[i - 1]))
        else:
            p_base[i] = p_base[i - 1] * (t_base[i] / t_base[i - 1]) ** (-G0 / (_BETA[i - 1] * R_AIR))
    return t_base, p_base


_T_BASE, _P_BASE = _layer_bases()
P_MAX_PA = float(_P_BASE[0])                    #: pressure at H_MIN_M, Pa (127,774)
P_MIN_PA = float(_P_BASE[-1] * np.exp(-G0 * (H_MAX_M - _H_BASE[-1]) / (R_AIR * _T_BASE[-1])))


def temperature(H: np.ndarray | float) -> np.ndarray:
    """Standard temperature T(H), K, at geopotential altitude H (m)."""
    H = np.asarray(H, dtype=float)
    i = np.clip(np.searchsorted(_H_BASE, H, side="right") - 1, 0, len(_H_BASE) - 1)
    return _T_BASE[i] + _BETA[i] * (H - _H_BASE[i])


def pressure(H: np.ndarray | float) -> np.ndarray:
    """Standard pressure p(H), Pa, at geopotential altitude H (m)."""
    H = np.asarray(H, dtype=float)
    i = np.clip(np.searchsorted(_H_BASE, H, side="right") - 1, 0, len(_H_BASE) - 1)
    beta = _BETA[i]
    t = _T_BASE[i] + beta * (H - _H_BASE[i])
    iso = beta == 0.0
    safe_beta = np.where(iso, 1.0, beta)
    p_grad = _P_BASE[i] * (t / _T_BASE[i]) ** (-G0 / (safe_beta * R_AIR))
    p_iso = _P_BASE[i] * np.exp(-G0 * (H - _H_BASE[i]) / (R_AIR * _T_BASE[i]))
    return np.where(iso, p_iso, p_grad)


def density(H: np.ndarray | float) -> np.ndarray:
    """Standard density rho(H), kg/m^3, at geopotential altitude H (m)."""
    return pressure(H) / (R_AIR * temperature(H))


def speed_of_sound(T_k: np.ndarray | float) -> np.ndarray:
    """Speed of sound a = sqrt(kappa R T), m/s, at static air temperature T (K)."""
    return np.sqrt(KAPPA * R_AIR * np.asarray(T_k, dtype=float))


def pressure_altitude(p: np.ndarray | float) -> np.ndarray:
    """Geopotential pressure altitude H (m) at which the standard pressure equals p (Pa).

    The exact inverse of :func:`pressure` inside [P_MIN_PA, P_MAX_PA]; outside, the layer at
    the end is continued (callers flag such pressures as out of range).  Non-positive p -> NaN.
    """
    p = np.asarray(p, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        # layer = the highest base whose pressure is >= p (base pressures decrease upward)
        n_at_or_above = len(_P_BASE) - np.searchsorted(_P_BASE[::-1], p, side="left")
        i = np.clip(n_at_or_above - 1, 0, len(_P_BASE) - 1)
        beta = _BETA[i]
        iso = beta == 0.0
        safe_beta = np.where(iso, 1.0, beta)
        ratio = p / _P_BASE[i]
        h_grad = _H_BASE[i] + _T_BASE[i] / safe_beta * (ratio ** (-safe_beta * R_AIR / G0) - 1.0)
        h_iso = _H_BASE[i] - R_AIR * _T_BASE[i] / G0 * np.log(ratio)
        out = np.where(iso, h_iso, h_grad)
    return np.where(p > 0.0, out, np.nan)


def geometric_to_geopotential(h: np.ndarray | float) -> np.ndarray:
    """Geopotential altitude H (m) of geometric height h (m): H = r0 h / (r0 + h)."""
    h = np.asarray(h, dtype=float)
    return R_EARTH_GOST * h / (R_EARTH_GOST + h)


def geopotential_to_geometric(H: np.ndarray | float) -> np.ndarray:
    """Geometric height h (m) of geopotential altitude H (m): h = r0 H / (r0 - H)."""
    H = np.asarray(H, dtype=float)
    return R_EARTH_GOST * H / (R_EARTH_GOST - H)
