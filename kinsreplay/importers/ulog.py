"""Importer for PX4 flight logs (ULog, read with pyulog).

Topics used (first instance, multi_id 0):

- ``sensor_combined`` -> ``/imu``: ``gyro_rad`` (rad/s) and ``accelerometer_m_s2`` (m/s^2),
  body FRD as PX4 uses; time = ``timestamp`` (the gyro sample); ``dt_s`` = ``gyro_integral_dt``,
  which is seconds (float) in old logs and microseconds (integer) in newer ones — told apart
  by its type and size.  The accelerometer's small timestamp offset
  (``accelerometer_timestamp_relative``) is not applied.
- ``vehicle_magnetometer`` -> ``/mag``: ``magnetometer_ga`` gauss x 1e-4 -> T, FRD.
- ``vehicle_air_data`` -> ``/air``: ``baro_pressure_pa`` is the static pressure (logs without
  it: ``sensor_baro.pressure``, hPa or Pa told apart by size).  Total
  pressure = static + impact pressure, taken from whichever of ``differential_pressure``
  (``differential_pressure_raw_pa`` / ``differential_pressure_pa``) or ``airspeed``
  (``indicated_airspeed_m_s`` through :func:`kinsreplay.nav.airdata.impact_pressure_from_ias`)
  has more samples, linearly interpolated to the baro times (NaN across gaps > 1.1 s).  The air
  temperature is left NaN: PX4's baro temperature is the sensor's, not the air's.
- ``vehicle_gps_position`` (else ``sensor_gps``) -> ``/gnss``: lat/lon either int 1e-7 deg (old)
  or float deg (new), ellipsoidal height (``alt_ellipsoid`` mm or ``altitude_ellipsoid_m``),
  NED velocity, ``eph``/``epv`` as the 1-sigma per-axis horizontal/vertical errors (as EKF2
  uses them), ``s_variance_m_s`` as velocity 1-sigma.  PX4 fix types 3 (3D) -> 1, 4 (DGPS) and 8
  (PPP) -> 2, 5 (RTK float) -> 5, 6 (RTK fixed) -> 4; types 0-2 and 7 are rejected.
- the onboard estimator -> ``/reference`` (marked in the metadata as an onboard estimate, not an
  independent reference): attitude from ``vehicle_attitude`` (q FRD -> NED, to roll, pitch,
  heading with :func:`kinsreplay.nav.attitude.quat_to_euler_array`); position from
  ``vehicle_global_position`` (ellipsoidal height), or from ``vehicle_local_position`` x, y, z
  about its ``ref_lat/ref_lon/ref_alt`` (AMSL, made ellipsoidal with the GNSS's geoid separation
  when the log has it); velocity from ``vehicle_local_position`` vx, vy, vz (NED).  Position
  and velocity are interpolated to the attitude times (NaN across gaps > 1.1 s).

Time: microseconds since boot (or since the epoch in SITL), shifted so that the earliest sample
of the imported topics is 0; the shift is recorded in the metadata.  pyulog loads the selected
topics of the file in memory (a ULog is read whole by it); the records are written per channel.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers._limits import MAX_TIME_S, TOO_LATE
from kinsreplay.importers._resample import interp_with_gaps
from kinsreplay.importers.report import SourceReport

GAUSS_T = 1e-4
MAX_INTERP_GAP_S = 1.1
TOPICS = ["sensor_combined", "vehicle_magnetometer", "vehicle_air_data", "sensor_baro",
          "differential_pressure", "airspeed", "vehicle_gps_position", "sensor_gps",
          "vehicle_attitude", "vehicle_global_position", "vehicle_local_position"]
#: PX4 GNSS fix_type -> GnssFix.fix_type (absent: rejected)
PX4_FIX = {3: 1, 4: 2, 5: 5, 6: 4, 8: 2}


@dataclass
class UlogData:
    """What a ULog gives: records per channel, metadata records, the time shift."""

    channels: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    origin_us: int = 0


def _vec(d: dict[str, np.ndarray], name: str) -> np.ndarray:
    return np.column_stack([d[f"{name}[{i}]"].astype(np.float64) for i in range(3)])


def _interp(t_to: np.ndarray, t_from: np.ndarray, v: np.ndarray) -> np.ndarray:
    return interp_with_gaps(t_to, t_from, v, MAX_INTERP_GAP_S)


def _time_key(d: dict[str, np.ndarray]) -> np.ndarray:
    """``timestamp_sample`` (time of the measurement) where the log fills it sanely, else ``timestamp``."""
    ts = d.get("timestamp_sample")
    if ts is not None and ts.size and (ts > 0).all() and (np.diff(ts.astype(np.int64)) >= 0).all():
        return ts
    return d["timestamp"]


def load_ulog(path: str | os.PathLike[str], report: SourceReport) -> UlogData:
    """Read a PX4 ULog into channel records (see the module docstring for the mapping)."""
    from pyulog import ULog

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        log = ULog(str(path), TOPICS, parse_header_only=False)
    except Exception as exc:  # pyulog raises bare Exceptions / struct errors for bad files
        raise InputError(f"{path}: not a readable ULog ({str(exc).splitlines()[0][:80]})") from None
    data: dict[str, dict[str, np.ndarray]] = {}
    for d in log.data_list:
        if d.multi_id == 0 and d.name not in data:
            data[d.name] = d.data
    report.read = int(sum(len(d.data["timestamp"]) for d in log.data_list))
    report.ignored = int(sum(len(d.data["timestamp"]) for d in log.data_list if d.multi_id != 0))
    if "sensor_combined" not in data and "vehicle_gps_position" not in data and "sensor_gps" not in data:
        raise InputError(f"{path}: no sensor_combined or GNSS topic in this ULog")
    starts = [int(_time_key(d)[0]) for d in data.values() if len(d["timestamp"])]
    origin = min(starts)
    out = UlogData(origin_us=origin)
    counter = _MessageCounter(log, data)

    def sec(d: dict[str, np.ndarray], key: str | None = None) -> np.ndarray:
        t = d[key] if key else _time_key(d)
        return (t.astype(np.int64) - origin) * 1e-6

    try:
        gnss_name = _convert_all(path, data, out, sec, report, counter)
    except KeyError as exc:
        raise InputError(f"{path}: a topic lacks the field {exc} this importer needs "
                         "(unsupported PX4 message version)") from None
    for topic in out.channels:
        report.notes[f"{topic} from"] = counter.sources.get(topic, "")
    report.notes["time origin"] = f"{origin} us (ULog timestamp of recording time 0)"
    out.metadata["ulog"] = {"time_origin_us": str(origin), "file": path.name,
                            "gnss_topic": gnss_name or "",
                            **{f"info.{k}": str(v) for k, v in sorted(log.msg_info_dict.items())
                               if k in ("sys_name", "ver_hw", "ver_sw", "sys_uuid")}}
    out.channels = {k: v for k, v in out.channels.items() if v.size}
    return out


def _convert_all(path: Path, data: dict[str, dict[str, np.ndarray]], out: UlogData, sec: Any,
                 report: SourceReport, counter: _MessageCounter) -> str | None:
    """Every channel of the log into ``out`` (KeyError when a topic lacks a field); returns the
    GNSS topic used."""
    gnss_name = "vehicle_gps_position" if "vehicle_gps_position" in data else (
        "sensor_gps" if "sensor_gps" in data else None)
    if "sensor_combined" in data:
        out.channels[channels.IMU] = _imu(data["sensor_combined"], sec(data["sensor_combined"], "timestamp"),
                                          report, counter)
    if "vehicle_magnetometer" in data:
        d = data["vehicle_magnetometer"]
        rec = channels.empty_records(channels.MAG, len(d["timestamp"]))
        rec["time_s"] = sec(d)
        m = _vec(d, "magnetometer_ga") * GAUSS_T
        rec["mag_x_t"], rec["mag_y_t"], rec["mag_z_t"] = m.T
        counter.sources[channels.MAG] = "vehicle_magnetometer.magnetometer_ga (gauss)"
        out.channels[channels.MAG] = _clean(rec, "vehicle_magnetometer", report, counter)
    if "vehicle_air_data" in data or "sensor_baro" in data:
        out.channels[channels.AIR] = _air(data, sec, report, counter)
    if gnss_name:
        out.channels[channels.GNSS] = _gnss(data[gnss_name], sec(data[gnss_name]), gnss_name, report, counter)
    geoid_sep = np.nan
    if gnss_name:
        g = data[gnss_name]
        if "alt_ellipsoid" in g:
            geoid_sep = float(np.median(g["alt_ellipsoid"].astype(np.float64) - g["alt"]) * 1e-3)
        elif "altitude_ellipsoid_m" in g:
            geoid_sep = float(np.median(g["altitude_ellipsoid_m"] - g["altitude_msl_m"]))
    if "vehicle_attitude" in data:
        ref, source = _reference(data, sec, geoid_sep)
        counter.sources[channels.REFERENCE] = source
        out.channels[channels.REFERENCE] = _clean(ref, "vehicle_attitude", report, counter)
        out.metadata["reference"] = {"kind": "onboard-estimate",
                                     "source": f"PX4 onboard estimator ({source}) in {path.name}",
                                     "independent": "false"}
    return gnss_name


class _MessageCounter:
    """Maps a rejected row of a topic to a message number for the report (topic order)."""

    def __init__(self, log: Any, data: dict[str, dict[str, np.ndarray]]) -> None:
        self.sources: dict[str, str] = {}

    def reject(self, report: SourceReport, topic: str, reason: str, rows: np.ndarray) -> None:
        # ULog messages have no line numbers: the report names the topic and the 1-based row
        if rows.size:
            report.reject(f"{topic}: {reason}", rows + 1)


def _clean(rec: np.ndarray, topic: str, report: SourceReport, counter: _MessageCounter,
           rows: np.ndarray | None = None) -> np.ndarray:
    """Reject rows with NaN values in every data field, negative or non-increasing time.

    ``rows`` are the topic row numbers (0-based) of ``rec``'s records, for the report.
    """
    names = [n for n in rec.dtype.names if n != "time_s" and rec.dtype[n].kind == "f"]
    rows = np.arange(rec.size) if rows is None else rows
    allnan = np.logical_and.reduce([np.isnan(rec[n]) for n in names]) if names else np.zeros(rec.size, bool)
    counter.reject(report, topic, "no values", rows[allnan])
    keep = ~allnan
    t = rec["time_s"]
    late = keep & ~(t <= MAX_TIME_S)
    counter.reject(report, topic, TOO_LATE, rows[late])
    keep &= ~late
    prev = np.maximum.accumulate(np.where(keep, t, -np.inf))
    prev = np.concatenate(([-np.inf], prev[:-1]))
    bad_t = keep & ~(t > prev)
    counter.reject(report, topic, "time not after the previous sample", rows[bad_t])
    keep &= ~bad_t
    report.check()
    return rec[keep]


def _imu(d: dict[str, np.ndarray], t: np.ndarray, report: SourceReport,
         counter: _MessageCounter) -> np.ndarray:
    rec = channels.empty_records(channels.IMU, t.size)
    rec["time_s"] = t
    idt = d["gyro_integral_dt"]
    if idt.dtype.kind == "f" and float(np.nanmedian(idt)) < 1.0:
        dt = idt.astype(np.float64)  # seconds (old logs)
        unit = "s"
    else:
        dt = idt.astype(np.float64) * 1e-6  # microseconds (newer logs)
        unit = "us"
    rec["dt_s"] = dt
    g = _vec(d, "gyro_rad")
    a = _vec(d, "accelerometer_m_s2")
    rec["gyro_x"], rec["gyro_y"], rec["gyro_z"] = g.T
    rec["acc_x"], rec["acc_y"], rec["acc_z"] = a.T
    counter.sources[channels.IMU] = f"sensor_combined (gyro_integral_dt in {unit})"
    rows = np.arange(t.size)
    bad = ~np.isfinite(np.column_stack([g, a])).all(axis=1)
    counter.reject(report, "sensor_combined", "non-finite rate or specific force", rows[bad])
    bad_dt = ~bad & ~(dt > 0)
    counter.reject(report, "sensor_combined", "gyro_integral_dt not positive", rows[bad_dt])
    keep = ~(bad | bad_dt)
    return _clean(rec[keep], "sensor_combined", report, counter, rows[keep])


def _air(data: dict[str, dict[str, np.ndarray]], sec: Any, report: SourceReport,
         counter: _MessageCounter) -> np.ndarray:
    from kinsreplay.nav.airdata import impact_pressure_from_ias

    if "vehicle_air_data" in data:
        name = "vehicle_air_data"
        d = data[name]
        p_static = d["baro_pressure_pa"].astype(np.float64)
        source = "vehicle_air_data.baro_pressure_pa"
    else:  # older logs: the raw baro; its pressure is in hPa in some PX4 versions, Pa in others
        name = "sensor_baro"
        d = data[name]
        p_static = d["pressure"].astype(np.float64)
        unit = "hPa" if np.nanmedian(p_static) < 2000.0 else "Pa"
        if unit == "hPa":
            p_static = p_static * 100.0
        source = f"sensor_baro.pressure ({unit})"
    t = sec(d)
    rec = channels.empty_records(channels.AIR, t.size)
    rec["time_s"] = t
    rec["p_static_pa"] = p_static
    candidates: list[tuple[int, str, np.ndarray, np.ndarray]] = []
    if "differential_pressure" in data:
        dp = data["differential_pressure"]
        key = ("differential_pressure_pa" if "differential_pressure_pa" in dp
               else "differential_pressure_raw_pa")
        if key in dp:
            candidates.append((len(dp["timestamp"]), f"differential_pressure.{key}", sec(dp),
                               dp[key].astype(np.float64)))
    if "airspeed" in data and "indicated_airspeed_m_s" in data["airspeed"]:
        a = data["airspeed"]
        qc = impact_pressure_from_ias(np.maximum(a["indicated_airspeed_m_s"].astype(np.float64), 0.0))
        candidates.append((len(a["timestamp"]), "airspeed.indicated_airspeed_m_s", sec(a), qc))
    if candidates:
        _, name, tq, qc = max(candidates, key=lambda c: c[0])
        order = np.argsort(tq, kind="stable")
        rec["p_total_pa"] = rec["p_static_pa"] + _interp(t, tq[order], qc[order])
        source += f"; total = static + {name}"
    counter.sources[channels.AIR] = source
    rows = np.arange(t.size)
    bad = ~(rec["p_static_pa"] > 0)
    counter.reject(report, name, "static pressure not positive", rows[bad])
    return _clean(rec[~bad], name, report, counter, rows[~bad])


def _gnss(d: dict[str, np.ndarray], t: np.ndarray, name: str, report: SourceReport,
          counter: _MessageCounter) -> np.ndarray:
    rec = channels.empty_records(channels.GNSS, t.size)
    rec["time_s"] = t
    if "latitude_deg" in d:
        lat, lon = d["latitude_deg"].astype(np.float64), d["longitude_deg"].astype(np.float64)
        alt = d["altitude_ellipsoid_m"].astype(np.float64)
        fmt = "float deg"
    else:
        lat, lon = d["lat"].astype(np.float64) * 1e-7, d["lon"].astype(np.float64) * 1e-7
        alt = d["alt_ellipsoid"].astype(np.float64) * 1e-3
        fmt = "int 1e-7 deg"
    rec["lat_rad"], rec["lon_rad"], rec["alt_m"] = np.radians(lat), np.radians(lon), alt
    vel_ok = d["vel_ned_valid"].astype(bool) if "vel_ned_valid" in d else np.ones(t.size, bool)
    for ours, px4 in (("vn_mps", "vel_n_m_s"), ("ve_mps", "vel_e_m_s"), ("vd_mps", "vel_d_m_s")):
        rec[ours] = np.where(vel_ok, d[px4].astype(np.float64), np.nan)
    rec["pos_std_n_m"] = rec["pos_std_e_m"] = d["eph"].astype(np.float64)
    rec["pos_std_d_m"] = d["epv"].astype(np.float64)
    rec["vel_std_mps"] = d["s_variance_m_s"].astype(np.float64)
    rec["hdop"] = d["hdop"].astype(np.float64)
    rec["num_sats"] = d["satellites_used"].astype(np.uint32)
    fix = d["fix_type"].astype(np.int64)
    rec["fix_type"] = np.array([PX4_FIX.get(int(f), 0) for f in fix], dtype=np.uint32)
    counter.sources[channels.GNSS] = f"{name} (lat/lon {fmt})"
    rows = np.arange(t.size)
    nofix = ~np.isin(fix, list(PX4_FIX))
    for f in np.unique(fix[nofix]):
        counter.reject(report, name, f"no 3D fix (PX4 fix_type {int(f)})", rows[nofix & (fix == f)])
    bad_pos = ~nofix & (~(np.abs(lat) <= 90) | ~(np.abs(lon) <= 360) | ~np.isfinite(alt))
    counter.reject(report, name, "invalid position", rows[bad_pos])
    keep = ~(nofix | bad_pos)
    return _clean(rec[keep], name, report, counter, rows[keep])


def _reference(data: dict[str, dict[str, np.ndarray]], sec: Any, geoid_sep: float) -> tuple[np.ndarray, str]:
    from kinsreplay.importers.csv_telemetry import wrap_2pi
    from kinsreplay.nav.attitude import quat_to_euler_array
    from kinsreplay.nav.earth import ned_to_geodetic

    att = data["vehicle_attitude"]
    t = sec(att)
    rec = channels.empty_records(channels.REFERENCE, t.size)
    rec["time_s"] = t
    q = np.column_stack([att[f"q[{i}]"].astype(np.float64) for i in range(4)])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    roll, pitch, heading = quat_to_euler_array(q)
    rec["roll_rad"], rec["pitch_rad"], rec["heading_rad"] = roll, pitch, wrap_2pi(heading)
    parts = ["vehicle_attitude"]
    loc = data.get("vehicle_local_position")
    if loc is not None:
        tl = sec(loc)
        ok_v = loc["v_xy_valid"].astype(bool) if "v_xy_valid" in loc else np.ones(tl.size, bool)
        for ours, px4 in (("vn_mps", "vx"), ("ve_mps", "vy"), ("vd_mps", "vz")):
            rec[ours] = _interp(t, tl[ok_v], loc[px4].astype(np.float64)[ok_v])
        parts.append("vehicle_local_position velocity")
    glob = data.get("vehicle_global_position")
    if glob is not None:
        tg = sec(glob)
        if "alt_ellipsoid" in glob:
            h, how = glob["alt_ellipsoid"].astype(np.float64), ""
        elif np.isfinite(geoid_sep):
            h = glob["alt"].astype(np.float64) + geoid_sep
            how = f" (alt + geoid separation {geoid_sep:.2f} m)"
        else:
            h, how = glob["alt"].astype(np.float64), " (alt AMSL)"
        rec["lat_rad"] = _interp(t, tg, np.radians(glob["lat"].astype(np.float64)))
        rec["lon_rad"] = _interp(t, tg, np.radians(glob["lon"].astype(np.float64)))
        rec["alt_m"] = _interp(t, tg, h)
        parts.append("vehicle_global_position" + how)
    elif loc is not None and "ref_lat" in loc:
        tl = sec(loc)
        ok = loc["xy_valid"].astype(bool) & loc["xy_global"].astype(bool) if "xy_global" in loc else \
            loc["xy_valid"].astype(bool)
        if ok.any():
            lat0 = np.radians(float(loc["ref_lat"][ok][0]))
            lon0 = np.radians(float(loc["ref_lon"][ok][0]))
            sep = geoid_sep if np.isfinite(geoid_sep) else 0.0
            h0 = float(loc["ref_alt"][ok][0]) + sep
            lat, lon, h = ned_to_geodetic(loc["x"].astype(np.float64)[ok], loc["y"].astype(np.float64)[ok],
                                          loc["z"].astype(np.float64)[ok], lat0, lon0, h0)
            rec["lat_rad"] = _interp(t, tl[ok], np.asarray(lat))
            rec["lon_rad"] = _interp(t, tl[ok], np.asarray(lon))
            rec["alt_m"] = _interp(t, tl[ok], np.asarray(h))
            parts.append("vehicle_local_position about ref_lat/ref_lon/ref_alt" +
                         (f" + geoid separation {sep:.2f} m" if np.isfinite(geoid_sep) else " (alt AMSL)"))
    return rec, ", ".join(parts)
