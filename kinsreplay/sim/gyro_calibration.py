"""A simulated rate-table calibration session of the KINS wave gyros (for ``calibrate gyro``).

The classic multi-position rate-table calibration (Titterton & Weston, Strapdown Inertial
Navigation Technology, 2nd ed., sec. 8.3; the paper leaves the fitting procedure open): in a
thermal chamber holding each of several temperature plateaus, each gyro axis in turn is
mounted pointing up on a single-axis rate table; the table stands still (a static interval,
for the bias) and then turns at constant rates in both directions (for the scale factors).
Between plateaus the chamber ramps linearly while the table stands still (recorded, but not
part of any segment).

The axis under test, pointing up, senses table rate + Omega_E sin(lat); the two horizontal
axes sense the horizontal Earth rate Omega_E cos(lat) turning with the table.  Accelerometers
read +g on the up axis (no accelerometer errors: they are not calibrated here).  The segment
list (the rate table's command log) goes into the MCAP metadata as JSON, with the true rate
along the tested axis, so the fit (``kinsreplay.calibration.gyro_fit``) needs no Earth model.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay.channels import IMU, empty_records
from kinsreplay.sim.gyro_model import WaveGyroModel

OMEGA_E = 7.292115e-5          #: Earth rotation rate, rad/s (WGS-84)
G_LOCAL = 9.8155               #: gravity at the calibration site, m/s^2 (56 deg N)
METADATA_NAME = "gyro_calibration"


@dataclass
class CalibrationSchedule:
    """The session plan: temperatures (degC), table rates (deg/s, magnitudes; each run both
    ways), durations (s), site latitude (deg)."""

    temps_c: list[float] = field(default_factory=lambda: [-55.0, -40.0, -25.0, -10.0, 5.0, 20.0,
                                                           35.0, 50.0, 60.0])
    rates_dps: list[float] = field(default_factory=lambda: [5.0, 20.0, 60.0, 150.0, 300.0])
    static_s: float = 100.0
    rate_s: float = 8.0
    transition_s: float = 60.0
    lat_deg: float = 56.0

    @classmethod
    def quick(cls) -> CalibrationSchedule:
        """A short session (3 plateaus, 2 rates) for tests and demonstrations."""
        return cls(temps_c=[-40.0, 10.0, 60.0], rates_dps=[20.0, 200.0], static_s=10.0, rate_s=4.0,
                   transition_s=10.0)


def _plan(s: CalibrationSchedule) -> list[dict[str, Any]]:
    """Consecutive intervals: dicts with duration, temp0/temp1 (ramp), axis up, table rate, segment kind."""
    plan: list[dict[str, Any]] = []
    prev_temp: float | None = None
    for temp in s.temps_c:
        if prev_temp is not None:
            plan.append({"kind": "transition", "dur": s.transition_s, "temp0": prev_temp, "temp1": temp,
                         "axis": 2, "rate": 0.0})
        for axis in range(3):
            plan.append({"kind": "static", "dur": s.static_s, "temp0": temp, "temp1": temp,
                         "axis": axis, "rate": 0.0})
            for r in s.rates_dps:
                for sign in (1.0, -1.0):
                    plan.append({"kind": "rate", "dur": s.rate_s, "temp0": temp, "temp1": temp,
                                 "axis": axis, "rate": sign * np.radians(r)})
        prev_temp = temp
    return plan


def simulate_gyro_calibration(model: WaveGyroModel, schedule: CalibrationSchedule | None = None,
                              rate_hz: float = 200.0) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Simulate a session with gyro ``model``: ``(/imu records, segments)``.

    Each segment: ``{"axis": "x"|"y"|"z", "kind": "static"|"rate", "t0_s", "t1_s", "temp_c",
    "table_rate_rps", "earth_rate_rps", "true_rate_rps"}`` (rates along the tested axis, rad/s).
    """
    s = schedule or CalibrationSchedule()
    plan = _plan(s)
    dt = 1.0 / rate_hz
    counts = np.array([int(round(p["dur"] * rate_hz)) for p in plan])
    n = int(counts.sum())
    idx = np.repeat(np.arange(len(plan)), counts)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    frac = (np.arange(n) - start[idx] + 0.5) / counts[idx]
    temp0 = np.array([p["temp0"] for p in plan])[idx]
    temp1 = np.array([p["temp1"] for p in plan])[idx]
    temp = temp0 + (temp1 - temp0) * frac
    axis_up = np.array([p["axis"] for p in plan])[idx]
    table = np.array([p["rate"] for p in plan])[idx]
    lat = np.radians(s.lat_deg)
    earth_up = OMEGA_E * np.sin(lat)
    earth_h = OMEGA_E * np.cos(lat)
    theta = np.cumsum(table) * dt
    omega = np.empty((n, 3))
    acc = np.zeros((n, 3))
    rows = np.arange(n)
    omega[rows, axis_up] = table + earth_up
    h1 = (axis_up + 1) % 3
    h2 = (axis_up + 2) % 3
    omega[rows, h1] = earth_h * np.cos(theta)
    omega[rows, h2] = -earth_h * np.sin(theta)
    acc[rows, axis_up] = G_LOCAL
    gyro, freq = model.measure(omega, temp, dt)

    rec = empty_records(IMU, n)
    rec["time_s"] = dt * np.arange(1, n + 1)
    rec["dt_s"] = dt
    for k, a in enumerate("xyz"):
        rec[f"gyro_{a}"] = gyro[:, k]
        rec[f"acc_{a}"] = acc[:, k]
        rec[f"gyro_freq_{a}"] = freq[:, k]
    rec["temp_k"] = temp + 273.15

    segments = []
    t_edges = np.concatenate([[0.0], np.cumsum(counts) * dt])
    for p, t0, t1 in zip(plan, t_edges[:-1], t_edges[1:], strict=True):
        if p["kind"] == "transition":
            continue
        segments.append({"axis": "xyz"[p["axis"]], "kind": p["kind"], "t0_s": float(t0), "t1_s": float(t1),
                         "temp_c": float(p["temp0"]), "table_rate_rps": float(p["rate"]),
                         "earth_rate_rps": float(earth_up), "true_rate_rps": float(p["rate"] + earth_up)})
    return rec, segments


def session_metadata(segments: list[dict[str, Any]], schedule: CalibrationSchedule, seed: int | None,
                     rate_hz: float) -> dict[str, str]:
    """The MCAP metadata record ``gyro_calibration`` describing the session."""
    return {"generator": "kins-replay simulate gyro-calibration", "seed": str(seed),
            "rate_hz": str(rate_hz), "lat_deg": str(schedule.lat_deg),
            "schedule": json.dumps(asdict(schedule)), "segments": json.dumps(segments)}


def write_raw_session(imu: np.ndarray, segments: list[dict[str, Any]], folder: str | Path) -> list[Path]:
    """The session as raw files: ``imu.csv`` (DESIGN.md format: deg/s, m/s^2, Hz, degC; FRD) and
    ``segments.json`` (the rate-table log, SI), for ``import csv`` + ``calibrate gyro --segments``."""
    import pandas as pd

    from kinsreplay.fileio import atomic_output

    folder = Path(folder)
    cols: dict[str, np.ndarray] = {"time_s": imu["time_s"]}
    for a in "xyz":
        cols[f"gyro_{a}_dps"] = np.degrees(imu[f"gyro_{a}"])
    for a in "xyz":
        cols[f"acc_{a}_mps2"] = imu[f"acc_{a}"]
    for a in "xyz":
        cols[f"gyro_freq_{a}_hz"] = imu[f"gyro_freq_{a}"]
    cols["temp_c"] = imu["temp_k"] - 273.15
    csv_path = folder / "imu.csv"
    with atomic_output(csv_path) as tmp:
        pd.DataFrame(cols).to_csv(tmp, index=False, float_format="%.12g", lineterminator="\n")
    json_path = folder / "segments.json"
    with atomic_output(json_path) as tmp:
        Path(tmp).write_text(json.dumps(segments, indent=1) + "\n")
    return [csv_path, json_path]
