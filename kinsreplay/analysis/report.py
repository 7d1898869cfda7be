"""The statistics of a replay output, recomputed from the file alone (``kins-replay stats``).

Reads the run's metadata (mode, estimator, outages, recovery rule, statistics window, solution
span, IMU count and wall time — the throughput is the replay's own) and the errors:
``/nav/error`` as written when the reference asked for is the one the replay used, else
recomputed the same way (at that reference's epochs) from ``/nav/solution`` against the other
reference channel copied into the file (``--against truth|reference``; from the written
solution, so with ``--output-rate`` thinning the recomputed figures carry its interpolation).
``--stats-from S`` recomputes them over another window.
The accumulation (:class:`kinsreplay.analysis.stats.StatsAccumulator`) does not depend on
block sizes, so the result equals what ``replay`` printed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from kinsreplay.channels import NAV_ERROR, NAV_SOLUTION, REFERENCE, TRUTH
from kinsreplay.errors import InputError, KinsError

META_RUN = "kinsreplay.replay"


def run_metadata(reader: Any, path: str | Path) -> dict[str, str]:
    """The replay's metadata record, or InputError if the file is not a replay output."""
    meta = reader.metadata().get(META_RUN)
    if not meta:
        raise InputError(f"{path}: no '{META_RUN}' metadata: not an output of kins-replay replay")
    needed = ("mode", "recovery", "outages", "solution_start_s", "solution_end_s", "imu_samples", "wall_s",
              "reference_max_gap_s")
    missing = [k for k in needed if k not in meta]
    if missing:
        raise InputError(f"{path}: the '{META_RUN}' metadata lacks {', '.join(missing)} "
                         "(written by another version of kins-replay?)")
    return meta


def recording_start(run: dict[str, str], topics: dict[str, Any]) -> float:
    """The recording's start (s): from the run metadata, else the first copied input message."""
    if run.get("recording_start_s"):
        return float(run["recording_start_s"])
    starts = [i.start_s for t, i in topics.items()
              if i.count and not t.startswith(("/nav/", "/replay/", "/imu/"))]
    return min(starts) if starts else 0.0


def stats_from_file(path: str | Path, against: str | None = None, block_s: float = 60.0,
                    stats_from_s: float | None = None) -> dict[str, Any]:
    """The stats JSON object of replay output ``path``; ``stats_from_s`` (s after the
    recording's start) overrides the replay's statistics window (None: the replay's own)."""
    from kinsreplay.analysis.errors import ReferenceEpochErrors
    from kinsreplay.analysis.stats import StatsAccumulator, build_stats
    from kinsreplay.replay.options import check_stats_from
    from kinsreplay.store import McapReader

    with McapReader(path) as reader:
        topics = reader.topics()
        run = run_metadata(reader, path)
        window, factor, hold = json.loads(run["recovery"])
        outages = [tuple(o) for o in json.loads(run["outages"])]
        window_s = (check_stats_from(stats_from_s) if stats_from_s is not None
                    else float(run.get("stats_from_s") or 0.0))
        acc = StatsAccumulator(outages, window, factor, hold,
                               from_time_s=recording_start(run, topics) + window_s)
        used = run.get("reference_channel") or None
        if against is None:
            want = used
        else:
            want = {"truth": TRUTH, "reference": REFERENCE}.get(against)
            if want is None:
                raise KinsError(f"--against must be truth or reference, got {against!r}")
            if want not in topics:
                raise KinsError(f"--against {against}: {path} has no {want} channel "
                                f"(it has: {', '.join(sorted(topics))})")
        if want is not None and want == used and NAV_ERROR in topics:
            for _t0, _t1, block in reader.iter_blocks([NAV_ERROR], block_s=block_s):
                acc.push(block[NAV_ERROR])
        elif want is not None:
            stream = ReferenceEpochErrors(float(run["reference_max_gap_s"]))
            for _t0, _t1, block in reader.iter_blocks([NAV_SOLUTION, want], block_s=block_s):
                stream.push_reference(block[want])
                acc.push(stream.push_solution(block[NAV_SOLUTION]))
            acc.push(stream.finish())
        duration = float(run["solution_end_s"]) - float(run["solution_start_s"])
        return build_stats(run["mode"], run.get("estimator") or None, duration, acc, int(run["imu_samples"]),
                           float(run["wall_s"]), window_s)
