"""WGS-84 Earth model against published values and pymap3d."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.nav import earth


def test_normal_gravity_published_values() -> None:
    # NIMA TR8350.2 table 3.4 (equator, pole, Somigliana's k, e^2); eq. 4-1 with those
    # published constants at 45 deg.
    assert earth.gravity(0.0, 0.0) == pytest.approx(9.7803253359, abs=1e-10)
    assert earth.gravity(math.pi / 2, 0.0) == pytest.approx(9.8321849378, abs=1e-10)
    assert earth.gravity(-math.pi / 2, 0.0) == pytest.approx(9.8321849378, abs=1e-10)
    assert earth.K_SOMIGLIANA == pytest.approx(0.00193185265241, abs=1e-14)
    assert earth.E2 == pytest.approx(6.69437999014e-3, abs=1e-14)
    g45 = 9.7803253359 * (1 + 0.00193185265241 * 0.5) / math.sqrt(1 - 6.69437999014e-3 * 0.5)
    assert earth.gravity(math.radians(45.0), 0.0) == pytest.approx(g45, abs=1e-12)
    assert g45 == pytest.approx(9.8061977693, abs=1e-10)


def test_gravity_height_gradient() -> None:
    # free-air gradient at the equator: -2 gamma_e / a (1 + f + m) = -3.0877e-6 s^-2
    grad = (earth.gravity(0.0, 100.0) - earth.gravity(0.0, 0.0)) / 100.0
    assert grad == pytest.approx(-3.0877e-6, rel=2e-4)
    # second-order term: 3 gamma h^2 / a^2 at 10 km
    g10 = earth.gravity(0.0, 10000.0)
    lin = earth.GAMMA_E * (1 - 2 / earth.A * (1 + earth.F + earth.M_RATIO) * 1e4)
    assert g10 - lin == pytest.approx(3 * earth.GAMMA_E * 1e8 / earth.A**2, rel=1e-9)
    arr = earth.gravity_array(np.array([0.0, 0.5]), np.array([0.0, 1000.0]))
    assert arr[1] == earth.gravity(0.5, 1000.0)


def test_radii_closed_form() -> None:
    r_m, r_n = earth.radii(0.0)
    assert r_n == pytest.approx(earth.A, rel=1e-15)
    assert r_m == pytest.approx(earth.A * (1 - earth.E2), rel=1e-15)
    r_m, r_n = earth.radii(math.pi / 2)
    assert r_m == pytest.approx(r_n, rel=1e-12)            # both a^2 / b at the pole
    assert r_n == pytest.approx(earth.A**2 / earth.B, rel=1e-12)


def test_rates() -> None:
    lat = math.radians(56.0)
    w = earth.omega_ie_ned(lat)
    assert np.linalg.norm(w) == pytest.approx(7.292115e-5, rel=1e-12)
    assert w[1] == 0.0 and w[2] < 0.0
    r_m, r_n = earth.radii(lat)
    en = earth.omega_en_ned(lat, 200.0, 10.0, 20.0)
    np.testing.assert_allclose(en, [20 / (r_n + 200), -10 / (r_m + 200), -20 * math.tan(lat) / (r_n + 200)],
                               rtol=1e-14)


@given(st.floats(-89.9, 89.9), st.floats(-180, 180), st.floats(-1000, 20000))
def test_ecef_against_pymap3d(lat_deg: float, lon_deg: float, h: float) -> None:
    x, y, z = earth.geodetic_to_ecef(math.radians(lat_deg), math.radians(lon_deg), h)
    xr, yr, zr = pymap3d.geodetic2ecef(lat_deg, lon_deg, h)
    np.testing.assert_allclose([x, y, z], [xr, yr, zr], atol=1e-6)
    la, lo, hh = earth.ecef_to_geodetic(x, y, z)
    assert float(la) == pytest.approx(math.radians(lat_deg), abs=1e-12)
    assert math.remainder(float(lo) - math.radians(lon_deg), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    assert float(hh) == pytest.approx(h, abs=1e-6)


@given(st.floats(-89.0, 89.0), st.floats(-179, 179), st.floats(-100, 5000),
       st.floats(-20000, 20000), st.floats(-20000, 20000), st.floats(-3000, 3000))
def test_ned_against_pymap3d_and_round_trip(lat0: float, lon0: float, h0: float, n: float, e: float,
                                            d: float) -> None:
    lat, lon, h = earth.ned_to_geodetic(n, e, d, math.radians(lat0), math.radians(lon0), h0)
    lr, lo_r, hr = pymap3d.ned2geodetic(n, e, d, lat0, lon0, h0)
    assert math.degrees(float(lat)) == pytest.approx(lr, abs=1e-10)
    assert math.degrees(float(lon)) == pytest.approx(lo_r, abs=1e-10)
    assert float(h) == pytest.approx(hr, abs=1e-5)
    n2, e2, d2 = earth.geodetic_to_ned(lat, lon, h, math.radians(lat0), math.radians(lon0), h0)
    np.testing.assert_allclose([n2, e2, d2], [n, e, d], atol=1e-6)


def test_ned_vectorised() -> None:
    lat0, lon0, h0 = 0.9, 0.7, 150.0
    n = np.linspace(-1e4, 1e4, 7)
    lat, lon, h = earth.ned_to_geodetic(n, 2 * n, 0.1 * n, lat0, lon0, h0)
    assert lat.shape == (7,)
    nn, ee, dd = earth.geodetic_to_ned(lat, lon, h, lat0, lon0, h0)
    np.testing.assert_allclose(np.stack([nn, ee, dd]), np.stack([n, 2 * n, 0.1 * n]), atol=1e-6)
