"""``kins-replay info FILE.mcap``: channels, schemas, counts, rates, time span, metadata and
gaps in the IMU stream of a recording (a rich table, or JSON with ``--json``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

#: an IMU interval longer than this multiple of the median interval is a gap
GAP_FACTOR = 1.5
#: how many of the largest gaps are listed
GAPS_LISTED = 5


def imu_gaps(time_s: Any, factor: float = GAP_FACTOR, listed: int = GAPS_LISTED) -> dict[str, Any]:
    """Gaps in a sample stream: intervals longer than ``factor`` x the median interval.

    Args:
        time_s: sample times, s (sorted).
    Returns:
        ``{"median_dt_s", "threshold_s", "count", "total_s", "largest": [{"start_s", "end_s",
        "duration_s"}]}`` with the ``listed`` longest gaps, longest first (``total_s`` is the
        summed length of the gap intervals).
    """
    import numpy as np

    t = np.asarray(time_s, dtype=np.float64)
    if len(t) < 3:
        return {"median_dt_s": None, "threshold_s": None, "count": 0, "total_s": 0.0, "largest": []}
    dt = np.diff(t)
    med = float(np.median(dt))
    thr = factor * med
    gap = np.flatnonzero(dt > thr)
    order = gap[np.argsort(-dt[gap], kind="stable")][:listed]
    return {
        "median_dt_s": med,
        "threshold_s": thr,
        "count": int(len(gap)),
        "total_s": float(dt[gap].sum()),
        "largest": [
            {"start_s": float(t[i]), "end_s": float(t[i + 1]), "duration_s": float(dt[i])} for i in order
        ],
    }


def summarize(path: Path, recover: bool = False) -> dict[str, Any]:
    """The ``info`` report of an MCAP file as a JSON-ready dict."""
    import math

    from kinsreplay.channels import IMU
    from kinsreplay.store import McapReader

    with McapReader(path, recover=recover) as r:
        topics = r.topics()
        channels = []
        for info in topics.values():
            span = info.end_s - info.start_s
            rate = (info.count - 1) / span if info.count > 1 and span > 0 else None
            channels.append(
                {
                    "topic": info.topic,
                    "schema": info.schema_name,
                    "count": info.count,
                    "rate_hz": rate,
                    "start_s": None if math.isnan(info.start_s) else info.start_s,
                    "end_s": None if math.isnan(info.end_s) else info.end_s,
                }
            )
        starts = [c["start_s"] for c in channels if c["start_s"] is not None]
        ends = [c["end_s"] for c in channels if c["end_s"] is not None]
        report: dict[str, Any] = {
            "file": str(path),
            "size_bytes": path.stat().st_size,
            "start_s": min(starts) if starts else None,
            "end_s": max(ends) if ends else None,
            "duration_s": (max(ends) - min(starts)) if starts else 0.0,
            "messages": sum(c["count"] for c in channels),
            "channels": channels,
            "metadata": r.metadata(),
        }
        if IMU in topics and topics[IMU].count and topics[IMU].schema_name == "kins.Imu":
            gaps = imu_gaps(r.read(IMU)["time_s"])
            report["imu_gaps"] = {"topic": IMU, **gaps}
        if recover:
            report["recovered_messages"] = r.recovered_messages
            report["damage"] = list(r.damage)
    return report


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _print_rich(rep: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    con.print(
        f"[bold]{rep['file']}[/bold]  {rep['size_bytes'] / 1e6:.2f} MB, {rep['messages']} messages, "
        f"{_fmt(rep['start_s'], '.3f')} .. {_fmt(rep['end_s'], '.3f')} s "
        f"({_fmt(rep['duration_s'], '.3f')} s)"
    )
    table = Table(title="channels")
    for col, just in (
        ("topic", "left"),
        ("schema", "left"),
        ("messages", "right"),
        ("rate Hz", "right"),
        ("start s", "right"),
        ("end s", "right"),
    ):
        table.add_column(col, justify=just, no_wrap=col in ("topic", "schema"))  # type: ignore[arg-type]
    for c in rep["channels"]:
        table.add_row(
            c["topic"],
            c["schema"],
            str(c["count"]),
            _fmt(c["rate_hz"], ".3f"),
            _fmt(c["start_s"], ".3f"),
            _fmt(c["end_s"], ".3f"),
        )
    con.print(table)
    if rep["metadata"]:
        meta = Table(title="metadata")
        meta.add_column("record")
        meta.add_column("key")
        meta.add_column("value", overflow="fold")
        for name, values in rep["metadata"].items():
            for k, v in values.items():
                meta.add_row(name, k, v)
        con.print(meta)
    gaps = rep.get("imu_gaps")
    if gaps:
        con.print(
            f"IMU gaps ({gaps['topic']}): {gaps['count']} intervals > {GAP_FACTOR} x median dt "
            f"{_fmt(gaps['median_dt_s'], '.6f')} s, {gaps['total_s']:.3f} s in total"
        )
        if gaps["largest"]:
            gt = Table(title="largest IMU gaps")
            for col in ("start s", "end s", "length s"):
                gt.add_column(col, justify="right")
            for g in gaps["largest"]:
                gt.add_row(f"{g['start_s']:.3f}", f"{g['end_s']:.3f}", f"{g['duration_s']:.3f}")
            con.print(gt)
    if "recovered_messages" in rep:
        damage = "; ".join(rep["damage"]) or "none found"
        con.print(f"recovered {rep['recovered_messages']} messages; damage: {damage}")


def command(
    file: Annotated[Path, typer.Argument(help="MCAP recording to describe.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON on stdout.")] = False,
    recover: Annotated[
        bool, typer.Option("--recover", help="Read a truncated or damaged file up to the damage.")
    ] = False,
) -> None:
    """Channels, schemas, message counts, rates, time span, metadata and IMU gaps of an MCAP file."""
    rep = summarize(file, recover=recover)
    if json_out:
        typer.echo(json.dumps(rep, indent=2))
    else:
        _print_rich(rep)
