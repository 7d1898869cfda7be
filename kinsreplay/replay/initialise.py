"""Where a replay starts: the initial position and the alignment.

Position (in this order): the first valid GNSS fix; else the reference's (or truth's) first
position; else ``replay.initial_lat_deg``/``initial_lon_deg``/``initial_alt_m``.

Attitude: :func:`kinsreplay.nav.alignment.align_stationary` on the first
``alignment.duration_s`` seconds of IMU data — level from the accelerometers, start-up gyro
bias b0 — with the heading from the magnetometer (WMM declination at the recording's date from
its metadata, else at ``replay.default_date``, never "today", so that a replay is reproducible)
when the file has ``/mag``; otherwise from the reference's first heading, else
``alignment.initial_heading_deg``.
Without any of them, ``--mode ins-gnss`` starts with heading 0 and lets the filter align the
heading in motion from the GNSS velocity (:mod:`kinsreplay.nav.init_motion`); the other modes
cannot start, and say so.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay.channels import GNSS, IMU, MAG, REFERENCE, TRUTH
from kinsreplay.errors import KinsError
from kinsreplay.nav.interfaces import InitialState


def first_valid(reader: Any, topic: str, start_s: float, span_s: float = 600.0) -> np.ndarray | None:
    """The first record of ``topic`` with a finite position, looking ``span_s`` from ``start_s``."""
    recs = reader.read(topic, start_s=start_s, end_s=start_s + span_s)
    ok = np.isfinite(recs["lat_rad"]) & np.isfinite(recs["lon_rad"]) & np.isfinite(recs["alt_m"])
    if topic == GNSS:
        ok &= recs["fix_type"] > 0
    idx = np.flatnonzero(ok)
    return recs[idx[0]] if len(idx) else None


def initial_position(reader: Any, topics: dict[str, Any], config: dict[str, Any]
                     ) -> tuple[float, float, float, str]:
    """(lat rad, lon rad, height m, source) of the start of navigation."""
    for topic in (GNSS, REFERENCE, TRUTH):
        if topic in topics and topics[topic].count:
            r = first_valid(reader, topic, topics[topic].start_s)
            if r is not None:
                return float(r["lat_rad"]), float(r["lon_rad"]), float(r["alt_m"]), topic
    rc = config["replay"]
    return (math.radians(rc["initial_lat_deg"]), math.radians(rc["initial_lon_deg"]),
            float(rc["initial_alt_m"]), "configuration")


def reference_heading(reader: Any, topics: dict[str, Any]) -> float | None:
    """The first finite heading of the reference (or truth), rad, or None."""
    for topic in (REFERENCE, TRUTH):
        if topic in topics and topics[topic].count:
            recs = reader.read(topic, start_s=topics[topic].start_s, end_s=topics[topic].start_s + 60.0)
            h = recs["heading_rad"][np.isfinite(recs["heading_rad"])]
            if len(h):
                return float(h[0])
    return None


def recording_date(reader: Any) -> str | None:
    """The recording's start date (ISO 8601) from its metadata, for the WMM declination."""
    meta = reader.metadata()
    for name in ("recording", "simulation"):
        when = meta.get(name, {}).get("start_utc")
        if when:
            return when
    return None


def initialise(reader: Any, path: str | Path, topics: dict[str, Any], mode: str, config: dict[str, Any]
               ) -> tuple[InitialState, list[tuple[float, str, str]]]:
    """The initial state of the run and the events that describe it."""
    from kinsreplay.nav.alignment import align_stationary

    t0 = topics[IMU].start_s
    window = float(config["alignment"]["duration_s"])
    imu = reader.read(IMU, start_s=t0, end_s=t0 + window)
    if len(imu) < 2:
        raise KinsError(f"{path}: /imu has fewer than 2 samples in its first {window:g} s")
    mag = reader.read(MAG, start_s=t0, end_s=t0 + window) if MAG in topics else None
    lat, lon, alt, pos_source = initial_position(reader, topics, config)
    heading: float | None = None
    heading_source = "magnetometer"
    in_motion = False
    if config["alignment"]["heading_source"] == "reference":
        heading, heading_source = reference_heading(reader, topics), "reference"
    elif config["alignment"]["heading_source"] == "in-motion":
        if mode != "ins-gnss":
            raise KinsError(f"alignment.heading_source = 'in-motion' needs --mode ins-gnss, not {mode}")
        heading, heading_source, in_motion = 0.0, "gnss-velocity-in-motion", True
    elif mag is None or len(mag) == 0:
        mag = None
        heading = reference_heading(reader, topics)
        heading_source = "reference"
        if heading is None:
            heading_source = "alignment.initial_heading_deg"
            if not math.isfinite(config["alignment"]["initial_heading_deg"]):
                if mode != "ins-gnss":
                    raise KinsError(
                        f"{path}: --mode {mode} needs an initial heading, but the file has no /mag and no "
                        "reference heading, and alignment.initial_heading_deg is not set"
                    )
                heading, heading_source, in_motion = 0.0, "gnss-velocity-in-motion", True
    date = recording_date(reader) if hasattr(reader, "metadata") else None
    date = date or config["replay"]["default_date"]
    initial = align_stationary(imu, mag, lat, lon, alt, config, date=date, initial_heading_rad=heading)
    if in_motion:
        initial.method = "stationary-level+gnss-velocity-in-motion"
        initial.att_std_rad = np.array([initial.att_std_rad[0], initial.att_std_rad[1], math.pi])
        initial.notes.append("heading unknown: aligned in motion from the GNSS velocity")
    initial.notes.append(f"initial position from {pos_source}; heading from {heading_source}")
    r, p, h = _euler(initial.q_nb)
    detail = (f"method={initial.method}; position from {pos_source}; heading from {heading_source}; "
              f"roll={math.degrees(r):.3f} deg, pitch={math.degrees(p):.3f} deg, "
              f"heading={math.degrees(h):.3f} deg; stationary={initial.stationary}")
    events = [(float(initial.time_s), "alignment", detail)]
    events += [(float(initial.time_s), "alignment_note", n) for n in initial.notes]
    return initial, events


def _euler(q: np.ndarray) -> tuple[float, float, float]:
    from kinsreplay.nav.attitude import quat_to_euler

    r, p, h = quat_to_euler(np.asarray(q, dtype=np.float64))
    return float(r), float(p), float(h)
