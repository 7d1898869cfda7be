"""The shipped samples: present, within the 20 MB budget, and made as samples/README.md says."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kinsreplay.store import McapReader

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def _commands() -> dict[str, str]:
    text = (SAMPLES / "README.md").read_text()
    pattern = r"kins-replay simulate (\S+) -o samples/\S+[^`]*"
    return {m.group(1): m.group(0) for m in re.finditer(pattern, text)}


def test_samples_fit_the_budget() -> None:
    files = sorted(SAMPLES.glob("*.mcap"))
    assert {f.name for f in files} == {"drive.mcap", "flight.mcap", "gyro-calibration.mcap"}
    assert sum(f.stat().st_size for f in files) <= 20_000_000


@pytest.mark.parametrize(("name", "scenario"), [("drive.mcap", "drive"), ("flight.mcap", "flight")])
def test_sample_metadata_matches_its_command(name: str, scenario: str) -> None:
    command = _commands()[scenario]
    seed = re.search(r"--seed (\d+)", command).group(1)
    with McapReader(SAMPLES / name) as r:
        meta = r.metadata()
        topics = r.topics()
    assert meta["simulation"]["scenario"] == scenario and meta["simulation"]["seed"] == seed
    duration = re.search(r"--duration (\S+)", command)
    if duration:
        assert float(meta["simulation"]["duration_s"]) == pytest.approx(float(duration.group(1)))
    assert {"/imu", "/gnss", "/air", "/mag", "/reference", "/truth"} <= set(topics)
    assert topics["/imu"].count >= 100_000
    assert "--config samples/samples.toml" in command
