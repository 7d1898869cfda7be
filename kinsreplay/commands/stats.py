"""``kins-replay stats OUT.mcap``: the error statistics of a replay output, from the file alone."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def command(
    path: Annotated[Path, typer.Argument(help="Replay output (MCAP).", metavar="OUT.mcap")],
    json_out: Annotated[bool, typer.Option("--json", help="Print the stats JSON.")] = False,
    against: Annotated[str | None, typer.Option("--against", help="truth | reference (default: what the "
                                                "replay used).")] = None,
    stats_from: Annotated[float | None, typer.Option(
        "--stats-from", metavar="S", help="Error statistics from S s after the recording's start "
        "(default: what the replay used).")] = None,
) -> None:
    """Error statistics of a replay output against its reference (recomputed from the file)."""
    import json

    from kinsreplay.analysis.report import stats_from_file

    stats = stats_from_file(path, against=against, stats_from_s=stats_from)
    if json_out:
        typer.echo(json.dumps(stats))
        return
    from rich.console import Console

    from kinsreplay.analysis.table import stats_tables

    console = Console()
    for table in stats_tables(stats):
        console.print(table)
