"""Strapdown mechanization throughput: ``python -m benchmarks.strapdown_bench [--samples N]``.

Data: a synthetic 200 Hz drive (10 m/s circles of 30 s period with a gentle pitch and vertical
oscillation at 55.7 deg N), perfect increments from ``increments_from_trajectory``.  Measures
one-core throughput of ``integrate`` (target >= 1,000,000 samples/s) and of the inverse, after
a warm-up call (numba compile excluded), best of three runs; then the round-trip accuracy; and
the autonomous mode's ``step_block`` (mechanization + relay + magnetic heading at 50 Hz,
including building the ``/nav/solution`` records) on the same data in 10 s blocks.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from kinsreplay.nav import attitude as att
from kinsreplay.nav import strapdown as sd


def _trajectory(n: int, dt: float = 0.005):
    t = np.arange(n) * dt
    w = 2 * np.pi / 30.0
    v = np.stack([10 * np.cos(w * t), 10 * np.sin(w * t), 0.2 * np.sin(0.3 * t)], axis=1)
    q = att.euler_to_quat_array(np.full(n, np.arctan(10 * w / 9.81)), 0.02 * np.sin(0.5 * t),
                                np.mod(w * t, 2 * np.pi))
    lat, lon, h = sd.positions_from_velocity(t, v, np.radians(55.7), np.radians(37.6), 150.0)
    return t, q, v, lat, lon, h


def _best_of(fn, repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2_000_000)
    args = parser.parse_args()
    n = args.samples
    traj = _trajectory(n + 1)
    t, q, v, lat, lon, h = traj
    sd.increments_from_trajectory(*(a[:10] for a in traj))          # compile / load cache
    dth, dv = sd.increments_from_trajectory(*traj)
    dt = np.diff(t)
    s0 = sd.make_state(q[0], v[0], lat[0], lon[0], h[0])
    sd.integrate(s0, dth[:10], dv[:10], dt[:10])
    wall_fwd = _best_of(lambda: sd.integrate(s0, dth, dv, dt))
    wall_inv = _best_of(lambda: sd.increments_from_trajectory(*traj))
    states = sd.integrate(s0, dth, dv, dt)
    print(f"data: {n} samples at 200 Hz ({n * 0.005 / 60:.1f} min of circle drive), one core, best of 3")
    print(f"integrate:                  {n / wall_fwd:,.0f} samples/s  ({wall_fwd:.3f} s)"
          "  target >= 1,000,000")
    print(f"increments_from_trajectory: {n / wall_inv:,.0f} samples/s  ({wall_inv:.3f} s)")
    for seconds in (60, int(n * 0.005)):
        k = min(int(seconds / 0.005), n)
        qt, qs = q[1:k + 1], states[:k, :4]
        vec = qt[:, :1] * qs[:, 1:] - qs[:, :1] * qt[:, 1:] - np.cross(qt[:, 1:], qs[:, 1:])
        att_err = 2 * np.linalg.norm(vec, axis=1).max()
        print(f"round trip, first {seconds} s: attitude {att_err:.1e} rad, "
              f"velocity {np.abs(states[:k, 4:7] - v[1:k + 1]).max():.1e} m/s, "
              f"height {np.abs(states[:k, 9] - h[1:k + 1]).max():.1e} m"
              + ("  (rounding amplified by the unstable free-inertial vertical channel)"
                 if seconds > 600 else ""))
    _autonomous(traj)


def _autonomous(traj) -> None:
    from kinsreplay.channels import empty_records
    from kinsreplay.config import load_config
    from kinsreplay.nav.autonomous import AutonomousMode
    from kinsreplay.nav.interfaces import InitialState

    t, q, v, lat, lon, h = traj
    dth, dv = sd.increments_from_trajectory(*traj)
    n = dth.shape[0]
    imu = empty_records("/imu", n)
    imu["time_s"] = t[1:]
    imu["dt_s"] = np.diff(t)
    for i, axis in enumerate("xyz"):
        imu["gyro_" + axis] = dth[:, i] / imu["dt_s"]
        imu["acc_" + axis] = dv[:, i] / imu["dt_s"]
    mag = empty_records("/mag", n // 4)
    mag["time_s"] = t[4::4][: n // 4]
    field = np.array([17e-6, 2e-6, 50e-6])
    m = np.einsum("nji,j->ni", att.quat_to_dcm_array(q[4::4][: n // 4]), field)
    mag["mag_x_t"], mag["mag_y_t"], mag["mag_z_t"] = m[:, 0], m[:, 1], m[:, 2]
    cfg = load_config(overrides={"alignment": {"declination_deg": 0.0}})
    init = InitialState(float(t[0]), float(lat[0]), float(lon[0]), float(h[0]), v[0], q[0], np.zeros(3),
                        "bench")
    AutonomousMode(cfg, init).step_block(imu[:100], {"/mag": mag[:25]})          # compile / load cache

    def run() -> None:
        mode = AutonomousMode(cfg, init)
        mt = mag["time_s"]
        for k0 in range(0, n, 2000):
            blk = imu[k0:k0 + 2000]
            sel = (mt > blk["time_s"][0] - 0.005) & (mt <= blk["time_s"][-1])
            mode.step_block(blk, {"/mag": mag[sel]})

    wall = _best_of(run, repeats=2)
    print(f"autonomous mode step_block: {n / wall:,.0f} samples/s  ({wall:.3f} s, 10 s blocks, "
          "/mag at 50 Hz)")

if __name__ == "__main__":
    main()
