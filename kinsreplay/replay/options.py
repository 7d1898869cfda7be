"""Replay options and the simulated GNSS outages.

Outages are given as ``--gnss-outage START:DURATION`` (repeatable; seconds, START from the
start of the recording, i.e. its first message on any input channel; the recording ends with
its last IMU sample) or ``--outage-schedule
random:COUNT:DURATION --seed N`` (COUNT outages of DURATION seconds at random times: the
recording after the first ``margin`` seconds is cut into COUNT equal slots and each outage is
placed uniformly at random inside its slot, so they never overlap; the same seed gives the
same times). Both kinds may be combined. Overlapping or touching outages are merged into one,
with a note. An outage starting outside the recording is an error; one running past its end is
cut at the end, with a note. Internally outages are ``(start_s, duration_s)`` on the
recording's own clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from kinsreplay.errors import KinsError

MODES = ("autonomous", "baro-inertial", "ins-gnss")
ESTIMATORS = ("paper", "full")
AGAINST = ("truth", "reference")

#: input channels each mode needs, and those it uses when present
MODE_NEEDS: dict[str, tuple[str, ...]] = {
    "autonomous": ("/imu",),
    "baro-inertial": ("/imu", "/air"),
    "ins-gnss": ("/imu", "/gnss"),
}
MODE_USES: dict[str, tuple[str, ...]] = {
    "autonomous": ("/imu", "/mag", "/air", "/gnss"),
    "baro-inertial": ("/imu", "/air", "/mag", "/gnss"),
    "ins-gnss": ("/imu", "/gnss", "/mag", "/air"),
}


@dataclass
class ReplayOptions:
    """Everything that shapes one replay run (the CLI options, in SI units)."""

    mode: str
    estimator: str = "full"
    smooth: bool = False
    gnss_outages: list[tuple[float, float]] = field(default_factory=list)   # (START, DURATION) s
    outage_schedule: str | None = None
    seed: int = 0
    gyro_cal: Path | None = None
    config_path: Path | None = None
    against: str | None = None        # None: /reference if present, else /truth
    output_rate_hz: float | None = None
    rrd_path: Path | None = None
    quiet: bool = False
    stats_from_s: float | None = None  # statistics window start, s after the recording's start (None: config)

    def validate(self) -> None:
        """Raise KinsError for an invalid combination of options."""
        if self.mode not in MODES:
            raise KinsError(f"--mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.estimator not in ESTIMATORS:
            raise KinsError(f"--estimator must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.against is not None and self.against not in AGAINST:
            raise KinsError(f"--against must be truth or reference, got {self.against!r}")
        if self.smooth and self.mode != "ins-gnss":
            raise KinsError("--smooth needs --mode ins-gnss (the RTS smoother runs on the INS/GNSS filter)")
        rate = self.output_rate_hz
        if rate is not None and not (rate > 0 and math.isfinite(rate)):
            raise KinsError(f"--output-rate must be a positive number of Hz, got {self.output_rate_hz}")
        if self.outage_schedule is not None:
            parse_schedule(self.outage_schedule)
        if self.stats_from_s is not None:
            check_stats_from(self.stats_from_s)

    def as_metadata(self) -> dict[str, str]:
        """The options as MCAP metadata strings."""
        return {
            "mode": self.mode,
            "estimator": self.estimator,
            "smooth": str(self.smooth).lower(),
            "gnss_outage": ";".join(f"{s:g}:{d:g}" for s, d in self.gnss_outages),
            "outage_schedule": self.outage_schedule or "",
            "seed": str(self.seed),
            "gyro_cal": str(self.gyro_cal) if self.gyro_cal else "",
            "config": str(self.config_path) if self.config_path else "",
            "against": self.against or "",
            "output_rate_hz": "" if self.output_rate_hz is None else f"{self.output_rate_hz:g}",
            "rrd": str(self.rrd_path) if self.rrd_path else "",
            "stats_from_s": "" if self.stats_from_s is None else f"{self.stats_from_s:g}",
        }


def check_stats_from(value: float, what: str = "--stats-from") -> float:
    """The statistics window start (s after the recording's start), or KinsError if not >= 0."""
    x = float(value)
    if not (math.isfinite(x) and x >= 0.0):
        raise KinsError(f"{what} must be a number of seconds >= 0 from the recording's start, got {value}")
    return x


def _number(text: str, what: str, spec: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise KinsError(f"{what} {spec!r}: {text!r} is not a number of seconds") from None
    if not math.isfinite(x):
        raise KinsError(f"{what} {spec!r}: {text!r} is not a finite number")
    return x


def parse_outage(spec: str) -> tuple[float, float]:
    """``"START:DURATION"`` (seconds) -> (start, duration); KinsError if malformed."""
    parts = spec.split(":")
    if len(parts) != 2:
        raise KinsError(f"--gnss-outage {spec!r}: expected START:DURATION in seconds, e.g. 600:60")
    start = _number(parts[0], "--gnss-outage", spec)
    dur = _number(parts[1], "--gnss-outage", spec)
    if start < 0:
        raise KinsError(f"--gnss-outage {spec!r}: START must be >= 0 s from the start of the recording")
    if dur <= 0:
        raise KinsError(f"--gnss-outage {spec!r}: DURATION must be > 0 s")
    return start, dur


def parse_schedule(spec: str) -> tuple[int, float]:
    """``"random:COUNT:DURATION"`` -> (count, duration); KinsError if malformed."""
    parts = spec.split(":")
    if len(parts) != 3 or parts[0] != "random":
        raise KinsError(f"--outage-schedule {spec!r}: expected random:COUNT:DURATION, e.g. random:5:60")
    try:
        count = int(parts[1])
    except ValueError:
        raise KinsError(f"--outage-schedule {spec!r}: COUNT {parts[1]!r} is not an integer") from None
    if count < 1:
        raise KinsError(f"--outage-schedule {spec!r}: COUNT must be >= 1")
    dur = _number(parts[2], "--outage-schedule", spec)
    if dur <= 0:
        raise KinsError(f"--outage-schedule {spec!r}: DURATION must be > 0 s")
    return count, dur


def random_outages(count: int, duration_s: float, seed: int, rec_start_s: float, rec_end_s: float,
                   margin_s: float) -> list[tuple[float, float]]:
    """COUNT non-overlapping outages (recording-clock start, duration) placed by ``seed``.

    The span ``[rec_start + margin, rec_end]`` is cut into COUNT equal slots; each outage starts
    uniformly at random in its slot so that it ends inside it.
    """
    import numpy as np

    lo = rec_start_s + margin_s
    span = rec_end_s - lo
    slot = span / count if span > 0 else 0.0
    if slot < duration_s:
        raise KinsError(
            f"--outage-schedule random:{count}:{duration_s:g}: {count} outages of {duration_s:g} s "
            f"do not fit "
            f"in the {max(span, 0.0):.1f} s of the recording after its first {margin_s:g} s"
        )
    rng = np.random.default_rng(seed)
    u = rng.random(count)
    return [(lo + k * slot + float(u[k]) * (slot - duration_s), float(duration_s)) for k in range(count)]


def resolve_outages(options: ReplayOptions, rec_start_s: float, rec_end_s: float, margin_s: float = 60.0
                    ) -> tuple[list[tuple[float, float]], list[str]]:
    """All outages on the recording's clock, sorted and merged; and the notes about them.

    ``rec_start_s``/``rec_end_s``: the recording's span (first input message, last IMU sample), s.
    """
    notes: list[str] = []
    intervals: list[tuple[float, float]] = []
    length = rec_end_s - rec_start_s
    for start, dur in options.gnss_outages:
        if start >= length:
            raise KinsError(
                f"--gnss-outage {start:g}:{dur:g}: starts outside the recording, which lasts {length:.1f} s"
            )
        a = rec_start_s + start
        b = a + dur
        if b > rec_end_s:
            notes.append(f"outage {start:g}:{dur:g} runs past the end of the recording; cut to "
                         f"{rec_end_s - a:.3f} s")
            b = rec_end_s
        intervals.append((a, b))
    if options.outage_schedule:
        count, dur = parse_schedule(options.outage_schedule)
        for a, d in random_outages(count, dur, options.seed, rec_start_s, rec_end_s, margin_s):
            intervals.append((a, a + d))
    intervals.sort()
    merged: list[list[float]] = []
    for a, b in intervals:
        if merged and a <= merged[-1][1]:
            notes.append(f"outages overlapping at {a - rec_start_s:.3f} s merged into one")
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return [(a, b - a) for a, b in merged], notes


def check_channels(mode: str, path: str | Path, available: dict[str, object]) -> None:
    """KinsError if the recording lacks a channel ``mode`` needs, listing what it has and needs."""
    missing = [c for c in MODE_NEEDS[mode] if c not in available]
    if missing:
        have = ", ".join(sorted(available)) or "no channels"
        raise KinsError(
            f"{path}: --mode {mode} needs {' + '.join(MODE_NEEDS[mode])}, but {', '.join(missing)} "
            f"is missing (the file has: {have})"
        )
