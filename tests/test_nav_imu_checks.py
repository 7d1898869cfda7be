"""IMU input checks: every repair rule counted, every refusal names the sample and time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.channels import empty_records
from kinsreplay.config import load_config
from kinsreplay.errors import InputError
from kinsreplay.nav.imu_checks import ImuChecker, check_imu


def _imu(n: int, dt: float = 0.005) -> np.ndarray:
    rec = empty_records("/imu", n)
    rec["time_s"] = 10.0 + np.arange(n) * dt
    rec["dt_s"] = dt
    t = rec["time_s"]
    rec["gyro_x"] = 0.01 * t
    rec["gyro_y"] = -0.02 * t
    rec["gyro_z"] = 0.003
    rec["acc_x"] = 0.1 * t
    rec["acc_y"] = 0.0
    rec["acc_z"] = -9.8
    return rec


def test_clean_input_untouched() -> None:
    rec = _imu(1000)
    out, rep = check_imu(rec, max_gap_s=0.05)
    for name in rec.dtype.names:
        np.testing.assert_array_equal(out[name], rec[name])
    assert (rep.read, rep.kept, rep.rejected) == (1000, 1000, 0)
    assert rep.warnings == []


def test_duplicates_and_out_of_order_dropped() -> None:
    rec = _imu(100)
    rec = np.concatenate([rec[:50], rec[49:50], rec[30:31], rec[50:]])   # duplicate of 49, late 30
    out, rep = check_imu(rec, max_gap_s=0.05)
    assert rep.dropped_duplicate == 1 and rep.dropped_out_of_order == 1
    assert rep.kept == 100 and np.all(np.diff(out["time_s"]) > 0)
    assert "2 rejected" in rep.summary()


def test_nan_values_interpolated_and_nan_time_dropped() -> None:
    rec = _imu(200)
    rec["gyro_y"][40:43] = np.nan
    rec["acc_x"][100] = np.inf
    rec["time_s"][150] = np.nan
    ref = _imu(200)
    out, rep = check_imu(rec, max_gap_s=0.05)
    assert rep.dropped_bad_time == 1
    assert rep.repaired_values == 4
    # the fields vary linearly in time, so the interpolation restores them exactly
    keep = np.isfinite(rec["time_s"])
    for name in ("gyro_y", "acc_x"):
        np.testing.assert_allclose(out[name], ref[name][keep], rtol=1e-12)
    # the dropped sample leaves a one-sample gap, bridged by stretching dt
    assert rep.bridged_gaps == 1
    assert out["dt_s"][150] == pytest.approx(0.010)   # the sample after the dropped one


def test_out_of_range_is_bad() -> None:
    rec = _imu(50)
    rec["gyro_z"][10] = math.radians(5000.0)
    out, rep = check_imu(rec, max_gap_s=0.05, max_gyro_dps=1000.0)
    assert rep.repaired_values == 1
    assert out["gyro_z"][10] == pytest.approx(0.003)


def test_long_bad_run_refused_with_index_and_time() -> None:
    rec = _imu(200)
    rec["acc_z"][60:80] = np.nan                  # 0.1 s of NaN
    with pytest.raises(InputError, match=r"sample 60 at t=10\.300000 s.*20 consecutive"):
        check_imu(rec, max_gap_s=0.05, max_bad_run_s=0.05)


def test_gap_bridged_or_refused() -> None:
    rec = _imu(100)
    rec = np.concatenate([rec[:40], rec[45:]])    # 5 samples lost: a 0.030 s step
    out, rep = check_imu(rec, max_gap_s=0.05)
    assert rep.bridged_gaps == 1 and rep.longest_bridged_gap_s == pytest.approx(0.030)
    assert out["dt_s"][40] == pytest.approx(0.030)
    rec2 = _imu(100)
    rec2 = np.concatenate([rec2[:40], rec2[60:]])  # 0.1 s step
    with pytest.raises(InputError, match=r"sample 40 at t=10\.300000 s: gap of 0\.105 s"):
        check_imu(rec2, max_gap_s=0.05)


def test_bad_dt_repaired_from_timestamps() -> None:
    rec = _imu(20)
    rec["dt_s"][[0, 5]] = [np.nan, -1.0]
    out, rep = check_imu(rec, max_gap_s=0.05)
    assert rep.repaired_dt == 2
    np.testing.assert_allclose(out["dt_s"], 0.005)


def test_blockwise_equals_whole_and_sees_gaps_across_blocks() -> None:
    cfg = load_config()
    rec = _imu(300)
    rec["gyro_x"][99:102] = np.nan                # a bad run across the block boundary
    whole = ImuChecker.from_config(cfg).process(rec)
    chk = ImuChecker.from_config(cfg)
    parts = np.concatenate([chk.process(rec[:100]), chk.process(rec[100:])])
    np.testing.assert_array_equal(parts["time_s"], whole["time_s"])
    assert np.all(np.isfinite(parts["gyro_x"]))
    chk2 = ImuChecker.from_config(cfg)
    chk2.process(rec[:100])
    with pytest.raises(InputError, match=r"sample 100 at t=11\.000000 s: gap of 0\.505 s"):
        chk2.process(rec[200:])                   # 0.5 s later: a gap between blocks


@given(st.lists(st.one_of(st.floats(0.0, 1.0), st.just(math.nan)), min_size=2, max_size=60),
       st.lists(st.sampled_from([0.0, math.nan, math.inf, 1.0]), min_size=2, max_size=60))
def test_property_output_is_clean(times: list[float], values: list[float]) -> None:
    n = min(len(times), len(values))
    rec = empty_records("/imu", n)
    rec["time_s"] = np.array(times[:n])
    rec["dt_s"] = 0.005
    for name in ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"):
        rec[name] = np.array(values[:n])
    try:
        out, rep = check_imu(rec, max_gap_s=10.0, max_bad_run_s=10.0)
    except InputError as exc:
        assert "/imu sample" in str(exc)
        return
    assert rep.kept + rep.rejected == rep.read == n
    assert np.all(np.diff(out["time_s"]) > 0)
    for name in ("gyro_x", "acc_z", "dt_s"):
        assert np.all(np.isfinite(out[name]))
    assert np.all(out["dt_s"] > 0)
