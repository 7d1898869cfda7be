"""Batch job expansion, mode-variant parsing and the flattening of stats into table rows."""

from __future__ import annotations

import math

import pytest

from kinsreplay.batch.jobs import (
    ModeVariant,
    expand_jobs,
    job_as_dict,
    job_from_dict,
    parse_recording,
    parse_variant,
    stats_row,
)
from kinsreplay.batch.runner import group_jobs, replay_args
from kinsreplay.batch.table import summarise
from kinsreplay.errors import KinsError


def test_parse_variant() -> None:
    assert parse_variant("autonomous") == ModeVariant("autonomous", "full", False)
    assert parse_variant("ins-gnss:paper") == ModeVariant("ins-gnss", "paper", False)
    assert parse_variant(" ins-gnss:full+smooth ") == ModeVariant("ins-gnss", "full", True)
    assert parse_variant("ins-gnss+smooth").label == "ins-gnss:full+smooth"
    for bad in ("walking", "ins-gnss:magic", "autonomous+smooth"):
        with pytest.raises(KinsError):
            parse_variant(bad)


def test_parse_recording() -> None:
    assert parse_recording("a/b.mcap") == ("file", "a/b.mcap", None)
    assert parse_recording("sim:drive") == ("sim", "drive", None)
    assert parse_recording("sim:flight:600") == ("sim", "flight", 600.0)
    for bad in ("sim:", "sim:drive:abc", "sim:drive:-5", "sim:a:1:2"):
        with pytest.raises(KinsError):
            parse_recording(bad)


def test_expand_and_group() -> None:
    variants = [parse_variant(v) for v in ("ins-gnss:paper", "ins-gnss:full", "ins-gnss:full+smooth")]
    jobs = expand_jobs(["sim:drive:300", "x.mcap"], variants, [0, 1, 2, 3], outage_schedule="random:1:60")
    assert len(jobs) == 2 * 3 * 4
    assert [j.index for j in jobs] == list(range(24))
    groups = group_jobs(jobs)
    assert len(groups) == 2 * 4                       # one simulation per (recording, seed)
    assert all(len(g) == 3 for g in groups)
    assert job_from_dict(job_as_dict(jobs[5])) == jobs[5]


def test_replay_args() -> None:
    job = expand_jobs(["r.mcap"], [parse_variant("ins-gnss:full+smooth")], [7],
                      gnss_outages=((100.0, 60.0),), outage_schedule="random:2:30", against="truth",
                      stats_from_s=300.0)[0]
    args = replay_args(job, "r.mcap", "o.mcap")
    assert args[:4] == ["replay", "r.mcap", "--mode", "ins-gnss"]
    assert "--smooth" in args
    assert args[args.index("--gnss-outage") + 1] == "100:60"
    assert args[args.index("--outage-schedule") + 1] == "random:2:30"
    assert args[args.index("--seed") + 1] == "7"
    assert args[args.index("--against") + 1] == "truth"
    assert args[args.index("--stats-from") + 1] == "300"
    assert args[args.index("--json") - 1] == "o.mcap"


def _stats(p95: float, outage_max: list[float], recovery: list[float | None]) -> dict:
    return {
        "mode": "ins-gnss", "estimator": "full", "duration_s": 600.0,
        "errors": {"horizontal_m": {"mean": 0.4, "std": 0.2, "rms": 0.45, "p95_abs": p95,
                                    "max_abs": 2.0, "count": 6000}},
        "outages": [{"start_s": 100.0 * i, "duration_s": 60.0, "max_horizontal_m": m,
                     "max_roll_deg": 0.1, "max_pitch_deg": 0.2, "max_heading_deg": 0.3,
                     "position_recovery_s": r, "attitude_recovery_s": 1.0}
                    for i, (m, r) in enumerate(zip(outage_max, recovery, strict=True))],
        "throughput": {"imu_samples": 120000, "wall_s": 0.5, "imu_samples_per_s": 240000.0},
    }


def test_stats_row_flattening() -> None:
    job = expand_jobs(["sim:drive"], [parse_variant("ins-gnss")], [0])[0]
    row = stats_row(job, _stats(0.55, [2.5, 4.0], [0.4, 0.9]), None, 1.25)
    assert row["ok"] and row["error"] == ""
    assert row["horizontal_m_p95_abs"] == 0.55
    assert row["horizontal_m_count"] == 6000
    assert math.isnan(row["roll_deg_std"]) and row["roll_deg_count"] == 0   # absent channel
    assert row["outage_count"] == 2
    assert row["outage_max_horizontal_m"] == 4.0                               # worst outage
    assert row["outage_position_recovery_s"] == 0.9
    assert row["imu_samples_per_s"] == 240000.0
    # an outage that never recovered makes the run's recovery NaN, not the other outage's value
    never = stats_row(job, _stats(0.55, [2.5, 4.0], [0.4, None]), None, 1.0)
    assert math.isnan(never["outage_position_recovery_s"])
    failed = stats_row(job, None, "replay exited 2: x.mcap: not an MCAP file", 0.0)
    assert not failed["ok"] and "not an MCAP" in failed["error"]
    assert math.isnan(failed["horizontal_m_p95_abs"]) and failed["outage_count"] == 0


def test_summarise_mean_and_spread() -> None:
    jobs = expand_jobs(["sim:drive"], [parse_variant("ins-gnss")], [0, 1, 2])
    p95s = (0.4, 0.5, 0.9)
    rows = [stats_row(j, _stats(p, [1.0], [0.5]), None, 1.0) for j, p in zip(jobs, p95s, strict=True)]
    rows.append(stats_row(expand_jobs(["sim:drive"], [parse_variant("ins-gnss")], [3])[0], None, "boom", 0))
    (entry,) = summarise(rows)
    assert entry["runs"] == 4 and entry["ok"] == 3
    assert entry["horizontal_m_p95_abs_mean"] == pytest.approx(0.6)
    assert entry["horizontal_m_p95_abs_std"] == pytest.approx(0.264575131, rel=1e-6)
