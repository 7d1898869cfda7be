"""Importer for ROS 2 bags in MCAP format (decoded with mcap-ros2-support).

Message types, one topic each (chosen with ``--topic-imu`` etc., or found by type when the bag
has exactly one topic of it):

- ``sensor_msgs/msg/Imu`` -> ``/imu``: ``angular_velocity`` (rad/s) and ``linear_acceleration``
  (m/s^2, specific force: about +9.81 on z when level in ROS's FLU body frame, REP 103) are
  mapped FLU -> FRD as (x, -y, -z); ``dt_s`` from the header stamps (the first sample: the
  median of the first intervals); ``orientation`` is not imported.
- ``sensor_msgs/msg/NavSatFix`` -> ``/gnss``: latitude/longitude (deg -> rad), altitude
  (ellipsoidal, as NavSatFix defines it), ``position_covariance`` (ENU, m^2) to the 1-sigma
  north = sqrt(cov[4]), east = sqrt(cov[0]), down = sqrt(cov[8]) unless its type is
  UNKNOWN; status -1 (no fix) is rejected; STATUS_FIX -> 1, SBAS/GBAS -> 2.  NavSatFix has no
  velocity: NaN unless a velocity topic is given (below).  The fixes are assembled at the end.
- ``geometry_msgs/msg/TwistStamped`` (only with ``--topic-gnss-velocity``, e.g. the ``vel``
  topic of nmea_navsat_driver): ENU linear velocity -> NED (vn = y, ve = x, vd = -z), given to
  the fix with the nearest stamp within 0.05 s.
- ``sensor_msgs/msg/MagneticField`` -> ``/mag``: tesla, FLU -> FRD.
- ``sensor_msgs/msg/FluidPressure`` -> ``/air``: the static pressure topic (Pa); an optional
  second topic of total (pitot) pressure is interpolated linearly to the static times (NaN
  across gaps > 1.1 s).  The pressure channels are small and are assembled at the end.

Time: ``header.stamp`` (the log time when the stamp is zero), shifted by an origin taken from
the first 2 s of the bag (the earliest stamp or log time seen there, floored to the
microsecond) so that the recording starts at 0; messages stamped before it, or not after the
previous one of their topic, are rejected.  Messages are streamed in log-time order.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers._limits import FIRST_DT_INTERVALS, MAX_TIME_S, TOO_LATE
from kinsreplay.importers._resample import interp_with_gaps
from kinsreplay.importers.report import SourceReport

TYPES = {
    "imu": "sensor_msgs/msg/Imu",
    "gnss": "sensor_msgs/msg/NavSatFix",
    "mag": "sensor_msgs/msg/MagneticField",
    "pressure": "sensor_msgs/msg/FluidPressure",
    "total_pressure": "sensor_msgs/msg/FluidPressure",
    "gnss_velocity": "geometry_msgs/msg/TwistStamped",
}
#: kinds only taken when asked for by name (a type alone does not say what they are)
EXPLICIT_ONLY = ("total_pressure", "gnss_velocity")
#: a GNSS velocity is matched to the fix with the nearest stamp within this, s
VELOCITY_MATCH_S = 0.05
KINS_TOPIC = {"imu": channels.IMU, "gnss": channels.GNSS, "mag": channels.MAG, "pressure": channels.AIR}
BLOCK_MESSAGES = 20000
ORIGIN_WINDOW_NS = 2_000_000_000
MAX_INTERP_GAP_S = 1.1


def _norm_type(name: str) -> str:
    """``sensor_msgs/Imu`` and ``sensor_msgs/msg/Imu`` are the same type."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[-1]}" if len(parts) == 2 else name


@dataclass
class Ros2Topics:
    """Topics asked for on the command line (None: find by type)."""

    imu: str | None = None
    gnss: str | None = None
    mag: str | None = None
    pressure: str | None = None
    total_pressure: str | None = None
    gnss_velocity: str | None = None


@dataclass
class Ros2Plan:
    """Which bag topic feeds which KINS channel."""

    path: Path
    chosen: dict[str, str] = field(default_factory=dict)  # kind -> bag topic

    def kins_topics(self) -> list[str]:
        return [KINS_TOPIC[k] for k in self.chosen if k in KINS_TOPIC]

    def options(self) -> dict[str, str]:
        return {f"topic_{k}": v for k, v in sorted(self.chosen.items())}


def _open(path: Path) -> Any:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    if not path.is_file():
        raise InputError(f"{path}: no such file")
    f = path.open("rb")
    try:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        reader.get_header()
    except Exception as exc:
        f.close()
        raise InputError(f"{path}: not a readable MCAP file ({str(exc)[:80]})") from None
    return f, reader


def _bag_topics(path: Path) -> dict[str, str]:
    """Bag topic -> message type, from the summary (or a scan if it has none)."""
    f, reader = _open(path)
    try:
        try:
            summary = reader.get_summary()
        except Exception:
            summary = None
        if summary is not None and summary.channels:
            return {ch.topic: _norm_type(summary.schemas[ch.schema_id].name)
                    for ch in summary.channels.values() if ch.schema_id in summary.schemas}
        out: dict[str, str] = {}
        for schema, channel, _msg in reader.iter_messages():
            if schema is not None:
                out.setdefault(channel.topic, _norm_type(schema.name))
        return out
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: cannot read the bag ({str(exc)[:80]})") from None
    finally:
        f.close()


def plan_ros2(path: str | os.PathLike[str], asked: Ros2Topics) -> Ros2Plan:
    """Choose the bag topics: the ones asked for (checked), else the only topic of each type."""
    path = Path(path)
    topics = _bag_topics(path)
    plan = Ros2Plan(path)
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none"
    for kind, want_type in TYPES.items():
        topic = getattr(asked, kind)
        if topic is not None:
            if topic not in topics:
                raise InputError(f"{path}: no topic {topic}; the bag has {listing}")
            if topics[topic] != want_type:
                raise InputError(f"{path}: topic {topic} is {topics[topic]}, not {want_type}")
            plan.chosen[kind] = topic
        elif kind not in EXPLICIT_ONLY:
            found = sorted(t for t, m in topics.items() if m == want_type and t not in plan.chosen.values()
                           and t != asked.total_pressure)
            if len(found) == 1:
                plan.chosen[kind] = found[0]
            elif len(found) > 1:
                raise InputError(f"{path}: several {want_type} topics ({', '.join(found)}); "
                                 f"choose one with --topic-{kind.replace('_', '-')}")
    if not any(k in plan.chosen for k in KINS_TOPIC):
        raise InputError(f"{path}: no Imu, NavSatFix, MagneticField or FluidPressure topic; "
                         f"the bag has {listing}")
    return plan


def _stamp_ns(msg: Any, log_time: int) -> int:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns != 0 else int(log_time)


def _origin_ns(plan: Ros2Plan) -> int:
    """Earliest stamp or log time in the first 2 s of the chosen topics, floored to 1 us."""
    f, reader = _open(plan.path)
    first_log = None
    best = None
    try:
        for _s, _c, message, decoded in reader.iter_decoded_messages(topics=list(plan.chosen.values()),
                                                                    log_time_order=True):
            if first_log is None:
                first_log = message.log_time
            if message.log_time > first_log + ORIGIN_WINDOW_NS:
                break
            t = min(_stamp_ns(decoded, message.log_time), message.log_time)
            best = t if best is None else min(best, t)
    except Exception:  # a damaged chunk or message: the origin from what came before it;
        pass           # read_ros2 meets the same damage and reports it as a rejection
    finally:
        f.close()
    return 0 if best is None else (best // 1000) * 1000


def read_ros2(path: str | os.PathLike[str], plan: Ros2Plan,
              report: SourceReport) -> Iterator[tuple[str, np.ndarray]]:
    """Stream ``(kins_topic, records)`` blocks from the bag following ``plan``."""
    path = Path(path)
    origin = _origin_ns(plan)
    kind_of = {v: k for k, v in plan.chosen.items()}
    rows: dict[str, list[tuple]] = {k: [] for k in plan.chosen}
    state = {k: _TopicState() for k in plan.chosen}
    f, reader = _open(path)
    number = 0
    try:
        it = reader.iter_decoded_messages(topics=list(plan.chosen.values()), log_time_order=True)
        while True:
            try:
                _schema, channel, message, decoded = next(it)
            except StopIteration:
                break
            except Exception as exc:  # a message that does not decode, a truncated chunk
                number += 1
                report.reject(f"undecodable message ({type(exc).__name__})", number)
                report.check()
                break
            number += 1
            kind = kind_of[channel.topic]
            try:
                row = _row(kind, decoded, message.log_time, origin, number, report, state[kind])
            except (AttributeError, TypeError, ValueError, IndexError) as exc:
                report.reject(f"{channel.topic}: malformed message ({type(exc).__name__})", number)
                row = None
            report.check()
            if row is not None:
                rows[kind].append(row)
            if kind in ("imu", "mag") and len(rows[kind]) >= BLOCK_MESSAGES:
                yield KINS_TOPIC[kind], _records(kind, rows[kind], state[kind])
                rows[kind] = []
    finally:
        f.close()
    report.read = number
    for kind in ("imu", "mag"):
        if kind in rows and rows[kind]:
            yield KINS_TOPIC[kind], _records(kind, rows[kind], state[kind])
    if "gnss" in rows and rows["gnss"]:
        gnss = _records("gnss", rows["gnss"], state["gnss"])
        if rows.get("gnss_velocity"):
            _merge_velocity(gnss, rows["gnss_velocity"], report)
        yield channels.GNSS, gnss
    if "pressure" in rows and rows["pressure"]:
        yield channels.AIR, _air(rows["pressure"], rows.get("total_pressure", []))
    report.notes["time origin"] = f"{origin} ns (ROS time of recording time 0)"
    report.notes["topics"] = ", ".join(f"{k} <- {v}" for k, v in sorted(plan.chosen.items()))


@dataclass
class _TopicState:
    last_ns: int = -1
    last_t: float = math.nan
    first_dt: float = math.nan


def _row(kind: str, msg: Any, log_time: int, origin: int, number: int, report: SourceReport,
         st: _TopicState) -> tuple | None:
    ns = _stamp_ns(msg, log_time)
    if ns < origin:
        report.reject(f"{kind}: stamped before the recording start", number)
        return None
    if ns <= st.last_ns:
        report.reject(f"{kind}: stamp not after the previous message", number)
        return None
    t = (ns - origin) * 1e-9
    if t > MAX_TIME_S:
        report.reject(f"{kind}: {TOO_LATE}", number)
        return None
    if kind == "imu":
        w, a = msg.angular_velocity, msg.linear_acceleration
        vals = (w.x, -w.y, -w.z, a.x, -a.y, -a.z)
    elif kind == "mag":
        m = msg.magnetic_field
        vals = (m.x, -m.y, -m.z)
    elif kind == "gnss":
        if msg.status.status < 0:
            report.reject("gnss: no fix (NavSatStatus -1)", number)
            return None
        cov = list(msg.position_covariance)
        known = msg.position_covariance_type != 0 and len(cov) == 9
        std = tuple(math.sqrt(c) if known and c >= 0 else math.nan for c in (
            cov[4] if known else 0, cov[0] if known else 0, cov[8] if known else 0))
        vals = (math.radians(msg.latitude), math.radians(msg.longitude), msg.altitude, *std,
                1 if msg.status.status == 0 else 2)
        if not (math.isfinite(vals[0]) and math.isfinite(vals[1]) and abs(msg.latitude) <= 90
                and abs(msg.longitude) <= 360):
            report.reject("gnss: invalid position", number)
            return None
    elif kind == "gnss_velocity":  # ENU linear velocity -> NED
        v = msg.twist.linear
        vals = (v.y, v.x, -v.z)
    else:
        vals = (float(msg.fluid_pressure),)
    if not all(math.isfinite(v) for v in vals[:6] if kind != "gnss"):
        report.reject(f"{kind}: non-finite value", number)
        return None
    st.last_ns = ns
    return (t, *vals)


def _records(kind: str, rows: list[tuple], st: _TopicState) -> np.ndarray:
    a = np.asarray(rows, dtype=np.float64)
    t = a[:, 0]
    if kind == "imu":
        out = channels.empty_records(channels.IMU, t.size)
        dt = np.diff(t, prepend=st.last_t)
        if math.isnan(st.first_dt):
            st.first_dt = float(np.median(np.diff(t[: FIRST_DT_INTERVALS + 1]))) if t.size > 1 else math.nan
            dt[0] = st.first_dt
        out["dt_s"] = dt
        for i, name in enumerate(("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")):
            out[name] = a[:, 1 + i]
    elif kind == "mag":
        out = channels.empty_records(channels.MAG, t.size)
        out["mag_x_t"], out["mag_y_t"], out["mag_z_t"] = a[:, 1], a[:, 2], a[:, 3]
    else:
        out = channels.empty_records(channels.GNSS, t.size)
        out["lat_rad"], out["lon_rad"], out["alt_m"] = a[:, 1], a[:, 2], a[:, 3]
        out["pos_std_n_m"], out["pos_std_e_m"], out["pos_std_d_m"] = a[:, 4], a[:, 5], a[:, 6]
        out["fix_type"] = a[:, 7].astype(np.uint32)
    out["time_s"] = t
    st.last_t = float(t[-1])
    return out


def _merge_velocity(gnss: np.ndarray, velocity: list[tuple], report: SourceReport) -> None:
    """Fill ``gnss`` vn/ve/vd from the velocity samples with the nearest stamp (within
    :data:`VELOCITY_MATCH_S`); fixes without one keep NaN (counted in the notes)."""
    v = np.asarray(velocity, dtype=np.float64)
    tv = v[:, 0]
    t = gnss["time_s"]
    if tv.size == 1:
        i = np.zeros(t.size, dtype=np.int64)
    else:
        j = np.clip(np.searchsorted(tv, t), 1, tv.size - 1)
        i = np.where(np.abs(tv[j - 1] - t) <= np.abs(tv[j] - t), j - 1, j)
    ok = np.abs(tv[i] - t) <= VELOCITY_MATCH_S
    for col, k in (("vn_mps", 1), ("ve_mps", 2), ("vd_mps", 3)):
        gnss[col] = np.where(ok, v[i, k], np.nan)
    report.notes["gnss velocity"] = f"{int(ok.sum())} of {t.size} fixes matched a velocity within " \
                                    f"{VELOCITY_MATCH_S} s"


def _air(static: list[tuple], total: list[tuple]) -> np.ndarray:
    s = np.asarray(static, dtype=np.float64)
    out = channels.empty_records(channels.AIR, s.shape[0])
    out["time_s"], out["p_static_pa"] = s[:, 0], s[:, 1]
    if total:
        tp = np.asarray(total, dtype=np.float64)
        tq, pq = tp[:, 0], tp[:, 1]
        v = interp_with_gaps(s[:, 0], tq, pq, MAX_INTERP_GAP_S)
        out["p_total_pa"] = v
    return out
