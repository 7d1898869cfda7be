"""Readable tables (rich) of the stats JSON: one run, or several modes side by side.

Units as in the JSON: metres, m/s, degrees (heading error wrapped to (−180, 180]).
"""

from __future__ import annotations

from typing import Any

from rich.table import Table

from kinsreplay.analysis.stats import ERROR_CHANNELS

_FIGURES = ("mean", "std", "rms", "p95_abs", "max_abs", "count")


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "—"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def stats_tables(stats: dict[str, Any]) -> list[Table]:
    """The error table, the outage table (if any) and a one-line run summary table."""
    title = f"{stats.get('mode')} ({stats.get('estimator') or '-'}), {stats.get('duration_s', 0.0):.1f} s"
    window = float(stats.get("stats_from_s") or 0.0)
    if window > 0:
        title += f", statistics from {window:g} s"
    err = Table(title=f"Errors against the reference — {title}")
    err.add_column("channel")
    for f in _FIGURES:
        err.add_column(f, justify="right")
    for name in ERROR_CHANNELS:
        row = stats["errors"].get(name, {})
        err.add_row(name, *[_fmt(row.get(f)) for f in _FIGURES])
    tables = [err]
    if stats.get("outages"):
        out = Table(title="GNSS outages (max |error| inside; recovery after the end)")
        cols = ("start_s", "duration_s", "max_horizontal_m", "max_roll_deg", "max_pitch_deg",
                "max_heading_deg", "position_recovery_s", "attitude_recovery_s")
        heads = ("start s", "dur s", "horiz m", "roll °", "pitch °", "head °", "pos rec s", "att rec s")
        for h in heads:
            out.add_column(h, justify="right")
        for o in stats["outages"]:
            out.add_row(*[_fmt(o.get(c)) for c in cols])
        tables.append(out)
    thr = stats.get("throughput") or {}
    if thr:
        t = Table(title="Throughput")
        for c in ("imu_samples", "wall_s", "imu_samples_per_s"):
            t.add_column(c, justify="right")
        t.add_row(*[_fmt(thr.get(c), 6) for c in ("imu_samples", "wall_s", "imu_samples_per_s")])
        tables.append(t)
    return tables


def comparison_rows(results: dict[str, dict[str, Any]], figures: tuple[str, ...] = ("mean", "std", "max_abs")
                    ) -> tuple[list[str], list[list[Any]]]:
    """Side-by-side rows: channel, figure, one value per mode, then ratios first mode / each other.

    The ratio (e.g. relay-regulator autonomous over the baro-inertial KF) is how the paper
    reports Algorithm 2's gain: "mean 2.3–6.3 × smaller, STD 2.5–6.5 × smaller". Means are
    compared in absolute value.
    """
    modes = list(results)
    header = ["channel", "figure", *modes, *[f"{modes[0]}/{m}" for m in modes[1:]]]
    rows: list[list[Any]] = []
    for name in ERROR_CHANNELS:
        for fig in figures:
            vals = [results[m]["errors"][name].get(fig) for m in modes]
            ratios = []
            for v in vals[1:]:
                if vals[0] is None or v is None or v == 0:
                    ratios.append(None)
                else:
                    ratios.append(abs(vals[0]) / abs(v))
            rows.append([name, fig, *vals, *ratios])
    return header, rows


def comparison_table(results: dict[str, dict[str, Any]]) -> Table:
    """The rich table of :func:`comparison_rows`."""
    header, rows = comparison_rows(results)
    table = Table(title="Modes compared on the same recording (ratio = first mode / other)")
    for i, h in enumerate(header):
        table.add_column(h, justify="left" if i < 2 else "right")
    for row in rows:
        table.add_row(row[0], row[1], *[_fmt(v) for v in row[2:]])
    return table
