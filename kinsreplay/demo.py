"""The Quick start job (``make demo``): the shipped drive sample through the main mode.

Replays ``samples/drive.mcap`` (a simulated drive like the paper's Arzamas road test, shipped
with the tool) in ``ins-gnss`` mode with a 60 s GNSS outage in the middle of the drive, and
writes to ``out/demo/``:

* ``drive-ins-gnss.mcap`` — the solution, errors, air data, events and the input channels;
* ``drive-ins-gnss.rrd`` — the Rerun recording (``rerun out/demo/drive-ins-gnss.rrd``);
* ``drive-ins-gnss.csv`` — the comparison CSV at 10 Hz;
* ``stats.json`` — the statistics;

and prints the statistics table. Run as ``python -m kinsreplay.demo [SAMPLE] [OUT_DIR]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

DEFAULT_SAMPLE = Path("samples/drive.mcap")
DEFAULT_OUT = Path("out/demo")
OUTAGE_S = 60.0


def outage_start(duration_s: float, margin_s: float) -> float:
    """START of the demo's outage: the middle of the recording, whole seconds, after the margin."""
    return float(max(round(margin_s), round(0.5 * duration_s - OUTAGE_S / 2)))


def main(argv: list[str] | None = None) -> int:
    """Run the demo; returns the exit code."""
    from rich.console import Console

    from kinsreplay.analysis.export import export_csv
    from kinsreplay.analysis.table import stats_tables
    from kinsreplay.config import load_config
    from kinsreplay.errors import KinsError
    from kinsreplay.fileio import atomic_output
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.replay.options import ReplayOptions
    from kinsreplay.store import McapReader

    args = list(sys.argv[1:] if argv is None else argv)
    sample = Path(args[0]) if args else DEFAULT_SAMPLE
    out_dir = Path(args[1]) if len(args) > 1 else DEFAULT_OUT
    console = Console()
    err = Console(stderr=True)
    try:
        if not sample.exists():
            raise KinsError(f"{sample}: the drive sample is missing; make it with "
                            f"'kins-replay simulate drive -o {sample}'")
        with McapReader(sample) as r:
            topics = r.topics()
        if "/imu" not in topics:
            raise KinsError(f"{sample}: no /imu channel")
        duration = topics["/imu"].end_s - min(i.start_s for i in topics.values() if i.count)
        start = outage_start(duration, load_config()["replay"]["outage_margin_s"])
        out_dir.mkdir(parents=True, exist_ok=True)
        mcap = out_dir / "drive-ins-gnss.mcap"
        rrd = out_dir / "drive-ins-gnss.rrd"
        csv = out_dir / "drive-ins-gnss.csv"
        err.print(f"replaying {sample} ({duration:.0f} s) in ins-gnss with a {OUTAGE_S:g} s GNSS outage "
                  f"from {start:g} s ...")
        stats = run_replay(sample, mcap, ReplayOptions(mode="ins-gnss", gnss_outages=[(start, OUTAGE_S)],
                                                       rrd_path=rrd))
        export_csv(mcap, csv, rate_hz=10.0)
        with atomic_output(out_dir / "stats.json") as tmp:
            tmp.write_text(json.dumps(stats, indent=2) + "\n")
    except KinsError as exc:
        err.print(f"kins-replay demo: error: {exc}")
        return 2
    for table in stats_tables(stats):
        console.print(table)
    console.print(f"wrote {mcap}, {rrd}, {csv} and {out_dir / 'stats.json'}  (view: rerun {rrd})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
