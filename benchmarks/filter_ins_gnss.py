"""INS/GNSS filter accuracy on the simulated KINS drive: forward, smoothed, 60 s outage.

Run as ``.venv/bin/python -m benchmarks.filter_ins_gnss [--seed N] [--duration S] [--outage-at S]
[--outages N] [--outage-spacing S] [--white-gnss] [--real-car] [--main-cases]
[--set KEY=VALUE ...]`` (``--set``: an ``ins_gnss`` key for every run, e.g.
``nhc_pitch_per_g_deg=0``; ``--real-car``: the simulated car's body slips off its track, see
:data:`REAL_CAR`; ``--main-cases``: fewer runs).  The README figures: ``--seed 1|2|3
--outages 5`` with and without ``--white-gnss``.

Two GNSS conditions: the default simulation (1.5 m / 3 m white position noise **plus** a 0.3 m,
100 s Gauss-Markov error per axis) and, with ``--white-gnss``, the issue's own conditions (white
GNSS noise only: ``sensors.gnss.pos_corr_sigma_m = 0`` in the simulation and in the filter's
sensor specification; nothing else changes, the random draws are the same).  On the default
simulation the script also prints the floor the correlated error sets: the horizontal p95 of
the realised Gauss-Markov error alone (the same seed simulated once more with the white parts
set to zero), which a filter that does not estimate it follows.

Data and initial state: see ``benchmarks/filter_common.py`` (G's simulated drive, the KINS
sensor errors of sensors.toml, errors against /truth).  Figures printed:

* full estimator, forward, GNSS throughout: horizontal position p95, roll/pitch/heading STD
  while moving (true speed > 1 m/s), after the first 300 s (targets p95 <= 0.6 m, roll/pitch
  STD <= 0.011 deg, heading STD <= 0.08 deg); the same with ``--smooth`` (target p95 <= 0.4 m);
* average NEES of (north, east, down, roll, pitch, heading) from the filter's own 1-sigma
  fields (diagonal approximation), sampled every 10 s, against its 95 % chi-square bounds (the
  bounds assume independent samples; the GNSS error is correlated over 100 s, so a single run
  scatters more than they say), also per component; runs: the defaults (GNSS error states;
  vehicle "auto" = ground here: NHC on), the same as an "air" vehicle (no NHC), the previous
  default (no GNSS error states, the correlated error as a consider term), GNSS states with a
  position random walk, and the older defaults (no consider terms) for comparison;
* 60 s GNSS outages (one at ``--outage-at``, or ``--outages N`` every ``--outage-spacing`` s):
  max horizontal error and max roll/pitch/heading error in each, position and attitude
  recovery times (DESIGN.md definition; position also against twice the run's own p95 with
  GNSS, see ``_outage``) for paper, full, full as an "air" vehicle (no NHC), full without GNSS
  states, full + smoother (targets <= 3 m forward, <= 1 m smoothed, position recovery <= 1 s,
  attitude <= 10 s), and the medians when there are several;
* the filter's own roll/pitch 1-sigma (RMS while moving, without the consider term) beside the
  measured STD: when they agree the filter is at the information limit of its measurements;
* the filter's own throughput (IMU samples per second of wall time inside the mode).
"""

from __future__ import annotations

import argparse
import copy
import tomllib

import numpy as np

from benchmarks import filter_common as fc
from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.nav.ins_gnss import InsGnssMode
from kinsreplay.nav.kalman import chi2_mean_bounds

#: --real-car: tyre slip of a passenger car (body sideslip about -1 deg at 0.5 g, sign aside)
#: and centimetre-per-second suspension and road motion, lateral and vertical
REAL_CAR = {"sideslip_per_g_deg": 2.0, "body_wander_mps": 0.03}


def _nominal(e: fc.Errors, t_from: float) -> dict[str, float]:
    sel = e.t > t_from
    mv = sel & (e.speed > 1.0)
    return {"p95": float(np.percentile(e.hor[sel], 95)), "roll_std": float(np.std(e.roll[mv])),
            "pitch_std": float(np.std(e.pitch[mv])), "heading_std": float(np.std(e.heading[mv])),
            "roll_mean": float(np.mean(e.roll[mv])), "pitch_mean": float(np.mean(e.pitch[mv])),
            "heading_mean": float(np.mean(e.heading[mv]))}


def _own_level_sigma(sol: np.ndarray, e: fc.Errors, t_from: float, mounting_rad: float) -> float:
    """RMS while moving of the filter's own roll and pitch 1-sigma (deg), the consider term
    (IMU-to-body misalignment, added in quadrature to the outputs) taken out again."""
    ts = sol["time_s"]
    sel = (e.t > t_from) & (e.speed > 1.0)
    iso = np.searchsorted(ts, e.t[sel] - 1e-6)
    v = [np.maximum(sol[f][iso] ** 2 - mounting_rad ** 2, 0.0) for f in ("roll_std_rad", "pitch_std_rad")]
    return float(np.sqrt(np.mean(np.concatenate(v)))) / fc.DEG


def _corr_floor(base: dict, seed: int, duration: float | None, t_from: float) -> float:
    """Horizontal p95 (m) after ``t_from`` of the realised time-correlated GNSS position error
    alone: the same seed simulated with the white position noise set to zero."""
    from kinsreplay.nav.earth import radii

    cfg = copy.deepcopy(base)
    cfg["sensors"]["gnss"]["pos_noise_h_m"] = 0.0
    cfg["sensors"]["gnss"]["pos_noise_v_m"] = 0.0
    rec = fc.simulate("drive", seed, duration, cfg)
    g = rec.channels[channels.GNSS]
    tr = rec.channels[channels.TRUTH]
    idx = np.clip(np.searchsorted(tr["time_s"], g["time_s"] - 1e-6), 0, len(tr) - 1)
    ok = (np.abs(tr["time_s"][idx] - g["time_s"]) < 1e-6) & (g["time_s"] > t_from)
    g, t = g[ok], tr[idx[ok]]
    rr = np.array([radii(x) for x in t["lat_rad"]])
    dn = (g["lat_rad"] - t["lat_rad"]) * (rr[:, 0] + t["alt_m"])
    de = (g["lon_rad"] - t["lon_rad"]) * (rr[:, 1] + t["alt_m"]) * np.cos(t["lat_rad"])
    return float(np.percentile(np.hypot(dn, de), 95))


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
    terms = [(err / sd) ** 2 for err, sd in comps]
    nees = sum(terms)
    lo, hi = chi2_mean_bounds(6, len(nees), 0.95)
    return float(np.mean(nees)), lo, hi, len(nees), [float(np.mean(x)) for x in terms]


def _outage(e: fc.Errors, a: float, d: float, t_from: float,
            all_outages: list[tuple[float, float]]) -> dict[str, float]:
    """Figures of the outage (a, d): maxima inside it; recovery times by the DESIGN.md
    definition (threshold twice the p95 over the 60 s before the outage) and, beside it, against
    twice the run's own p95 with GNSS (after ``t_from``, outside every outage and the 60 s after
    each): the 60 s before one outage are a small sample of an error correlated over 100 s, so
    that threshold scatters with the outage's position (0.24-1.25 m on seeds 1-3)."""
    w = (e.t >= a) & (e.t <= a + d)
    pre = (e.t >= a - 60.0) & (e.t < a)
    nominal = e.t > t_from
    for a2, d2 in all_outages:
        nominal &= ~((e.t >= a2) & (e.t < a2 + d2 + 60.0))
    out = {"max_h": float(e.hor[w].max()), "pos_thr": float(2 * np.percentile(e.hor[pre], 95)),
           "run_thr": float(2 * np.percentile(e.hor[nominal], 95))}
    out["end_h"] = float(np.interp(a + d, e.t, e.hor))
    out["pos_rec"] = fc.recovery_s(e.t, e.hor, a + d, out["pos_thr"])
    out["pos_rec_run"] = fc.recovery_s(e.t, e.hor, a + d, out["run_thr"])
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
    ap.add_argument("--outages", type=int, default=1,
                    help="number of 60 s outages, every --outage-spacing s from --outage-at (default 1)")
    ap.add_argument("--outage-spacing", type=float, default=300.0, help="s between outage starts")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override an ins_gnss key for every run (TOML value), e.g. nhc_pitch_per_g_deg=0")
    ap.add_argument("--white-gnss", action="store_true",
                    help="the issue's conditions: white GNSS position noise only (pos_corr_sigma_m = 0)")
    ap.add_argument("--real-car", action="store_true",
                    help="a car whose body is not exactly on its track: simulation.drive."
                         f"sideslip_per_g_deg = {REAL_CAR['sideslip_per_g_deg']} and "
                         f"body_wander_mps = {REAL_CAR['body_wander_mps']}")
    ap.add_argument("--main-cases", action="store_true",
                    help="only the default and 'air' runs with GNSS, and paper / full / full smoothed "
                         "in the outages")
    args = ap.parse_args()
    base = load_config()
    if args.white_gnss:
        base["sensors"]["gnss"]["pos_corr_sigma_m"] = 0.0
    if args.real_car:
        base["simulation"]["drive"].update(REAL_CAR)
        print(f"car body off its track (--real-car): {REAL_CAR}")
    for item in args.set:
        key, _, value = item.partition("=")
        base["ins_gnss"][key.strip()] = tomllib.loads(f"v = {value}")["v"]
        print(f"ins_gnss.{key.strip()} = {base['ins_gnss'][key.strip()]!r} (--set)")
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
    sn = base["sensors"]["gnss"]
    white_sigma, gnss_rate = float(sn["pos_noise_h_m"]), float(sn["rate_hz"])
    if args.white_gnss:
        print(f"GNSS: white noise only ({sn['pos_noise_h_m']} m / {sn['pos_noise_v_m']} m, "
              f"{sn['vel_noise_mps']} m/s; --white-gnss: the issue's conditions)")
    else:
        floor = _corr_floor(base, args.seed, args.duration, t_eval)
        print(f"GNSS: white {sn['pos_noise_h_m']} m / {sn['pos_noise_v_m']} m + Gauss-Markov "
              f"{sn['pos_corr_sigma_m']} m / {sn['pos_corr_time_s']:g} s, {sn['vel_noise_mps']} m/s; "
              f"horizontal p95 of the realised correlated error alone after 300 s: {floor:.3f} m "
              f"(expected 2.45 x {sn['pos_corr_sigma_m']} = {2.45 * sn['pos_corr_sigma_m']:.2f} m)")

    print("\nGNSS throughout (after the first 300 s; attitude while moving):")
    previous = {"ins_gnss": {"estimate_gnss_bias": False}}
    older = {"ins_gnss": {"estimate_gnss_bias": False, "consider_gnss_correlated_error": False,
                          "imu_body_misalignment_mrad": 0.0}}
    gnss_states = {"ins_gnss": {"position_psd_m2ps": 0.001}}
    throughout = [("full (default: GNSS error states; auto: ground, NHC)", {"ins_gnss": {}}),
                  ("full, vehicle air (no NHC)", {"ins_gnss": {"vehicle": "air"}}),
                  ("full, no GNSS error states, consider term = previous default (NHC)", previous),
                  ("full, GNSS error states + position PSD 0.001 (NHC)", gnss_states),
                  ("full, no GNSS states, no consider terms = older defaults (NHC)", older)]
    for label, over in throughout[:2] if args.main_cases else throughout:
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
              f"      filter's own roll/pitch 1-sigma (RMS while moving, no consider term) "
              f"{_own_level_sigma(sol, e, t_eval, mode.mounting_std):.4f} deg;\n"
              f"      mean roll {nom['roll_mean']:+.4f} pitch {nom['pitch_mean']:+.4f} "
              f"heading {nom['heading_mean']:+.4f} deg")
        print(f"  {label} smoothed: horizontal p95 {noms['p95']:.3f} m (target <= 0.4); STD roll "
              f"{noms['roll_std']:.4f} pitch {noms['pitch_std']:.4f} heading {noms['heading_std']:.4f} deg")
        mean, lo, hi, cnt, per = _nees(sol, e, t_eval)
        print(f"      NEES (6 dof, diagonal, every 10 s, {cnt} samples): mean {mean:.2f}, "
              f"95 % bounds [{lo:.2f}, {hi:.2f}] -> {'inside' if lo <= mean <= hi else 'OUTSIDE'}; "
              "per component (1 expected) N/E/D/roll/pitch/heading " + " ".join(f"{v:.2f}" for v in per))
        print(f"      vehicle {md['vehicle']}; final gyro bias {md['gyro_bias_final_dph']} deg/h, "
              f"scale {md['gyro_scale_final_ppm']} ppm; "
              f"accel {md['acc_bias_final_mg']} mg; rejected pos/vel "
              f"{md['gnss_position_rejected']}/{md['gnss_velocity_rejected']}; smoother "
              f"{md['smoother_epochs']} epochs, {md['smoother_stored_mb']} MB stored")
        print(f"      mode throughput (forward + smoother storage, machine shared): "
              f"{n / wall:,.0f} IMU samples/s")

    if args.skip_outage:
        return
    d = 60.0
    outs = [(init.time_s + args.outage_at + k * args.outage_spacing, d) for k in range(args.outages)]
    outs = [(a, d) for a, d in outs if a + d + 10.0 < e.t[-1]]
    speeds = ", ".join(f"{np.interp(a, e.t, e.speed):.1f}" for a, _ in outs)
    print(f"\n{len(outs)} x 60 s GNSS outage from t = {', '.join(f'{a:.0f}' for a, _ in outs)} s "
          f"(true speed there {speeds} m/s); recovery by the DESIGN.md definition (fixes alone: the "
          f"median time in which averaging {gnss_rate:g} Hz fixes of {white_sigma} m white noise, "
          "without a prior, brings an error of 3 thresholds or more within the threshold) and, "
          "[in brackets], "
          "against twice the run's own p95 with GNSS:")
    cases = [("paper", "paper", False, {}), ("full, air (no NHC)", "full", False, {"vehicle": "air"}),
             ("full (NHC)", "full", False, {}),
             ("full (NHC), no GNSS states", "full", False, previous["ins_gnss"]),
             ("full (NHC), GNSS st.+PSD", "full", False, gnss_states["ins_gnss"]),
             ("full, air, smooth", "full", True, {"vehicle": "air"}),
             ("full (NHC), smooth", "full", True, {})]
    if args.main_cases:
        cases = [c for c in cases if c[0] in ("paper", "full (NHC)", "full (NHC), smooth")]
    for label, est, smooth, over in cases:
        cfg = copy.deepcopy(config)
        cfg["ins_gnss"].update(over)
        m = InsGnssMode(cfg, init, est, smooth=smooth, metadata=rec.metadata)
        s, _ev, _w = fc.run(m, rec, init.time_s, outages=outs)
        if smooth:
            s = fc.smoothed(m, s)
        es = fc.errors(s, truth)
        res = [_outage(es, a, d, t_eval, outs) for a, d in outs]
        for o in res:
            # the fixes-alone scale applies to a forward filter whose error at the outage's end is
            # well above the threshold (a smoother also uses the fixes after the recovery)
            alone = (f"fixes alone {fc.recovery_from_fixes_s(white_sigma, gnss_rate, o['pos_thr']):.1f} s"
                     if not smooth and o["end_h"] > 3.0 * o["pos_thr"] else "fixes alone -")
            print(f"  {label:26s} max horizontal {o['max_h']:8.2f} m; max roll {o['max_roll']:.3f} pitch "
                  f"{o['max_pitch']:.3f} heading {o['max_heading']:.3f} deg; recovery position "
                  f"{o['pos_rec']:.2f} s (threshold {o['pos_thr']:.2f} m, at the end {o['end_h']:.2f} m; "
                  f"{alone}) "
                  f"[{o['pos_rec_run']:.2f} s, {o['run_thr']:.2f} m], attitude {o['att_rec']:.2f} s")
        if len(res) > 1:
            med = {k: float(np.nanmedian([o[k] for o in res])) for k in res[0]}
            print(f"  {label:26s} MEDIAN of {len(res)}: max horizontal {med['max_h']:.2f} m; recovery "
                  f"position {med['pos_rec']:.2f} s [{med['pos_rec_run']:.2f} s], "
                  f"attitude {med['att_rec']:.2f} s")


if __name__ == "__main__":
    main()
