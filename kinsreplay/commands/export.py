"""``kins-replay export OUT.mcap --csv comparison.csv``: solution, reference, errors as CSV."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def command(
    path: Annotated[Path, typer.Argument(help="Replay output (MCAP).", metavar="OUT.mcap")],
    csv: Annotated[Path, typer.Option("--csv", help="CSV file to write.", metavar="comparison.csv")],
    rate: Annotated[float | None, typer.Option("--rate", help="One row per 1/RATE s (default: every "
                                               "solution epoch).", metavar="HZ")] = None,
) -> None:
    """Export a replay output as one CSV row per solution epoch (solution, reference, errors, air data)."""
    from kinsreplay.analysis.export import export_csv
    from kinsreplay.errors import KinsError

    if rate is not None and not rate > 0:
        raise KinsError(f"--rate must be a positive number of Hz, got {rate}")
    counts = export_csv(path, csv, rate_hz=rate)
    typer.echo(f"wrote {csv}: {counts['rows']} rows from {counts['epochs_read']} solution epochs", err=True)
