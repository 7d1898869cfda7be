"""Strapdown mechanization throughput: ``python -m benchmarks.strapdown_bench [--samples N]``.

Data: a synthetic 200 Hz drive (10 m/s circles of 30 s period with a gentle pitch and vertical
oscillation at 55.7 deg N), perfect increments from ``increments_from_trajectory``.  Measures
one-core throughput of ``integrate`` (target >= 1,000,000 samples/s) and of the inverse, after
a warm-up call (numba compile excluded), best of three runs; then the round-trip accuracy.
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

if __name__ == "__main__":
    main()
