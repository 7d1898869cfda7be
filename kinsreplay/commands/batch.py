"""``kins-replay batch``: every combination of recordings, modes and seeds, one stats row per run."""

from __future__ import annotations

from pathlib import Path

import typer


def command(
    recordings: list[str] = typer.Argument(
        ..., help="MCAP recordings, or sim:SCENARIO[:DURATION_S] specs simulated afresh per seed."),
    modes: str = typer.Option(
        ..., "--modes", help="Comma-separated MODE[:ESTIMATOR][+smooth], e.g. autonomous,ins-gnss:paper,"
        "ins-gnss:full+smooth."),
    output: Path = typer.Option(..., "-o", "--output", help="Results table (.parquet, or .csv)."),
    seeds: int = typer.Option(1, "--seeds", help="Number of seeds per recording and mode (Monte Carlo)."),
    seed_start: int = typer.Option(0, "--seed-start", help="First seed."),
    gnss_outage: list[str] = typer.Option([], "--gnss-outage", help="START:DURATION (s), repeatable."),
    outage_schedule: str | None = typer.Option(
        None, "--outage-schedule", help="random:COUNT:DURATION, drawn with each run's seed."),
    against: str | None = typer.Option(None, "--against", help="truth or reference."),
    config: Path | None = typer.Option(None, "--config", help="Configuration TOML for every run."),
    stats_from: float | None = typer.Option(
        None, "--stats-from", metavar="S", help="Error statistics from S s after the recording start."),
    workers: int = typer.Option(0, "--workers", help="Local worker processes (0: one per core)."),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Dask distributed scheduler address, e.g. tcp://HOST:8786."),
    keep_dir: Path | None = typer.Option(None, "--keep-dir", help="Keep each run's output MCAP here."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar or summary."),
) -> None:
    """Run every combination of recordings x modes x seeds and collect one row of statistics per run."""
    import os
    import sys

    from kinsreplay.batch.jobs import expand_jobs, parse_variant
    from kinsreplay.batch.runner import run_batch
    from kinsreplay.batch.table import summary_table, write_results
    from kinsreplay.errors import KinsError
    from kinsreplay.replay.options import parse_outage, parse_schedule

    variants = [parse_variant(m) for m in modes.split(",") if m.strip()]
    if not variants:
        raise KinsError("--modes: give at least one mode")
    if seeds < 1:
        raise KinsError("--seeds must be >= 1")
    if outage_schedule:
        parse_schedule(outage_schedule)
    if against is not None and against not in ("truth", "reference"):
        raise KinsError(f"--against must be truth or reference, got {against!r}")
    if output.suffix.lower() not in (".parquet", ".csv"):
        raise KinsError(f"{output}: the results table must end in .parquet or .csv")
    for rec in recordings:
        if not rec.startswith("sim:") and not Path(rec).is_file():
            raise KinsError(f"{rec}: recording not found")
    if keep_dir is not None:
        keep_dir.mkdir(parents=True, exist_ok=True)
    outages = tuple(parse_outage(s) for s in gnss_outage)
    jobs = expand_jobs([r if r.startswith("sim:") else str(Path(r).resolve()) for r in recordings],
                       variants, list(range(seed_start, seed_start + seeds)), gnss_outages=outages,
                       outage_schedule=outage_schedule, against=against,
                       config_path=str(config.resolve()) if config else None, stats_from_s=stats_from)
    n_workers = workers if workers > 0 else (os.cpu_count() or 1)

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    err = Console(stderr=True)
    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=err, disable=quiet) as progress:
        task = progress.add_task("batch runs", total=len(jobs))
        rows = run_batch(jobs, workers=n_workers, scheduler=scheduler,
                         keep_dir=str(keep_dir) if keep_dir else None,
                         on_rows=lambda r: progress.advance(task, len(r)))
    write_results(rows, output)
    failed = sum(1 for r in rows if not r["ok"])
    if not quiet:
        err.print(summary_table(rows))
    print(f"kins-replay batch: {len(rows)} runs, {len(rows) - failed} ok, {failed} failed -> {output}",
          file=sys.stderr)
