"""Magnetic heading: tilt compensation and iron correction (hypothesis), WMM declination."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.nav import attitude as att
from kinsreplay.nav import magnetic


@given(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(0.0, 2 * math.pi - 1e-6), st.floats(0.3, 1.45))
def test_tilt_compensated_heading_recovers_heading(roll: float, pitch: float, heading: float,
                                                   incl: float) -> None:
    # field in magnetic NED: horizontal H toward magnetic north, dipping by the inclination
    f = 50e-6
    m_n = np.array([f * math.cos(incl), 0.0, f * math.sin(incl)])
    c_bn = att.quat_to_dcm(att.euler_to_quat(roll, pitch, heading)).T
    m_b = c_bn @ m_n
    psi = magnetic.tilt_compensated_heading(m_b[0], m_b[1], m_b[2], roll, pitch)
    assert math.remainder(psi - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    arr = magnetic.tilt_compensated_heading_array(m_b[None, :], roll, pitch)
    assert arr[0] == pytest.approx(psi, abs=1e-12)


@given(st.tuples(*[st.floats(-5e-6, 5e-6)] * 3), st.tuples(*[st.floats(-0.05, 0.05)] * 9))
def test_iron_correction_inverts_the_model(hard: tuple[float, ...], soft: tuple[float, ...]) -> None:
    s = np.eye(3) + np.array(soft).reshape(3, 3)
    m_true = np.array([[20e-6, -3e-6, 45e-6], [1e-6, 19e-6, 44e-6]])
    raw = m_true @ np.linalg.inv(s).T + np.array(hard)       # m_raw = S^-1 m + h
    np.testing.assert_allclose(magnetic.correct_iron(raw, np.array(hard), s), m_true, atol=1e-15)


def test_declination_wmm() -> None:
    # rows of NOAA/NCEI's WMM2025_TEST_VALUES.txt (decimal year, height km, lat, lon -> D deg),
    # published to 0.01 deg
    for year, h_km, lat, lon, d in ((2025.0, 28.0, 89.0, -121.0, -99.77), (2025.0, 51.0, -33.0, 109.0, -5.49),
                                    (2027.0, 37.0, -66.0, -5.0, -17.22)):
        got = math.degrees(magnetic.declination(math.radians(lat), math.radians(lon), h_km * 1000.0, year))
        assert got == pytest.approx(d, abs=0.006), (lat, lon)
    # the date forms agree
    a = magnetic.declination(0.97, 0.66, 200.0, dt.date(2026, 7, 2))
    b = magnetic.declination(0.97, 0.66, 200.0, "2026-07-02")
    assert a == pytest.approx(b, abs=1e-6)
    f = magnetic.field_ned(0.97, 0.66, 200.0, 2026.5)
    assert math.atan2(f[1], f[0]) == pytest.approx(magnetic.declination(0.97, 0.66, 200.0, 2026.5), abs=1e-9)
    assert 40e-6 < np.linalg.norm(f) < 60e-6
