"""Where a replay's records go: OUT.mcap channels, the .rrd, the errors and the statistics.

:class:`OutputSink` receives the navigation mode's records block by block, in time order, and

* marks ``in_outage`` on every solution epoch inside a simulated GNSS outage;
* thins the solution to ``--output-rate`` (:mod:`kinsreplay.replay.thinning`) and writes it as
  ``/nav/solution``; ``/nav/location`` (``foxglove.LocationFix``: degrees, metres, a diagonal
  covariance from the solution's 1σ) at ``replay.location_rate_hz``;
* computes ``/nav/error`` at the chosen reference channel's own epochs, the IMU-rate solution
  (before any thinning) interpolated to them (:class:`kinsreplay.analysis.errors.ReferenceEpochErrors`),
  and feeds the statistics (:class:`kinsreplay.analysis.stats.StatsAccumulator`) with exactly
  the records it writes, so ``kins-replay stats`` on the file reproduces them;
* passes ``/nav/sensor_bias``, ``/nav/innovation``, ``/nav/airdata`` through, and logs all of
  it to the Rerun writer when there is one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay.channels import (
    NAV_AIRDATA,
    NAV_ERROR,
    NAV_INNOVATION,
    NAV_LOCATION,
    NAV_SENSOR_BIAS,
    NAV_SOLUTION,
)
from kinsreplay.replay.thinning import Thinner

#: the forward (unsmoothed) solution, written beside the smoothed one with ``--smooth``
NAV_SOLUTION_FORWARD = "/nav/solution_forward"
DEG = 180.0 / math.pi


def outage_mask(t: np.ndarray, outages: list[tuple[float, float]]) -> np.ndarray:
    """True at epochs ``t`` (s) inside any outage ``[start, start + duration]``."""
    m = np.zeros(len(t), dtype=bool)
    for start, dur in outages:
        m |= (t >= start) & (t <= start + dur)
    return m


def write_locations(writer: Any, sol: np.ndarray) -> None:
    """``foxglove.LocationFix`` messages of solution records, in bulk
    (:meth:`kinsreplay.store.McapWriter.write_location_fixes`): WGS-84 degrees, ellipsoidal
    height; the position covariance diagonal (ENU, m²) from the solution's 1σ, type 2
    (diagonal known), or zeros and type 0 (unknown) where a 1σ is not finite."""
    t = np.asarray(sol["time_s"], dtype=np.float64)
    ve, vn, vd = (np.asarray(sol[f], dtype=np.float64) ** 2
                  for f in ("pos_std_e_m", "pos_std_n_m", "pos_std_d_m"))
    known = np.isfinite(ve) & np.isfinite(vn) & np.isfinite(vd)
    cov = np.zeros((len(t), 9))
    cov[:, 0] = np.where(known, ve, 0.0)
    cov[:, 4] = np.where(known, vn, 0.0)
    cov[:, 8] = np.where(known, vd, 0.0)
    writer.write_location_fixes(NAV_LOCATION, t, np.asarray(sol["lat_rad"], dtype=np.float64) * DEG,
                                np.asarray(sol["lon_rad"], dtype=np.float64) * DEG,
                                np.asarray(sol["alt_m"], dtype=np.float64), cov,
                                np.where(known, 2, 0).astype(np.int64))


class OutputSink:
    """Writes one run's outputs; see the module docstring."""

    def __init__(self, writer: Any, replay_cfg: dict[str, Any], outages: list[tuple[float, float]],
                 output_rate_hz: float | None, with_reference: bool, rrd: Any = None,
                 stats_from_time_s: float = -math.inf) -> None:
        from kinsreplay.analysis.errors import ReferenceEpochErrors
        from kinsreplay.analysis.stats import StatsAccumulator

        self.w = writer
        self.outages = outages
        self.rrd = rrd
        self._out_thin = Thinner(output_rate_hz) if output_rate_hz else None
        self._fwd_thin = Thinner(output_rate_hz) if output_rate_hz else None
        self._loc_thin = Thinner(replay_cfg["location_rate_hz"])
        self.errors = ReferenceEpochErrors(replay_cfg["reference_max_gap_s"]) if with_reference else None
        self.stats = StatsAccumulator(outages, replay_cfg["recovery_window_s"], replay_cfg["recovery_factor"],
                                      replay_cfg["recovery_hold_s"], from_time_s=stats_from_time_s)
        self.counts = {"solution": 0, "solution_in": 0, "error": 0, "location": 0, "sensor_bias": 0,
                       "innovation": 0, "airdata": 0, "forward": 0}
        self.first_t: float | None = None
        self.last_t: float | None = None

    def mark_outages(self, sol: np.ndarray) -> np.ndarray:
        """``in_outage`` set from the outage intervals (in place; returns the records)."""
        if len(sol) and self.outages:
            sol["in_outage"] = outage_mask(sol["time_s"], self.outages).astype(sol["in_outage"].dtype)
        elif len(sol):
            sol["in_outage"] = 0
        return sol

    def reference(self, ref: np.ndarray) -> None:
        """Reference (or truth) records of this block."""
        if self.errors is not None and len(ref):
            self.errors.push_reference(ref)
            if self.rrd is not None:
                self.rrd.log_reference(ref)

    def forward_solution(self, sol: np.ndarray) -> None:
        """With ``--smooth``: the forward filter's solution (thinned like the output)."""
        sol = self._fwd_thin.thin(sol) if self._fwd_thin is not None else sol
        if len(sol):
            self.w.write_records(NAV_SOLUTION_FORWARD, sol, schema="kins.NavSolution")
            self.counts["forward"] += len(sol)

    def solution(self, sol: np.ndarray) -> None:
        """The final solution of this block (forward, or smoothed): write it and its errors."""
        self.counts["solution_in"] += len(sol)
        self.mark_outages(sol)
        if self.errors is not None:
            self._write_errors(self.errors.push_solution(sol))
        if self._out_thin is not None:
            sol = self._out_thin.thin(sol)
        if len(sol) == 0:
            return
        if self.first_t is None:
            self.first_t = float(sol["time_s"][0])
        self.last_t = float(sol["time_s"][-1])
        self.w.write_records(NAV_SOLUTION, sol)
        self.counts["solution"] += len(sol)
        loc = sol[self._loc_thin.mask(sol["time_s"])]
        if len(loc):
            write_locations(self.w, loc)
            self.counts["location"] += len(loc)
        if self.rrd is not None:
            self.rrd.log_solution(sol)

    def _write_errors(self, err: np.ndarray) -> None:
        if len(err) == 0:
            return
        self.w.write_records(NAV_ERROR, err)
        self.counts["error"] += len(err)
        self.stats.push(err)
        if self.rrd is not None:
            self.rrd.log_errors(err)

    def records(self, topic: str, recs: np.ndarray) -> None:
        """Pass-through channels: ``/nav/sensor_bias``, ``/nav/innovation``, ``/nav/airdata``."""
        if recs is None or len(recs) == 0:
            return
        self.w.write_records(topic, recs)
        if topic == NAV_SENSOR_BIAS:
            self.counts["sensor_bias"] += len(recs)
            if self.rrd is not None:
                self.rrd.log_bias(recs)
        elif topic == NAV_INNOVATION:
            self.counts["innovation"] += len(recs)
            if self.rrd is not None:
                self.rrd.log_innovation(recs)
        elif topic == NAV_AIRDATA:
            self.counts["airdata"] += len(recs)
            if self.rrd is not None:
                self.rrd.log_airdata(recs)

    def finish(self) -> None:
        """End of the run: reference epochs after the solution's last epoch give no error row."""
        if self.errors is not None:
            self._write_errors(self.errors.finish())
