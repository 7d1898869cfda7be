"""Baro-inertial (the paper's Algorithm 2) vs relay-corrected autonomous mode on a flight.

Run as ``.venv/bin/python -m benchmarks.filter_baro_inertial [--seed N] [--duration S]``.

Data: G's simulated maneuvering flight (``kinsreplay.sim.recording.simulate("flight")``: the
KINS sensor errors of sensors.toml -- see ``benchmarks/filter_common.py`` -- plus wind 8 m/s
aloft, angle of attack 4 deg per g, sideslip 2 deg per g, pressure transducer noise 2 Pa and
bias 5 Pa); both modes start from B's stationary alignment on the runway and get the same
``/imu``, ``/air`` and ``/mag``; errors against ``/truth`` while airborne (TAS above
``baro_inertial.min_tas_mps``, |pitch| < 60 deg).  Runs: the relay-corrected autonomous mode,
the paper-faithful baro-inertial filter (TAS along body x), the same with the optional
angle-of-attack model set to the simulated aircraft's lift curve (``simulation.flight.aoa_*``),
and the "best" variants with the optional wind states (``baro_inertial.estimate_wind``; the
final wind estimate is printed against the simulated wind aloft).
Printed: mean (signed, the paper's "mathematical expectation")
and STD of roll and pitch errors for each mode and their ratios (the paper reports 2.3-6.3x
smaller means and 2.5-6.5x smaller STDs; the target here is >= 3x on every channel), and the
baro-inertial height error.
"""

from __future__ import annotations

import argparse
import copy

import numpy as np

from benchmarks import filter_common as fc
from kinsreplay import channels
from kinsreplay.config import load_config
from kinsreplay.nav.baro_inertial import BaroInertialMode


def _run_with_mag(mode, rec, start_s: float, block_s: float = 10.0) -> np.ndarray:
    imu = rec.channels[channels.IMU]
    imu = imu[imu["time_s"] > start_s]
    others = {k: rec.channels[k][rec.channels[k]["time_s"] > start_s] for k in (channels.AIR, channels.MAG)}
    edges = np.arange(start_s, imu["time_s"][-1] + block_s, block_s)
    ii = np.searchsorted(imu["time_s"], edges, side="right")
    idx = {k: np.searchsorted(v["time_s"], edges, side="right") for k, v in others.items()}
    sols = []
    for b in range(len(edges) - 1):
        if ii[b] == ii[b + 1]:
            continue
        aids = {k: v[idx[k][b]:idx[k][b + 1]] for k, v in others.items()}
        res = mode.step_block(imu[ii[b]:ii[b + 1]], aids)
        sols.append(res.records[channels.NAV_SOLUTION])
    mode.finish()
    return np.concatenate(sols)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=None, help="s (default: the whole flight)")
    args = ap.parse_args()
    config = load_config()
    rec = fc.simulate("flight", args.seed, args.duration, config)
    truth = rec.channels[channels.TRUTH]
    dur = float(rec.metadata["simulation"]["duration_s"])
    print(f"data: simulated flight, seed {args.seed}, {dur:.0f} s; "
          f"gyro bias {rec.metadata['simulation.errors']['gyro_bias_at_start_dph']} deg/h")
    init, how = fc.initial_state(rec, copy.deepcopy(config))
    print(f"initial state: {how}")
    from kinsreplay.nav.autonomous import AutonomousMode

    # the variant with the angle-of-attack model configured with the simulated aircraft's lift curve
    aoa_cfg = copy.deepcopy(config)
    fl = config["simulation"]["flight"]
    aoa_cfg["baro_inertial"].update({"aoa_per_g_deg": fl["aoa_per_g_deg"],
                                     "aoa_zero_lift_deg": fl["aoa_zero_lift_deg"],
                                     "aoa_ref_speed_mps": fl["aoa_ref_speed_mps"]})
    wind_cfg = copy.deepcopy(config)
    wind_cfg["baro_inertial"]["estimate_wind"] = True
    wind_aoa_cfg = copy.deepcopy(aoa_cfg)
    wind_aoa_cfg["baro_inertial"]["estimate_wind"] = True
    frm = np.radians(fl["wind_from_deg"])
    print(f"simulated wind aloft: N {-fl['wind_speed_mps'] * np.cos(frm):+.2f}, "
          f"E {-fl['wind_speed_mps'] * np.sin(frm):+.2f} m/s (turbulence {fl['turbulence_mps']} m/s)")
    results = {}
    for name, mode in (("autonomous", AutonomousMode(config, init, date=rec.start_utc)),
                       ("baro-inertial", BaroInertialMode(config, init)),
                       ("baro+aoa", BaroInertialMode(aoa_cfg, init)),
                       ("baro+wind", BaroInertialMode(wind_cfg, init)),
                       ("baro+wind+aoa", BaroInertialMode(wind_aoa_cfg, init))):
        sol = _run_with_mag(mode, rec, init.time_s)
        results[name] = (sol, fc.errors(sol, truth))
        md = mode.metadata()
        if "wind_final_mps" in md:
            print(f"  {name}: final wind estimate N, E {md['wind_final_mps']} "
                  f"+- {md['wind_final_std_mps']} m/s")
    # airborne: true speed above the air-velocity threshold
    e_b = results["baro-inertial"][1]
    pitch_true = np.interp(e_b.t, truth["time_s"], truth["pitch_rad"])
    air = (e_b.speed > config["baro_inertial"]["min_tas_mps"]) & (np.abs(pitch_true) < np.radians(60.0))
    print(f"evaluated while airborne, |pitch| < 60 deg (roll undefined near the vertical of a loop): "
          f"{air.sum() / 50.0:.0f} s of truth at 50 Hz")
    stats = {}
    for name, (_sol, e) in results.items():
        stats[name] = {ax: (float(np.mean(getattr(e, ax)[air])), float(np.std(getattr(e, ax)[air])))
                       for ax in ("roll", "pitch")}
        s = stats[name]
        print(f"  {name:14s} roll mean {s['roll'][0]:+.3f} STD {s['roll'][1]:.3f} deg; "
              f"pitch mean {s['pitch'][0]:+.3f} STD {s['pitch'][1]:.3f} deg; "
              f"height error RMS {np.sqrt(np.mean(e.down[air] ** 2)):.1f} m")
    a = stats["autonomous"]
    for other in ("baro-inertial", "baro+aoa", "baro+wind", "baro+wind+aoa"):
        b = stats[other]
        for ax in ("roll", "pitch"):
            r_mean = abs(a[ax][0]) / max(abs(b[ax][0]), 1e-9)
            print(f"  ratio autonomous / {other}, {ax}: |mean| {r_mean:.1f}x, "
                  f"STD {a[ax][1] / max(b[ax][1], 1e-9):.1f}x (target >= 3x)")


if __name__ == "__main__":
    main()
