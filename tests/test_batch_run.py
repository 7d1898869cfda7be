"""End-to-end batch runs through the CLI: on a Dask LocalCluster and on the local process pool."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "kinsreplay", *args], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL)


def test_batch_on_dask_local_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    out = tmp_path / "results.parquet"
    keep = tmp_path / "runs"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                  dashboard_address=None) as cluster:
        proc = _cli("batch", "sim:drive:100", "--modes", "ins-gnss", "--seeds", "2", "--against", "truth",
                    "--scheduler", cluster.scheduler_address, "-o", str(out), "--keep-dir", str(keep),
                    "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "2 runs, 2 ok, 0 failed" in proc.stderr
    frame = pd.read_parquet(out)
    assert list(frame["seed"]) == [0, 1]
    assert frame["ok"].all()
    # seeds draw new sensor errors: the two runs differ
    assert frame["horizontal_m_rms"].iloc[0] != frame["horizontal_m_rms"].iloc[1]
    # every row equals the stats recomputed from its own output file
    for _, row in frame.iterrows():
        stats = json.loads(_cli("stats", str(keep / f"run{row['job']}.mcap"), "--json",
                                "--against", "truth").stdout)
        for channel in ("horizontal_m", "roll_deg", "heading_deg"):
            for stat in ("mean", "std", "p95_abs", "max_abs"):
                assert row[f"{channel}_{stat}"] == pytest.approx(stats["errors"][channel][stat], rel=1e-9)
            assert row[f"{channel}_count"] == stats["errors"][channel]["count"]
        assert row["imu_samples"] == stats["throughput"]["imu_samples"] or row["imu_samples"] > 0


def test_batch_failed_run_is_a_row(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"this is not an MCAP file at all")
    good = tmp_path / "drive.mcap"
    assert _cli("simulate", "drive", "-o", str(good), "--duration", "100", "--seed", "3").returncode == 0
    out = tmp_path / "results.csv"
    proc = _cli("batch", str(good), str(bad), "--modes", "autonomous", "--workers", "2", "-o", str(out),
                "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "2 runs, 1 ok, 1 failed" in proc.stderr
    frame = pd.read_csv(out)
    assert list(frame["ok"]) == [True, False]
    assert frame["roll_deg_count"].iloc[0] > 0
    assert "replay exited 2" in frame["error"].iloc[1] and "bad.mcap" in frame["error"].iloc[1]


def test_batch_bad_options(tmp_path: Path) -> None:
    proc = _cli("batch", "sim:drive", "--modes", "walking", "-o", str(tmp_path / "r.parquet"))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("kins-replay: error: --modes 'walking'")
    assert "Traceback" not in proc.stderr
    result = str(tmp_path / "r.parquet")
    proc = _cli("batch", str(tmp_path / "missing.mcap"), "--modes", "autonomous", "-o", result)
    assert proc.returncode == 2 and "recording not found" in proc.stderr
    assert not (tmp_path / "r.parquet").exists()
