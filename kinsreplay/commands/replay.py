"""``kins-replay replay IN.mcap --mode ... -o OUT.mcap``: one recording through one mode."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def command(
    input_path: Annotated[Path, typer.Argument(help="Recording (MCAP) to replay.", metavar="IN.mcap")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Replay output (MCAP).", metavar="OUT.mcap")],
    mode: Annotated[str, typer.Option("--mode", help="autonomous | baro-inertial | ins-gnss")],
    estimator: Annotated[str, typer.Option("--estimator", help="ins-gnss: paper (the paper's 8 states) | "
                                           "full (15 states with sensor biases).")] = "full",
    smooth: Annotated[bool, typer.Option("--smooth", help="ins-gnss: RTS-smooth the solution "
                                         "(forward solution kept as /nav/solution_forward).")] = False,
    gnss_outage: Annotated[list[str] | None, typer.Option(
        "--gnss-outage", help="Withhold GNSS for DURATION s from START s after the recording's start, "
        "START:DURATION; repeatable.", metavar="START:DURATION")] = None,
    outage_schedule: Annotated[str | None, typer.Option(
        "--outage-schedule", help="random:COUNT:DURATION — COUNT outages at random times "
        "(see --seed).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of --outage-schedule.")] = 0,
    gyro_cal: Annotated[Path | None, typer.Option("--gyro-cal", help="Gyro calibration tables (TOML) to "
                                                  "compensate the gyros with.")] = None,
    config: Annotated[Path | None, typer.Option("--config", help="User TOML over the defaults.")] = None,
    against: Annotated[str | None, typer.Option("--against", help="truth | reference: what the errors are "
                                                "against (default /reference, else /truth).")] = None,
    output_rate: Annotated[float | None, typer.Option("--output-rate", help="Thin the written solution to "
                                                      "this rate, Hz (default: every IMU epoch).")] = None,
    rrd: Annotated[Path | None, typer.Option("--rrd", help="Also write a Rerun recording.",
                                             metavar="OUT.rrd")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print only the stats JSON on stdout.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    stats_from: Annotated[float | None, typer.Option("--stats-from", metavar="S", help="Error statistics "
                                                     "from S s after the recording's start (outage figures: "
                                                     "all of it); default replay.stats_from_s.")] = None,
) -> None:
    """Replay a recording through a KINS navigation mode; write the solution, errors and statistics."""
    import json

    from kinsreplay.replay.engine import run_replay
    from kinsreplay.replay.options import ReplayOptions, parse_outage

    options = ReplayOptions(
        mode=mode, estimator=estimator, smooth=smooth,
        gnss_outages=[parse_outage(s) for s in (gnss_outage or [])],
        outage_schedule=outage_schedule, seed=seed, gyro_cal=gyro_cal, config_path=config, against=against,
        output_rate_hz=output_rate, rrd_path=rrd, quiet=quiet or json_out, stats_from_s=stats_from,
    )
    stats = run_replay(input_path, output, options)
    if json_out:
        typer.echo(json.dumps(stats))
        return
    from rich.console import Console

    from kinsreplay.analysis.table import stats_tables

    console = Console()
    for table in stats_tables(stats):
        console.print(table)
    console.print(f"wrote {output}" + (f" and {rrd}" if rrd else ""))
