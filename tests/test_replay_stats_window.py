"""``--stats-from S``: the error statistics over the recording after its first S seconds.

Checked against numpy on the written ``/nav/error`` rows; ``stats FILE`` must reproduce the
replay's figures from the metadata, and the outage figures must not depend on the window.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_replay import build_recording
from test_replay_cli import _cli, _run


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    d = tmp_path_factory.mktemp("window")
    rec = d / "rec.mcap"
    build_recording(rec, duration_s=120.0, gyro_bias_dph=5.0)
    out = {"rec": rec, "dir": d}
    for name, extra in (("all", ()), ("late", ("--stats-from", "60"))):
        path = d / f"{name}.mcap"
        p = _run("replay", str(rec), "--mode", "ins-gnss", "--gnss-outage", "40:15", "-o", str(path),
                 "--json", *extra)
        assert p.returncode == 0, p.stderr
        out[name] = (path, json.loads(p.stdout))
    return out


def _errors_after(path: Path, from_s: float) -> tuple[np.ndarray, float]:
    from kinsreplay.store import McapReader

    with McapReader(path) as r:
        topics = r.topics()
        err = r.read("/nav/error")
    start = min(i.start_s for t, i in topics.items() if i.count and not t.startswith(("/nav/", "/replay/")))
    return err[err["time_s"] >= start + from_s], start


def test_window_counts_only_the_later_errors(runs: dict) -> None:
    path, stats = runs["late"]
    assert stats["stats_from_s"] == 60.0
    late, start = _errors_after(path, 60.0)
    for name, field, scale in (("horizontal_m", "horizontal_m", 1.0), ("vd_mps", "vd_mps", 1.0),
                               ("heading_deg", "heading_rad", 180.0 / math.pi)):
        v = late[field] * scale
        v = v[np.isfinite(v)]
        e = stats["errors"][name]
        assert e["count"] == len(v) > 0
        assert e["mean"] == pytest.approx(float(np.mean(v)), rel=1e-9, abs=1e-12)
        assert e["std"] == pytest.approx(float(np.std(v)), rel=1e-9)
        assert e["max_abs"] == float(np.max(np.abs(v)))
    assert start == 0.0
    # the whole-run figures are those of every written error (the DESIGN contract's default)
    path_all, stats_all = runs["all"]
    assert stats_all["stats_from_s"] == 0.0
    every, _ = _errors_after(path_all, 0.0)
    assert stats_all["errors"]["horizontal_m"]["count"] == int(np.isfinite(every["horizontal_m"]).sum())
    assert stats_all["errors"]["horizontal_m"]["count"] > stats["errors"]["horizontal_m"]["count"]


def test_outage_figures_do_not_depend_on_the_window(runs: dict) -> None:
    assert runs["late"][1]["outages"] == runs["all"][1]["outages"]
    o = runs["late"][1]["outages"][0]
    assert o["start_s"] == 40.0 and o["max_horizontal_m"] is not None


def test_stats_file_reproduces_and_overrides(runs: dict) -> None:
    path, stats = runs["late"]
    s = _run("stats", str(path), "--json")
    assert s.returncode == 0, s.stderr
    assert json.loads(s.stdout) == stats                          # the window comes from the metadata
    assert "statistics from 60 s" in _run("stats", str(path)).stdout          # the table says so
    s0 = _run("stats", str(path), "--json", "--stats-from", "0")
    again = json.loads(s0.stdout)
    all_stats = runs["all"][1]
    assert again["stats_from_s"] == 0.0
    assert again["errors"] == all_stats["errors"]                 # the same run, the whole window
    s90 = json.loads(_run("stats", str(runs["all"][0]), "--json", "--stats-from", "90").stdout)
    late, _ = _errors_after(runs["all"][0], 90.0)
    assert s90["errors"]["north_m"]["count"] == int(np.isfinite(late["north_m"]).sum())


def test_compare_window_and_bad_values(runs: dict) -> None:
    rec, d = runs["rec"], runs["dir"]
    p = _run("compare", str(rec), "--modes", "autonomous,ins-gnss", "--stats-from", "60", "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert all(r["stats_from_s"] == 60.0 for r in res.values())
    # the same epochs as the replay with the window (the outage does not change which are written)
    late_count = runs["late"][1]["errors"]["horizontal_m"]["count"]
    assert res["ins-gnss"]["errors"]["horizontal_m"]["count"] == late_count
    assert res["autonomous"]["errors"]["horizontal_m"]["count"] == late_count
    for value, text in (("-5", "--stats-from must be"), ("500", "lasts only")):
        c = _cli("replay", str(rec), "--mode", "autonomous", "-o", str(d / "bad.mcap"), "--stats-from", value)
        assert c.returncode == 2 and text in c.stderr, c.stderr
        assert len([ln for ln in c.stderr.splitlines() if ln.strip()]) == 1
    assert not (d / "bad.mcap").exists()
