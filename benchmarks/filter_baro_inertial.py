"""Baro-inertial (the paper's Algorithm 2) vs relay-corrected autonomous mode on a flight.

Run as ``.venv/bin/python -m benchmarks.filter_baro_inertial [--seeds 1,2,3] [--duration S]
[--drift 10,25,45,100]``.

Data: G's simulated maneuvering flight (``kinsreplay.sim.recording.simulate("flight")``, 567 s:
take-off, climbing turn, 45 and 60 deg turns, aileron roll, loop, dive, S-turns, descent,
landing): the KINS sensor errors of sensors.toml -- see ``benchmarks/filter_common.py`` -- plus
wind 8 m/s aloft growing through a 100 m boundary layer, 1 m/s turbulence, angle of attack
4 deg per g, sideslip 2 deg per g, pressure transducer noise 2 Pa and bias 5 Pa, magnetometer
hard iron not calibrated (the stationary alignment's magnetic heading is off by several
degrees).  Both modes start from B's stationary alignment on the runway and get the same
``/imu``, ``/air`` and ``/mag``.

Evaluation: errors against ``/truth`` while airborne (TAS above ``baro_inertial.min_tas_mps``)
with |true pitch| < 60 deg (Euler roll is undefined near the vertical of the loop); mean (signed,
the paper's "mathematical expectation") and STD of roll and pitch; ratios relay / KF per seed
(|mean| ratios and STD ratios; the paper reports 2.3-6.3x smaller means and 2.5-6.5x smaller
STDs, the aim here is >= 3x on every channel).  Checked once (seed 1): the error of the
vertical as a vector (psi_N, psi_E of C_est C_true^T rotated into the true heading frame, defined
at every attitude) gives the same STDs within 0.01 deg, with or without the loop; the loop is not
what limits the ratios.

Runs: the relay-corrected autonomous mode; the paper-faithful baro-inertial filter (defaults:
TAS along body x, wind as measurement error); ``+aoa``: the optional angle-of-attack model set to
the simulated aircraft's lift curve (``simulation.flight.aoa_*``); ``+wind``: the wind states
(``estimate_wind``); ``best``: :data:`BEST` -- wind states with the wind-shear random walk
(``wind_shear_mps_per_sqrtm`` 0.3), the angle-of-attack model and the residual gyro and
accelerometer bias states (``estimate_gyro_bias``, ``estimate_accel_bias``), attitude noise
1 deg/sqrt(h) and air-velocity sigma 5 m/s, chosen on seeds 1-3 of the shipped flight: with the
default Q/R, shear 0 / 0.1 / 0.2 / 0.3 / 0.5 m/s/sqrt(m) gave mean STD ratios roll
1.8 / 2.0 / 2.3 / 2.7 / 3.3, pitch 1.6 / 2.0 / 2.1 / 2.1 / 2.1, but 2.2 / 2.3 / 2.3 / 2.2 / 2.0 and
2.6 / 2.8 / 2.5 / 2.4 / 2.2 with 100 deg/h Gauss-Markov drift, so the middle value; then a grid
of attitude noise 0.5 / 1 / 3 deg/sqrt(h) x air-velocity sigma 3 / 5 / 10 m/s x shear 0.2 / 0.3
(3.7 / 2.2 on seeds 1-3 for the choice; 3.7 / 2.9 on the unseen seeds 4-6; at 45 deg/h drift
every grid point gave 1.4-2.0).  A heading state (psi_D), tried too, changed the STDs by
< 0.01 deg and is not offered.

``--drift``: the sensitivity to the gyros' in-run drift.  Each value is
``sensors.gyro.bias_instability_dph``, the 1-sigma of the simulated first-order Gauss-Markov
in-run bias (300 s; the shipped value 10 deg/h is the first row), given to the simulator and to
the filters' process noise alike; every other error and random stream stays the same.  The
drift each row really has is printed: the max over the flight and the axes of the 100-s mean
gyro error after the start-up write-off b0 (the paper's "in-run drift after compensation
<= 100 deg/h" measured like ``benchmarks/paper_repro.py``); on seeds 1-3 the values 10 / 30 /
60 / 100 deg/h gave 28-38 / 64-75 / 114-156 / 190-264 deg/h, so 45 is about the paper's
100 deg/h class.

``--gust-follow tau_h,tau_v``: the optional ``simulation.flight.gust_follow_s`` (absent from the
shipped configuration): the aircraft also follows the gusts through first-order lags (horizontal
and vertical response times, s), so turbulence moves it and shows in the accelerometers as in
real flight; the shipped flight keeps the frozen path (gusts change only the air data).  The
rows use 10 s horizontal (drag and side-force response, m / (rho S V C_D) is 10-20 s for a light
aircraft) and 0.5 s vertical (heave, 2 m / (rho S V C_L_alpha) ~ 0.2-0.5 s): with the 1 m/s, 3 s
gusts the vertical accelerations are ~0.3 m/s^2 RMS, "light turbulence".

Results (2026-12-14, seeds 1-6, whole flight; mean of the per-seed STD ratios relay / KF, roll
and pitch, worst seed in brackets):

==========================================  ========================  ========================
flight                                      paper-faithful KF        best KF
==========================================  ========================  ========================
as shipped (drift after b0 16-48 deg/h)     1.40 (1.30), 1.07 (0.95)  3.70 (2.47), 2.57 (1.46)
Gauss-Markov 25 deg/h (18-79 deg/h)         1.37, 1.06                2.54, 2.14
Gauss-Markov 45 deg/h (36-120 deg/h)        1.34, 1.06                1.86, 1.76
Gauss-Markov 100 deg/h (85-264 deg/h)       1.35, 1.34                1.80, 1.97
as shipped + gust following 10 s / 0.5 s    1.65, 1.51                4.02 (2.80), 3.53 (1.70)
45 deg/h + gust following                   2.06, 2.75                2.81, 4.44 (1.57)
==========================================  ========================  ========================

Relay STDs roll / pitch: 0.41 / 0.29, 0.42 / 0.30, 0.45 / 0.32, 0.69 / 0.56, 0.48 / 0.40,
0.75 / 0.81 deg; best KF as shipped 0.13 / 0.12 deg.  |mean| ratios of the best KF as shipped
9.0 / 1.5 (the relay's pitch mean is 0.02 deg).  So >= 3x is reached for the roll STD as
shipped and for both STDs with gust following (means over seeds), never on every seed, and not
by the paper-faithful filter.  The README section "Filters" explains why, with the numbers.
"""

from __future__ import annotations

import argparse
import copy
from typing import Any

import numpy as np

from benchmarks import filter_common as fc
from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.nav.autonomous import AutonomousMode
from kinsreplay.nav.baro_inertial import BaroInertialMode

#: the documented "best" baro-inertial configuration (the AoA keys come from the aircraft)
BEST = {"estimate_wind": True, "wind_shear_mps_per_sqrtm": 0.3, "estimate_gyro_bias": True,
        "estimate_accel_bias": True, "attitude_rw_dpsh": 1.0, "air_velocity_std_mps": 5.0}


def _run_with_mag(mode: Any, rec: Any, start_s: float, block_s: float = 10.0) -> tuple[np.ndarray, float]:
    """Feed ``/imu``, ``/air`` and ``/mag`` after ``start_s``; (solution, relay-on fraction or NaN)."""
    imu = rec.channels[channels.IMU]
    imu = imu[imu["time_s"] > start_s]
    others = {k: rec.channels[k][rec.channels[k]["time_s"] > start_s] for k in (channels.AIR, channels.MAG)}
    edges = np.arange(start_s, imu["time_s"][-1] + block_s, block_s)
    ii = np.searchsorted(imu["time_s"], edges, side="right")
    idx = {k: np.searchsorted(v["time_s"], edges, side="right") for k, v in others.items()}
    sols, relay = [], []
    for b in range(len(edges) - 1):
        if ii[b] == ii[b + 1]:
            continue
        aids = {k: v[idx[k][b]:idx[k][b + 1]] for k, v in others.items()}
        res = mode.step_block(imu[ii[b]:ii[b + 1]], aids)
        sols.append(res.records[channels.NAV_SOLUTION])
        if isinstance(mode, AutonomousMode):
            relay.append(mode.relay_active())
    mode.finish()
    sol = np.concatenate(sols)
    if not relay:
        return sol, float("nan")
    on = np.concatenate(relay)
    truth = rec.channels[channels.TRUTH]
    tas = np.interp(sol["time_s"], truth["time_s"], _speed(truth))
    return sol, float(on[tas > 20.0].mean())


def _speed(tr: np.ndarray) -> np.ndarray:
    return np.sqrt(tr["vn_mps"] ** 2 + tr["ve_mps"] ** 2 + tr["vd_mps"] ** 2)


def residual_drift_dph(rec: Any, config: dict[str, Any], seed: int, duration: float | None,
                       b0: np.ndarray, start_s: float) -> float:
    """Max over the axes and the run of the 100-s mean gyro error after the write-off b0 (deg/h):
    the recording's gyros minus a perfect IMU on the same trajectory."""
    from kinsreplay.sim.recording import simulate

    perfect = simulate("flight", config, seed=seed, duration_s=duration, perfect=True)
    imu, ref = rec.channels[channels.IMU], perfect.channels[channels.IMU]
    err = np.column_stack([imu[f"gyro_{a}"] - ref[f"gyro_{a}"] for a in "xyz"]) - b0
    err = err[imu["time_s"] > start_s]
    n = int(round(100.0 * config["sensors"]["gyro"]["rate_hz"]))
    if len(err) <= n:
        return float("nan")
    cs = np.cumsum(np.vstack([np.zeros(3), err]), axis=0)
    return float(np.abs((cs[n:] - cs[:-n]) / n).max() * 180.0 / np.pi * 3600.0)


def variants(config: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """name -> baro_inertial overrides of the KF runs."""
    fl = config["simulation"]["flight"]
    aoa = {"aoa_per_g_deg": fl["aoa_per_g_deg"], "aoa_zero_lift_deg": fl["aoa_zero_lift_deg"],
           "aoa_ref_speed_mps": fl["aoa_ref_speed_mps"]}
    return {"baro-inertial": {}, "+aoa": aoa, "+wind": {"estimate_wind": True},
            "+wind+aoa": dict(aoa, estimate_wind=True), "best": dict(aoa, **BEST)}


def one_run(seed: int, duration: float | None, drift_dph: float | None,
            gust_follow_s: list[float] | None = None) -> dict[str, Any]:
    """Simulate one flight and run every mode on it; per-mode (mean, STD) of roll and pitch, deg."""
    config = load_config()
    if drift_dph is not None:
        config["sensors"]["gyro"]["bias_instability_dph"] = float(drift_dph)
    if gust_follow_s:
        config["simulation"]["flight"]["gust_follow_s"] = list(gust_follow_s)
    rec = fc.simulate("flight", seed, duration, config)
    truth = rec.channels[channels.TRUTH]
    init, how = fc.initial_state(rec, copy.deepcopy(config))
    out: dict[str, Any] = {"seed": seed, "init": how, "stats": {}, "wind": {},
                           "duration_s": float(rec.metadata["simulation"]["duration_s"])}
    out["drift_dph"] = residual_drift_dph(rec, config, seed, duration, np.asarray(init.gyro_bias_rps),
                                          init.time_s)
    modes: dict[str, Any] = {"relay": AutonomousMode(config, init, date=rec.start_utc)}
    for name, over in variants(config).items():
        cfg = copy.deepcopy(config)
        cfg["baro_inertial"].update(over)
        modes[name] = BaroInertialMode(cfg, init)
    sel = None
    for name, mode in modes.items():
        sol, on = _run_with_mag(mode, rec, init.time_s)
        e = fc.errors(sol, truth)
        if sel is None:
            pitch_true = np.interp(e.t, truth["time_s"], truth["pitch_rad"])
            sel = (e.speed > config["baro_inertial"]["min_tas_mps"]) & (np.abs(pitch_true) < np.radians(60.0))
            out["evaluated_s"] = float(sel.sum() / config["simulation"]["truth_rate_hz"])
        if name == "relay":
            out["relay_on_airborne"] = on
        out["stats"][name] = {ax: (float(np.mean(getattr(e, ax)[sel])), float(np.std(getattr(e, ax)[sel])))
                              for ax in ("roll", "pitch")}
        out["stats"][name]["height_rms"] = float(np.sqrt(np.mean(e.down[sel] ** 2)))
        md = mode.metadata()
        if "wind_final_mps" in md:
            out["wind"][name] = (md["wind_final_mps"], md["wind_final_std_mps"])
    return out


def ratios(run: dict[str, Any], name: str) -> np.ndarray:
    """[|mean| roll, STD roll, |mean| pitch, STD pitch] ratios relay / ``name``."""
    a, b = run["stats"]["relay"], run["stats"][name]
    return np.array([abs(a[ax][k]) / max(abs(b[ax][k]), 1e-9) for ax in ("roll", "pitch") for k in (0, 1)])


def report(runs: list[dict[str, Any]], label: str) -> None:
    seeds = ",".join(str(r["seed"]) for r in runs)
    drift = ", ".join(f"{r['drift_dph']:.0f}" for r in runs)
    relay_on = ", ".join(f"{r['relay_on_airborne']:.2f}" for r in runs)
    print(f"\n== {label}: seeds {seeds}; {runs[0]['duration_s']:.0f} s flights, evaluated "
          f"{np.mean([r['evaluated_s'] for r in runs]):.0f} s airborne with |pitch| < 60 deg")
    print(f"   residual gyro drift after b0 (max 100-s mean): {drift} deg/h; relay on while airborne: "
          f"{relay_on} of the time")
    names = list(runs[0]["stats"])
    for name in names:
        st = np.array([[r["stats"][name][ax][k] for ax in ("roll", "pitch") for k in (0, 1)] for r in runs])
        m = st.mean(axis=0)
        h = np.mean([r["stats"][name]["height_rms"] for r in runs])
        line = (f"   {name:14s} roll mean {m[0]:+.3f} STD {m[1]:.3f}; pitch mean {m[2]:+.3f} "
                f"STD {m[3]:.3f} deg; height RMS {h:.1f} m")
        if name != "relay":
            rr = np.array([ratios(r, name) for r in runs])
            line += (f" | ratios relay/KF (per-seed mean, min): roll |mean| {rr[:, 0].mean():.1f} "
                     f"({rr[:, 0].min():.1f}) "
                     f"STD {rr[:, 1].mean():.2f} ({rr[:, 1].min():.2f}); pitch |mean| {rr[:, 2].mean():.1f} "
                     f"({rr[:, 2].min():.1f}) STD {rr[:, 3].mean():.2f} ({rr[:, 3].min():.2f})")
        print(line)
    for name in ("+wind", "best"):
        w = [r["wind"].get(name) for r in runs if r["wind"].get(name)]
        if w:
            print(f"   final wind estimate {name}: " + "; ".join(f"N {v[0][0]:+.1f} E {v[0][1]:+.1f} "
                                                            f"(+- {v[1][0]:.1f}, {v[1][1]:.1f})" for v in w)
                  + " m/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1", help="comma-separated seeds (default 1)")
    ap.add_argument("--seed", type=int, default=None, help="one seed (overrides --seeds)")
    ap.add_argument("--duration", type=float, default=None, help="s (default: the whole flight)")
    ap.add_argument("--gust-follow", default="",
                    help="tau_h,tau_v s: the aircraft follows the gusts (simulation.flight.gust_follow_s; "
                         "default: the shipped frozen path)")
    ap.add_argument("--drift", default="",
                    help="comma-separated sensors.gyro.bias_instability_dph rows, deg/h "
                         "(default: as shipped)")
    args = ap.parse_args()
    seeds = [args.seed] if args.seed is not None else [int(s) for s in args.seeds.split(",") if s]
    config = load_config()
    fl = config["simulation"]["flight"]
    frm = np.radians(fl["wind_from_deg"])
    print(f"simulated wind aloft: N {-fl['wind_speed_mps'] * np.cos(frm):+.2f}, "
          f"E {-fl['wind_speed_mps'] * np.sin(frm):+.2f} m/s (turbulence {fl['turbulence_mps']} m/s); "
          f"best = {BEST} + the aircraft's angle-of-attack curve")
    rows: list[float | None] = [float(v) for v in args.drift.split(",") if v] or [None]
    for drift in rows:
        follow = [float(v) for v in args.gust_follow.split(",") if v] or None
        runs = [one_run(s, args.duration, drift, follow) for s in seeds]
        shipped = config["sensors"]["gyro"]["bias_instability_dph"]
        label = (f"gyro Gauss-Markov in-run bias {drift:g} deg/h" if drift is not None
                 else f"as shipped (gyro Gauss-Markov in-run bias {shipped:g} deg/h)")
        if drift is not None and drift == shipped:
            label += " = as shipped"
        if follow:
            label += (f"; the aircraft follows the gusts (tau {follow[0]:g} s horizontal, "
                      f"{follow[1]:g} s vertical)")
        print(f"initial state: {runs[0]['init']}")
        report(runs, label)


if __name__ == "__main__":
    main()
