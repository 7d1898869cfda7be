"""The results table of a batch: written atomically, summarised per mode variant."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kinsreplay.fileio import atomic_output

#: figures shown in the summary (column, label)
SUMMARY_COLUMNS = (
    ("horizontal_m_p95_abs", "horiz p95 m"),
    ("roll_deg_std", "roll STD °"),
    ("pitch_deg_std", "pitch STD °"),
    ("heading_deg_std", "heading STD °"),
    ("outage_max_horizontal_m", "outage max m"),
    ("imu_samples_per_s", "IMU samples/s"),
)


def write_results(rows: list[dict[str, Any]], path: Path) -> None:
    """Write the rows as Parquet (or CSV, by suffix) through a temporary name."""
    import pandas as pd

    frame = pd.DataFrame(rows)
    with atomic_output(path) as tmp:
        if path.suffix.lower() == ".csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False, engine="pyarrow")


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per variant (and recording): run counts and mean and standard deviation of the figures."""
    import numpy as np

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["recording"], row["variant"]), []).append(row)
    out = []
    for (rec, variant), members in groups.items():
        ok = [m for m in members if m["ok"]]
        entry: dict[str, Any] = {"recording": rec, "variant": variant, "runs": len(members), "ok": len(ok)}
        for col, _ in SUMMARY_COLUMNS:
            values = np.array([m.get(col, np.nan) for m in ok], dtype=float)
            values = values[np.isfinite(values)]
            entry[f"{col}_mean"] = float(values.mean()) if values.size else float("nan")
            entry[f"{col}_std"] = float(values.std(ddof=1)) if values.size > 1 else float("nan")
        out.append(entry)
    return out


def summary_table(rows: list[dict[str, Any]]):  # -> rich.table.Table
    """A rich table of :func:`summarise`: mean ± std over the seeds."""
    import math

    from rich.table import Table

    table = Table(title="batch results (mean ± std over seeds)")
    table.add_column("recording")
    table.add_column("variant")
    table.add_column("ok/runs", justify="right")
    for _, label in SUMMARY_COLUMNS:
        table.add_column(label, justify="right")
    for e in summarise(rows):
        cells = []
        for col, _ in SUMMARY_COLUMNS:
            m, s = e[f"{col}_mean"], e[f"{col}_std"]
            if math.isnan(m):
                cells.append("–")
            elif math.isnan(s):
                cells.append(f"{m:.4g}")
            else:
                cells.append(f"{m:.4g} ± {s:.2g}")
        table.add_row(Path(e["recording"]).name, e["variant"], f"{e['ok']}/{e['runs']}", *cells)
    return table
