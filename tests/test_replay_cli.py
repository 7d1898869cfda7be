"""The replay, stats, export and compare commands through the real console entry point."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_replay import build_recording


def _cli(*args: str) -> subprocess.CompletedProcess:
    """Through the console entry point (exit codes, the one-line error)."""
    return subprocess.run([sys.executable, "-m", "kinsreplay", *args], capture_output=True, text=True,
                          timeout=600, check=False)


class _Result:
    def __init__(self, returncode: int, stdout: str, stderr: str) -> None:
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def _run(*args: str) -> _Result:
    """In process, through the Typer app (fast: no interpreter start-up per call)."""
    from typer.testing import CliRunner

    from kinsreplay.cli import app

    r = CliRunner().invoke(app, list(args))
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    return _Result(r.exit_code, r.stdout, r.stderr if r.stderr_bytes is not None else "")


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cli") / "rec.mcap"
    build_recording(path, duration_s=120.0, gyro_bias_dph=5.0)
    return path


def test_replay_json_then_stats_and_export(small: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.mcap"
    p = _run("replay", str(small), "--mode", "ins-gnss", "--gnss-outage", "80:20", "-o", str(out), "--json")
    assert p.returncode == 0, p.stderr
    stats = json.loads(p.stdout)                     # stdout holds the JSON and nothing else
    assert stats["mode"] == "ins-gnss" and len(stats["outages"]) == 1
    s = _run("stats", str(out), "--json")
    assert s.returncode == 0, s.stderr
    assert json.loads(s.stdout) == stats
    table = _run("stats", str(out))
    assert "horizontal_m" in table.stdout and "GNSS outages" in table.stdout
    e = _run("export", str(out), "--csv", str(tmp_path / "c.csv"), "--rate", "5")
    assert e.returncode == 0, e.stderr
    with open(tmp_path / "c.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 601                          # 0.005 s, then every 0.2 s to 120 s
    assert rows[0].keys() >= {"time_s", "err_horizontal_m", "mode", "in_outage", "ias_mps"}
    assert sum(int(r["in_outage"]) for r in rows) == 101


def test_user_errors_are_one_line_exit_2(small: Path, tmp_path: Path) -> None:
    for args, text in (
        (["replay", str(small), "--mode", "ins-gnss", "--gnss-outage", "500:10", "-o",
          str(tmp_path / "o.mcap")], "outside the recording"),
        (["stats", str(small)], "not an output of kins-replay replay"),
        (["replay", str(tmp_path / "missing.mcap"), "--mode", "autonomous", "-o", str(tmp_path / "o.mcap")],
         "missing.mcap"),
    ):
        p = _cli(*args)
        assert p.returncode == 2, (args, p.stderr)
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("kins-replay: error:") and text in lines[0], p.stderr
    assert not (tmp_path / "o.mcap").exists()


def test_compare_writes_ratios(small: Path, tmp_path: Path) -> None:
    p = _run("compare", str(small), "--modes", "autonomous,ins-gnss", "--csv", str(tmp_path / "cmp.csv"),
             "--json")
    assert p.returncode == 0, p.stderr
    results = json.loads(p.stdout)
    assert list(results) == ["autonomous", "ins-gnss"]
    with open(tmp_path / "cmp.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["channel", "figure", "autonomous", "ins-gnss", "autonomous/ins-gnss"]
    assert len(rows) == 1 + 10 * 3
    row = next(r for r in rows if r[0] == "horizontal_m" and r[1] == "max_abs")
    a, b, ratio = float(row[2]), float(row[3]), float(row[4])
    assert a == results["autonomous"]["errors"]["horizontal_m"]["max_abs"]
    assert ratio == pytest.approx(a / b, rel=1e-12) and ratio > 1.0     # GNSS aiding helps position
