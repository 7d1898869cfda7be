"""Simulator speed and truth accuracy: ``python -m benchmarks.sim_bench [--minutes M] [--flight]
[--allan-hours H]``.

Data: the default ``drive`` scenario (the Arzamas road test, repeated laps if longer) with
the default KINS sensor set, seed 0; optionally the scripted flight too.  Measures the wall
time of each stage of ``kinsreplay.sim.recording.simulate`` for a drive of ``--minutes``
(default 60; target: well under a minute for one hour), then writing the MCAP file, after a
warm-up run (numba compile excluded); then the perfect-IMU round trip: the exact increments
replayed through ``nav.strapdown.integrate`` over the first 20 minutes, the largest velocity,
attitude and position differences from the truth; with ``--allan-hours``, the Allan deviation
of the simulated x gyro's error on a static session at the default gyro configuration (constant
temperature) against the model's closed form.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from kinsreplay.config import load_config
from kinsreplay.nav.strapdown import increments_from_trajectory, integrate, make_state
from kinsreplay.sim._kernels import quat_mul_many
from kinsreplay.sim.recording import simulate, write_mcap


def _time_simulation(scenario: str, minutes: float | None) -> None:
    config = load_config()
    duration = None if minutes is None else 60.0 * minutes
    t0 = time.perf_counter()
    rec = simulate(scenario, config, seed=0, duration_s=duration)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, f"{scenario}.mcap")
        write_mcap(rec, path)
        size = os.path.getsize(path)
    t2 = time.perf_counter()
    n_imu = len(rec.channels["/imu"])
    end = rec.trajectory.end_s
    print(f"{scenario}: {end / 60:.1f} min simulated, {n_imu} IMU samples; simulate {t1 - t0:.2f} s "
          f"({n_imu / (t1 - t0):,.0f} IMU samples/s), write MCAP {t2 - t1:.2f} s, {size / 1e6:.1f} MB; "
          f"total {t2 - t0:.2f} s = {end / (t2 - t0):.0f} x real time")
    info = rec.metadata["simulation"]
    if "distance_m" in info:
        print(f"  distance {float(info['distance_m']) / 1000:.1f} km, laps {info['laps']}")


def _round_trip(scenario: str, seconds: float) -> None:
    config = load_config()
    rec = simulate(scenario, config, seed=0, duration_s=seconds, perfect=True)
    traj = rec.trajectory
    t = np.arange(0.0, traj.end_s, 0.005)
    s = traj.states(t)
    dtheta, dv = increments_from_trajectory(s.t, s.q_nb, s.v_ned, s.lat, s.lon, s.h)
    out = integrate(make_state(s.q_nb[0], s.v_ned[0], s.lat[0], s.lon[0], s.h[0]), dtheta, dv, np.diff(t))
    dvel = np.max(np.abs(out[:, 4:7] - s.v_ned[1:]))
    q_err = quat_mul_many(np.ascontiguousarray(s.q_nb[1:] * np.array([1.0, -1.0, -1.0, -1.0])),
                          np.ascontiguousarray(out[:, :4]))
    datt = np.max(2.0 * np.arcsin(np.minimum(np.linalg.norm(q_err[:, 1:], axis=1), 1.0)))
    dpos = max(np.max(np.abs(out[:, 7] - s.lat[1:])) * 6.36e6, np.max(np.abs(out[:, 9] - s.h[1:])))
    print(f"perfect-IMU round trip, {scenario} {traj.end_s / 60:.0f} min at 200 Hz: max |dv| {dvel:.2e} m/s, "
          f"max attitude {np.degrees(datt) * 3600:.2e} arcsec, max position {dpos:.2e} m")


def _allan(hours: float) -> None:
    """Allan deviation of the simulated gyro error on a static session at the default config
    (constant temperature), against the model: ARW N^2 / tau plus the Gauss-Markov in-run bias."""
    import math

    config = load_config(overrides={"simulation": {"thermal": {"warmup_rise_c": 0.0}}})
    seconds = 3600.0 * hours
    rec = simulate("static", config, seed=0, duration_s=seconds)
    ideal = simulate("static", config, seed=0, duration_s=seconds, perfect=True)
    g = config["sensors"]["gyro"]
    dt = 1.0 / g["rate_hz"]
    err = rec.channels["/imu"]["gyro_x"] - ideal.channels["/imu"]["gyro_x"]
    theta = np.concatenate([[0.0], np.cumsum(err) * dt])
    n_arw = math.radians(g["arw_dpsh"]) / 60.0
    sigma, tc = g["bias_instability_dph"] * math.pi / 180.0 / 3600.0, g["bias_corr_time_s"]
    print(f"Allan deviation of the x gyro error, {hours:g} h static at 200 Hz, constant temperature "
          f"(config: ARW {g['arw_dpsh']} deg/sqrt(h), Gauss-Markov {g['bias_instability_dph']} deg/h, "
          f"{tc:g} s):")
    print("   tau s   simulated deg/h   model deg/h   +-1 sigma of the estimate (non-overlapping bound)")
    for tau in (0.1, 1.0, 10.0, 100.0, 300.0, 1000.0):
        m = int(round(tau / dt))
        if 3 * m > err.size:
            break
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[: -2 * m]
        adev = math.sqrt(np.mean(d**2) / (2.0 * tau**2))
        x = tau / tc
        gm = 2 * sigma**2 * tc / tau * (1.0 - (3.0 - 4.0 * math.exp(-x) + math.exp(-2.0 * x)) / (2.0 * x))
        model = math.sqrt(n_arw**2 / tau + gm)
        k = 180.0 / math.pi * 3600.0
        spread = 1.0 / math.sqrt(2.0 * (seconds / tau - 1.0))
        print(f"  {tau:6g}   {adev * k:15.3f}   {model * k:11.3f}   {100 * spread:.0f} %")
    print(f"  ARW read at tau = 1 s: {adev_at(theta, dt, 1.0) * 60.0 * 180.0 / math.pi:.3f} deg/sqrt(h)")


def adev_at(theta: np.ndarray, dt: float, tau: float) -> float:
    """Overlapping Allan deviation at ``tau`` from the integrated signal ``theta``."""
    m = int(round(tau / dt))
    d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[: -2 * m]
    return float(np.sqrt(np.mean(d**2) / (2.0 * tau**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="drive length, minutes")
    parser.add_argument("--flight", action="store_true", help="also time the scripted flight")
    parser.add_argument("--allan-hours", type=float, default=0.0,
                        help="also print the gyro Allan deviation of a static session this long")
    args = parser.parse_args()
    simulate("drive", load_config(), seed=0, duration_s=20.0)   # warm-up: numba compile, imports
    _time_simulation("drive", args.minutes)
    if args.flight:
        _time_simulation("flight", None)
    _round_trip("drive", 1200.0)
    if args.allan_hours > 0:
        _allan(args.allan_hours)


if __name__ == "__main__":
    main()
