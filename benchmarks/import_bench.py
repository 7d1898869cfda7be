"""CSV import throughput and memory: ``python -m benchmarks.import_bench [--rows N] [--gb G]``.

Data: a synthetic imu.csv (200 Hz time column, six normally distributed rate/force columns
with 6 decimals, a temperature column) written to a temporary folder.
Figures:

- parse + convert: rows/s of :func:`kinsreplay.importers.csv_telemetry.read_csv` alone
  (pyarrow CSV blocks, single-threaded, vectorised unit conversion);
- full import: rows/s of ``kins-replay import csv --imu`` into an MCAP file (parse, convert,
  write zstd-compressed protobuf records through the store);
- with ``--gb G``: a G-gigabyte CSV is generated and imported, and the peak resident memory
  of the process is printed (bounded: the file is streamed in 8 MiB blocks).

- nmea: lines per CPU-second of a synthetic 10 Hz GGA/RMC/VTG/GST log with recorder prefixes.

Target (issue 8): >= 500,000 IMU rows/s on one core.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

HEADER = "time_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_mps2,acc_y_mps2,acc_z_mps2,temp_c\n"


def write_imu_csv(path: Path, rows: int, seed: int = 0, piece: int = 500_000) -> int:
    """Write ``rows`` synthetic IMU rows to ``path`` in pieces (pyarrow's CSV writer, shortest
    round-trip float text); returns the file size in bytes."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    rng = np.random.default_rng(seed)
    names = HEADER.strip().split(",")
    with path.open("wb") as f:
        for start in range(0, rows, piece):
            n = min(piece, rows - start)
            cols = [np.round((start + np.arange(n)) * 0.005, 3)]
            cols += [np.round(rng.normal(size=n), 6) for _ in range(6)]
            cols.append(np.full(n, 21.5))
            table = pa.table(dict(zip(names, cols, strict=True)))
            pacsv.write_csv(table, f, pacsv.WriteOptions(include_header=start == 0, quoting_style="none"))
    return path.stat().st_size


def write_nmea(path: Path, epochs: int) -> int:
    """A 10 Hz GNSS log with recorder prefixes: GGA, RMC, VTG, GST per epoch; returns lines."""
    from functools import reduce
    from operator import xor

    def sentence(body: str) -> str:
        return f"${body}*{reduce(xor, body.encode(), 0):02X}"

    lines = []
    for k in range(epochs):
        sod = 7 * 3600 + k * 0.1
        hms = f"{int(sod // 3600):02d}{int(sod % 3600 // 60):02d}{sod % 60:05.2f}"
        lat = f"55{23.3993337 + k * 1e-6:010.7f}"
        pre = f"{k * 0.1 + 0.05:.3f},"
        lines += [pre + sentence(f"GNGGA,{hms},{lat},N,04350.3998898,E,1,10,0.90,143.239,M,14.000,M,,"),
                  pre + sentence(f"GNRMC,{hms},A,{lat},N,04350.3998898,E,10.5,78.3,150626,,,A"),
                  pre + sentence("GNVTG,78.324,T,,M,10.5,N,19.446,K,A"),
                  pre + sentence(f"GNGST,{hms},2.0,1.5,1.5,0.0,1.5,1.5,3.0")]
    path.write_text("\n".join(lines) + "\n")
    return len(lines)


def bench_parse(path: Path) -> tuple[int, float, float]:
    from kinsreplay.importers.csv_telemetry import read_csv
    from kinsreplay.importers.report import SourceReport

    rep = SourceReport(str(path))
    t0, c0 = time.perf_counter(), time.process_time()
    n = sum(r.size for r in read_csv(path, "imu", rep))
    return n, time.perf_counter() - t0, time.process_time() - c0


def bench_import(path: Path, out: Path) -> tuple[int, float, float]:
    from typer.testing import CliRunner

    from kinsreplay.cli import app

    t0, c0 = time.perf_counter(), time.process_time()
    res = CliRunner().invoke(app, ["import", "csv", "--imu", str(path), "-o", str(out)])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if res.exit_code != 0:
        raise SystemExit(f"import failed: {res.output} {res.exception}")
    from kinsreplay.store import McapReader

    with McapReader(out) as r:
        n = r.topics()["/imu"].count
    return n, wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000, help="rows of the throughput file")
    ap.add_argument("--gb", type=float, default=0.0, help="also import a synthetic CSV of this many GB")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        csv = d / "imu.csv"
        size = write_imu_csv(csv, args.rows)
        print(
            f"data: synthetic imu.csv, {args.rows} rows, {size / 1e6:.1f} MB ({size / args.rows:.0f} B/row)"
        )
        bench_parse(csv)  # warm the page cache and imports
        n, wall, cpu = bench_parse(csv)
        print(f"parse + convert: {n} rows in {wall:.3f} s = {n / wall:,.0f} rows/s; "
              f"CPU {cpu:.3f} s = {n / cpu:,.0f} rows per CPU-second (target >= 500,000)")
        small = d / "small.csv"
        write_imu_csv(small, 1000)
        _, wall, cpu = bench_import(small, d / "small.mcap")
        print(f"start-up (first import in the process, 1000 rows): {wall:.3f} s, CPU {cpu:.3f} s")
        n, wall, cpu = bench_import(csv, d / "imu.mcap")
        print(f"full import to MCAP: {n} rows in {wall:.3f} s = {n / wall:,.0f} rows/s; CPU {cpu:.3f} s = "
              f"{n / cpu:,.0f} rows per CPU-second; output {(d / 'imu.mcap').stat().st_size / 1e6:.1f} MB")
        nm = d / "gnss.nmea"
        n_lines = write_nmea(nm, 25_000)
        from kinsreplay.importers.nmea import NmeaOptions, read_nmea
        from kinsreplay.importers.report import SourceReport

        c0 = time.process_time()
        epochs = sum(r.size for r in read_nmea(nm, NmeaOptions(), SourceReport(str(nm))))
        cpu = time.process_time() - c0
        print(f"nmea: {n_lines} lines ({epochs} epochs of GGA+RMC+VTG+GST) in CPU {cpu:.2f} s = "
              f"{n_lines / cpu:,.0f} lines per CPU-second")
        if args.gb > 0:
            rows = int(args.gb * 1e9 / (size / args.rows))
            big = d / "big.csv"
            csv.unlink()
            size = write_imu_csv(big, rows, seed=1)
            before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            n, wall, cpu = bench_import(big, d / "big.mcap")
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            print(
                f"large file: {size / 1e9:.2f} GB, {n} rows imported in {wall:.1f} s "
                f"= {n / wall:,.0f} rows/s (CPU {cpu:.1f} s = {n / cpu:,.0f} rows per CPU-second); "
                f"peak RSS {peak:.0f} MiB (before the import {before:.0f} MiB)"
            )


if __name__ == "__main__":
    main()
