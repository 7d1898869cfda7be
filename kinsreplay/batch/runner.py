"""Running a batch: each task simulates (if asked) and replays through the public CLI.

A task is one (recording, seed) group: a ``sim:`` recording is simulated once for the seed
with ``kins-replay simulate``, then every mode variant is replayed on it with
``kins-replay replay ... --json``, so the table measures exactly what users get.  Tasks run
on a local process pool or on a Dask distributed cluster (``--scheduler tcp://HOST:PORT``);
either way a failed run becomes a row with its error, never a lost batch.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from typing import Any

from kinsreplay.batch.jobs import Job, job_as_dict, job_from_dict, parse_recording, stats_row

#: how long one CLI call of a task may take before it is a failed run, s
CALL_TIMEOUT_S = 3600.0


def _cli(args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "kinsreplay", *args], capture_output=True, text=True,
                          timeout=CALL_TIMEOUT_S, stdin=subprocess.DEVNULL)


def _failure(proc: subprocess.CompletedProcess[str], what: str) -> str:
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    return f"{what} exited {proc.returncode}: {lines[-1] if lines else 'no message'}"


def replay_args(job: Job, recording_path: str, out_path: str) -> list[str]:
    """The ``kins-replay replay`` arguments of a job."""
    v = job.variant
    args = ["replay", recording_path, "--mode", v.mode, "--estimator", v.estimator, "-o", out_path,
            "--json", "--quiet"]
    if v.smooth:
        args.append("--smooth")
    for start, dur in job.gnss_outages:
        args += ["--gnss-outage", f"{start:g}:{dur:g}"]
    if job.outage_schedule:
        args += ["--outage-schedule", job.outage_schedule, "--seed", str(job.seed)]
    if job.against:
        args += ["--against", job.against]
    if job.config_path:
        args += ["--config", job.config_path]
    if job.stats_from_s is not None:
        args += ["--stats-from", f"{job.stats_from_s:g}"]
    return args


def run_group(jobs: list[dict[str, Any]], keep_dir: str | None = None) -> list[dict[str, Any]]:
    """Run one (recording, seed) group of jobs (plain dicts); one stats row per job.

    Runs in a worker process (or a Dask worker): needs nothing but the installed package.
    """
    parsed = [job_from_dict(j) for j in jobs]
    rows: list[dict[str, Any]] = []
    work = tempfile.mkdtemp(prefix="kins-batch-")
    try:
        first = parsed[0]
        kind, name, duration = parse_recording(first.recording)
        recording_path = name or ""
        sim_error: str | None = None
        if kind == "sim":
            recording_path = os.path.join(work, f"{name}-seed{first.seed}.mcap")
            args = ["simulate", name or "", "-o", recording_path, "--seed", str(first.seed)]
            if duration is not None:
                args += ["--duration", f"{duration:g}"]
            if first.config_path:
                args += ["--config", first.config_path]
            proc = _cli(args)
            if proc.returncode != 0:
                sim_error = _failure(proc, "simulate")
        for job in parsed:
            t0 = time.perf_counter()
            if sim_error is not None:
                rows.append(stats_row(job, None, sim_error, 0.0))
                continue
            out_path = os.path.join(work, f"run{job.index}.mcap")
            try:
                proc = _cli(replay_args(job, recording_path, out_path))
            except subprocess.TimeoutExpired:
                rows.append(stats_row(job, None, f"replay timed out after {CALL_TIMEOUT_S:g} s",
                                      time.perf_counter() - t0))
                continue
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                rows.append(stats_row(job, None, _failure(proc, "replay"), wall))
                continue
            try:
                stats = json.loads(proc.stdout)
            except json.JSONDecodeError as exc:
                rows.append(stats_row(job, None, f"replay printed no stats JSON ({exc})", wall))
                continue
            rows.append(stats_row(job, stats, None, wall))
            if keep_dir:
                shutil.move(out_path, os.path.join(keep_dir, f"run{job.index}.mcap"))
            else:
                os.unlink(out_path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def group_jobs(jobs: list[Job]) -> list[list[dict[str, Any]]]:
    """Jobs grouped by (recording, seed), each group sharing one simulated recording."""
    groups: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for job in jobs:
        groups.setdefault((job.recording, job.seed), []).append(job_as_dict(job))
    return list(groups.values())


def _failed_rows(group: list[dict[str, Any]], message: str) -> list[dict[str, Any]]:
    return [stats_row(job_from_dict(j), None, message, 0.0) for j in group]


def run_local(groups: list[list[dict[str, Any]]], workers: int, keep_dir: str | None
              ) -> Iterator[list[dict[str, Any]]]:
    """Run the groups on a local process pool; yields each group's rows as it completes."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    if workers <= 1:
        for group in groups:
            yield run_group(group, keep_dir)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_group, g, keep_dir): g for g in groups}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # a crashed worker is a failed row, not a lost batch
                yield _failed_rows(futures[fut], f"worker failed: {exc}")


def run_dask(groups: list[list[dict[str, Any]]], scheduler: str, keep_dir: str | None
             ) -> Iterator[list[dict[str, Any]]]:
    """Run the groups on an existing Dask distributed cluster at ``scheduler``."""
    from dask.distributed import Client, as_completed

    from kinsreplay.errors import KinsError

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise KinsError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})") from None
    try:
        futures = [client.submit(run_group, g, keep_dir, pure=False) for g in groups]
        index = {f.key: g for f, g in zip(futures, groups, strict=True)}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:
                yield _failed_rows(index[fut.key], f"worker failed: {exc}")
    finally:
        client.close()


def run_batch(jobs: list[Job], *, workers: int = 1, scheduler: str | None = None,
              keep_dir: str | None = None,
              on_rows: Callable[[list[dict[str, Any]]], None] | None = None) -> list[dict[str, Any]]:
    """Run every job; rows sorted by job index.  ``on_rows`` is called as groups complete."""
    groups = group_jobs(jobs)
    stream = run_dask(groups, scheduler, keep_dir) if scheduler else run_local(groups, workers, keep_dir)
    rows: list[dict[str, Any]] = []
    for group_rows in stream:
        rows.extend(group_rows)
        if on_rows is not None:
            on_rows(group_rows)
    rows.sort(key=lambda r: r["job"])
    return rows
