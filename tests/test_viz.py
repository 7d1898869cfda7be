"""The Rerun writer: the .rrd loads back with Rerun's own reader and holds the entities."""

from __future__ import annotations

import math

import numpy as np

from kinsreplay.channels import (
    NAV_ERROR,
    NAV_INNOVATION,
    NAV_SENSOR_BIAS,
    NAV_SOLUTION,
    REFERENCE,
    empty_records,
)
from kinsreplay.viz.rerun_writer import RerunWriter, rrd_entities


def _states(topic: str, t: np.ndarray) -> np.ndarray:
    rec = empty_records(topic, len(t))
    rec["time_s"] = t
    rec["lat_rad"] = math.radians(55.4) + 1e-7 * t
    rec["lon_rad"] = math.radians(43.8)
    rec["alt_m"] = 150.0
    for f in ("vn_mps", "ve_mps", "vd_mps", "roll_rad", "pitch_rad"):
        rec[f] = 0.0
    rec["heading_rad"] = 0.3
    return rec


def test_rrd_round_trip(tmp_path) -> None:
    t = np.arange(0.0, 30.0, 0.005)
    out = tmp_path / "run.rrd"
    w = RerunWriter(out, rate_hz=20.0)
    for part in np.array_split(np.arange(len(t)), 4):
        sol = _states(NAV_SOLUTION, t[part])
        sol["mode"] = 2
        w.log_solution(sol)
        w.log_reference(_states(REFERENCE, t[part][::20]))
        err = empty_records(NAV_ERROR, len(part))
        err["time_s"] = t[part]
        err["horizontal_m"] = 1.0
        w.log_errors(err)
        bias = empty_records(NAV_SENSOR_BIAS, len(part))
        bias["time_s"] = t[part]
        bias["gyro_bias_x"] = 1e-4
        w.log_bias(bias)
    inn = empty_records(NAV_INNOVATION, 10)
    inn["time_s"] = np.arange(10.0)
    inn["source"] = 1
    inn["nis"] = 1.0
    inn["r0"] = 0.1
    w.log_innovation(inn)
    w.log_outages([(10.0, 5.0)], 0.0)
    w.log_events([(10.0, "outage_start", ""), (15.0, "outage_end", "")])
    assert not out.exists()
    w.close()
    ents = rrd_entities(out)
    for e in ("/map/solution", "/map/reference", "/map/solution_track", "/world/solution", "/world/body",
              "/attitude/heading_deg", "/attitude/reference/roll_deg", "/errors/horizontal_m",
              "/gnss/outage", "/bias/gyro_x_dph", "/innovation/gnss_velocity/nis", "/events"):
        assert e in ents, (e, sorted(ents))
    assert not list(tmp_path.glob(".*partial*"))
    from rerun.chunk import RrdReader

    assert len(RrdReader(str(out)).blueprints()) == 1     # the default layout travels with the file


def test_rrd_abort_leaves_nothing(tmp_path) -> None:
    out = tmp_path / "run.rrd"
    w = RerunWriter(out)
    w.log_solution(_states(NAV_SOLUTION, np.arange(0.0, 1.0, 0.005)))
    w.abort()
    assert not out.exists()
    assert not list(tmp_path.iterdir())
