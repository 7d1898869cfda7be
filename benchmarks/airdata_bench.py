"""Accuracy of the air data computer on a simulated flight (issue 4).

Run: ``.venv/bin/python -m benchmarks.airdata_bench [--seed N]``.

Data: a flight profile made here (standard atmosphere, no wind, TAS along the flight path):
60 s on the ground, 40 s take-off roll to 75 m/s TAS, climb at 10 m/s to 3000 m, a level
cruise at 140 m/s TAS with four altitude changes of +-300 m at 15 m/s (vertical acceleration
up to 2 m/s^2 in the push-overs), descent at -8 m/s, landing, 60 s on the ground.  Static
and total pressures from the standard atmosphere and the compressible pitot relation,
through the 20 ms first-order lag of the pressure lines, plus the quartz transducers' bias
and white noise from ``sensors.air`` (stated in the output); total temperature with recovery
factor 1 plus 0.2 K noise.  Errors: IAS against the true IAS (only where IAS > 30 m/s: an
airspeed indicator is not used below that), vertical speed against d/dt of the geometric
height, airborne only.  2 sigma is reported as 2 x RMS (bias included) and as the 95.45th
percentile of |error|.  Paper: IAS <= 3.5 km/h, vertical speed <= 0.4 m/s (2 sigma).

Second part: the simulator's maneuvering flight (``kinsreplay.sim.recording.simulate("flight")``:
take-off, turns, roll, a loop with up to 4 g, dive, landing; its own transducer errors, wind,
the day's atmosphere), errors where IAS > 30 m/s.  Rows "+INS" / "INS-aided" feed the loop
with a vertical acceleration (the truth plus a 1 mg bias and 0.05 m/s^2 white noise, standing
in for the inertial solution), the baro-inertial complementary form of ``nav/vertical.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.signal import lfilter

from kinsreplay.channels import AIR, empty_records
from kinsreplay.config import load_config
from kinsreplay.nav import airdata as ad
from kinsreplay.nav import atmosphere as atm

INS_ACC_BIAS = 0.01     #: vertical-acceleration bias of the inertial aiding, m/s^2 (1 mg)
INS_ACC_NOISE = 0.05    #: its white noise per air sample, m/s^2


def smooth_steps(t: np.ndarray, knots: list[tuple[float, float]], ramp_s: float) -> np.ndarray:
    """Piecewise-constant value with raised-cosine ramps of ``ramp_s`` at each knot (time, new value)."""
    out = np.full(t.shape, knots[0][1])
    prev = knots[0][1]
    for tk, vk in knots[1:]:
        x = np.clip((t - tk) / ramp_s, 0.0, 1.0)
        out = out + (vk - prev) * 0.5 * (1.0 - np.cos(np.pi * x))
        prev = vk
    return out


def flight_profile(fs: float) -> dict[str, np.ndarray]:
    """Time (s), geometric height (m), vertical speed (m/s), TAS (m/s), on-ground mask."""
    t = np.arange(0.0, 1900.0, 1.0 / fs)
    vz = smooth_steps(t, [(0.0, 0.0), (100.0, 10.0), (400.0, 0.0),
                          (600.0, 15.0), (620.0, 0.0), (800.0, -15.0), (820.0, 0.0),
                          (1000.0, 15.0), (1020.0, 0.0), (1200.0, -15.0), (1220.0, 0.0),
                          (1400.0, -8.0), (1775.0, 0.0)], ramp_s=12.0)
    h = 150.0 + np.concatenate([[0.0], np.cumsum(0.5 * (vz[1:] + vz[:-1]) / fs)])
    tas = smooth_steps(t, [(0.0, 0.0), (60.0, 75.0), (420.0, 140.0), (1400.0, 80.0),
                           (1790.0, 0.0)], ramp_s=40.0)
    return {"t": t, "h": h, "vz": vz, "tas": tas, "ground": (t < 100.0) | (t > 1790.0)}


def simulate_air(p: dict[str, np.ndarray], sensors: dict, rng: np.random.Generator,
                 fs: float) -> np.ndarray:
    """``/air`` records for the profile, with the transducers' lag, bias and noise."""
    H = atm.geometric_to_geopotential(p["h"])
    ps_true = atm.pressure(H)
    T = atm.temperature(H)
    mach = p["tas"] / atm.speed_of_sound(T)
    pt_true = ad.total_pressure(mach, ps_true)
    alpha = 1.0 - np.exp(-1.0 / (fs * sensors["lag_s"]))

    def lag(x: np.ndarray) -> np.ndarray:
        return lfilter([alpha], [1.0, alpha - 1.0], x, zi=[x[0] * (1.0 - alpha)])[0]

    n = len(p["t"])
    rec = empty_records(AIR, len(p["t"]))
    rec["time_s"] = p["t"]
    rec["p_static_pa"] = lag(ps_true) + sensors["static_bias_pa"] \
        + sensors["static_noise_pa"] * rng.standard_normal(n)
    rec["p_total_pa"] = lag(pt_true) + sensors["total_bias_pa"] * rng.choice([-1.0, 1.0]) \
        + sensors["total_noise_pa"] * rng.standard_normal(n)
    rec["t_air_k"] = T * (1.0 + 0.2 * mach**2) + sensors["temp_noise_k"] * rng.standard_normal(n)
    return rec


def two_sigma(err: np.ndarray) -> tuple[float, float, float]:
    e = err[np.isfinite(err)]
    rms = float(np.sqrt(np.mean(e**2)))
    return 2.0 * rms, float(np.percentile(np.abs(e), 95.45)), float(np.max(np.abs(e)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    cfg = load_config()
    sensors = cfg["sensors"]["air"]
    fs = sensors["rate_hz"]
    rng = np.random.default_rng(args.seed)
    prof = flight_profile(fs)
    air = simulate_air(prof, sensors, rng, fs)
    H = atm.geometric_to_geopotential(prof["h"])
    ias_true = ad.indicated_airspeed(ad.total_pressure(prof["tas"] / atm.speed_of_sound(atm.temperature(H)),
                                                      atm.pressure(H)) - atm.pressure(H))
    print("air data benchmark: simulated flight, standard atmosphere, no wind, "
          f"{len(air)} samples at {fs:.0f} Hz ({prof['t'][-1] / 60:.1f} min), seed {args.seed}")
    print(f"  transducers: static bias {sensors['static_bias_pa']} Pa, "
          f"noise {sensors['static_noise_pa']} Pa; "
          f"total bias +-{sensors['total_bias_pa']} Pa, noise {sensors['total_noise_pa']} Pa; "
          f"line lag {sensors['lag_s'] * 1000:.0f} ms; temperature noise {sensors['temp_noise_k']} K")
    print("  profile: climb 10 m/s to 3 km, four +-300 m steps at 15 m/s (12 s ramps, up to 2 m/s^2), "
          "descent -8 m/s; TAS up to 140 m/s")
    airborne = ~prof["ground"]
    maneuver = np.zeros(len(air), dtype=bool)
    for t0 in (100, 400, 600, 620, 800, 820, 1000, 1020, 1200, 1220, 1400, 1775):
        maneuver |= (prof["t"] >= t0) & (prof["t"] < t0 + 20.0)
    print(f"  {'vz filter':<28} {'IAS 2sig km/h':>14} {'vz 2xRMS':>9} {'vz p95.45':>9} {'vz max':>7} "
          f"{'steady p95':>10} {'lag':>8} {'noise@3km':>9} {'wall ms':>8}")
    acc_true = np.gradient(prof["vz"], prof["t"])
    ins_acc = acc_true + INS_ACC_BIAS + INS_ACC_NOISE * rng.standard_normal(len(acc_true))
    for order, omega, aided in ((2, 0.8, False), (2, 1.5, False), (3, 1.0, False), (3, 1.5, False),
                                (3, 2.0, False), (3, 2.5, False), (3, 0.5, True)):
        c = load_config(overrides={"airdata": {"vz_filter_order": order, "vz_bandwidth_rad_s": omega}})
        comp = ad.AirDataComputer(c)
        t0 = time.perf_counter()
        blocks = [comp.process(air[s], ins_acc[s] if aided else None)
                  for s in np.array_split(np.arange(len(air)), 20)]
        wall = (time.perf_counter() - t0) * 1e3
        out = np.concatenate(blocks)
        fast = airborne & (ias_true > 30.0)
        ias_2s, ias_p, _ = two_sigma(out["ias_mps"][fast] - ias_true[fast])
        err_vz = out["vz_mps"] - prof["vz"]
        vz_2s, vz_p, vz_max = two_sigma(err_vz[airborne])
        _, vz_steady, _ = two_sigma(err_vz[airborne & ~maneuver])
        f = comp.vz_filter
        sigma_h = sensors["static_noise_pa"] / (float(atm.density(3000.0)) * atm.G0)
        lag_unit = "s" if order == 2 else "s^2"
        label = f"order {order}, omega {omega} rad/s" + (" +INS" if aided else "")
        print(f"  {label:<28} {ias_2s * 3.6:>14.3f} {vz_2s:>9.3f} {vz_p:>9.3f} {vz_max:>7.2f} "
              f"{vz_steady:>10.3f} "
              f"{f.lag_s():>5.2f} {lag_unit:<3}{f.noise_std(sigma_h, 1 / fs):>8.3f} {wall:>8.1f}")
    simulator_flight(args.seed)
    print("  targets: IAS 2 sigma <= 1.75 km/h (paper 3.5), vertical speed 2 sigma <= 0.2 m/s (paper 0.4)")
    print(f"  +INS / INS-aided: the inertial vertical acceleration as loop input (bias {INS_ACC_BIAS} m/s^2, "
          f"noise {INS_ACC_NOISE} m/s^2 per sample)")
    print("  lag: speed error per m/s^2 of vertical acceleration (order 2) or per m/s^3 of jerk (order 3); "
          "'steady p95' excludes the 20 s after each change of vertical speed")


def simulator_flight(seed: int) -> None:
    """The same figures on the simulator's maneuvering flight (``kins-replay simulate flight``)."""
    from kinsreplay.channels import AIR as AIR_TOPIC
    from kinsreplay.sim.pressure import true_air
    from kinsreplay.sim.recording import PITOT, simulate

    cfg = load_config()
    rec = simulate("flight", cfg, seed=seed)
    air = rec.channels[AIR_TOPIC]
    truth = rec.trajectory.states(air["time_s"])
    ps, pt, _ = true_air(truth, cfg, PITOT["flight"])
    ias_true = ad.indicated_airspeed(pt - ps)
    vz_true = -truth.v_ned[:, 2]
    fast = ias_true > 30.0
    acc = np.gradient(vz_true, air["time_s"])
    print(f"  simulator flight (kinsreplay.sim, seed {seed}): {len(air)} samples, "
          f"{air['time_s'][-1] / 60:.1f} min, vertical acceleration up to {np.max(np.abs(acc)):.1f} m/s^2, "
          f"IAS up to {np.max(ias_true):.0f} m/s")
    rng = np.random.default_rng(seed + 100)
    ins_acc = acc + INS_ACC_BIAS + INS_ACC_NOISE * rng.standard_normal(len(acc))
    for order, omega, aided in ((3, 1.5, False), (3, 2.0, False), (2, 1.5, False), (3, 0.5, True)):
        c = load_config(overrides={"airdata": {"vz_filter_order": order, "vz_bandwidth_rad_s": omega}})
        comp = ad.AirDataComputer(c)
        out = np.concatenate([comp.process(air[s], ins_acc[s] if aided else None)
                              for s in np.array_split(np.arange(len(air)), 10)])
        ias_2s, _, _ = two_sigma(out["ias_mps"][fast] - ias_true[fast])
        err = out["vz_mps"][fast] - vz_true[fast]
        vz_2s, vz_p, vz_max = two_sigma(err)
        calm = fast & (np.abs(acc) < 0.5)
        _, vz_calm, _ = two_sigma(out["vz_mps"][calm] - vz_true[calm])
        label = f"order {order}, omega {omega} rad/s" + (", INS-aided" if aided else "")
        print(f"    {label:<36} IAS 2sig {ias_2s * 3.6:.3f} km/h; vz 2xRMS {vz_2s:.3f}, "
              f"p95.45 {vz_p:.3f}, max {vz_max:.2f} m/s; |a_z| < 0.5 m/s^2: p95.45 {vz_calm:.3f}")


if __name__ == "__main__":
    main()
