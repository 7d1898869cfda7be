"""Store throughput: write and read one hour of 200 Hz IMU (720,000 kins.Imu messages).

Run: ``.venv/bin/python -m benchmarks.store_bench [--n N] [--repeat R] [--library-n M]
[--replay-hours H]``

Data: synthetic IMU records (time 0..3600 s at 200 Hz, dt 5 ms, six Gaussian rate/force
columns, resonator frequencies and temperature NaN), one MCAP message per sample, zstd level 1,
4 MiB chunks.  Prints messages/s for our fixed-layout path (write, read, block iteration) and,
for comparison, the ``mcap`` library's per-message path (mcap-protobuf-support writer, and its
reader with the protobuf decoder) on the first ``--library-n`` messages, plus file sizes.
Best of ``--repeat`` runs; one core; numba kernels warmed up first.  Targets: >= 2,000,000
messages/s read and >= 1,000,000/s written.

Replay I/O (``--replay-hours``, default 1; 0 skips it): the store's share of
``replay --mode ins-gnss`` without the filter.  Data: the simulator's drive
(``benchmarks.replay_bench.build_recording``: IMU 200 Hz, GNSS/reference 10 Hz, air, mag,
truth 50 Hz) and the output channels of one real replay of it (/nav/solution and /nav/error at
200 Hz, /nav/airdata, /nav/innovation, /nav/sensor_bias, /nav/location), held in memory.  Timed:
reading the input in 10 s blocks (``iter_blocks`` of /imu /gnss /air /mag /truth, as the
engine does), writing the output channels block by block, and copying the six input channels
into the output, under four settings: "before" (chunk and data-section CRC-32s, zstd level 1
for every channel, every copied chunk decoded and re-encoded: the store's behaviour before the
throughput work, minus its slower encoder), the defaults (no CRC-32s, zstd frame checksums,
level -3 for /nav/ channels, verbatim chunk copies), and the defaults with every channel at
level 1, and uncompressed.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from kinsreplay.channels import empty_records, message_class
from kinsreplay.store import McapReader, McapWriter


def make_imu(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    r = empty_records("/imu", n)
    r["time_s"] = np.arange(n) / 200.0
    r["dt_s"] = 0.005
    for k in ("gyro_x", "gyro_y", "gyro_z"):
        r[k] = rng.normal(scale=1e-3, size=n)
    for k in ("acc_x", "acc_y"):
        r[k] = rng.normal(scale=0.05, size=n)
    r["acc_z"] = -9.81 + rng.normal(scale=0.05, size=n)
    return r


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def replay_io(hours: float, repeat: int) -> None:
    """The replay I/O figures (see the module docstring)."""
    from benchmarks.replay_bench import build_recording
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.replay.options import ReplayOptions

    tmp = Path(tempfile.mkdtemp(prefix="store_bench_replay_"))
    inp, ref = tmp / "in.mcap", tmp / "ref.mcap"
    build_recording(inp, hours)
    run_replay(inp, ref, ReplayOptions(mode="ins-gnss", quiet=True))
    location = "/nav/location"
    with McapReader(ref) as r:
        outputs = {t: r.read(t) for t in r.topics() if t.startswith("/nav/") and t != location}
        cls = message_class("foxglove.LocationFix")
        fixes = r.read_messages(location)
    fix_t = np.array([m["timestamp"]["seconds"] + m["timestamp"]["nanos"] * 1e-9 for m in fixes])
    fix_msgs = [cls(**m) for m in fixes]
    with McapReader(inp) as r:
        inputs = list(r.topics())
        n_imu = r.topics()["/imu"].count
    read_topics = ["/imu", "/gnss", "/air", "/mag", "/truth"]
    out_bytes = sum(v.nbytes for v in outputs.values())
    out_t = {t: np.ascontiguousarray(v["time_s"]) for t, v in outputs.items()}

    def run(level: int | None, crc: bool, verbatim: bool, compression: str = "zstd") -> float:
        out = tmp / "out.mcap"
        out.unlink(missing_ok=True)
        t = time.perf_counter()
        with McapReader(inp) as r, McapWriter(out, level=level, crc=crc, compression=compression) as w:
            for t0, t1, _block in r.iter_blocks(read_topics, block_s=10.0):
                for topic, recs in outputs.items():
                    a, b = np.searchsorted(out_t[topic], [t0, t1])
                    if b > a:
                        w.write_records(topic, recs[a:b])
                a, b = np.searchsorted(fix_t, [t0, t1])
                if b > a:
                    w.write_messages(location, fix_msgs[a:b], fix_t[a:b])
            w.copy_channels(r, inputs, verbatim=verbatim)
        dt = time.perf_counter() - t
        run.size = out.stat().st_size  # type: ignore[attr-defined]
        return dt

    run(None, False, True)  # warm-up (page cache, numba)
    print(
        f"replay I/O: {hours:g} h drive, {n_imu} IMU samples; input {inp.stat().st_size / 1e6:.0f} MB, "
        f"output channels {out_bytes / 1e6:.0f} MB as records; best of {repeat}"
    )
    for label, args in (
        ("before: CRC-32s, level 1, copies re-encoded", (1, True, False)),
        ("defaults: no CRC-32, /nav/ at -3, verbatim copy", (None, False, True)),
        ("defaults, every channel at level 1", (1, False, True)),
        ("defaults, uncompressed (CRC-32 kept)", (None, False, True, "")),
    ):
        t = best(lambda args=args: run(*args), repeat)
        print(
            f"  {label:48s} {t:6.2f} s  {n_imu / t:10,.0f} IMU samples/s  "
            f"output {run.size / 1e6:5.0f} MB"  # type: ignore[attr-defined]
        )
    for p in tmp.iterdir():
        p.unlink()
    tmp.rmdir()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=720_000, help="IMU messages (default one hour at 200 Hz)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--library-n", type=int, default=100_000, help="messages for the mcap library path")
    ap.add_argument("--replay-hours", type=float, default=1.0, help="replay I/O data length, h (0: skip)")
    args = ap.parse_args()
    imu = make_imu(args.n)
    tmp = Path(tempfile.mkdtemp(prefix="store_bench_"))
    path = tmp / "imu.mcap"

    def write() -> None:
        with McapWriter(path) as w:
            for s in range(0, len(imu), 20_000):  # streamed, as importers and replay do
                w.write_records("/imu", imu[s : s + 20_000])

    def read() -> None:
        with McapReader(path) as r:
            out = r.read("/imu")
        assert len(out) == len(imu)

    def blocks() -> None:
        n = 0
        with McapReader(path) as r:
            for _, _, b in r.iter_blocks(["/imu"], block_s=10.0):
                n += len(b["/imu"])
        assert n == len(imu)

    # warm up (numba kernels load from cache or compile)
    with McapWriter(tmp / "warm.mcap") as w:
        w.write_records("/imu", imu[:1000])
    with McapReader(tmp / "warm.mcap") as r:
        r.read("/imu")

    t_write = best(write, args.repeat)
    size = os.path.getsize(path)
    t_read = best(read, args.repeat)
    t_blocks = best(blocks, args.repeat)
    with McapReader(path) as r:
        assert r.read("/imu").tobytes() == imu.tobytes()

    # the mcap library's per-message path, for comparison
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    from mcap_protobuf.writer import Writer

    m = min(args.library_n, args.n)
    Imu = message_class("kins.Imu")
    lib_path = tmp / "lib.mcap"
    names = imu.dtype.names
    rows = imu[:m]

    def lib_write() -> None:
        with open(lib_path, "wb") as f:
            w = Writer(f)
            for rec in rows:
                ns = round(float(rec["time_s"]) * 1e9)
                w.write_message(
                    "/imu", Imu(**{k: float(rec[k]) for k in names}), log_time=ns, publish_time=ns
                )
            w.finish()

    def lib_read() -> None:
        k = 0
        with open(lib_path, "rb") as f:
            for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                k += 1
        assert k == m

    t_lib_write = best(lib_write, 1)
    t_lib_read = best(lib_read, 1)
    lib_size = os.path.getsize(lib_path)

    print(
        f"store benchmark: {args.n} kins.Imu messages (synthetic 200 Hz, zstd level 1, 4 MiB chunks), "
        f"best of {args.repeat}"
    )
    print(f"  write (fixed layout)         {args.n / t_write:12,.0f} msg/s  ({t_write:.3f} s)  target 1e6")
    print(f"  read  (McapReader.read)      {args.n / t_read:12,.0f} msg/s  ({t_read:.3f} s)  target 2e6")
    print(f"  read  (iter_blocks, 10 s)    {args.n / t_blocks:12,.0f} msg/s  ({t_blocks:.3f} s)")
    print(
        f"  file size                    {size / 1e6:12.1f} MB    ({size / args.n:.1f} bytes/msg, "
        f"{size / (imu.nbytes):.2f} of the raw records)"
    )
    print(f"  mcap library write ({m} msgs) {m / t_lib_write:12,.0f} msg/s")
    print(f"  mcap library read  ({m} msgs) {m / t_lib_read:12,.0f} msg/s  (protobuf decoder)")
    print(f"  mcap library file size        {lib_size / m:12.1f} bytes/msg (zero fields dropped)")
    print(
        f"  ratio to the library path      write x{(args.n / t_write) / (m / t_lib_write):.0f}, "
        f"read x{(args.n / t_read) / (m / t_lib_read):.0f}"
    )
    load = os.getloadavg()[0]
    print(f"  machine: {os.cpu_count()} cores, load average {load:.1f} (rates scale down with load)")
    for p in tmp.iterdir():
        p.unlink()
    tmp.rmdir()
    if args.replay_hours > 0:
        replay_io(args.replay_hours, args.repeat)


if __name__ == "__main__":
    main()
