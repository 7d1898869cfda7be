"""Several modes on the same recording, side by side (``kins-replay compare``).

The paper's Algorithm 2 result is a comparison of this kind: the baro-inertial Kalman filter
against relay-regulator vertical correction (here the autonomous mode) on the same flights,
reported as ratios of the mean and STD of the attitude errors ("2.3–6.3 × smaller mean,
2.5–6.5 × smaller STD"). Each mode is replayed into a temporary output; only the statistics are
kept. The CSV has one row per (channel, figure) with one column per mode and one ratio column
per other mode (:func:`kinsreplay.analysis.table.comparison_rows`).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from kinsreplay.errors import KinsError


def compare_modes(input_path: str | Path, modes: list[str], estimator: str = "full",
                  gnss_outages: list[tuple[float, float]] | None = None, config_path: Path | None = None,
                  against: str | None = None, quiet: bool = True, stats_from_s: float | None = None
                  ) -> dict[str, dict[str, Any]]:
    """{mode: stats JSON} for each of ``modes`` replayed on ``input_path``."""
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.replay.options import MODES, ReplayOptions

    if len(modes) < 2:
        raise KinsError(f"--modes needs at least two modes, got {','.join(modes) or 'none'}")
    bad = [m for m in modes if m not in MODES]
    if bad:
        raise KinsError(f"--modes: unknown mode {', '.join(bad)} (known: {', '.join(MODES)})")
    if len(set(modes)) != len(modes):
        raise KinsError("--modes: each mode once")
    results: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="kins-compare-") as tmp:
        for m in modes:
            opts = ReplayOptions(mode=m, estimator=estimator, gnss_outages=list(gnss_outages or []),
                                 config_path=config_path, against=against, quiet=quiet,
                                 stats_from_s=stats_from_s)
            results[m] = run_replay(input_path, Path(tmp) / f"{m}.mcap", opts)
    return results


def write_comparison_csv(results: dict[str, dict[str, Any]], path: str | Path) -> None:
    """The comparison rows as CSV (empty cells where a figure is undefined)."""
    import csv

    from kinsreplay.analysis.table import comparison_rows
    from kinsreplay.fileio import atomic_output

    header, rows = comparison_rows(results)
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for row in rows:
            w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
