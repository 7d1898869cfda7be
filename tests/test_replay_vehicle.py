"""The engine hands the recording's metadata to the INS/GNSS filter, which picks the vehicle.

A PX4 ULog import has /air without pitot pressure; without its metadata the filter's
fallback rule would take it for a ground vehicle and apply the non-holonomic constraint.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from kinsreplay.store import McapReader

ULOG = Path(__file__).parent / "data" / "px4" / "px4_sitl_events_trimmed.ulg"


def _run(*args: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "kinsreplay", *args], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def _mode_metadata(path: Path) -> dict:
    with McapReader(path) as r:
        return json.loads(r.metadata()["kinsreplay.replay"]["mode_metadata"])


def test_px4_log_is_an_air_vehicle_and_a_drive_is_ground(tmp_path: Path) -> None:
    _run("import", "ulog", str(ULOG), "-o", str(tmp_path / "px4.mcap"))
    _run("replay", str(tmp_path / "px4.mcap"), "--mode", "ins-gnss", "-o", str(tmp_path / "o1.mcap"),
         "--quiet")
    meta = _mode_metadata(tmp_path / "o1.mcap")
    assert meta["vehicle"].startswith("air") and meta["nhc"] is False and meta["nhc_updates"] == 0

    _run("simulate", "drive", "-o", str(tmp_path / "d.mcap"), "--duration", "150", "--seed", "4")
    _run("replay", str(tmp_path / "d.mcap"), "--mode", "ins-gnss", "-o", str(tmp_path / "o2.mcap"), "--quiet")
    meta = _mode_metadata(tmp_path / "o2.mcap")
    assert meta["vehicle"].startswith("ground") and meta["nhc"] is True and meta["nhc_updates"] > 100


def test_ground_vehicle_outage_is_free_inertial_even_with_static_pressure(tmp_path: Path) -> None:
    """A car's /air holds static pressure only: its GNSS outage runs free-inertial (mode 3, with
    the NHC), not the baro-inertial reserve mode (mode 1), which needs the true airspeed; and
    no barometric-height update is made."""
    _run("simulate", "drive", "-o", str(tmp_path / "d.mcap"), "--duration", "200", "--seed", "3")
    _run("replay", str(tmp_path / "d.mcap"), "--mode", "ins-gnss", "--gnss-outage", "150:30",
         "-o", str(tmp_path / "o.mcap"), "--quiet")
    with McapReader(tmp_path / "o.mcap") as r:
        sol = r.read("/nav/solution")
        events = r.read_messages("/replay/events")
    meta = _mode_metadata(tmp_path / "o.mcap")
    inside = (sol["time_s"] > 152.0) & (sol["time_s"] < 180.0)
    assert set(sol["mode"][inside].tolist()) == {3}
    assert 1 not in set(sol["mode"].tolist())
    switches = [e["detail"] for e in events if e["kind"] == "mode_switch"]
    assert switches == ["ins-gnss -> free-inertial", "free-inertial -> ins-gnss"]
    assert meta["baro_altitude_updates"] == 0 and meta["air_velocity_updates"] == 0
