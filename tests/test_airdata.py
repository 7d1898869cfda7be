"""Air data computer (kinsreplay.nav.airdata) and the vertical-speed filter (nav.vertical)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.channels import AIR, channel_dtype, empty_records
from kinsreplay.config import load_config
from kinsreplay.nav import airdata as ad
from kinsreplay.nav import atmosphere as atm
from kinsreplay.nav.vertical import VerticalSpeedFilter


def _air(t: np.ndarray, ps: np.ndarray, pt: np.ndarray, tk: np.ndarray | float = np.nan) -> np.ndarray:
    rec = empty_records(AIR, len(t))
    rec["time_s"] = t
    rec["p_static_pa"] = ps
    rec["p_total_pa"] = pt
    rec["t_air_k"] = tk
    return rec


def test_mach_08_at_10000_m_textbook() -> None:
    # ISA 10,000 m: p = 26436.3 Pa, T = 223.15 K, a = 299.463 m/s.  M 0.8: Pt/Ps = 1.128^3.5
    # = 1.524340, q_c = 13861.6 Pa, TAS = 239.570 m/s, CAS = 146.985 m/s (285.7 kt).
    ps = atm.pressure(10000.0)
    pt = ps * 1.128**3.5
    assert pt - ps == pytest.approx(13861.6, abs=0.1)
    comp = ad.AirDataComputer(load_config())
    tt = 223.15 * (1 + 0.2 * 0.64)       # total temperature, recovery 1
    out = comp.process(_air(np.array([0.0]), np.array([ps]), np.array([pt]), tt))
    assert out["mach"][0] == pytest.approx(0.8, abs=1e-12)
    assert out["tas_mps"][0] == pytest.approx(239.570, abs=1e-3)
    assert out["ias_mps"][0] == pytest.approx(146.985, abs=1e-3)
    assert out["h_abs_m"][0] == pytest.approx(10000.0, abs=1e-6)
    assert out["flags"][0] == 0
    assert out.dtype == channel_dtype("/nav/airdata")


def test_sea_level_ias_equals_tas_and_sonic_point() -> None:
    assert float(ad.indicated_airspeed(ad.total_pressure(0.5, atm.P0) - atm.P0)) == \
        pytest.approx(0.5 * atm.A0, rel=1e-12)
    # sonic: q_c / P0 = 1.2^3.5 - 1 = 0.892929 gives IAS = a0 = 340.294 m/s
    assert float(ad.indicated_airspeed(atm.P0 * (1.2**3.5 - 1))) == pytest.approx(340.294, abs=1e-3)
    assert ad.SONIC_RATIO == pytest.approx(1.892929, abs=1e-6)


@pytest.mark.parametrize(("M", "ratio"), [(1.5, 3.4133), (2.0, 5.6404), (3.0, 12.061)])
def test_rayleigh_pitot_textbook(M: float, ratio: float) -> None:
    # normal-shock tables (NACA 1135): p02/p1 at M = 1.5, 2, 3
    assert float(ad.pressure_ratio(M)) == pytest.approx(ratio, rel=1e-4)
    assert float(ad.mach_from_ratio(ratio)) == pytest.approx(M, rel=2e-4)


def test_supersonic_flagged_and_optionally_rejected() -> None:
    ps = atm.pressure(12000.0)
    pt = float(ad.total_pressure(1.6, ps))
    comp = ad.AirDataComputer(load_config())
    out = comp.process(_air(np.array([0.0]), np.array([ps]), np.array([pt])))
    assert out["mach"][0] == pytest.approx(1.6, abs=1e-9)
    assert out["flags"][0] & ad.FLAG_SUPERSONIC
    assert out["flags"][0] & ad.FLAG_STD_TEMPERATURE          # no temperature measured
    assert out["tas_mps"][0] == pytest.approx(1.6 * atm.speed_of_sound(216.65), rel=1e-9)
    strict = ad.AirDataComputer(load_config(overrides={"airdata": {"allow_supersonic": False}}))
    out = strict.process(_air(np.array([0.0]), np.array([ps]), np.array([pt])))
    assert out["flags"][0] & ad.FLAG_INVALID and np.isnan(out["mach"][0])
    assert strict.counts["invalid_supersonic"] == 1


# Below M ~ 1e-4 the ratio Pt/Ps - 1 ~ 0.7 M^2 falls under the float64 resolution of the ratio
# (a Mach of 1e-8 gives Pt/Ps == 1.0 exactly), so the round trip is tested from there up.
@given(st.floats(min_value=1e-4, max_value=3.5), st.floats(min_value=-500.0, max_value=25000.0))
def test_mach_round_trip(M: float, H: float) -> None:
    ps = atm.pressure(H)
    assert float(ad.mach_from_ratio(ad.total_pressure(M, ps) / ps)) == pytest.approx(M, abs=1e-9)


@given(st.floats(min_value=0.0, max_value=700.0))
def test_ias_round_trip(v: float) -> None:
    assert float(ad.indicated_airspeed(ad.impact_pressure_from_ias(v))) == pytest.approx(v, abs=1e-8)


def test_recovery_factor() -> None:
    assert float(ad.static_temperature(250.0, 0.8, 0.9)) == pytest.approx(250.0 / (1 + 0.9 * 0.2 * 0.64))


def test_sanity_limits_flag_and_count() -> None:
    ps = np.array([101325.0, 500.0, 101325.0, 90000.0, 101325.0, np.nan, 101325.0, 101325.0])
    pt = np.array([102000.0, 600.0, 101000.0, 400000.0, 102000.0, 102000.0, 101315.0, np.nan])
    tk = np.array([290.0, 290.0, 290.0, 290.0, 120.0, 290.0, 290.0, np.nan])
    comp = ad.AirDataComputer(load_config(), qfe_pa=101325.0)
    out = comp.process(_air(np.arange(8.0), ps, pt, tk))
    invalid = (out["flags"] & ad.FLAG_INVALID) > 0
    np.testing.assert_array_equal(invalid, [False, True, True, True, True, True, False, False])
    for name in ("ias_mps", "tas_mps", "mach", "h_abs_m", "h_rel_m", "vz_mps"):
        assert np.all(np.isnan(out[name][invalid]))
        assert np.all(np.isfinite(out[name][[0, 6]]))
    # Pt 10 Pa below Ps at rest is within the tolerance: q_c = 0
    assert out["ias_mps"][6] == 0.0
    # no Pt: altitudes but no airspeeds
    assert np.isnan(out["ias_mps"][7]) and np.isfinite(out["h_abs_m"][7])
    assert out["flags"][7] & ad.FLAG_NO_TOTAL
    c = comp.counts
    assert (c["read"], c["valid"], c["invalid"]) == (8, 3, 5)
    assert c["invalid_static_range"] == 1 and c["invalid_total_below_static"] == 1
    assert c["invalid_total_range"] == 1 and c["invalid_temperature_range"] == 1
    assert c["invalid_static_missing"] == 1


def test_qfe_configured_and_automatic() -> None:
    t = np.arange(0.0, 10.0, 0.02)
    h = np.where(t < 5.0, 150.0, 150.0 + 10.0 * (t - 5.0))
    ps = atm.pressure(h)
    comp = ad.AirDataComputer(load_config())
    out = comp.process(_air(t, ps, ps))
    assert comp.qfe_pa == pytest.approx(atm.pressure(150.0))
    np.testing.assert_allclose(out["h_rel_m"], h - 150.0, atol=1e-6)
    np.testing.assert_allclose(out["h_abs_m"], h, atol=1e-6)
    qfe = float(atm.pressure(100.0))
    comp = ad.AirDataComputer(load_config(overrides={"airdata": {"qfe_pa": qfe}}))
    out = comp.process(_air(t, ps, ps))
    np.testing.assert_allclose(out["h_rel_m"], h - 100.0, atol=1e-6)
    assert comp.metadata()["qfe_source"] == "configured"


def test_qfe_not_on_ground_is_noted() -> None:
    t = np.arange(0.0, 3.0, 0.02)
    ps = np.full(t.shape, atm.pressure(1000.0))
    comp = ad.AirDataComputer(load_config())
    comp.process(_air(t, ps, ps + ad.impact_pressure_from_ias(60.0)))
    assert comp.notes and "did not start on the ground" in comp.notes[0]


def _climb_profile(fs: float = 50.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geopotential altitude: level 60 s, climb 8 m/s for 120 s (ramps of 8 s), level; speed truth."""
    t = np.arange(0.0, 300.0, 1.0 / fs)
    v = np.interp(t, [0.0, 60.0, 68.0, 180.0, 188.0, 300.0], [0.0, 0.0, 8.0, 8.0, 0.0, 0.0])
    h = 1000.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs)])
    return t, h, v


@pytest.mark.parametrize("order", [2, 3])
def test_vertical_speed_on_noisy_climb(order: int) -> None:
    cfg = load_config(overrides={"airdata": {"vz_filter_order": order, "vz_bandwidth_rad_s": 0.8}})
    sensors = cfg["sensors"]["air"]
    rng = np.random.default_rng(7)
    t, h, v = _climb_profile()
    noise = sensors["static_noise_pa"] * rng.standard_normal(t.size)
    ps = atm.pressure(h) + sensors["static_bias_pa"] + noise
    comp = ad.AirDataComputer(cfg)
    # three blocks: state carried across them
    parts = [comp.process(_air(t[s], ps[s], ps[s])) for s in np.array_split(np.arange(t.size), 3)]
    vz = np.concatenate([p["vz_mps"] for p in parts])
    geo = (atm.R_EARTH_GOST / (atm.R_EARTH_GOST - h)) ** 2
    err = vz - v * geo
    steady = (t > 100.0) & (t < 170.0) | (t > 230.0)
    f = comp.vz_filter
    sigma_h = sensors["static_noise_pa"] / (atm.density(1300.0) * atm.G0)
    predicted = f.noise_std(float(sigma_h), 0.02)
    # on steady segments: no bias, noise as stated (within 25 %)
    assert abs(err[steady].mean()) < 0.02
    assert err[steady].std() == pytest.approx(predicted, rel=0.25)
    ramp = (t > 60.0) & (t < 90.0)
    if order == 2:
        # the 1 m/s^2 ramps: the error reaches the steady lag A * 2 zeta / omega (overshoot < 15 %)
        assert np.max(np.abs(err[ramp])) < 1.15 * 1.0 * f.lag_s() + 4 * predicted
        assert np.max(np.abs(err[ramp])) > 0.9 * 1.0 * f.lag_s()
    else:
        # jerk steps (0 -> 1 m/s^2 in one sample) excite a transient, but no steady lag remains
        late = (t > 66.0) & (t < 68.0)
        assert np.max(np.abs(err[late])) < 0.3


def test_vertical_filter_lag_and_noise_formulas() -> None:
    f2 = VerticalSpeedFilter(0.8, 0.7071, 2)
    assert f2.lag_s() == pytest.approx(2 * 0.7071 / 0.8)
    assert f2.noise_std(1.0, 0.02) == pytest.approx(np.sqrt(0.02 * 0.8**3 / (4 * 0.7071)), rel=1e-9)
    # constant acceleration 0.5 m/s^2 from rest: order 2 lags by A * lag, order 3 by ~0
    t = np.arange(0.0, 60.0, 0.01)
    h = 0.25 * t**2
    for order, expected in ((2, 0.5 * f2.lag_s()), (3, 0.0)):
        f = VerticalSpeedFilter(0.8, 0.7071, order)
        _, v, a = f.process(t, h)
        assert 0.5 * t[-1] - v[-1] == pytest.approx(expected, abs=0.01)
        if order == 3:
            assert a[-1] == pytest.approx(0.5, abs=0.01)


def test_vertical_filter_noise_matches_lyapunov_order3() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 2000.0, 0.02)
    f = VerticalSpeedFilter(0.8, 0.7071, 3)
    _, v, _ = f.process(t, rng.standard_normal(t.size))
    assert v[5000:].std() == pytest.approx(f.noise_std(1.0, 0.02), rel=0.1)


def test_vertical_filter_gap_restart_and_invalid_hold() -> None:
    f = VerticalSpeedFilter(0.8)
    t = np.array([0.0, 1.0, 2.0, 3.0, 10.0, 11.0])
    h = np.array([0.0, 0.0, np.nan, 0.0, 100.0, 100.0])
    hf, v, _ = f.process(t, h, np.array([True, True, True, True, True, True]))
    assert np.isfinite(v).all()
    # NaN at t=2 only predicts; the gap 3 -> 10 s > reset_gap_s restarts at h = 100
    assert f.restarts == 1 and hf[4] == 100.0 and v[4] == 0.0
    f = VerticalSpeedFilter(0.8)
    _, v, _ = f.process(np.array([0.0, 1.0]), np.array([np.nan, 5.0]), np.array([True, False]))
    assert np.isnan(v).all()


def test_out_of_table_pressure_flagged() -> None:
    cfg = load_config(overrides={"airdata": {"static_min_pa": 10.0}})
    comp = ad.AirDataComputer(cfg, qfe_pa=101325.0)
    out = comp.process(_air(np.array([0.0, 1.0]), np.array([50.0, 1000.0]), np.array([60.0, 1100.0])))
    assert out["flags"][0] & ad.FLAG_CLAMPED and not out["flags"][1] & ad.FLAG_CLAMPED
    assert out["h_abs_m"][0] > atm.H_MAX_M


def test_vertical_speed_with_inertial_acceleration_follows_maneuvers() -> None:
    # a 2 m/s^2 push-over (vertical speed 0 -> 15 m/s in ~12 s) at 3000 m, noisy pressure:
    # with the inertial vertical acceleration (biased 0.02 m/s^2, noisy) the loop has no lag
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 200.0, 0.02)
    v = np.interp(t, [0.0, 50.0, 62.0, 120.0, 132.0, 200.0], [0.0, 0.0, 15.0, 15.0, 0.0, 0.0])
    h = 3000.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.02)])
    a = np.gradient(v, t)
    H = atm.geometric_to_geopotential(h)
    ps = atm.pressure(H) + 2.0 * rng.standard_normal(t.size)
    cfg = load_config(overrides={"airdata": {"vz_bandwidth_rad_s": 0.5}})
    plain = ad.AirDataComputer(cfg).process(_air(t, ps, ps))
    a_ins = a + 0.02 + 0.05 * rng.standard_normal(t.size)
    aided = ad.AirDataComputer(cfg).process(_air(t, ps, ps), accel_up=a_ins)
    late = t > 40.0
    err_plain = np.abs(plain["vz_mps"] - v)[late]
    err_aided = np.abs(aided["vz_mps"] - v)[late]
    assert np.max(err_plain) > 2.0                 # the pressure-only loop lags the push-over
    assert np.percentile(err_aided, 95.45) < 0.1
    assert np.max(err_aided) < 0.25


@pytest.mark.parametrize("dT", [-20.0, 0.0, 25.0])
def test_vertical_speed_temperature_correction_in_a_non_standard_atmosphere(dT: float) -> None:
    # hydrostatic ISA + dT troposphere in geopotential H: T = T0 + dT - L H,
    # p = P0 ((T0 + dT - L H) / (T0 + dT))^(g0 / (R L)); a steady 10 m/s geopotential climb
    t = np.arange(0.0, 120.0, 0.02)
    H = 1000.0 + 10.0 * t
    L = 0.0065
    T = atm.T0 + dT - L * H
    p = atm.P0 * (T / (atm.T0 + dT)) ** (atm.G0 / (atm.R_AIR * L))
    comp = ad.AirDataComputer(load_config(), qfe_pa=atm.P0)
    out = comp.process(_air(t, p, p, T))            # Pt = Ps: at rest in the air, T_total = T_s
    late = t > 30.0
    geo = (atm.R_EARTH_GOST / (atm.R_EARTH_GOST - H)) ** 2
    np.testing.assert_allclose(out["vz_mps"][late], 10.0 * geo[late], rtol=2e-3)
    plain = ad.AirDataComputer(load_config(overrides={"airdata": {"vz_temperature_correction": False}}),
                               qfe_pa=atm.P0).process(_air(t, p, p, T))
    ratio = (plain["vz_mps"][late] / out["vz_mps"][late]).mean()
    assert ratio == pytest.approx(float(np.mean(atm.temperature(out["h_abs_m"][late]) / T[late])), rel=2e-3)
