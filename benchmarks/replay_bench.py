"""End-to-end replay benchmark: ``replay --mode ins-gnss`` on simulated 200 Hz drives.

Run as ``.venv/bin/python -m benchmarks.replay_bench [--hours H] [--long-hours L] [--quick]``,
or ``... --airdata [FILE]`` for the air data figure alone.

Data: the simulator's drive scenario (``kinsreplay.sim.recording.simulate("drive")``: the
KINS sensor set, IMU at 200 Hz, GNSS 10 Hz, air and magnetometer 50 Hz, reference 10 Hz, truth
50 Hz), one hour by default. The long recording for the memory figure is made of consecutive
one-hour simulated drives (different seeds, times shifted so the file is one continuous
clock), written hour by hour so the builder itself stays small.

Figures printed:
* end-to-end throughput (read MCAP, full INS/GNSS filter, write every output at the IMU rate,
  errors, statistics; no --rrd): IMU samples per second of wall time and per CPU second of the
  replay process (target >= 500,000; on a shared machine the CPU figure is the steadier one);
* the extra CPU time of ``--rrd`` and of ``--smooth``, each alone;
* peak RSS of the replay process (VmHWM, each replay in a fresh subprocess) for H hours and
  for L hours (target: within 1.5x);
* determinism: two runs give byte-identical /nav/solution and /nav/error;
* the engine's own per-epoch work alone (errors, statistics, LocationFix messages), timed
  in-process on the output without the store's reads;
* ``--airdata``: the air data vertical speed error against ``/truth`` (2σ, p95, max; m/s) on
  ``samples/flight.mcap`` (the shipped aerobatic flight) in every mode, with the solution's
  vertical acceleration aiding the loop (default) and without (``replay.airdata_inertial =
  false``, pressure only).
Each replay runs once after a warm-up run (numba caches compiled) on a 2-core machine shared
with other work, so the figures carry that noise.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def build_recording(path: Path, hours: float, seed0: int = 1) -> None:
    """Consecutive simulated one-hour drives (the last one cut to the remainder) into one MCAP."""
    from kinsreplay.sim.recording import simulate
    from kinsreplay.store import McapWriter

    with McapWriter(path, metadata={"benchmark": {"builder": "benchmarks/replay_bench.py",
                                                  "hours": f"{hours:g}"}}) as w:
        remaining = hours * 3600.0
        offset = 0.0
        k = 0
        while remaining > 1.0:
            seg = min(3600.0, remaining)
            rec = simulate("drive", seed=seed0 + k, duration_s=seg)
            for topic, recs in rec.channels.items():
                recs = recs.copy()
                recs["time_s"] = recs["time_s"] + offset
                if offset > 0:
                    recs = recs[recs["time_s"] > offset]      # no duplicated epoch at the seam
                w.write_records(topic, recs)
            del rec
            offset += seg
            remaining -= seg
            k += 1


_CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from kinsreplay.replay.engine import run_replay
from kinsreplay.replay.options import ReplayOptions
args = json.loads(sys.argv[1])
t0 = time.perf_counter()
r0 = resource.getrusage(resource.RUSAGE_SELF)
stats = run_replay(Path(args["input"]), Path(args["output"]), ReplayOptions(
    mode="ins-gnss", quiet=True, smooth=args["smooth"],
    rrd_path=Path(args["rrd"]) if args["rrd"] else None,
    gnss_outages=[tuple(o) for o in args["outages"]]))
wall = time.perf_counter() - t0
r1 = resource.getrusage(resource.RUSAGE_SELF)
cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
hwm = 0
for line in open("/proc/self/status"):
    if line.startswith("VmHWM:"):
        hwm = int(line.split()[1]) * 1024
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "peak_rss_bytes": hwm,
                  "imu_samples": stats["throughput"]["imu_samples"],
                  "horizontal_p95_m": stats["errors"]["horizontal_m"]["p95_abs"]}))
"""


def replay_child(inp: Path, out: Path, rrd: Path | None = None, smooth: bool = False,
                 outages: list[tuple[float, float]] | None = None) -> dict:
    """One replay in a fresh Python process; its wall time and peak RSS."""
    arg = json.dumps({"input": str(inp), "output": str(out), "rrd": str(rrd) if rrd else "", "smooth": smooth,
                      "outages": outages or []})
    proc = subprocess.run([sys.executable, "-c", _CHILD, arg], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"replay failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def engine_side_rate(out: Path, block_s: float = 60.0) -> tuple[int, float]:
    """The engine's own per-epoch work on a replay output, timed alone (in-process, the store's
    reading excluded): errors at the reference's epochs, the statistics and the LocationFix
    messages of every /nav/solution epoch, block by block as in the replay. Returns (solution
    epochs, seconds)."""
    from kinsreplay.analysis.errors import ReferenceEpochErrors
    from kinsreplay.analysis.stats import StatsAccumulator
    from kinsreplay.replay.outputs import write_locations
    from kinsreplay.replay.thinning import Thinner
    from kinsreplay.store import McapReader, McapWriter

    stream = ReferenceEpochErrors(1.0)
    acc = StatsAccumulator()
    loc = Thinner(5.0)
    n = 0
    busy = 0.0
    with McapReader(out) as r, McapWriter(out.with_name("locations.mcap")) as w:
        for _t0, _t1, block in r.iter_blocks(["/nav/solution", "/reference"], block_s=block_s):
            sol = block["/nav/solution"]
            t0 = time.perf_counter()
            stream.push_reference(block["/reference"])
            acc.push(stream.push_solution(sol))
            write_locations(w, sol[loc.mask(sol["time_s"])])
            busy += time.perf_counter() - t0
            n += len(sol)
        t0 = time.perf_counter()
        acc.push(stream.finish())
        acc.errors()
        busy += time.perf_counter() - t0
    return n, busy


def vz_errors(out: Path) -> tuple[float, float, float]:
    """(2σ, p95 |e|, max |e|) of /nav/airdata vz against /truth (interpolated), m/s."""
    from kinsreplay.store import McapReader

    with McapReader(out) as r:
        ad, truth = r.read("/nav/airdata"), r.read("/truth")
    t = ad["time_s"]
    ok = np.isfinite(ad["vz_mps"]) & (t >= truth["time_s"][0]) & (t <= truth["time_s"][-1])
    e = ad["vz_mps"][ok] + np.interp(t[ok], truth["time_s"], truth["vd_mps"])
    return 2.0 * float(np.std(e)), float(np.percentile(np.abs(e), 95)), float(np.max(np.abs(e)))


def airdata_figures(sample: Path) -> None:
    """Print the vertical speed error with and without the inertial aiding, every mode."""
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.replay.options import MODES, ReplayOptions

    print(f"data: {sample} (/air 50 Hz, /truth); vz error = /nav/airdata vz + truth vd")
    with tempfile.TemporaryDirectory(prefix="kins-bench-") as tmpd:
        off = Path(tmpd) / "off.toml"
        off.write_text("[replay]\nairdata_inertial = false\n")
        for label, cfg in (("pressure only", off), ("inertially aided", None)):
            for mode in MODES:
                out = Path(tmpd) / f"{mode}.mcap"
                run_replay(sample, out, ReplayOptions(mode=mode, quiet=True, config_path=cfg))
                two_sigma, p95, mx = vz_errors(out)
                print(f"  {label:17s} {mode:14s} vz error 2σ {two_sigma:.3f} m/s, p95 {p95:.3f}, "
                      f"max {mx:.3f}")


def _same_outputs(a: Path, b: Path) -> bool:
    from kinsreplay.store import McapReader

    with McapReader(a) as ra, McapReader(b) as rb:
        return all(np.array_equal(ra.read(t).view(np.uint8), rb.read(t).view(np.uint8))
                   for t in ("/nav/solution", "/nav/error"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="length of the throughput recording, h")
    ap.add_argument("--long-hours", type=float, default=10.0, help="length of the memory comparison, h")
    ap.add_argument("--quick", action="store_true", help="0.1 h and 0.3 h instead (a smoke run)")
    ap.add_argument("--airdata", nargs="?", const="samples/flight.mcap", default=None, metavar="FILE",
                    help="only the air data vertical speed figure (default samples/flight.mcap)")
    a = ap.parse_args()
    if a.airdata:
        airdata_figures(Path(a.airdata))
        return
    hours, long_hours = (0.1, 0.3) if a.quick else (a.hours, a.long_hours)
    with tempfile.TemporaryDirectory(prefix="kins-bench-") as tmpd:
        tmp = Path(tmpd)
        rec = tmp / "drive.mcap"
        t0 = time.perf_counter()
        build_recording(rec, hours)
        print(f"data: {hours:g} h simulated drive (200 Hz IMU), built in {time.perf_counter() - t0:.1f} s, "
              f"{rec.stat().st_size / 1e6:.1f} MB")
        replay_child(rec, tmp / "warm.mcap")                       # numba caches, page cache
        base = replay_child(rec, tmp / "a.mcap")
        rate = base["imu_samples"] / base["wall_s"]
        print(f"replay ins-gnss (full), no --rrd: {base['imu_samples']} IMU samples in "
              f"{base['wall_s']:.2f} s wall ({base['cpu_s']:.2f} s CPU) = {rate:,.0f} samples/s wall, "
              f"{base['imu_samples'] / base['cpu_s']:,.0f} per CPU second (target >= 500,000); "
              f"peak RSS {base['peak_rss_bytes'] / 1e6:.0f} MB; "
              f"horizontal p95 {base['horizontal_p95_m']:.2f} m")
        n_side, busy = engine_side_rate(tmp / "a.mcap")
        print(f"engine side alone (errors + statistics + LocationFix of {n_side} epochs, in-process, store "
              f"reads excluded): {busy:.2f} s = {n_side / busy:,.0f} epochs/s")
        again = replay_child(rec, tmp / "b.mcap")
        print(f"deterministic (/nav/solution, /nav/error byte-identical over two runs): "
              f"{_same_outputs(tmp / 'a.mcap', tmp / 'b.mcap')}  (second run {again['wall_s']:.2f} s wall, "
              f"{again['cpu_s']:.2f} s CPU)")
        with_rrd = replay_child(rec, tmp / "r.mcap", rrd=tmp / "r.rrd")
        print(f"--rrd: +{with_rrd['cpu_s'] - base['cpu_s']:.2f} s CPU ({with_rrd['cpu_s']:.2f} s CPU, "
              f"{with_rrd['wall_s']:.2f} s wall in all), .rrd {(tmp / 'r.rrd').stat().st_size / 1e6:.1f} MB")
        outage = [(0.5 * hours * 3600.0, 60.0)]
        with_smooth = replay_child(rec, tmp / "s.mcap", smooth=True, outages=outage)
        print(f"--smooth (with a 60 s outage): +{with_smooth['cpu_s'] - base['cpu_s']:.2f} s CPU "
              f"({with_smooth['cpu_s']:.2f} s CPU, {with_smooth['wall_s']:.2f} s wall in all), "
              f"peak RSS {with_smooth['peak_rss_bytes'] / 1e6:.0f} MB")
        for p in tmp.glob("*.mcap"):
            if p != rec:
                p.unlink()
        long_rec = tmp / "long.mcap"
        build_recording(long_rec, long_hours, seed0=100)
        rec.unlink()
        long = replay_child(long_rec, tmp / "l.mcap")
        ratio = long["peak_rss_bytes"] / base["peak_rss_bytes"]
        print(f"memory: peak RSS {base['peak_rss_bytes'] / 1e6:.0f} MB for {hours:g} h, "
              f"{long['peak_rss_bytes'] / 1e6:.0f} MB for {long_hours:g} h: ratio {ratio:.2f} "
              f"(target <= 1.5); "
              f"{long_hours:g} h at {long['imu_samples'] / long['wall_s']:,.0f} samples/s wall, "
              f"{long['imu_samples'] / long['cpu_s']:,.0f} per CPU second")
        d_n = long["imu_samples"] - base["imu_samples"]
        d_cpu = long["cpu_s"] - base["cpu_s"]
        if d_n > 0 and d_cpu > 0:
            print(f"marginal rate ({long_hours:g} h minus {hours:g} h): {d_n / d_cpu:,.0f} samples per CPU "
                  f"second; fixed start-up (imports, numba cache loads, alignment) ≈ "
                  f"{base['cpu_s'] - base['imu_samples'] * d_cpu / d_n:.1f} s CPU")


if __name__ == "__main__":
    main()
