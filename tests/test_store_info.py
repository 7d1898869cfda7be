"""``kins-replay info``: report contents, IMU gaps, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kinsreplay.channels import empty_records
from kinsreplay.commands.info import imu_gaps
from kinsreplay.store import McapWriter


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    code = "import sys; from kinsreplay.cli import main; sys.argv = ['kins-replay', *sys.argv[1:]]; main()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("info") / "rec.mcap"
    t = np.arange(2000) / 200.0
    t = np.concatenate([t[:500], t[520:1500], t[1503:]])  # gaps of 0.105 s and 0.02 s
    imu = empty_records("/imu", len(t))
    imu["time_s"] = t + 10.0
    imu["dt_s"] = 0.005
    with McapWriter(
        path, metadata={"kins-replay": {"command": "test", "version": "0.1.0"}}, chunk_size=16384
    ) as w:
        w.write_records("/imu", imu)
        w.write_records(
            "/gnss", {"time_s": 10.0 + np.arange(10), "fix_type": np.full(10, 3), "num_sats": np.full(10, 8)}
        )
    return path


def test_imu_gaps_closed_form() -> None:
    t = np.array([0.0, 0.01, 0.02, 0.05, 0.06, 0.07, 0.09, 0.10])
    g = imu_gaps(t)
    assert g["median_dt_s"] == pytest.approx(0.01)
    assert g["count"] == 2 and g["total_s"] == pytest.approx(0.05)
    assert g["largest"][0] == pytest.approx({"start_s": 0.02, "end_s": 0.05, "duration_s": 0.03})
    assert g["largest"][1]["start_s"] == pytest.approx(0.07)


def test_info_json(recording: Path) -> None:
    res = run_cli("info", str(recording), "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    ch = {c["topic"]: c for c in rep["channels"]}
    assert ch["/imu"]["count"] == 1977 and ch["/imu"]["schema"] == "kins.Imu"
    assert ch["/gnss"]["rate_hz"] == pytest.approx(1.0)
    assert rep["start_s"] == 10.0 and rep["end_s"] == pytest.approx(19.995)
    assert rep["metadata"] == {"kins-replay": {"command": "test", "version": "0.1.0"}}
    gaps = rep["imu_gaps"]
    assert gaps["count"] == 2
    assert gaps["largest"][0]["start_s"] == pytest.approx(12.495)
    assert gaps["largest"][0]["duration_s"] == pytest.approx(0.105)
    assert gaps["largest"][1]["duration_s"] == pytest.approx(0.02)


def test_info_table(recording: Path) -> None:
    res = run_cli("info", str(recording))
    assert res.returncode == 0, res.stderr
    for text in ("/imu", "kins.GnssFix", "1977", "197.699", "largest IMU gaps", "12.495"):
        assert text in res.stdout


def test_info_errors_are_one_line_exit_2(tmp_path: Path, recording: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    for path, problem in ((tmp_path / "missing.mcap", "no such file"), (bad, "not an MCAP file")):
        res = run_cli("info", str(path))
        assert res.returncode == 2
        assert res.stderr.strip().count("\n") == 0 and problem in res.stderr and str(path) in res.stderr
        assert "Traceback" not in res.stderr
    res = run_cli("--debug", "info", str(bad))
    assert res.returncode == 2 and "Traceback" in res.stderr
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(recording.read_bytes()[:30000])
    res = run_cli("info", str(cut))
    assert res.returncode == 2 and "truncated" in res.stderr and "--recover" in res.stderr
    res = run_cli("info", str(cut), "--recover", "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    assert 0 < rep["recovered_messages"] < 1987 and rep["damage"]
