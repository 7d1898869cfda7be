"""Standard atmosphere (kinsreplay.nav.atmosphere) against published tables and `ambiance`."""

from __future__ import annotations

import numpy as np
import pytest
from ambiance import Atmosphere
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.nav import atmosphere as atm

# ICAO Standard Atmosphere (Doc 7488/3) / GOST 4401-81 tables: geopotential altitude (m),
# pressure (Pa), temperature (K), density (kg/m^3).
TABLE = [
    (-500.0, 107477.0, 291.400, 1.28489),
    (0.0, 101325.0, 288.150, 1.22500),
    (1000.0, 89874.6, 281.650, 1.11164),
    (2000.0, 79495.2, 275.150, 1.00649),
    (3000.0, 70108.5, 268.650, 0.909122),
    (5000.0, 54019.9, 255.650, 0.736116),
    (8000.0, 35599.8, 236.150, 0.525168),
    (10000.0, 26436.3, 223.150, 0.412707),
    (11000.0, 22632.1, 216.650, 0.363918),
    (12000.0, 19330.4, 216.650, 0.310828),
    (15000.0, 12044.6, 216.650, 0.193674),
    (18000.0, 7504.84, 216.650, 0.120676),
    (20000.0, 5474.89, 216.650, 0.0880349),
    (25000.0, 2511.02, 221.650, 0.0394658),
    (32000.0, 868.019, 228.650, 0.0132250),
]


@pytest.mark.parametrize(("H", "p", "T", "rho"), TABLE)
def test_published_table(H: float, p: float, T: float, rho: float) -> None:
    assert atm.pressure(H) == pytest.approx(p, rel=1e-4 * 0.5)      # 0.005 %
    assert atm.temperature(H) == pytest.approx(T, abs=1e-9)
    assert atm.density(H) == pytest.approx(rho, rel=1e-4)
    assert atm.pressure_altitude(p) == pytest.approx(H, abs=0.05)


def test_against_ambiance_in_every_layer() -> None:
    H = np.linspace(-2000.0, 50000.0, 521)
    ref = Atmosphere(atm.geopotential_to_geometric(H))
    np.testing.assert_allclose(ref.H, H, atol=1e-6)
    np.testing.assert_allclose(atm.pressure(H), ref.pressure, rtol=1e-5)
    np.testing.assert_allclose(atm.temperature(H), ref.temperature, atol=1e-9)
    np.testing.assert_allclose(atm.density(H), ref.density, rtol=1e-5)
    np.testing.assert_allclose(atm.speed_of_sound(atm.temperature(H)), ref.speed_of_sound, rtol=1e-9)


def test_sea_level_constants() -> None:
    assert atm.RHO0 == pytest.approx(1.225, abs=1e-6)
    assert atm.A0 == pytest.approx(340.294, abs=1e-3)
    assert atm.P_MAX_PA == pytest.approx(atm.pressure(-2000.0))


def test_tropopause_is_continuous_and_exact() -> None:
    eps = 1e-6
    for Hb in (11000.0, 20000.0, 32000.0, 47000.0):
        assert atm.pressure(Hb - eps) == pytest.approx(atm.pressure(Hb + eps), rel=1e-9)
        assert atm.temperature(Hb - eps) == pytest.approx(atm.temperature(Hb + eps), abs=1e-6)
    # isothermal layer: log-linear pressure with scale height R T / g0
    H = np.array([11000.0, 14000.0, 17000.0, 20000.0])
    lp = np.log(atm.pressure(H))
    np.testing.assert_allclose(np.diff(lp), -3000.0 * atm.G0 / (atm.R_AIR * 216.65), rtol=1e-12)


@given(st.floats(min_value=-2000.0, max_value=51000.0))
def test_inverse_round_trip(H: float) -> None:
    assert float(atm.pressure_altitude(atm.pressure(H))) == pytest.approx(H, abs=1e-6)


@given(st.floats(min_value=atm.P_MIN_PA, max_value=atm.P_MAX_PA))
def test_pressure_round_trip(p: float) -> None:
    assert float(atm.pressure(atm.pressure_altitude(p))) == pytest.approx(p, rel=1e-12)


@given(st.floats(min_value=-1000.0, max_value=80000.0))
def test_geopotential_conversion_round_trip(h: float) -> None:
    H = atm.geometric_to_geopotential(h)
    assert float(atm.geopotential_to_geometric(H)) == pytest.approx(h, abs=1e-6)
    assert H <= h + 1e-9


def test_pressure_altitude_of_nonpositive_is_nan() -> None:
    assert np.all(np.isnan(atm.pressure_altitude(np.array([0.0, -5.0, np.nan]))))
