"""Filter follow-ups (issue 6): NEES consistency on G's simulated drive, the vehicle type and
its non-holonomic constraint, the baro-inertial wind estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_filter_support import config, drive, errors, flight, initial_state, run_mode

from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.errors import ConfigError
from kinsreplay.nav._fusion_mode import resolve_vehicle
from kinsreplay.nav.baro_inertial import BaroInertialMode
from kinsreplay.nav.ins_gnss import InsGnssMode
from kinsreplay.nav.kalman import chi2_mean_bounds
from kinsreplay.nav.measurements import SRC_NHC

D = 180.0 / math.pi


# ---- NEES on G's simulated drive ------------------------------------------------------------

@pytest.fixture(scope="module")
def sim_drive():
    from kinsreplay.nav.alignment import align_stationary
    from kinsreplay.sim.recording import simulate

    cfg = load_config()
    # 600 s of G's drive, seed 1: GNSS 1.5 m white + 0.3 m / 100 s Gauss-Markov, the KINS sensor errors
    rec = simulate("drive", cfg, seed=1, duration_s=600.0)
    imu = rec.channels[channels.IMU]
    sel = imu["time_s"] <= imu["time_s"][0] + 100.0
    mag = rec.channels[channels.MAG]
    tr = rec.channels[channels.TRUTH][0]
    init = align_stationary(imu[sel], mag[mag["time_s"] <= imu["time_s"][0] + 100.0], float(tr["lat_rad"]),
                            float(tr["lon_rad"]), float(tr["alt_m"]), cfg, date=rec.start_utc)
    return rec, init


def _run_sim(mode, rec, start_s: float) -> np.ndarray:
    imu = rec.channels[channels.IMU]
    imu = imu[imu["time_s"] > start_s]
    gnss = rec.channels[channels.GNSS]
    gnss = gnss[gnss["time_s"] > start_s]
    air = rec.channels[channels.AIR]
    sols = []
    for a in np.arange(start_s, imu["time_s"][-1], 10.0):
        b = a + 10.0
        blk = imu[(imu["time_s"] > a) & (imu["time_s"] <= b)]
        if len(blk):
            aids = {channels.GNSS: gnss[(gnss["time_s"] > a) & (gnss["time_s"] <= b)],
                    channels.AIR: air[(air["time_s"] > a) & (air["time_s"] <= b)]}
            sols.append(mode.step_block(blk, aids).records[channels.NAV_SOLUTION])
    mode.finish()
    return np.concatenate(sols)


def _nees(sol: np.ndarray, truth: np.ndarray, t_from: float) -> tuple[float, int]:
    """Average 6-dof NEES (N, E, D position; roll, pitch, heading) every 10 s after t_from."""
    from kinsreplay.nav.earth import radii

    picks = np.arange(t_from, truth["time_s"][-1], 10.0)
    tr = truth[np.searchsorted(truth["time_s"], picks - 1e-6)]
    s = sol[np.searchsorted(sol["time_s"], tr["time_s"] - 1e-6)]
    assert np.allclose(s["time_s"], tr["time_s"], atol=1e-6)
    rm, rn = np.array([radii(x) for x in tr["lat_rad"]]).T
    e = [(s["lat_rad"] - tr["lat_rad"]) * (rm + tr["alt_m"]),
         (s["lon_rad"] - tr["lon_rad"]) * (rn + tr["alt_m"]) * np.cos(tr["lat_rad"]),
         s["alt_m"] - tr["alt_m"]]
    for f in ("roll_rad", "pitch_rad", "heading_rad"):
        e.append((s[f] - tr[f] + math.pi) % (2 * math.pi) - math.pi)
    sig = [s[f] for f in ("pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "roll_std_rad", "pitch_std_rad",
                          "heading_std_rad")]
    nees = sum((a / b) ** 2 for a, b in zip(e, sig, strict=True))
    return float(np.mean(nees)), len(nees)


def test_full_filter_nees_is_inside_its_bounds_by_default(sim_drive) -> None:
    rec, init = sim_drive
    truth = rec.channels[channels.TRUTH]
    mode = InsGnssMode(load_config(), init, "full", metadata=rec.metadata)
    sol = _run_sim(mode, rec, init.time_s)
    nees, n = _nees(sol, truth, init.time_s + 200.0)
    lo, hi = chi2_mean_bounds(6, n, 0.95)
    assert n == 40 and lo == pytest.approx(4.97, abs=0.01) and hi == pytest.approx(7.12, abs=0.01)
    # the default: GNSS error states (zero-mean Gauss-Markov, running estimate decaying with it)
    assert mode.active[18:21].tolist() == [1.0, 1.0, 1.0] and mode.gnss_corr_std == 0.0
    assert lo <= nees <= hi, nees                 # 6.77 measured
    # the alternatives, also consistent: GNSS error states with a small position random walk, and
    # no GNSS error states with the correlated error as a consider term (the previous default)
    alt = {}
    for label, over in (("psd", {"position_psd_m2ps": 0.001}), ("consider", {"estimate_gnss_bias": False})):
        cfg = load_config(overrides={"ins_gnss": over})
        alt[label] = _run_sim(InsGnssMode(cfg, init, "full", metadata=rec.metadata), rec, init.time_s)
        nees_alt, _ = _nees(alt[label], truth, init.time_s + 200.0)
        assert lo <= nees_alt <= hi, (label, nees_alt)   # psd 6.30, consider 6.37 measured
    # the consider terms change only the reported sigmas, not the solution
    bare = {"estimate_gnss_bias": False, "consider_gnss_correlated_error": False,
            "imu_body_misalignment_mrad": 0.0}
    sol_old = _run_sim(InsGnssMode(load_config(overrides={"ins_gnss": bare}), init, "full",
                                   metadata=rec.metadata), rec, init.time_s)
    assert np.array_equal(alt["consider"]["lat_rad"], sol_old["lat_rad"])
    # the defaults before the consider terms (no GNSS states) were over-confident by ~5x
    nees_old, _ = _nees(sol_old, truth, init.time_s + 200.0)
    assert nees_old > 3.0 * hi                     # 29 measured
    # the consider terms: roll/pitch sigmas at least 0.25 mrad, position sigmas at least 0.3 m
    late = alt["consider"]["time_s"] > init.time_s + 200.0
    assert np.min(alt["consider"]["roll_std_rad"][late]) >= 0.25e-3
    assert np.min(alt["consider"]["pos_std_e_m"][late]) >= 0.3
    assert np.min(sol["roll_std_rad"][late]) >= 0.25e-3


# ---- vehicle type and the non-holonomic constraint --------------------------------------------

def test_vehicle_resolution_rules() -> None:
    air = channels.empty_records(channels.AIR, 3)
    air["time_s"] = [0.0, 0.1, 0.2]
    air["p_static_pa"] = 101000.0
    assert resolve_vehicle("auto", {"simulation": {"scenario": "drive"}})[0] == "ground"
    assert resolve_vehicle("auto", {"simulation": {"scenario": "static"}})[0] == "ground"
    assert resolve_vehicle("auto", {"simulation": {"scenario": "flight"}})[0] == "air"
    assert resolve_vehicle("auto", {"recording": {"source": "x"}}) == (None, "auto: undecided")
    assert resolve_vehicle("auto", {"ulog": {"file": "a.ulg"}}, {channels.AIR: air})[0] == "air"
    assert resolve_vehicle("auto", None, {channels.GNSS: air[:0]})[0] == "ground"       # no /air
    assert resolve_vehicle("auto", None, {channels.AIR: air})[0] == "ground"            # no pitot
    assert resolve_vehicle("auto", None, {channels.AIR: air[:0]})[0] is None            # wait
    air["p_total_pa"] = 102000.0
    assert resolve_vehicle("auto", None, {channels.AIR: air})[0] == "air"
    assert resolve_vehicle("ground", {"simulation": {"scenario": "flight"}}) == ("ground", "configured")
    assert resolve_vehicle("air", None, {}) == ("air", "configured")
    with pytest.raises(ConfigError, match="ins_gnss.vehicle"):
        resolve_vehicle("boat")
    with pytest.raises(ConfigError, match="ins_gnss.vehicle"):
        InsGnssMode(config(vehicle="boat"), initial_state(drive(1.0)), "full")


def test_ground_vehicle_gets_the_nonholonomic_constraint_and_a_better_heading() -> None:
    run = drive(240.0, seed=1)
    init = initial_state(run, heading_err_deg=2.0, level_err_deg=0.1)
    out = {}
    for label, md in (("ground", {"simulation": {"scenario": "drive"}}),
                      ("air", {"simulation": {"scenario": "flight"}}), ("blocks", None)):
        mode = InsGnssMode(config(), init, "full", metadata=md)
        sol, inn, _b, _ev = run_mode(mode, run)              # no /air in the aids: ground
        e = errors(sol, run)
        late = e["t"] > 120.0
        out[label] = (mode.metadata(), int(np.sum(inn["source"] == SRC_NHC)),
                      float(np.std(e["heading"][late]) * D))
    md, n_nhc, head = out["ground"]
    assert md["nhc"] and md["vehicle"] == "ground (auto: simulated scenario 'drive')"
    # 10 Hz while moving above 1 m/s: 220 s of the 240
    assert n_nhc == pytest.approx(2200, rel=0.03) and md["nhc_updates"] == n_nhc
    md_a, n_a, head_a = out["air"]
    assert not md_a["nhc"] and n_a == 0 and md_a["vehicle"].startswith("air")
    md_b, n_b, head_b = out["blocks"]
    assert md_b["vehicle"] == "ground (auto: no /air channel)" and n_b == n_nhc
    assert head_b == pytest.approx(head, rel=1e-9)
    assert head < 0.5 * head_a, (head, head_a)
    # nhc_enabled = false switches it off even for a ground vehicle
    ground = {"simulation": {"scenario": "drive"}}
    mode = InsGnssMode(config(nhc_enabled=False), init, "full", metadata=ground)
    _sol, inn, _b, _ev = run_mode(mode, run)
    assert np.sum(inn["source"] == SRC_NHC) == 0
    # the paper estimator stays paper-faithful: no NHC
    mode = InsGnssMode(config(), init, "paper", metadata={"simulation": {"scenario": "drive"}})
    _sol, inn, _b, _ev = run_mode(mode, run)
    assert np.sum(inn["source"] == SRC_NHC) == 0


# ---- baro-inertial wind estimate ------------------------------------------------------------

def test_baro_inertial_wind_estimate_converges_to_the_simulated_wind() -> None:
    wind = (-4.0, 7.0)                               # N, E m/s (8.1 m/s from 300 deg)
    run, air = flight(300.0, seed=3, wind_ne=wind)
    init = initial_state(run, heading_err_deg=0.0, level_err_deg=0.3, pos_err_m=0.0)
    res = {}
    for est in (False, True):
        # the start velocity known to 0.1 m/s (as after zero-velocity updates on the runway)
        cfg = load_config(overrides={"baro_inertial": {"estimate_wind": est, "init_vel_std_mps": 0.1}})
        mode = BaroInertialMode(cfg, init)
        sol, _inn, _b, _ev = run_mode(mode, run, air=air)
        e = errors(sol, run)
        late = e["t"] > 100.0
        res[est] = (mode, float(np.sqrt(np.mean(e["vn"][late] ** 2 + e["ve"][late] ** 2))))
    mode, v_rms = res[True]
    md = mode.metadata()
    w_est = np.array(md["wind_final_mps"])
    w_std = np.array(md["wind_final_std_mps"])
    # measured: (-3.28, 8.18) +- (1.7, 1.7) m/s; the residual comes from the 20 deg/h heading drift
    np.testing.assert_allclose(w_est, wind, atol=1.5)
    assert np.all(np.abs(w_est - wind) < 2.0 * w_std) and np.all(w_std < 2.5)
    # the paper-faithful filter (wind as measurement error) pulls the INS velocity by the wind
    paper, v_rms_paper = res[False]
    assert "wind_final_mps" not in paper.metadata()
    assert v_rms_paper > 2.5 and v_rms < 0.5 * v_rms_paper, (v_rms, v_rms_paper)
