"""``kins-replay compare IN.mcap --modes autonomous,baro-inertial``: modes side by side."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def command(
    input_path: Annotated[Path, typer.Argument(help="Recording (MCAP).", metavar="IN.mcap")],
    modes: Annotated[str, typer.Option("--modes", help="Comma-separated modes, e.g. "
                                       "autonomous,baro-inertial; ratios are first mode / each other.")],
    csv: Annotated[Path | None, typer.Option("--csv", help="Write the comparison table as CSV.")] = None,
    estimator: Annotated[str, typer.Option("--estimator", help="ins-gnss estimator: paper | full.")] = "full",
    gnss_outage: Annotated[list[str] | None, typer.Option("--gnss-outage", metavar="START:DURATION",
                                                          help="As for replay; repeatable.")] = None,
    config: Annotated[Path | None, typer.Option("--config", help="User TOML over the defaults.")] = None,
    against: Annotated[str | None, typer.Option("--against", help="truth | reference.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print {mode: stats} JSON only.")] = False,
    stats_from: Annotated[float | None, typer.Option("--stats-from", metavar="S", help="Error statistics "
                                                     "from S s after the recording's start.")] = None,
) -> None:
    """Replay one recording in several modes and compare their error statistics (with ratios)."""
    import json

    from kinsreplay.analysis.compare import compare_modes, write_comparison_csv
    from kinsreplay.replay.options import parse_outage

    names = [m.strip() for m in modes.split(",") if m.strip()]
    results = compare_modes(input_path, names, estimator=estimator,
                            gnss_outages=[parse_outage(s) for s in (gnss_outage or [])], config_path=config,
                            against=against, quiet=json_out, stats_from_s=stats_from)
    if csv is not None:
        write_comparison_csv(results, csv)
    if json_out:
        typer.echo(json.dumps(results))
        return
    from rich.console import Console

    from kinsreplay.analysis.table import comparison_table

    Console().print(comparison_table(results))
