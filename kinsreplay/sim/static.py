"""A static session: the unit standing still on a bench (alignment and sensor-noise studies).

The Earth still turns under it, so the perfect gyros read the Earth rate resolved in body
axes and the accelerometers read minus normal gravity (Groves, 2nd ed., sec. 5.6).
Configuration: ``simulation.static`` (position, attitude in degrees, duration).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay.sim.trajectory import Trajectory


def static_trajectory(config: dict[str, Any], duration_s: float | None = None) -> Trajectory:
    """A still unit at the configured place and attitude for ``duration_s`` (None: configured)."""
    sim = config["simulation"]
    c = sim["static"]
    rate = sim["knot_rate_hz"]
    end = c["duration_s"] if duration_s is None else duration_s
    t = np.arange(0.0, end + 0.5 / rate, 1.0 / rate)
    t = t[t <= end + 1e-9]
    angles = np.zeros((t.size, 5))
    angles[:, 0] = math.radians(c["heading_deg"])
    angles[:, 1] = math.radians(c["pitch_deg"])
    angles[:, 2] = math.radians(c["roll_deg"])
    info = {"scenario": "static", "place": f"{c['lat_deg']} N {c['lon_deg']} E {c['alt_m']} m"}
    return Trajectory(t, np.zeros((t.size, 3)), angles, math.radians(c["lat_deg"]),
                      math.radians(c["lon_deg"]), c["alt_m"], None, "static", info)
