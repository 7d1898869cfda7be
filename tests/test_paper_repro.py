"""The paper-reproduction suite's --quick mode runs and its JSON holds every row of the table.

No accuracy figure is asserted here: those are benchmark outputs (benchmarks/paper_repro.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from benchmarks import paper_repro

EXPECTED_ROWS = {
    "gyro_drift", "ias_2sigma", "vz_2sigma",
    "baro_ratio_roll_mean", "baro_ratio_roll_std", "baro_ratio_pitch_mean", "baro_ratio_pitch_std",
    "pos_p95", "pos_max",
    *(f"att_{ch}_{s}" for ch in ("roll", "pitch", "heading") for s in ("mean", "std", "max")),
    "outage_pos_max", "outage_roll", "outage_pitch", "outage_heading",
    "outage_pos_recovery", "outage_att_recovery",
    "throughput", "peak_rss",
}
#: rows whose value may be NaN in a short run (an error that never came back within the run)
MAY_BE_NAN = {"outage_pos_recovery", "outage_att_recovery"}


def test_quick_suite_writes_every_row(tmp_path: Path) -> None:
    result = paper_repro.main(["--quick", "--workers", "2", "--out-dir", str(tmp_path)])
    saved = json.loads((tmp_path / "paper-quick.json").read_text())
    assert saved["quick"] is True and saved["seeds"] == 2
    keys = [r["key"] for r in saved["rows"]]
    assert set(keys) == EXPECTED_ROWS and len(keys) == len(EXPECTED_ROWS)
    for r in saved["rows"]:
        cells = [c for c in (r["faithful"], r["best"]) if isinstance(c, dict)]
        assert cells, f"row {r['key']} has no measured value"
        if r["key"] not in MAY_BE_NAN:
            assert all(c["n"] >= 1 and math.isfinite(c["mean"]) for c in cells), r
    md = (tmp_path / "paper-quick.md").read_text()
    assert md.count("\n| ") == len(EXPECTED_ROWS) + 1          # header + one line per row
    assert (tmp_path / "outage_growth-quick.png").stat().st_size > 10_000
    assert result["rows"] == saved["rows"]
