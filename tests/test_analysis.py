"""Errors against a reference, their statistics and the outage/recovery rule."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.analysis.errors import (
    ErrorStream,
    ReferenceEpochErrors,
    interpolate_reference,
    ned_at_origins,
    solution_errors,
    wrap_2pi,
    wrap_pi,
)
from kinsreplay.analysis.stats import ChannelStats, OutageTracker, StatsAccumulator
from kinsreplay.channels import NAV_ERROR, NAV_SOLUTION, REFERENCE, empty_records

D2R = math.pi / 180.0


@given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_wrap_ranges(x: float) -> None:
    w = float(wrap_pi(x))
    assert -math.pi < w <= math.pi
    assert math.isclose(math.cos(w), math.cos(x), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(x), abs_tol=1e-9)
    v = float(wrap_2pi(x))
    assert 0.0 <= v < 2 * math.pi
    assert math.isclose(math.sin(v), math.sin(x), abs_tol=1e-9)


def test_wrap_pi_edges() -> None:
    assert float(wrap_pi(math.pi)) == pytest.approx(math.pi)
    assert float(wrap_pi(-math.pi)) == pytest.approx(math.pi)
    assert float(wrap_pi(3 * math.pi)) == pytest.approx(math.pi)


def _reference(t: np.ndarray) -> np.ndarray:
    ref = empty_records(REFERENCE, len(t))
    ref["time_s"] = t
    ref["lat_rad"] = (55.0 + 1e-5 * t) * D2R
    ref["lon_rad"] = (43.0 + 2e-5 * t) * D2R
    ref["alt_m"] = 150.0 + 0.5 * t
    ref["vn_mps"] = 1.0 + 0.1 * t
    ref["ve_mps"] = -2.0
    ref["vd_mps"] = 0.0
    ref["roll_rad"] = 0.01 * t
    ref["pitch_rad"] = -0.02 * t
    ref["heading_rad"] = wrap_2pi(6.2 + 0.1 * t)      # crosses 2 pi -> 0
    return ref


def test_interpolation_closed_form_and_wrap() -> None:
    ref = _reference(np.arange(0.0, 10.01, 0.1))
    t = np.array([0.0, 0.05, 1.234, 2.999, 10.0])
    out = interpolate_reference(ref, t, max_gap_s=0.5)
    np.testing.assert_allclose(out["alt_m"], 150.0 + 0.5 * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["vn_mps"], 1.0 + 0.1 * t, atol=1e-12)
    np.testing.assert_allclose(out["lat_rad"], (55.0 + 1e-5 * t) * D2R, atol=1e-15)
    np.testing.assert_allclose(out["pitch_rad"], -0.02 * t, atol=1e-12)
    expected_heading = np.mod(6.2 + 0.1 * t, 2 * math.pi)
    np.testing.assert_allclose(np.cos(out["heading_rad"]), np.cos(expected_heading), atol=1e-12)
    np.testing.assert_allclose(np.sin(out["heading_rad"]), np.sin(expected_heading), atol=1e-12)
    assert np.all((out["heading_rad"] >= 0) & (out["heading_rad"] < 2 * math.pi))


def test_interpolation_outside_and_across_gaps_is_nan() -> None:
    t_ref = np.concatenate([np.arange(0.0, 5.0, 0.1), np.arange(8.0, 10.0, 0.1)])
    ref = _reference(t_ref)
    out = interpolate_reference(ref, np.array([-0.1, 4.85, 6.0, 8.05, 10.5]), max_gap_s=0.5)
    assert np.isnan(out["alt_m"][0]) and np.isnan(out["alt_m"][2]) and np.isnan(out["alt_m"][4])
    assert np.isfinite(out["alt_m"][1]) and np.isfinite(out["alt_m"][3])


def test_ned_errors_match_pymap3d() -> None:
    rng = np.random.default_rng(3)
    n = 200
    lat0 = rng.uniform(-80, 80, n)
    lon0 = rng.uniform(-180, 180, n)
    h0 = rng.uniform(-100, 5000, n)
    lat = lat0 + rng.normal(0, 0.01, n)
    lon = lon0 + rng.normal(0, 0.01, n)
    h = h0 + rng.normal(0, 50, n)
    north, east, down = ned_at_origins(lat * D2R, lon * D2R, h, lat0 * D2R, lon0 * D2R, h0)
    en, ee, ed = pymap3d.geodetic2ned(lat, lon, h, lat0, lon0, h0)
    np.testing.assert_allclose(north, en, atol=1e-6)
    np.testing.assert_allclose(east, ee, atol=1e-6)
    np.testing.assert_allclose(down, ed, atol=1e-6)


def _solution_from(ref: np.ndarray, d_north: float, d_heading_deg: float) -> np.ndarray:
    sol = empty_records(NAV_SOLUTION, len(ref))
    for name in ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad",
                 "pitch_rad"):
        sol[name] = ref[name]
    r_m = 6335439.327 / (1 - 0.00669437999014 * np.sin(ref["lat_rad"]) ** 2) ** 1.5
    sol["lat_rad"] = ref["lat_rad"] + d_north / (r_m + ref["alt_m"])
    sol["heading_rad"] = wrap_2pi(ref["heading_rad"] + d_heading_deg * D2R)
    sol["vn_mps"] = ref["vn_mps"] + 0.25
    return sol


def test_solution_errors_known_offsets() -> None:
    ref = _reference(np.arange(0.0, 10.0, 0.1))
    sol = _solution_from(ref, d_north=3.0, d_heading_deg=-1.5)
    err = solution_errors(sol, ref)
    np.testing.assert_allclose(err["north_m"], 3.0, atol=1e-3)
    np.testing.assert_allclose(err["east_m"], 0.0, atol=1e-3)
    np.testing.assert_allclose(err["horizontal_m"], 3.0, atol=1e-3)
    np.testing.assert_allclose(err["vn_mps"], 0.25, atol=1e-12)
    np.testing.assert_allclose(err["heading_rad"], -1.5 * D2R, atol=1e-12)  # wrapped across 0/360
    np.testing.assert_allclose(err["roll_rad"], 0.0, atol=1e-15)


@given(st.lists(st.integers(min_value=1, max_value=400), min_size=1, max_size=8))
def test_error_stream_is_block_independent(cuts: list[int]) -> None:
    t_ref = np.arange(0.0, 20.0, 0.1)
    ref = _reference(t_ref)
    t_sol = np.arange(0.0, 21.0, 0.005)
    sol = _solution_from(_reference(t_sol), 1.0, 0.3)
    whole = solution_errors(sol, interpolate_reference(ref, t_sol, 0.5))
    stream = ErrorStream(0.5)
    got = []
    edges = np.unique(np.clip(np.cumsum(cuts) * 0.05, 0, 21.0))
    edges = np.concatenate([[0.0], edges, [21.0 + 1]])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        stream.push_reference(ref[(t_ref >= a) & (t_ref < b)])
        _, e = stream.push_solution(sol[(t_sol >= a) & (t_sol < b)])
        got.append(e)
    got.append(stream.finish()[1])
    out = np.concatenate(got)
    assert len(out) == len(whole)
    for name in NAV_ERROR_FIELDS:
        np.testing.assert_array_equal(out[name], whole[name])


NAV_ERROR_FIELDS = ("time_s", "north_m", "east_m", "down_m", "horizontal_m", "vn_mps", "heading_rad")


@given(st.lists(st.integers(min_value=1, max_value=400), min_size=1, max_size=8))
def test_reference_epoch_errors_are_block_independent_and_exact(cuts: list[int]) -> None:
    """/nav/error at the reference's epochs: a 200 Hz solution linear in time interpolated to
    10 Hz reference epochs offset by 2.5 ms gives the known offsets (3 m north, -1.5 deg heading,
    0.25 m/s) whatever the block cuts; epochs shared with the solution give the same errors as
    ErrorStream (the reference interpolated to the solution instead); reference epochs outside
    the solution's span give no row."""
    t_sol = np.arange(2.0, 21.0, 0.005)
    sol = _solution_from(_reference(t_sol), 3.0, -1.5)
    t_ref = np.arange(0.0, 25.0, 0.1) + 0.0025
    ref = _reference(t_ref)
    stream = ReferenceEpochErrors(0.5)
    got = []
    edges = np.unique(np.clip(np.cumsum(cuts) * 0.05, 0, 25.0))
    edges = np.concatenate([[0.0], edges, [26.0]])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        stream.push_reference(ref[(t_ref >= a) & (t_ref < b)])
        got.append(stream.push_solution(sol[(t_sol >= a) & (t_sol < b)]))
    got.append(stream.finish())
    out = np.concatenate(got)
    inside = (t_ref >= t_sol[0]) & (t_ref <= t_sol[-1])
    np.testing.assert_array_equal(out["time_s"], t_ref[inside])
    assert stream.reference_outside == int((~inside).sum()) and stream.reference_count == len(t_ref)
    np.testing.assert_allclose(out["north_m"], 3.0, atol=2e-3)
    np.testing.assert_allclose(out["east_m"], 0.0, atol=2e-3)
    np.testing.assert_allclose(out["vn_mps"], 0.25, atol=1e-9)
    np.testing.assert_allclose(out["heading_rad"], -1.5 * D2R, atol=1e-9)   # across the 0/360 wrap
    np.testing.assert_allclose(out["roll_rad"], 0.0, atol=1e-12)
    # shared epochs: the same numbers as the reference interpolated to the solution epochs
    t2 = 5.0 + np.arange(1001) * 0.005
    sol2 = _solution_from(_reference(t2), 3.0, -1.5)
    ref2 = _reference(t2[::20])
    a = ReferenceEpochErrors(0.5)
    a.push_reference(ref2)
    e_ref = a.push_solution(sol2)
    b = ErrorStream(0.5)
    b.push_reference(ref2)
    _, e_sol = b.push_solution(sol2)
    assert len(e_ref) == len(ref2)
    for name in NAV_ERROR_FIELDS:
        np.testing.assert_array_equal(e_ref[name], e_sol[name][::20])


def test_reference_epoch_errors_nan_across_a_solution_gap() -> None:
    t_sol = np.concatenate([np.arange(0.0, 5.0, 0.005), np.arange(7.0, 10.0, 0.005)])
    sol = _solution_from(_reference(t_sol), 1.0, 0.0)
    stream = ReferenceEpochErrors(1.0)
    stream.push_reference(_reference(np.arange(0.0, 10.0, 0.5)))
    out = stream.push_solution(sol)
    gap = (out["time_s"] > 4.995) & (out["time_s"] < 7.0)       # 5.0, 5.5, 6.0, 6.5 s: inside the gap
    assert gap.sum() == 4 and np.all(np.isnan(out["north_m"][gap]))
    np.testing.assert_allclose(out["north_m"][~gap], 1.0, atol=2e-3)


def test_channel_stats_against_numpy_and_chunking() -> None:
    rng = np.random.default_rng(7)
    x = rng.normal(-0.4, 1.7, 150_001)
    x[::997] = np.nan
    a, b = ChannelStats(), ChannelStats()
    for part in np.array_split(x, 13):
        a.push(part)
    for part in np.array_split(x, 3):
        b.push(part)
    ra = a.result()
    assert ra == b.result()          # bit-identical whatever the blocks
    v = x[np.isfinite(x)]
    assert ra["count"] == len(v)
    assert ra["mean"] == pytest.approx(np.mean(v), rel=1e-12)
    assert ra["std"] == pytest.approx(np.std(v), rel=1e-12)
    assert ra["rms"] == pytest.approx(np.sqrt(np.mean(v * v)), rel=1e-12)
    assert ra["max_abs"] == np.max(np.abs(v))
    assert ra["p95_abs"] == pytest.approx(np.percentile(np.abs(v), 95), rel=1e-3)


def test_channel_stats_empty_is_null() -> None:
    r = ChannelStats().result()
    assert r["count"] == 0 and r["mean"] is None and r["p95_abs"] is None


def _trace(t: np.ndarray, start: float, end: float, tau: float) -> np.ndarray:
    """|error| 1 before the outage, growing linearly in it, decaying exponentially after."""
    e = np.ones_like(t)
    inside = (t >= start) & (t <= end)
    e[inside] = 1.0 + 10.0 * (t[inside] - start)
    after = t > end
    peak = 1.0 + 10.0 * (end - start)
    e[after] = 1.0 + (peak - 1.0) * np.exp(-(t[after] - end) / tau)
    return e


def test_outage_recovery_closed_form() -> None:
    t = np.arange(0.0, 300.0, 0.01)
    start, dur, tau = 100.0, 60.0, 4.0
    e = _trace(t, start, start + dur, tau)
    att = 0.1 * e
    tracker = OutageTracker(start, dur)
    for part in np.array_split(np.arange(len(t)), 17):
        tracker.push(t[part], {"horizontal_m": e[part], "roll_deg": att[part], "pitch_deg": -att[part],
                               "heading_deg": att[part]})
    r = tracker.result()
    # threshold 2 x p95 before = 2; back within 2 when (peak-1) exp(-s/tau) <= 1
    expected = tau * math.log(10.0 * dur)
    assert r["position_recovery_s"] == pytest.approx(expected, abs=0.011)
    assert r["attitude_recovery_s"] == pytest.approx(expected, abs=0.011)
    assert r["max_horizontal_m"] == pytest.approx(1.0 + 10.0 * dur, rel=1e-9)
    assert r["max_pitch_deg"] == pytest.approx(0.1 * (1.0 + 10.0 * dur), rel=1e-9)


def test_outage_never_recovers_is_null() -> None:
    t = np.arange(0.0, 200.0, 0.1)
    e = np.where(t < 100.0, 1.0, 50.0)
    tracker = OutageTracker(100.0, 30.0)
    tracker.push(t, {"horizontal_m": e, "roll_deg": e, "pitch_deg": e, "heading_deg": e})
    r = tracker.result()
    assert r["position_recovery_s"] is None and r["attitude_recovery_s"] is None


def test_recovery_needs_five_seconds_of_hold() -> None:
    t = np.arange(0.0, 200.0, 0.1)
    e = np.ones_like(t)
    e[(t >= 100) & (t < 130)] = 20.0
    e[(t >= 131) & (t < 134)] = 20.0     # back briefly at 130-131, for good from 134
    tracker = OutageTracker(100.0, 30.0)
    tracker.push(t, {"horizontal_m": e, "roll_deg": e, "pitch_deg": e, "heading_deg": e})
    assert tracker.result()["position_recovery_s"] == pytest.approx(4.0, abs=1e-9)


def test_accumulator_units_in_degrees() -> None:
    err = empty_records(NAV_ERROR, 1000)
    err["time_s"] = np.arange(1000) * 0.1
    err["heading_rad"] = 0.5 * D2R
    acc = StatsAccumulator()
    acc.push(err)
    out = acc.errors()
    assert out["heading_deg"]["mean"] == pytest.approx(0.5)
    assert out["north_m"]["count"] == 0


def test_attitude_only_reference_gives_attitude_errors_only() -> None:
    t_ref = np.arange(0.0, 20.0, 0.1)
    ref = _reference(t_ref)
    for name in ("lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps"):
        ref[name] = np.nan                   # a PX4 log without GNSS: attitude only
    t = np.arange(0.0, 19.0, 0.005)
    sol = _solution_from(_reference(t), 1.0, 0.5)
    stream = ErrorStream(0.5)
    stream.push_reference(ref)
    acc = StatsAccumulator()
    acc.push(stream.push_solution(sol)[1])
    acc.push(stream.finish()[1])
    e = acc.errors()
    for name in ("horizontal_m", "north_m", "east_m", "down_m", "vn_mps", "ve_mps", "vd_mps"):
        assert e[name]["count"] == 0 and e[name]["mean"] is None
    assert e["heading_deg"]["count"] == len(t)
    assert e["heading_deg"]["mean"] == pytest.approx(0.5, abs=1e-9)


def test_attitude_error_across_the_euler_branch_in_a_loop() -> None:
    from kinsreplay.nav.attitude import euler_to_quat

    ref = _reference(np.array([0.0]))
    sol = _solution_from(ref, 0.0, 0.0)
    # the reference just past the top of a loop: pitch 90.05 deg written as the conventional
    # triple (roll 180, pitch 89.95, heading 180 + 30); the solution still on the near side
    ref["roll_rad"], ref["pitch_rad"], ref["heading_rad"] = np.pi, 89.95 * D2R, wrap_2pi(np.pi + 30 * D2R)
    sol["roll_rad"], sol["pitch_rad"], sol["heading_rad"] = 0.0, 89.9 * D2R, 30 * D2R
    err = solution_errors(sol, ref)
    for name in ("roll_rad", "pitch_rad", "heading_rad"):
        assert abs(err[name][0]) < 0.2 * D2R, (name, err[name][0] / D2R)
    # both triples are nearly the same rotation (independent check through the quaternions)
    q1 = euler_to_quat(np.pi, 89.95 * D2R, np.pi + 30 * D2R)
    q2 = euler_to_quat(0.0, 89.9 * D2R, 30 * D2R)
    assert 2 * math.degrees(math.acos(min(1.0, abs(float(np.dot(q1, q2)))))) < 0.2


@given(st.lists(st.floats(min_value=0.01, max_value=2.0), min_size=1, max_size=30),
       st.lists(st.floats(min_value=-3.0, max_value=70.0), min_size=1, max_size=60),
       st.integers(min_value=0, max_value=2**31 - 1))
def test_interpolation_kernel_against_numpy(dts: list[float], times: list[float], seed: int) -> None:
    """The compiled interpolation against np.interp (linear fields) and the wrapped-angle rule."""
    rng = np.random.default_rng(seed)
    rt = np.cumsum(dts)
    ref = empty_records(REFERENCE, len(rt))
    ref["time_s"] = rt
    ref["lat_rad"] = rng.uniform(-1.5, 1.5, len(rt))
    ref["alt_m"] = rng.uniform(-100, 5000, len(rt))
    ref["heading_rad"] = rng.uniform(0, 2 * np.pi, len(rt))
    ref["pitch_rad"] = rng.uniform(-1.5, 1.5, len(rt))
    t = np.sort(np.asarray(times))
    gap = 1.0
    out = interpolate_reference(ref, t, max_gap_s=gap)
    i = np.searchsorted(rt, t, side="right") - 1
    inside = ((i >= 0) & (i < len(rt) - 1)) | (t == rt[-1])
    i0 = np.clip(i, 0, max(len(rt) - 2, 0))
    i1 = np.minimum(i0 + 1, len(rt) - 1)
    inside &= (rt[i1] - rt[i0]) <= gap
    assert np.array_equal(np.isfinite(out["lat_rad"]), inside)
    if inside.any():
        np.testing.assert_allclose(out["lat_rad"][inside], np.interp(t[inside], rt, ref["lat_rad"]),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(out["alt_m"][inside], np.interp(t[inside], rt, ref["alt_m"]),
                                   rtol=0, atol=1e-9)
        h = out["heading_rad"][inside]
        assert np.all((h >= 0.0) & (h < 2 * np.pi))
        # heading moves along the shorter arc: within the wrapped distance of both neighbours
        d_total = np.abs(wrap_pi(ref["heading_rad"][i1[inside]] - ref["heading_rad"][i0[inside]]))
        d_left = np.abs(wrap_pi(h - ref["heading_rad"][i0[inside]]))
        assert np.all(d_left <= d_total + 1e-9)


def test_chunk_kernel_against_numpy() -> None:
    """The compiled chunk pass: moments vs numpy, histogram vs the bin rule evaluated with numpy."""
    from kinsreplay.analysis import stats as st_mod

    rng = np.random.default_rng(7)
    x = np.concatenate((rng.normal(0.3, 2.0, 5000), [0.0, 1e-15, -3e15, 1.0, -0.5]))
    acc = ChannelStats()
    acc.push(x)
    res = acc.result()
    assert res["count"] == len(x)
    assert res["mean"] == pytest.approx(float(np.mean(x)), rel=1e-12)
    assert res["std"] == pytest.approx(float(np.std(x)), rel=1e-12)
    assert res["rms"] == pytest.approx(float(np.sqrt(np.mean(x * x))), rel=1e-12)
    assert res["max_abs"] == 3e15
    ax = np.abs(x)
    with np.errstate(divide="ignore"):
        k = np.floor((np.log2(ax) - st_mod._MIN_EXP) * st_mod._BINS_PER_OCTAVE)
    idx = np.where(ax == 0.0, 0, np.clip(k, 0, st_mod._NBINS - 3) + 1).astype(np.intp)
    np.testing.assert_array_equal(acc.hist, np.bincount(idx, minlength=st_mod._NBINS))
