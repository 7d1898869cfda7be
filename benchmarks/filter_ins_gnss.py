"""INS/GNSS filter accuracy on the simulated KINS drive: forward, smoothed, 60 s outage.

Run as ``.venv/bin/python -m benchmarks.filter_ins_gnss [--seed N] [--duration S] [--outage-at S]``.

Data and initial state: see ``benchmarks/filter_common.py`` (G's simulated drive, the KINS
sensor errors of sensors.toml, errors against /truth).  Figures printed:

* full estimator, forward, GNSS throughout: horizontal position p95, roll/pitch/heading STD
  while moving (true speed > 1 m/s), after the first 300 s (targets p95 <= 0.6 m, roll/pitch
  STD <= 0.011 deg, heading STD <= 0.08 deg); the same with ``--smooth`` (target p95 <= 0.4 m);
* average NEES of (north, east, down, roll, pitch, heading) from the filter's own 1-sigma
  fields (diagonal approximation), sampled every 10 s, against its 95 % chi-square bounds (the
  bounds assume independent samples; the GNSS error is correlated over 100 s, so a single run
  scatters more than they say); runs: the defaults (vehicle "auto" = ground here: NHC on), the
  same as an "air" vehicle (no NHC), the GNSS-error-state alternative and the previous defaults
  (no consider terms in the reported sigmas) for comparison;
* one 60 s GNSS outage while moving: max horizontal error and max roll/pitch/heading error in
  the outage, position and attitude recovery times (DESIGN.md definition) for paper, full,
  full as an "air" vehicle (no NHC), full + smoother (targets <= 3 m forward, <= 1 m smoothed,
  position recovery <= 1 s, attitude <= 10 s);
* the filter's own throughput (IMU samples per second of wall time inside the mode).
"""

from __future__ import annotations

import argparse
import copy

import numpy as np

from benchmarks import filter_common as fc
from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.nav.ins_gnss import InsGnssMode
from kinsreplay.nav.kalman import chi2_mean_bounds


def _nominal(e: fc.Errors, t_from: float) -> dict[str, float]:
    sel = e.t > t_from
    mv = sel & (e.speed > 1.0)
    return {"p95": float(np.percentile(e.hor[sel], 95)), "roll_std": float(np.std(e.roll[mv])),
            "pitch_std": float(np.std(e.pitch[mv])), "heading_std": float(np.std(e.heading[mv])),
            "roll_mean": float(np.mean(e.roll[mv])), "pitch_mean": float(np.mean(e.pitch[mv])),
            "heading_mean": float(np.mean(e.heading[mv]))}


def _nees(sol: np.ndarray, e: fc.Errors, t_from: float) -> tuple[float, float, float, int]:
    ts = sol["time_s"]
    picks = np.arange(t_from, e.t[-1], 10.0)
    ie = np.searchsorted(e.t, picks)
    ie = ie[ie < len(e.t)]
    iso = np.searchsorted(ts, e.t[ie] - 1e-6)
    s = sol[iso]
    comps = [(e.north[ie], s["pos_std_n_m"]), (e.east[ie], s["pos_std_e_m"]), (e.down[ie], s["pos_std_d_m"]),
             (e.roll[ie] * fc.DEG, s["roll_std_rad"]), (e.pitch[ie] * fc.DEG, s["pitch_std_rad"]),
             (e.heading[ie] * fc.DEG, s["heading_std_rad"])]
    nees = sum((err / sd) ** 2 for err, sd in comps)
    lo, hi = chi2_mean_bounds(6, len(nees), 0.95)
    return float(np.mean(nees)), lo, hi, len(nees)


def _outage(e: fc.Errors, a: float, d: float) -> dict[str, float]:
    w = (e.t >= a) & (e.t <= a + d)
    pre = (e.t >= a - 60.0) & (e.t < a)
    out = {"max_h": float(e.hor[w].max())}
    out["pos_rec"] = fc.recovery_s(e.t, e.hor, a + d, 2 * np.percentile(e.hor[pre], 95))
    att_rec = []
    for name in ("roll", "pitch", "heading"):
        x = getattr(e, name)
        out[f"max_{name}"] = float(np.abs(x[w]).max())
        att_rec.append(fc.recovery_s(e.t, x, a + d, 2 * np.percentile(np.abs(x[pre]), 95)))
    out["att_rec"] = float(np.max(att_rec))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=None, help="s (default: the whole drive)")
    ap.add_argument("--outage-at", type=float, default=900.0, help="outage start, s")
    ap.add_argument("--skip-outage", action="store_true")
    args = ap.parse_args()
    base = load_config()
    rec = fc.simulate("drive", args.seed, args.duration, base)
    truth = rec.channels[channels.TRUTH]
    dur = float(rec.metadata["simulation"]["duration_s"])
    n_imu, n_gnss = len(rec.channels[channels.IMU]), len(rec.channels[channels.GNSS])
    print(f"data: simulated drive, seed {args.seed}, {dur:.0f} s, {n_imu} IMU samples at 200 Hz, "
          f"{n_gnss} GNSS fixes")
    errs = rec.metadata["simulation.errors"]
    print(f"drawn sensor errors: gyro bias {errs['gyro_bias_at_start_dph']} deg/h, "
          f"scale {errs['gyro_scale_error_ppm']} ppm; accel bias {errs['accel_bias_mg']} mg")
    config = copy.deepcopy(base)
    init, how = fc.initial_state(rec, config)
    print(f"initial state: {how}")
    t_eval = init.time_s + 300.0

    print("\nGNSS throughout (after the first 300 s; attitude while moving):")
    previous = {"ins_gnss": {"consider_gnss_correlated_error": False, "imu_body_misalignment_mrad": 0.0}}
    gnss_states = {"ins_gnss": {"estimate_gnss_bias": True, "position_psd_m2ps": 0.001}}
    for label, over in (("full (default; auto: ground, NHC)", {"ins_gnss": {}}),
                        ("full, vehicle air (no NHC)", {"ins_gnss": {"vehicle": "air"}}),
                        ("full, GNSS error states + position PSD 0.001 (NHC)", gnss_states),
                        ("full, no consider terms = previous defaults (NHC)", previous)):
        cfg = copy.deepcopy(config)
        cfg["ins_gnss"].update(over["ins_gnss"])
        cfg["sensors"]["gyro"].update(over.get("gyro", {}))
        cfg["sensors"]["accel"].update(over.get("accel", {}))
        mode = InsGnssMode(cfg, init, "full", smooth=True, metadata=rec.metadata)
        sol, _ev, wall = fc.run(mode, rec, init.time_s)
        n = len(sol)
        e = fc.errors(sol, truth)
        nom = _nominal(e, t_eval)
        sm = fc.smoothed(mode, sol)
        noms = _nominal(fc.errors(sm, truth), t_eval)
        md = mode.metadata()
        print(f"  {label} forward : horizontal p95 {nom['p95']:.3f} m (target <= 0.6); "
              f"STD roll {nom['roll_std']:.4f} "
              f"pitch {nom['pitch_std']:.4f} heading {nom['heading_std']:.4f} deg "
              "(targets 0.011 / 0.011 / 0.08);\n"
              f"      mean roll {nom['roll_mean']:+.4f} pitch {nom['pitch_mean']:+.4f} "
              f"heading {nom['heading_mean']:+.4f} deg")
        print(f"  {label} smoothed: horizontal p95 {noms['p95']:.3f} m (target <= 0.4); STD roll "
              f"{noms['roll_std']:.4f} pitch {noms['pitch_std']:.4f} heading {noms['heading_std']:.4f} deg")
        mean, lo, hi, cnt = _nees(sol, e, t_eval)
        print(f"      NEES (6 dof, diagonal, every 10 s, {cnt} samples): mean {mean:.2f}, "
              f"95 % bounds [{lo:.2f}, {hi:.2f}] -> {'inside' if lo <= mean <= hi else 'OUTSIDE'}")
        print(f"      vehicle {md['vehicle']}; final gyro bias {md['gyro_bias_final_dph']} deg/h, "
              f"scale {md['gyro_scale_final_ppm']} ppm; "
              f"accel {md['acc_bias_final_mg']} mg; rejected pos/vel "
              f"{md['gnss_position_rejected']}/{md['gnss_velocity_rejected']}; smoother "
              f"{md['smoother_epochs']} epochs, {md['smoother_stored_mb']} MB stored")
        print(f"      mode throughput (forward + smoother storage, machine shared): "
              f"{n / wall:,.0f} IMU samples/s")

    if args.skip_outage:
        return
    a, d = init.time_s + args.outage_at, 60.0
    print(f"\n60 s GNSS outage from t = {a:.0f} s (true speed there {np.interp(a, e.t, e.speed):.1f} m/s):")
    cases = [("paper", "paper", False, {}), ("full, air (no NHC)", "full", False, {"vehicle": "air"}),
             ("full (NHC)", "full", False, {}),
             ("full (NHC), GNSS states", "full", False, gnss_states["ins_gnss"]),
             ("full, air, smooth", "full", True, {"vehicle": "air"}),
             ("full (NHC), smooth", "full", True, {})]
    for label, est, smooth, over in cases:
        cfg = copy.deepcopy(config)
        cfg["ins_gnss"].update(over)
        m = InsGnssMode(cfg, init, est, smooth=smooth, metadata=rec.metadata)
        s, _ev, _w = fc.run(m, rec, init.time_s, outages=[(a, d)])
        if smooth:
            s = fc.smoothed(m, s)
        o = _outage(fc.errors(s, truth), a, d)
        print(f"  {label:24s} max horizontal {o['max_h']:8.2f} m; max roll {o['max_roll']:.3f} pitch "
              f"{o['max_pitch']:.3f} heading {o['max_heading']:.3f} deg; "
              f"recovery position {o['pos_rec']:.2f} s, attitude {o['att_rec']:.2f} s")


if __name__ == "__main__":
    main()
