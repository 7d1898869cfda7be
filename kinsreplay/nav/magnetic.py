"""Magnetic heading: hard/soft-iron correction, tilt compensation, declination from the WMM.

Literature: Groves, 2nd ed., sec. 6.1 (magnetic heading, eq. 6.5-6.7: levelling the measured
field with roll and pitch); Caruso, "Applications of magnetic sensors for low cost compass
systems", IEEE PLANS 2000 (tilt compensation, hard and soft iron); NOAA/BGS, *The World
Magnetic Model 2025* (declination mu0), evaluated with the maintained ``pygeomag`` package.

Frames and units: field in body FRD, tesla; angles in rad; magnetic heading measured from
magnetic north, clockwise seen from above, in [0, 2 pi); true heading = magnetic heading +
declination (east positive).

Iron model: the raw measurement is m_raw = S^-1 m_true + h (h hard-iron offset, S soft-iron
correction matrix), so the correction is m = S (m_raw - h).
"""

from __future__ import annotations

import datetime as _dt
import math
from functools import lru_cache

import numpy as np
from numba import njit

_TWO_PI = 2.0 * math.pi


def correct_iron(mag: np.ndarray, hard_iron: np.ndarray | None = None,
                 soft_iron: np.ndarray | None = None) -> np.ndarray:
    """Hard/soft-iron corrected field S (m_raw - h) for (N, 3) or (3,) raw samples (any unit,
    ``hard_iron`` in the same unit; ``soft_iron`` a 3x3 matrix, identity if None)."""
    m = np.asarray(mag, dtype=float)
    if hard_iron is not None:
        m = m - np.asarray(hard_iron, dtype=float)
    if soft_iron is not None:
        m = m @ np.asarray(soft_iron, dtype=float).reshape(3, 3).T
    return m


@njit(cache=True)
def tilt_compensated_heading(mx: float, my: float, mz: float, roll: float, pitch: float) -> float:
    """Magnetic heading (rad, [0, 2 pi)) from a body-FRD field sample and roll/pitch (rad).

    The field is levelled with Ry(pitch) Rx(roll); in the levelled frame the horizontal field
    is H [cos psi, -sin psi], so psi = atan2(-m_e, m_n) (Groves eq. 6.6)."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    m_n = mx * cp + (my * sr + mz * cr) * sp
    m_e = my * cr - mz * sr
    psi = math.atan2(-m_e, m_n)
    if psi < 0.0:
        psi += _TWO_PI
    if psi >= _TWO_PI:
        psi -= _TWO_PI
    return psi


def tilt_compensated_heading_array(mag: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """:func:`tilt_compensated_heading` for (N, 3) samples and (N,) angles, rad."""
    m = np.asarray(mag, dtype=float).reshape(-1, 3)
    roll = np.broadcast_to(np.asarray(roll, dtype=float), (m.shape[0],))
    pitch = np.broadcast_to(np.asarray(pitch, dtype=float), (m.shape[0],))
    return _headings(np.ascontiguousarray(m), np.ascontiguousarray(roll), np.ascontiguousarray(pitch))


@njit(cache=True)
def _headings(m: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    out = np.empty(m.shape[0])
    for i in range(m.shape[0]):
        out[i] = tilt_compensated_heading(m[i, 0], m[i, 1], m[i, 2], roll[i], pitch[i])
    return out


def _decimal_year(date: _dt.date | _dt.datetime | float | str | None) -> float:
    if date is None:
        date = _dt.datetime.now(_dt.UTC)
    if isinstance(date, int | float):
        return float(date)
    if isinstance(date, str):
        date = _dt.datetime.fromisoformat(date)
    if isinstance(date, _dt.datetime):
        start = _dt.datetime(date.year, 1, 1, tzinfo=date.tzinfo)
        end = _dt.datetime(date.year + 1, 1, 1, tzinfo=date.tzinfo)
        return date.year + (date - start).total_seconds() / (end - start).total_seconds()
    start_d, end_d = _dt.date(date.year, 1, 1), _dt.date(date.year + 1, 1, 1)
    return date.year + (date - start_d).days / (end_d - start_d).days


@lru_cache(maxsize=8)
def _geomag(year: int):
    from pygeomag import GeoMag

    return GeoMag(base_year=min(max(year, 2010), 2029))


def _wmm(lat: float, lon: float, alt_m: float, date: _dt.date | _dt.datetime | float | str | None):
    year = _decimal_year(date)
    return _geomag(int(year)).calculate(glat=math.degrees(lat), glon=math.degrees(lon), alt=alt_m / 1000.0,
                                        time=year, allow_date_outside_lifespan=True)


def declination(lat: float, lon: float, alt: float,
                date: _dt.date | _dt.datetime | float | str | None = None) -> float:
    """Magnetic declination mu0 (rad, east positive) from the World Magnetic Model at geodetic
    ``lat``, ``lon`` (rad), ellipsoidal height ``alt`` (m) and ``date`` (a date/datetime, an ISO
    string, a decimal year, or None for now).  The WMM epoch file covering the date is used."""
    return math.radians(_wmm(lat, lon, alt, date).d)


def field_ned(lat: float, lon: float, alt: float,
              date: _dt.date | _dt.datetime | float | str | None = None) -> np.ndarray:
    """The WMM main field (north, east, down) in tesla at the given place and date."""
    r = _wmm(lat, lon, alt, date)
    return np.array([r.x, r.y, r.z]) * 1e-9
