"""The Rerun recording (.rrd) of a replay, logged in bulk column sends.

Everything is logged with ``RecordingStream.send_columns`` — one call per entity per
:data:`FLUSH_ROWS` buffered samples, never one call per sample — on the timeline ``time`` (a
duration: seconds of the recording's clock). Samples are thinned to ``rate_hz`` (the first
epoch of each 1/rate bin, :mod:`kinsreplay.replay.thinning`); the static overview tracks keep one point per
``track_interval_s``, so memory is bounded by the recording's length over that interval.

Entities (degrees and metres at this edge; the local 3D frame is NED at the first solution
position, declared with ``ViewCoordinates.FRD`` = x north, y east, z down):

* ``map/solution``, ``map/reference`` — ``GeoPoints`` (lat, lon in degrees) over time, and
  ``map/solution_track``, ``map/reference_track`` — static ``GeoLineStrings``;
* ``world/solution``, ``world/reference`` — ``Points3D`` in local NED (m); ``world/body`` — a
  ``Transform3D`` (position and attitude quaternion body FRD -> NED); ``world/solution_track``,
  ``world/reference_track`` — static ``LineStrips3D``;
* ``attitude/{roll,pitch,heading}_deg`` and ``attitude/reference/...`` — ``Scalars``;
* ``errors/{horizontal_m,north_m,east_m,down_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,heading_deg}``;
* ``gnss/outage`` — 1 inside a simulated GNSS outage, 0 outside (step series), marking the
  intervals on every plot's timeline; ``gnss/used`` — the solution's GNSS-used flag;
* ``bias/gyro_{x,y,z}_dph`` (deg/h), ``bias/acc_{x,y,z}_mg`` (milli-g, g = 9.80665 m/s²);
* ``innovation/<source>/{nis,r0,r1,r2}`` (source: gnss_position, gnss_velocity, ...);
* ``airdata/{ias_mps,tas_mps,mach,h_abs_m,h_rel_m,vz_mps}``; ``events`` — ``TextLog``.

A default blueprint (:func:`default_blueprint`) travels with the file. The file is written
under a temporary name and renamed when complete (as
:func:`kinsreplay.fileio.atomic_output`), so an interrupted run leaves no complete-looking .rrd.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay.fileio import partial_path
from kinsreplay.replay.thinning import Thinner

DEG = 180.0 / math.pi
G0 = 9.80665
#: rows buffered per entity before one ``send_columns`` call
FLUSH_ROWS = 4096

INNOVATION_SOURCES = {0: "gnss_position", 1: "gnss_velocity", 2: "air_velocity", 3: "non_holonomic",
                      4: "zero_velocity", 5: "baro_altitude", 6: "magnetic_heading"}
_ERROR_FIELDS = (("horizontal_m", "horizontal_m", 1.0), ("north_m", "north_m", 1.0),
                 ("east_m", "east_m", 1.0),
                 ("down_m", "down_m", 1.0), ("vn_mps", "vn_mps", 1.0), ("ve_mps", "ve_mps", 1.0),
                 ("vd_mps", "vd_mps", 1.0), ("roll_deg", "roll_rad", DEG), ("pitch_deg", "pitch_rad", DEG),
                 ("heading_deg", "heading_rad", DEG))
_AIR_FIELDS = ("ias_mps", "tas_mps", "mach", "h_abs_m", "h_rel_m", "vz_mps")
_COLORS = {"solution": (230, 90, 30, 255), "reference": (40, 120, 230, 255)}


def default_blueprint() -> object:
    """The viewer layout: map and local 3D view on the left; attitude, errors (with the GNSS
    outage step series on both), biases / innovations / air data and the event log on the right."""
    import rerun.blueprint as rrb

    def series(origin: str, name: str) -> object:
        return rrb.TimeSeriesView(origin=origin, contents=["$origin/**", "/gnss/outage"], name=name)

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.MapView(origin="map", name="Map (solution, reference)"),
                     rrb.Spatial3DView(origin="world", name="Local NED (x north, y east, z down)")),
        rrb.Vertical(series("attitude", "Attitude, deg"), series("errors", "Errors: m, m/s, deg"),
                     rrb.Tabs(series("bias", "Estimated biases"), series("innovation", "Innovations, NIS"),
                              series("airdata", "Air data")),
                     rrb.TextLogView(origin="events", name="Events")),
        column_shares=[2, 3]))


class RerunWriter:
    """Streams a replay's channels into ``path`` (.rrd), block by block."""

    def __init__(self, path: str | os.PathLike[str], rate_hz: float = 20.0, track_interval_s: float = 1.0,
                 application_id: str = "kins-replay") -> None:
        import rerun as rr

        self._rr = rr
        self.path = Path(path)
        if self.path.parent and not self.path.parent.exists():
            from kinsreplay.errors import KinsError

            raise KinsError(f"{self.path}: output folder {self.path.parent} does not exist")
        self._tmp = partial_path(self.path)
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(str(self._tmp), default_blueprint=default_blueprint())
        self.rec.log("world", rr.ViewCoordinates.FRD, static=True)
        self.rec.log("gnss/outage", rr.SeriesLines(names="GNSS outage (1 = withheld)",
                                                   interpolation_mode="StepAfter"), static=True)
        self._thin = {k: Thinner(rate_hz) for k in ("solution", "reference", "error", "air", "bias")}
        self._track_thin = {k: Thinner(1.0 / track_interval_s) for k in ("solution", "reference")}
        self._tracks: dict[str, list[np.ndarray]] = {"solution": [], "reference": []}
        self._origin: tuple[float, float, float] | None = None
        self._buffers: dict[str, tuple[Any, list[np.ndarray], dict[str, list[np.ndarray]], list[int]]] = {}
        self._closed = False

    # -- helpers ---------------------------------------------------------------------------
    def _send(self, entity: str, t: np.ndarray, builder: Any, **arrays: np.ndarray) -> None:
        """Buffer rows of ``entity``; one ``send_columns`` per :data:`FLUSH_ROWS` rows (or at close)."""
        if len(t) == 0:
            return
        buf = self._buffers.get(entity)
        if buf is None:
            buf = self._buffers[entity] = (builder, [], {k: [] for k in arrays}, [0])
        buf[1].append(np.asarray(t, dtype=np.float64))
        for k, v in arrays.items():
            buf[2][k].append(np.asarray(v))
        buf[3][0] += len(t)
        if buf[3][0] >= FLUSH_ROWS:
            self._flush(entity)

    def _flush(self, entity: str) -> None:
        builder, times, cols, count = self._buffers.pop(entity)
        if count[0] == 0:
            return
        columns = builder(**{k: np.concatenate(v) for k, v in cols.items()})
        self.rec.send_columns(entity, indexes=[self._rr.TimeColumn("time", duration=np.concatenate(times))],
                              columns=columns)

    def _scalars(self, entity: str, t: np.ndarray, values: np.ndarray) -> None:
        self._send(entity, t, self._rr.Scalars.columns, scalars=np.asarray(values, dtype=np.float64))

    def _ned(self, lat: np.ndarray, lon: np.ndarray, h: np.ndarray) -> np.ndarray:
        from kinsreplay.nav.earth import geodetic_to_ned

        if self._origin is None:
            self._origin = (float(lat[0]), float(lon[0]), float(h[0]))
        n, e, d = geodetic_to_ned(lat, lon, h, *self._origin)
        return np.column_stack([n, e, d])

    def _states(self, kind: str, rec: np.ndarray) -> None:
        rr = self._rr
        ok = np.isfinite(rec["lat_rad"]) & np.isfinite(rec["lon_rad"]) & np.isfinite(rec["alt_m"])
        t = rec["time_s"]
        if ok.any():
            p = rec[ok]
            ll = np.column_stack([p["lat_rad"] * DEG, p["lon_rad"] * DEG])
            self._send(f"map/{kind}", p["time_s"], rr.GeoPoints.columns, positions=ll)
            ned = self._ned(p["lat_rad"], p["lon_rad"], p["alt_m"])
            self._send(f"world/{kind}", p["time_s"], rr.Points3D.columns, positions=ned)
            keep = self._track_thin[kind].mask(p["time_s"])
            if keep.any():
                self._tracks[kind].append(np.column_stack([ll[keep], ned[keep]]))
        prefix = "attitude" if kind == "solution" else "attitude/reference"
        for name in ("roll", "pitch", "heading"):
            self._scalars(f"{prefix}/{name}_deg", t, rec[f"{name}_rad"] * DEG)

    # -- public logging --------------------------------------------------------------------
    def log_solution(self, sol: np.ndarray) -> None:
        """``kins.NavSolution`` records: map and 3D position, body pose, attitude, flags."""
        if len(sol) == 0:
            return
        sol = self._thin["solution"].thin(sol)
        if len(sol) == 0:
            return
        self._states("solution", sol)
        ok = np.isfinite(sol["lat_rad"])
        if ok.any():
            from kinsreplay.nav.attitude import euler_to_quat_array

            p = sol[ok]
            q = np.asarray(euler_to_quat_array(p["roll_rad"], p["pitch_rad"], p["heading_rad"]))
            xyzw = np.column_stack([q[:, 1], q[:, 2], q[:, 3], q[:, 0]])
            ned = self._ned(p["lat_rad"], p["lon_rad"], p["alt_m"])
            self._send("world/body", p["time_s"], self._rr.Transform3D.columns, translation=ned,
                       quaternion=xyzw)
        self._scalars("gnss/used", sol["time_s"], sol["gnss_used"].astype(np.float64))

    def log_reference(self, ref: np.ndarray) -> None:
        """``kins.Reference`` records (the reference or the truth)."""
        if len(ref):
            ref = self._thin["reference"].thin(ref)
            if len(ref):
                self._states("reference", ref)

    def log_errors(self, err: np.ndarray) -> None:
        """``kins.NavError`` records, as m, m/s and degrees."""
        if len(err) == 0:
            return
        err = self._thin["error"].thin(err)
        for name, field, scale in _ERROR_FIELDS:
            self._scalars(f"errors/{name}", err["time_s"], err[field] * scale)

    def log_bias(self, bias: np.ndarray) -> None:
        """``kins.SensorBias`` records: gyro bias in deg/h, accelerometer bias in milli-g."""
        if len(bias) == 0:
            return
        bias = self._thin["bias"].thin(bias)
        for ax in "xyz":
            self._scalars(f"bias/gyro_{ax}_dph", bias["time_s"], bias[f"gyro_bias_{ax}"] * DEG * 3600.0)
            self._scalars(f"bias/acc_{ax}_mg", bias["time_s"], bias[f"acc_bias_{ax}"] / G0 * 1000.0)

    def log_innovation(self, inn: np.ndarray) -> None:
        """``kins.Innovation`` records, per measurement source (all of them: they are few)."""
        for code in np.unique(inn["source"]) if len(inn) else []:
            sel = inn[inn["source"] == code]
            name = INNOVATION_SOURCES.get(int(code), f"source_{int(code)}")
            for comp in ("nis", "r0", "r1", "r2"):
                if np.isfinite(sel[comp]).any():
                    self._scalars(f"innovation/{name}/{comp}", sel["time_s"], sel[comp])

    def log_airdata(self, air: np.ndarray) -> None:
        """``kins.AirDataSolution`` records."""
        if len(air) == 0:
            return
        air = self._thin["air"].thin(air)
        for name in _AIR_FIELDS:
            self._scalars(f"airdata/{name}", air["time_s"], air[name])

    def log_events(self, events: list[tuple[float, str, str]]) -> None:
        """Replay events ``(time_s, kind, detail)`` as a text log."""
        if not events:
            return
        t = np.array([e[0] for e in events], dtype=np.float64)
        text = [f"{kind}: {detail}" if detail else kind for _, kind, detail in events]
        level = ["WARN" if ("reject" in kind or "outage" in kind) else "INFO" for _, kind, _ in events]
        self.rec.send_columns("events", indexes=[self._rr.TimeColumn("time", duration=t)],
                              columns=self._rr.TextLog.columns(text=text, level=level))

    def log_outages(self, outages: list[tuple[float, float]], t_start: float) -> None:
        """The outage intervals ``(start_s, duration_s)`` as a 0/1 step series."""
        t = [t_start]
        v = [0.0]
        for start, dur in outages:
            t += [start, start + dur]
            v += [1.0, 0.0]
        self._scalars("gnss/outage", np.array(t), np.array(v))

    def close(self) -> None:
        """Log the static tracks, finish the file and move it to its final name."""
        if self._closed:
            return
        rr = self._rr
        for entity in list(self._buffers):
            self._flush(entity)
        for kind, parts in self._tracks.items():
            if not parts:
                continue
            pts = np.concatenate(parts)
            color = _COLORS[kind]
            self.rec.log(f"map/{kind}_track", rr.GeoLineStrings(lat_lon=[pts[:, :2]], colors=[color]),
                         static=True)
            self.rec.log(f"world/{kind}_track", rr.LineStrips3D([pts[:, 2:]], colors=[color]), static=True)
        self.rec.flush()
        self.rec.disconnect()
        self._closed = True
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Stop writing and remove the partial file."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self.rec.disconnect()
        with contextlib.suppress(FileNotFoundError):
            self._tmp.unlink()


def rrd_entities(path: str | os.PathLike[str]) -> set[str]:
    """The entity paths in an .rrd file, read back with Rerun's own reader."""
    from rerun.chunk import RrdReader

    return {str(p) for p in RrdReader(str(path)).store().schema().entity_paths()}
