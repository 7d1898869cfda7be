"""The job list of a batch run and the flattening of one run's stats into a table row.

A batch is the cross product of recordings x mode variants x seeds.  A *recording* is either
an MCAP file or a simulation spec ``sim:SCENARIO[:DURATION_S]`` (``sim:drive:600``), which is
simulated afresh for every seed, so that the seeds draw new sensor errors (Monte Carlo) as
well as new random outage times.  A *mode variant* is ``MODE[:ESTIMATOR][+smooth]``, e.g.
``autonomous``, ``ins-gnss:paper``, ``ins-gnss:full+smooth``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from kinsreplay.errors import KinsError

#: stats JSON channels and statistics, in the order of the table's columns
ERROR_CHANNELS = ("horizontal_m", "north_m", "east_m", "down_m", "vn_mps", "ve_mps", "vd_mps",
                  "roll_deg", "pitch_deg", "heading_deg")
ERROR_STATS = ("mean", "std", "rms", "p95_abs", "max_abs", "count")
OUTAGE_FIELDS = ("max_horizontal_m", "max_roll_deg", "max_pitch_deg", "max_heading_deg",
                 "position_recovery_s", "attitude_recovery_s")


@dataclass(frozen=True)
class ModeVariant:
    """One way of replaying: mode, estimator and whether to smooth."""

    mode: str
    estimator: str = "full"
    smooth: bool = False

    @property
    def label(self) -> str:
        text = self.mode if self.mode != "ins-gnss" else f"{self.mode}:{self.estimator}"
        return text + ("+smooth" if self.smooth else "")


@dataclass(frozen=True)
class Job:
    """One replay run of a batch."""

    index: int
    recording: str
    variant: ModeVariant
    seed: int
    gnss_outages: tuple[tuple[float, float], ...] = ()
    outage_schedule: str | None = None
    against: str | None = None
    config_path: str | None = None
    stats_from_s: float | None = None


def parse_variant(text: str) -> ModeVariant:
    """``MODE[:ESTIMATOR][+smooth]`` -> ModeVariant; KinsError naming the bad part."""
    from kinsreplay.replay.options import ESTIMATORS, MODES

    spec = text.strip()
    smooth = spec.endswith("+smooth")
    if smooth:
        spec = spec[: -len("+smooth")]
    mode, _, estimator = spec.partition(":")
    if mode not in MODES:
        raise KinsError(f"--modes {text!r}: mode must be one of {', '.join(MODES)}")
    estimator = estimator or "full"
    if estimator not in ESTIMATORS:
        raise KinsError(f"--modes {text!r}: estimator must be one of {', '.join(ESTIMATORS)}")
    if smooth and mode != "ins-gnss":
        raise KinsError(f"--modes {text!r}: +smooth needs ins-gnss")
    return ModeVariant(mode, estimator, smooth)


def parse_recording(text: str) -> tuple[str, str | None, float | None]:
    """A recording argument -> ("file", path, None) or ("sim", scenario, duration_s or None)."""
    if not text.startswith("sim:"):
        return ("file", text, None)
    parts = text.split(":")
    if len(parts) not in (2, 3) or not parts[1]:
        raise KinsError(f"recording {text!r}: expected sim:SCENARIO[:DURATION_S], e.g. sim:drive:600")
    duration = None
    if len(parts) == 3:
        try:
            duration = float(parts[2])
        except ValueError:
            raise KinsError(f"recording {text!r}: duration {parts[2]!r} is not a number of seconds") from None
        if not (duration > 0 and math.isfinite(duration)):
            raise KinsError(f"recording {text!r}: duration must be > 0 s")
    return ("sim", parts[1], duration)


def expand_jobs(recordings: list[str], variants: list[ModeVariant], seeds: list[int], *,
                gnss_outages: tuple[tuple[float, float], ...] = (), outage_schedule: str | None = None,
                against: str | None = None, config_path: str | None = None,
                stats_from_s: float | None = None) -> list[Job]:
    """The cross product, in a stable order (recording, then variant, then seed)."""
    jobs: list[Job] = []
    for rec in recordings:
        parse_recording(rec)
        for variant in variants:
            for seed in seeds:
                jobs.append(Job(len(jobs), rec, variant, seed, gnss_outages, outage_schedule, against,
                                config_path, stats_from_s))
    return jobs


def stats_row(job: Job, stats: dict[str, Any] | None, error: str | None, wall_s: float) -> dict[str, Any]:
    """One table row: the job's keys, then every stats figure as a flat column.

    Error channels become ``<channel>_<stat>`` (e.g. ``horizontal_m_p95_abs``); outages are
    summarised over the run as ``outage_count`` and, per outage field, the worst value
    (``outage_max_horizontal_m``, ...; recovery times: the longest, NaN if never recovered).
    A failed run keeps its job keys, NaN figures and the error text.
    """
    row: dict[str, Any] = {
        "job": job.index,
        "recording": job.recording,
        "variant": job.variant.label,
        "mode": job.variant.mode,
        "estimator": job.variant.estimator,
        "smooth": job.variant.smooth,
        "seed": job.seed,
        "outages": ";".join(f"{s:g}:{d:g}" for s, d in job.gnss_outages),
        "outage_schedule": job.outage_schedule or "",
        "ok": error is None,
        "error": error or "",
        "wall_s": wall_s,
    }
    errors = (stats or {}).get("errors", {})
    for channel in ERROR_CHANNELS:
        entry = errors.get(channel, {})
        for stat in ERROR_STATS:
            value = entry.get(stat)
            if stat == "count":
                row[f"{channel}_{stat}"] = int(value) if value is not None else 0
            else:
                row[f"{channel}_{stat}"] = float(value) if value is not None else math.nan
    outages = (stats or {}).get("outages", [])
    row["outage_count"] = len(outages)
    for name in OUTAGE_FIELDS:
        values = [o.get(name) for o in outages]
        finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
        never = any(v is None or not math.isfinite(float(v)) for v in values)
        if not finite or (never and name.endswith("recovery_s")):
            row[f"outage_{name}"] = math.nan
        else:
            row[f"outage_{name}"] = max(finite)
    throughput = (stats or {}).get("throughput", {})
    row["imu_samples"] = int(throughput.get("imu_samples", 0) or 0)
    row["imu_samples_per_s"] = float(throughput.get("imu_samples_per_s", math.nan) or math.nan)
    row["duration_s"] = float((stats or {}).get("duration_s", math.nan) or math.nan)
    return row


def job_as_dict(job: Job) -> dict[str, Any]:
    """A picklable plain form of a job (for process pools and Dask)."""
    d = asdict(job)
    d["variant"] = asdict(job.variant)
    return d


def job_from_dict(d: dict[str, Any]) -> Job:
    d = dict(d)
    d["variant"] = ModeVariant(**d["variant"])
    d["gnss_outages"] = tuple(tuple(x) for x in d["gnss_outages"])
    return Job(**d)
