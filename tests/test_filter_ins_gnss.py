"""INS/GNSS filters on short simulated drives (tests/test_filter_support.py): convergence, bias
estimation, gating, outages (paper vs full), smoother, in-motion heading alignment."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_filter_support import DPH, MG, config, drive, errors, initial_state, run_mode

from kinsreplay import channels
from kinsreplay.nav.ins_gnss import InsGnssMode
from kinsreplay.nav.measurements import SRC_GNSS_POS

D = 180.0 / math.pi


@pytest.fixture(scope="module")
def run():
    # 240 s: 20 s still, then S-turns at up to 15 m/s; gyro biases (30, -20, 25) deg/h,
    # accel biases (0.8, -0.6, 0.5) mg, ARW 0.3 deg/sqrt(h), VRW 0.05 m/s/sqrt(h);
    # GNSS 10 Hz, 1.5 m / 0.05 m/s white noise.
    return drive(240.0, seed=1)


@pytest.fixture(scope="module")
def outage_run():
    return drive(300.0, seed=2)


def test_full_filter_converges_from_stated_initial_errors(run) -> None:
    # initial errors: 3 m north, 2 deg heading, 0.1 deg roll and pitch, biases unknown
    mode = InsGnssMode(config(), initial_state(run, heading_err_deg=2.0, level_err_deg=0.1), "full")
    sol, inn, _bias, _ev = run_mode(mode, run)
    assert len(sol) == len(run.imu)
    assert np.all(sol["mode"] == channels.MODE_CODES["ins-gnss"])
    e = errors(sol, run)
    late = e["t"] > 120.0
    assert np.percentile(e["hor"][late], 95) < 0.6
    assert np.max(np.abs(e["roll"][late])) * D < 0.08
    assert np.max(np.abs(e["pitch"][late])) * D < 0.08
    assert np.max(np.abs(e["heading"][late])) * D < 0.3
    assert np.max(np.abs(e["vn"][late])) < 0.1
    # the filter's own sigmas are consistent with the errors (within 3 sigma nearly always)
    assert np.mean(np.abs(e["n"][late]) < 3 * sol["pos_std_n_m"][late]) > 0.97
    assert np.mean(np.abs(e["heading"][late]) < 3 * sol["heading_std_rad"][late]) > 0.9
    # every GNSS epoch gave a position and a velocity update, none rejected
    gnss_inn = inn[inn["source"] <= 1]
    assert len(gnss_inn) == 2 * len(run.gnss)
    assert gnss_inn["rejected"].sum() == 0


def test_full_filter_estimates_injected_biases(run) -> None:
    mode = InsGnssMode(config(), initial_state(run), "full")
    _sol, _inn, bias, _ev = run_mode(mode, run)
    last = bias[-1]
    est_g = np.array([last["gyro_bias_x"], last["gyro_bias_y"], last["gyro_bias_z"]])
    est_a = np.array([last["acc_bias_x"], last["acc_bias_y"], last["acc_bias_z"]])
    # tolerances: gyro 6 deg/h per axis (of 20-30 deg/h injected), accelerometer 0.25 mg
    np.testing.assert_allclose(est_g / DPH, run.gyro_bias / DPH, atol=6.0)
    np.testing.assert_allclose(est_a / MG, run.acc_bias / MG, atol=0.25)
    # the reported sigmas shrank from their initial values (30 deg/h, 1 mg)
    assert last["gyro_bias_std_z"] / DPH < 10.0
    assert last["acc_bias_std_z"] / MG < 0.2


def test_gating_rejects_a_50_m_gnss_jump_and_counts_it(run) -> None:
    jumped = run.gnss.copy()
    k = int(np.searchsorted(jumped["time_s"], 150.0))
    jumped["lat_rad"][k] += 50.0 / 6.36e6        # 50 m north for one epoch
    from dataclasses import replace

    bad = replace(run, gnss=jumped)
    mode = InsGnssMode(config(), initial_state(run), "full")
    sol, inn, _bias, events = run_mode(mode, bad)
    pos = inn[inn["source"] == SRC_GNSS_POS]
    hit = pos[np.isclose(pos["time_s"], jumped["time_s"][k])]
    assert len(hit) == 1 and hit["rejected"][0] == 1 and hit["nis"][0] > 100.0
    assert hit["r0"][0] == pytest.approx(-50.0, abs=6.0)     # INS minus GNSS, north (+ 1.5 m noise)
    assert pos["rejected"].sum() == 1
    assert mode.metadata()["gnss_position_rejected"] == 1
    assert any(kind == "measurement_rejected" and "gnss position" in d for _t, kind, d in events)
    e = errors(sol, run)
    around = (e["t"] > 149.0) & (e["t"] < 152.0)
    assert np.max(e["hor"][around]) < 0.6


def test_paper_filter_drifts_fast_in_an_outage_and_full_filter_far_less(outage_run) -> None:
    drop = (200.0, 260.0)
    out = {}
    for est in ("paper", "full"):
        mode = InsGnssMode(config(), initial_state(outage_run), est)
        sol, _inn, bias, events = run_mode(mode, outage_run, drop=drop)
        e = errors(sol, outage_run)
        window = (e["t"] >= drop[0]) & (e["t"] <= drop[1])
        out[est] = (e, window, sol, events, bias)
    e_p, w, sol_p, ev_p, bias_p = out["paper"]
    e_f, _, sol_f, ev_f, _ = out["full"]
    max_p = e_p["hor"][w].max()
    max_f = e_f["hor"][w].max()
    assert max_p > 40.0                       # no bias states: tens of metres in one minute
    assert max_f < 20.0 and max_p > 4.0 * max_f
    assert bias_p is None                     # the paper filter estimates no sensor errors
    # free-inertial during the outage (mode 3), back to ins-gnss at the first fix
    mid = (sol_f["time_s"] > 205.0) & (sol_f["time_s"] < 255.0)
    assert np.all(sol_f["mode"][mid] == channels.MODE_CODES["free-inertial"])
    switches = [(t, d) for t, k, d in ev_f if k == "mode_switch"]
    assert switches[0][1] == "ins-gnss -> free-inertial" and drop[0] < switches[0][0] < drop[0] + 1.5
    assert switches[1][1] == "free-inertial -> ins-gnss"
    assert switches[1][0] == pytest.approx(drop[1], abs=0.11)
    # position recovers within 1 s of the first fix
    after = (e_f["t"] > drop[1] + 1.0) & (e_f["t"] < drop[1] + 10.0)
    assert e_f["hor"][after].max() < 1.0


def test_smoother_is_never_worse_than_the_forward_filter(outage_run) -> None:
    drop = (200.0, 260.0)
    mode = InsGnssMode(config(), initial_state(outage_run), "full", smooth=True)
    sol, _inn, _bias, _ev = run_mode(mode, outage_run, drop=drop)
    smooth = np.concatenate([mode.smoothed(sol[i:i + 5000]) for i in range(0, len(sol), 5000)])
    ef = errors(sol, outage_run)
    es = errors(smooth, outage_run)
    sel = ef["t"] > 60.0
    for key in ("hor", "vn", "ve", "roll", "pitch", "heading"):
        rms_f = np.sqrt(np.mean(ef[key][sel] ** 2))
        rms_s = np.sqrt(np.mean(es[key][sel] ** 2))
        assert rms_s <= rms_f * 1.001, key
    w = (ef["t"] >= drop[0]) & (ef["t"] <= drop[1])
    assert es["hor"][w].max() < 0.3 * ef["hor"][w].max()
    # smoothed sigmas are smaller than the forward ones in the outage
    assert np.all(smooth["pos_std_n_m"][w] <= sol["pos_std_n_m"][w] + 1e-9)
    assert mode.metadata()["smoother_epochs"] >= 10 * 240 + 59   # GNSS epochs + 1 Hz across the outage


@pytest.fixture(scope="module")
def in_motion_run(run):
    # heading 70 deg wrong and declared unknown: aligned in motion from the GNSS track
    init = initial_state(run, heading_err_deg=70.0, method="stationary-level+heading-unknown")
    mode = InsGnssMode(config(), init, "full", smooth=True)
    sol, _inn, _bias, events = run_mode(mode, run)
    smooth = np.concatenate([mode.smoothed(sol[i:i + 7000]) for i in range(0, len(sol), 7000)])
    return mode, sol, smooth, events


def test_in_motion_heading_alignment_without_a_heading(run, in_motion_run) -> None:
    mode, sol, _smooth, events = in_motion_run
    t_align = [t for t, k, _d in events if k == "init_motion"]
    t_coast = [t for t, k, _d in events if k == "init_motion_coasting"]
    assert len(t_align) == 1 and len(t_coast) == 1
    assert 20.0 < t_align[0] < 30.0                # once the speed passes 3 m/s
    assert 20.0 < t_coast[0] < t_align[0]          # moving off (0.3 m/s) comes first
    assert np.all(np.isnan(sol["heading_std_rad"][sol["time_s"] < t_align[0] - 0.2]))
    # every fix from the coasting start up to the alignment was withheld, and counted
    g = run.gnss["time_s"]
    md = mode.metadata()
    assert md["gnss_epochs_coasted_before_alignment"] == np.sum((g >= t_coast[0]) & (g < t_align[0]))
    assert md["gnss_position_updates"] + md["gnss_epochs_coasted_before_alignment"] == len(g)
    e = errors(sol, run)
    after = e["t"] > t_align[0] + 5.0
    # coasting kept the wrong heading out of the level and the biases: after the alignment the
    # level is as good as with a known heading (0.065 deg max there), not 0.5-1 deg
    assert np.max(np.abs(e["roll"][after])) * D < 0.08
    assert np.max(np.abs(e["pitch"][after])) * D < 0.08
    late = e["t"] > 150.0
    assert np.max(np.abs(e["heading"][late])) * D < 0.15
    assert np.percentile(e["hor"][after], 95) < 0.5
    assert md["heading"] == "gnss-velocity-in-motion"


def test_coasting_that_lasts_too_long_resumes_the_updates(run) -> None:
    init = initial_state(run, heading_err_deg=70.0, method="stationary-level+heading-unknown")
    mode = InsGnssMode(config(init_motion_coast_max_s=0.5), init, "full", smooth=True)
    sol, _inn, _bias, events = run_mode(mode, run)
    seq = [(t, k, d) for t, k, d in events if k.startswith("init_motion")]
    assert [k for _t, k, _d in seq] == ["init_motion_coasting", "init_motion_coasting_end", "init_motion"]
    (t0, _k0, _d0), (t1, _k1, d1), (t2, _k2, _d2) = seq
    assert "too long" in d1 and 0.5 < t1 - t0 <= 0.6 + 1e-9 and t2 > t1   # 10 Hz fixes
    g = run.gnss["time_s"]
    assert mode.metadata()["gnss_epochs_coasted_before_alignment"] == np.sum((g >= t0) & (g < t1))
    # back onto the fix at the end of the coasting, then aligned as usual
    e = errors(sol, run)
    assert e["hor"][(e["t"] > t1) & (e["t"] < t1 + 0.05)].max() < 2.0
    late = e["t"] > 150.0
    assert np.max(np.abs(e["heading"][late])) * D < 0.5
    smooth = np.concatenate([mode.smoothed(sol[i:i + 7000]) for i in range(0, len(sol), 7000)])
    es = errors(smooth, run)
    assert np.all(np.isfinite(smooth["heading_std_rad"]))
    assert np.max(np.abs(es["heading"][(es["t"] > 5.0) & (es["t"] < t0)])) * D < 0.5


def test_smoother_carries_the_in_motion_alignment_back(run, in_motion_run) -> None:
    _mode, sol, smooth, events = in_motion_run
    t_align = [t for t, k, _d in events if k == "init_motion"][0]
    es = errors(smooth, run)
    before = (es["t"] > 5.0) & (es["t"] < t_align)
    # the forward heading before the alignment is the initial 70 deg error; the smoothed one is
    # the alignment's, carried back by the gyros, with a 1-sigma that says so
    ef = errors(sol, run)
    assert np.min(np.abs(ef["heading"][before])) * D > 60.0
    assert np.max(np.abs(es["heading"][before])) * D < 0.3        # 0.17 measured
    hs = smooth["heading_std_rad"][before]
    assert np.all(np.isfinite(hs)) and np.all(np.diff(hs) <= 1e-12)   # shrinking toward the alignment
    assert np.mean(np.abs(es["heading"][before]) < 3.0 * hs) > 0.99
    # the coasting interval's positions were dead-reckoned along the wrong heading (metres
    # forward); rotated back with the heading they are as good as the rest
    assert ef["hor"][(ef["t"] > 20.0) & (ef["t"] < t_align)].max() > 2.0
    assert es["hor"][es["t"] > 5.0].max() < 0.4
    assert np.all(np.isfinite(smooth["heading_std_rad"]))


def test_gnss_lever_arm_is_compensated() -> None:
    # antenna 1.2 m ahead and 0.8 m above the IMU: fixes are of the antenna
    run = drive(150.0, seed=4)
    lever = np.array([1.2, 0.0, -0.8])
    from kinsreplay.nav.attitude import euler_to_quat_array, quat_to_dcm_array
    from kinsreplay.nav.earth import radii

    g = run.gnss.copy()
    idx = np.searchsorted(run.truth[:, 0], g["time_s"] - 1e-9)
    tr = run.truth[idx]
    C = quat_to_dcm_array(euler_to_quat_array(tr[:, 7], tr[:, 8], tr[:, 9]))
    off = C @ lever
    RM = np.array([radii(x)[0] for x in tr[:, 1]])
    RN = np.array([radii(x)[1] for x in tr[:, 1]])
    g["lat_rad"] += off[:, 0] / (RM + tr[:, 3])
    g["lon_rad"] += off[:, 1] / ((RN + tr[:, 3]) * np.cos(tr[:, 1]))
    g["alt_m"] -= off[:, 2]
    from dataclasses import replace

    moved = replace(run, gnss=g)
    res = {}
    for name, arm in (("with", lever.tolist()), ("without", [0.0, 0.0, 0.0])):
        mode = InsGnssMode(config(lever_arm_m=arm), initial_state(run), "full")
        sol, *_ = run_mode(mode, moved)
        e = errors(sol, moved)
        late = e["t"] > 80.0
        res[name] = (np.sqrt(np.mean(e["hor"][late] ** 2)), np.sqrt(np.mean(e["d"][late] ** 2)))
    assert res["with"][0] < 0.5 and res["with"][1] < 0.6
    assert res["without"][0] > 0.8 and res["without"][1] > 0.6


def test_gyro_scale_factor_states_with_the_non_holonomic_constraint() -> None:
    # z gyro scale factor +800 ppm (1.6 sigma of sensors.gyro.scale_factor_ppm) on the S-turn drive
    run = drive(240.0, seed=5, gyro_scale_ppm=(0.0, 0.0, 800.0))
    res = {}
    for scale in (True, False):
        mode = InsGnssMode(config(nhc_enabled=True, estimate_gyro_scale=scale), initial_state(run), "full")
        sol, inn, *_ = run_mode(mode, run)
        e = errors(sol, run)
        late = e["t"] > 120.0
        res[scale] = (np.std(e["heading"][late]) * D, mode.metadata())
        assert mode.metadata()["nhc_updates"] > 2000
        assert np.sum(inn["source"] == 3) == mode.metadata()["nhc_updates"] + np.sum(
            (inn["source"] == 3) & (inn["rejected"] == 1))
    assert res[True][1]["gyro_scale_final_ppm"][2] == pytest.approx(800.0, abs=250.0)
    assert res[False][1]["gyro_scale_final_ppm"] == [0.0, 0.0, 0.0]
    assert res[True][0] < res[False][0] < 0.06


def test_paper_filter_velocity_only_switch(run) -> None:
    # the paper's Z = GNSS - INS velocities only: no position innovations, position not held
    res = {}
    for use_pos in (True, False):
        mode = InsGnssMode(config(paper_use_position=use_pos), initial_state(run, pos_err_m=3.0), "paper")
        sol, inn, bias, _ev = run_mode(mode, run)
        assert bias is None
        res[use_pos] = (errors(sol, run), inn)
    e_pos, inn_pos = res[True]
    e_vel, inn_vel = res[False]
    assert np.sum(inn_vel["source"] == SRC_GNSS_POS) == 0
    assert np.sum(inn_pos["source"] == SRC_GNSS_POS) == len(run.gnss)
    late = e_pos["t"] > 150.0
    # the 3 m initial north error stays (velocity aiding cannot see it) without the coordinates
    assert np.median(np.abs(e_vel["n"][late])) > 1.5
    assert np.percentile(e_pos["hor"][late], 95) < 1.0
    # the 8-state filter reports no heights sigma (not a state) and no sensor errors
    sol_rows = InsGnssMode(config(), initial_state(run), "paper").step_block(run.imu[:400], {})
    assert np.all(np.isnan(sol_rows.records[channels.NAV_SOLUTION]["pos_std_d_m"]))


def test_configuration_errors_are_one_line_config_errors(run) -> None:
    from kinsreplay.errors import ConfigError

    init = initial_state(run)
    with pytest.raises(ConfigError, match="estimator"):
        InsGnssMode(config(), init, "kalman")
    with pytest.raises(ConfigError, match="outage_mode"):
        InsGnssMode(config(outage_mode="dead-reckoning"), init)
    with pytest.raises(ConfigError, match="lever_arm_m"):
        InsGnssMode(config(lever_arm_m=[1.0, 2.0]), init)
    with pytest.raises(ConfigError, match="nhc_pitch_per_g_deg must not be negative"):
        InsGnssMode(config(nhc_pitch_per_g_deg=-1.0), init)
    with pytest.raises(ConfigError, match="init_motion_coast_max_s must not be negative, got -5.0"):
        InsGnssMode(config(init_motion_coast_max_s=-5.0), init)


def test_gnss_error_estimate_decays_with_its_gauss_markov_process() -> None:
    # no GNSS at all for 100 s: nothing observes the GNSS-error states, so their running estimate
    # only decays, beta(T) = beta(0) exp(-T / tau) with tau = sensors.gnss.pos_corr_time_s = 100 s,
    # and their variance stays at the stationary sigma^2 = 0.3^2 m^2
    run = drive(100.0, seed=3)
    cfg = config(estimate_gnss_bias=True)
    mode = InsGnssMode(cfg, initial_state(run), "full")
    assert mode.active[18:21].tolist() == [1.0, 1.0, 1.0] and mode.gnss_corr_var == pytest.approx(0.09)
    mode.bias[9:12] = [0.3, -0.2, 0.1]
    run_mode(mode, run, drop=(0.0, 1e9))
    span = run.imu["time_s"][-1] - run.truth[0, 0]              # 100 s of propagation
    expected = np.array([0.3, -0.2, 0.1]) * math.exp(-span / 100.0)
    assert mode.bias[9:12] == pytest.approx(expected, rel=2e-3)  # 0.1104, -0.0736, 0.0368 m
    assert np.diag(mode.P)[18:21] == pytest.approx([0.09] * 3, rel=1e-6)
    assert mode.metadata()["gnss_error_final_m"] == pytest.approx([0.11, -0.074, 0.037], abs=1.5e-3)


def test_level_error_floor_of_gnss_velocity_aiding_matches_its_closed_form() -> None:
    # The tilt loop of the INS/GNSS filter reduced to two states, x = [dv, g psi]: dv' = g psi,
    # psi' = ARW noise, dv measured at 10 Hz with 0.05 m/s.  Its continuous steady state is
    # P22 = sqrt(2) q^(3/4) r^(1/4) (q = g^2 ARW^2, r = sigma_v^2 dt): 0.0123 deg for the KINS
    # gyros (0.3 deg/sqrt(h)) -- the floor of the forward roll/pitch STD on the simulated drive,
    # whatever else the filter does (measured there 0.0137-0.0156 deg, the filter's own 0.0139).
    from kinsreplay.config import load_config
    from kinsreplay.nav.kalman import discretize_diag, propagate, scalar_update

    sensors = load_config()["sensors"]
    g = 9.80665
    q = (g * sensors["gyro"]["arw_dpsh"] / 60.0 / D) ** 2
    sv, dt = sensors["gnss"]["vel_noise_mps"], 1.0 / sensors["gnss"]["rate_hz"]
    F = np.array([[0.0, 1.0], [0.0, 0.0]])
    Phi, Qd = discretize_diag(F, np.array([0.0, q]), dt)
    P = np.diag([1.0, 1e-4])
    x = np.zeros(2)
    for _ in range(5000):                                  # 500 s: far past the ~4 s loop time
        propagate(P, Phi, Qd)
        scalar_update(x, P, np.array([1.0, 0.0]), sv * sv, 0.0)
    closed = math.sqrt(math.sqrt(2.0) * q ** 0.75 * (sv * sv * dt) ** 0.25) / g * D
    assert closed == pytest.approx(0.01233, abs=5e-5)
    assert math.sqrt(P[1, 1]) / g * D == pytest.approx(closed, rel=0.02)   # 0.01228 discrete


def test_nonholonomic_vertical_noise_follows_the_suspension_pitch() -> None:
    # the body pitches 20 deg/g on its suspension (exaggerated, so the effect is sharp) while the
    # velocity keeps the road's direction: the body-vertical velocity is not zero while the speed
    # changes, and a constant-noise NHC turns that into pitch error, which drives the along-track
    # error in a 60 s GNSS outage.  ins_gnss.nhc_pitch_per_g_deg = 20 grows the vertical noise by
    # V * 20 deg/g * |a_x| / g and keeps it out.
    run = drive(300.0, seed=4, pitch_per_g_deg=20.0)
    res = {}
    for k in (0.0, 20.0):
        mode = InsGnssMode(config(nhc_pitch_per_g_deg=k), initial_state(run), "full",
                           metadata={"simulation": {"scenario": "drive"}})
        sol, *_ = run_mode(mode, run, drop=(60.0, 120.0))
        e = errors(sol, run)
        w = (e["t"] >= 60.0) & (e["t"] < 120.0)
        res[k] = (float(np.max(e["hor"][w])), float(np.std(e["pitch"][e["t"] > 100.0]) * D))
    assert res[0.0][0] == pytest.approx(2.71, abs=0.1) and res[20.0][0] == pytest.approx(1.49, abs=0.1)
    assert res[20.0][1] < 0.7 * res[0.0][1]        # pitch STD 0.022 vs 0.036 deg


def test_smoother_bridges_a_long_coasting(run) -> None:
    # aligning only at 12 m/s: 13 s of dead reckoning along a heading 70 deg wrong
    init = initial_state(run, heading_err_deg=70.0, method="stationary-level+heading-unknown")
    mode = InsGnssMode(config(init_motion_speed_mps=12.0), init, "full", smooth=True)
    sol, _inn, _bias, events = run_mode(mode, run)
    smooth = np.concatenate([mode.smoothed(sol[i:i + 7000]) for i in range(0, len(sol), 7000)])
    t_coast = [t for t, k, _d in events if k == "init_motion_coasting"][0]
    t_align = [t for t, k, _d in events if k == "init_motion"][0]
    assert t_align - t_coast > 10.0
    assert any(k == "init_motion_coasting_gap" for _t, k, _d in events)
    ef, es = errors(sol, run), errors(smooth, run)
    w = (ef["t"] >= t_coast) & (ef["t"] < t_align)
    assert ef["hor"][w].max() > 50.0                  # forward: 107 m measured
    assert es["hor"][w].max() < 0.6                   # rotated and bridged: 0.27 m measured
    assert np.abs(es["vn"][w]).max() < 0.2 and np.abs(es["ve"][w]).max() < 0.2
