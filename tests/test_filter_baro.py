"""Baro-inertial fusion (the paper's Algorithm 2 + vertical channel) on a short simulated
maneuvering flight, and ins-gnss switching to baro-inertial in a GNSS outage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_filter_support import config, drive, errors, flight, initial_state, run_mode

from kinsreplay import channels
from kinsreplay.nav.baro_inertial import BaroInertialMode
from kinsreplay.nav.ins_gnss import InsGnssMode
from kinsreplay.nav.measurements import SRC_AIR_VEL, SRC_BARO

D = 180.0 / math.pi


@pytest.fixture(scope="module")
def flight_run():
    # 300 s at 70 m/s, banks up to 40 deg, climbs/descents of 5 deg; gyro biases (30, -25, 20)
    # deg/h not written off, accel biases 0.5 mg; air pressures with 2 Pa noise
    return flight(300.0, seed=3)


def test_baro_inertial_holds_the_vertical_where_free_inertial_drifts(flight_run) -> None:
    run, air = flight_run
    init = initial_state(run, heading_err_deg=0.0, level_err_deg=0.3, pos_err_m=0.0)
    baro = BaroInertialMode(config(), init)
    sol, inn, bias, events = run_mode(baro, run, air=air)
    assert bias is None
    assert np.all(sol["mode"] == channels.MODE_CODES["baro-inertial"])
    e = errors(sol, run)
    # free-inertial reference run: the same filter with no aiding at all
    free = BaroInertialMode(config(), init)
    sol_f, *_ = run_mode(free, run, air=None)
    ef = errors(sol_f, run)
    late = e["t"] > 100.0
    for axis in ("roll", "pitch"):
        err_b = np.sqrt(np.mean(e[axis][late] ** 2)) * D
        err_f = np.sqrt(np.mean(ef[axis][late] ** 2)) * D
        assert err_b < 0.25, axis
        assert err_f > 3.0 * err_b, axis
    # the vertical channel: height within 8 m of the truth (baro referred to the start height)
    assert np.max(np.abs(e["d"][late])) < 8.0
    assert np.max(np.abs(ef["d"][late])) > 20.0
    assert np.max(np.abs(e["vd"][late])) < 1.0
    # updates: air velocity at 10 Hz with TAS above 20 m/s, baro height at 10 Hz
    n_air = int(np.sum(inn["source"] == SRC_AIR_VEL))
    assert n_air == pytest.approx(10 * 300, rel=0.02)
    assert int(np.sum(inn["source"] == SRC_BARO)) == pytest.approx(10 * 300, rel=0.02)
    md = baro.metadata()
    assert md["air_velocity_updates"] + md["air_velocity_rejected"] == n_air
    # heading and horizontal position are not estimated: NaN sigmas
    assert np.all(np.isnan(sol["heading_std_rad"])) and np.all(np.isnan(sol["pos_std_n_m"]))
    assert np.all(np.isfinite(sol["roll_std_rad"]))


def test_ins_gnss_runs_baro_inertial_in_an_outage_when_air_data_exist(flight_run) -> None:
    run, air = flight_run
    # GNSS for the flight: the drive helper's noise model on the flight truth
    g = drive(1.0).gnss[:0]
    from kinsreplay.nav.earth import radii

    idx = np.arange(20, len(run.truth), 20)
    tr = run.truth[idx]
    rng = np.random.default_rng(9)
    g = channels.empty_records(channels.GNSS, len(idx))
    RM = np.array([radii(x)[0] for x in tr[:, 1]])
    g["time_s"] = tr[:, 0]
    g["lat_rad"] = tr[:, 1] + rng.normal(0, 1.5, len(idx)) / (RM + tr[:, 3])
    g["lon_rad"] = tr[:, 2]
    g["alt_m"] = tr[:, 3]
    g["vn_mps"], g["ve_mps"], g["vd_mps"] = tr[:, 4], tr[:, 5], tr[:, 6]
    g["fix_type"] = 1
    from dataclasses import replace

    with_gnss = replace(run, gnss=g)
    init = initial_state(run, heading_err_deg=1.0, level_err_deg=0.2, pos_err_m=0.0)
    mode = InsGnssMode(config(), init, "full")
    sol, inn, _bias, events = run_mode(mode, with_gnss, drop=(150.0, 250.0), air=air)
    inside = (sol["time_s"] > 152.0) & (sol["time_s"] < 249.0)
    assert np.all(sol["mode"][inside] == channels.MODE_CODES["baro-inertial"])
    assert np.all(sol["mode"][sol["time_s"] > 251.0] == channels.MODE_CODES["ins-gnss"])
    assert [d for _t, k, d in events if k == "mode_switch"] == ["ins-gnss -> baro-inertial",
                                                               "baro-inertial -> ins-gnss"]
    air_inn = inn[inn["source"] == SRC_AIR_VEL]
    assert len(air_inn) > 900 and np.all((air_inn["time_s"] > 150.0) & (air_inn["time_s"] < 250.1))
    e = errors(sol, with_gnss)
    assert np.max(np.abs(e["roll"][inside])) * D < 0.3
    assert np.max(np.abs(e["pitch"][inside])) * D < 0.3


def test_outage_mode_free_inertial_ignores_air_data(flight_run) -> None:
    run, air = flight_run
    init = initial_state(run, heading_err_deg=0.0, level_err_deg=0.1, pos_err_m=0.0)
    mode = InsGnssMode(config(outage_mode="free-inertial"), init, "full")
    sol, inn, _bias, events = run_mode(mode, run, air=air)     # no GNSS at all in this run
    assert np.all(sol["mode"][sol["time_s"] > 2.0] == channels.MODE_CODES["free-inertial"])
    assert [d for _t, k, d in events if k == "mode_switch"] == ["ins-gnss -> free-inertial"]
    assert np.sum(inn["source"] == SRC_AIR_VEL) == 0
