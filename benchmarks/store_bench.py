"""Store throughput: write and read one hour of 200 Hz IMU (720,000 kins.Imu messages).

Run: ``.venv/bin/python -m benchmarks.store_bench [--n N] [--repeat R] [--library-n M]``

Data: synthetic IMU records (time 0..3600 s at 200 Hz, dt 5 ms, six Gaussian rate/force
columns, resonator frequencies and temperature NaN), one MCAP message per sample, zstd level 1,
4 MiB chunks.  Prints messages/s for our fixed-layout path (write, read, block iteration) and,
for comparison, the ``mcap`` library's per-message path (mcap-protobuf-support writer, and its
reader with the protobuf decoder) on the first ``--library-n`` messages, plus file sizes.
Best of ``--repeat`` runs; one core; numba kernels warmed up first.  Targets: >= 2,000,000
messages/s read and >= 1,000,000/s written.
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=720_000, help="IMU messages (default one hour at 200 Hz)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--library-n", type=int, default=100_000, help="messages for the mcap library path")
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


if __name__ == "__main__":
    main()
