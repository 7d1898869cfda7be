"""The comparison CSV: columns exactly as DESIGN.md, row counts, values, thinning."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from kinsreplay.analysis.export import csv_columns, export_csv
from kinsreplay.channels import NAV_AIRDATA, NAV_SOLUTION, REFERENCE, empty_records
from kinsreplay.errors import InputError

D2R = math.pi / 180.0
DESIGN_COLUMNS = (
    "time_s, lat_deg, lon_deg, alt_m, vn_mps, ve_mps, vd_mps, roll_deg, pitch_deg, heading_deg, "
    "ref_lat_deg, ref_lon_deg, ref_alt_m, ref_vn_mps, ref_ve_mps, ref_vd_mps, ref_roll_deg, ref_pitch_deg, "
    "ref_heading_deg, err_north_m, err_east_m, err_down_m, err_horizontal_m, err_vn_mps, err_ve_mps, "
    "err_vd_mps, err_roll_deg, err_pitch_deg, err_heading_deg, mode, gnss_used, in_outage"
).split(", ")
AIR = ["ias_mps", "tas_mps", "mach", "h_abs_m", "h_rel_m", "vz_mps"]


def _write_output(path: Path, with_ref: bool = True, with_air: bool = True) -> None:
    from kinsreplay.store import McapWriter

    t = np.arange(1, 4001) * 0.005                    # 20 s at 200 Hz
    sol = empty_records(NAV_SOLUTION, len(t))
    sol["time_s"] = t
    sol["lat_rad"] = 55.0 * D2R + 1e-7 * t
    sol["lon_rad"] = 43.0 * D2R
    sol["alt_m"] = 100.0 + 0.1 * t
    sol["vn_mps"] = 1.0
    sol["ve_mps"] = sol["vd_mps"] = 0.0
    sol["roll_rad"] = 0.01
    sol["pitch_rad"] = -0.02
    sol["heading_rad"] = 359.5 * D2R
    sol["mode"] = np.where(t < 10, 2, 3)
    sol["gnss_used"] = (np.arange(len(t)) % 20 == 0).astype(np.uint32)
    sol["in_outage"] = (t >= 10).astype(np.uint32)
    with McapWriter(path, metadata={"kinsreplay.replay": {"reference_channel": REFERENCE if with_ref else "",
                                                          "reference_max_gap_s": "1.0",
                                                          "airdata_hold_s": "1.0"}}) as w:
        w.write_records(NAV_SOLUTION, sol)
        if with_ref:
            tr = np.arange(0, 15.01, 0.1)                 # the reference ends at 15 s
            ref = empty_records(REFERENCE, len(tr))
            ref["time_s"] = tr
            ref["lat_rad"] = 55.0 * D2R + 1e-7 * tr
            ref["lon_rad"] = 43.0 * D2R
            ref["alt_m"] = 100.0 + 0.1 * tr - 2.0         # solution 2 m high: err_down = -2
            ref["vn_mps"] = 0.9
            ref["ve_mps"] = ref["vd_mps"] = 0.0
            ref["roll_rad"] = ref["pitch_rad"] = 0.0
            ref["heading_rad"] = 0.5 * D2R                # heading error -1 deg across north
            w.write_records(REFERENCE, ref)
        if with_air:
            ta = np.arange(0, 20.0, 0.02)
            air = empty_records(NAV_AIRDATA, len(ta))
            air["time_s"] = ta
            for k, name in enumerate(AIR):
                air[name] = k + ta
            air["flags"] = 0
            w.write_records(NAV_AIRDATA, air)


def test_columns_rows_and_values(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    _write_output(out)
    csv = tmp_path / "run.csv"
    counts = export_csv(out, csv)
    header = csv.read_text().splitlines()[0].split(",")
    assert header == DESIGN_COLUMNS + AIR == csv_columns(True)
    d = pd.read_csv(csv)
    assert counts == {"epochs_read": 4000, "rows": 4000} and len(d) == 4000
    np.testing.assert_allclose(d["time_s"], np.arange(1, 4001) * 0.005, rtol=0, atol=1e-12)
    inside = d[d["time_s"] <= 15.0]
    np.testing.assert_allclose(inside["err_down_m"], -2.0, atol=1e-6)
    np.testing.assert_allclose(inside["err_vn_mps"], 0.1, atol=1e-12)
    np.testing.assert_allclose(inside["err_heading_deg"], -1.0, atol=1e-9)
    np.testing.assert_allclose(inside["heading_deg"], 359.5, atol=1e-9)
    np.testing.assert_allclose(inside["ref_heading_deg"], 0.5, atol=1e-9)
    after = d[d["time_s"] > 15.0 + 1e-9]
    assert after["ref_lat_deg"].isna().all() and after["err_north_m"].isna().all()
    assert set(d["mode"]) == {"ins-gnss", "free-inertial"}
    assert d["in_outage"].sum() == int(np.sum(np.arange(1, 4001) * 0.005 >= 10))
    # air data: latest sample at or before the epoch (0.02 s grid)
    row = d.iloc[100]                                   # t = 0.505 s -> air sample at 0.50 s
    assert row["tas_mps"] == pytest.approx(1.0 + 0.50)
    assert row["vz_mps"] == pytest.approx(5.0 + 0.50)


def test_rate_thins_rows(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    _write_output(out)
    counts = export_csv(out, tmp_path / "r.csv", rate_hz=10.0)
    d = pd.read_csv(tmp_path / "r.csv")
    assert counts["rows"] == len(d) == 201             # 0.005 s, then 0.1 ... 20.0 s
    assert d["gnss_used"].iloc[2:].eq(1).all()          # GNSS epochs between rows are not lost


def test_without_reference_or_air(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    _write_output(out, with_ref=False, with_air=False)
    export_csv(out, tmp_path / "n.csv")
    d = pd.read_csv(tmp_path / "n.csv")
    assert list(d.columns) == DESIGN_COLUMNS
    assert d["ref_lat_deg"].isna().all() and d["err_heading_deg"].isna().all()
    assert len(d) == 4000


def test_not_a_replay_output(tmp_path: Path) -> None:
    from kinsreplay.channels import IMU
    from kinsreplay.store import McapWriter

    path = tmp_path / "rec.mcap"
    imu = empty_records(IMU, 3)
    imu["time_s"] = [0.0, 0.005, 0.01]
    with McapWriter(path) as w:
        w.write_records(IMU, imu)
    with pytest.raises(InputError, match="no /nav/solution"):
        export_csv(path, tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()
