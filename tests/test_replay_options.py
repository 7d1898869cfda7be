"""Replay options: outage parsing, random schedules, merging, thinning."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.errors import KinsError
from kinsreplay.replay.options import (
    ReplayOptions,
    check_channels,
    parse_outage,
    parse_schedule,
    random_outages,
    resolve_outages,
)
from kinsreplay.replay.thinning import Thinner

finite = st.floats(min_value=0.0, max_value=1e6, allow_nan=False, allow_infinity=False)


@given(finite, st.floats(min_value=1e-3, max_value=1e5, allow_nan=False))
def test_parse_outage_round_trip(start: float, dur: float) -> None:
    assert parse_outage(f"{start!r}:{dur!r}") == (start, dur)


@pytest.mark.parametrize("spec", ["600", "600:", ":60", "a:60", "600:60:1", "-5:60", "600:0", "600:-1",
                                  "nan:60", "600:inf"])
def test_parse_outage_rejects(spec: str) -> None:
    with pytest.raises(KinsError, match="--gnss-outage"):
        parse_outage(spec)


@pytest.mark.parametrize("spec", ["random", "random:3", "fixed:3:60", "random:0:60", "random:x:60",
                                  "random:3:0", "random:3:abc"])
def test_parse_schedule_rejects(spec: str) -> None:
    with pytest.raises(KinsError, match="--outage-schedule"):
        parse_schedule(spec)


@given(st.integers(min_value=1, max_value=20), st.floats(min_value=1.0, max_value=100.0),
       st.integers(min_value=0, max_value=2**31))
def test_random_outages_fit_do_not_overlap_and_repeat(count: int, dur: float, seed: int) -> None:
    lo, hi, margin = 10.0, 10.0 + 120.0 + count * 150.0, 120.0
    a = random_outages(count, dur, seed, lo, hi, margin)
    assert a == random_outages(count, dur, seed, lo, hi, margin)
    assert len(a) == count
    for (s0, d0), (s1, _d1) in zip(a[:-1], a[1:], strict=True):
        assert s0 + d0 <= s1
    assert a[0][0] >= lo + margin and a[-1][0] + a[-1][1] <= hi + 1e-9


def test_random_outages_that_do_not_fit() -> None:
    with pytest.raises(KinsError, match="do not fit"):
        random_outages(10, 60.0, 0, 0.0, 500.0, 120.0)


def test_resolve_merges_and_cuts_with_notes() -> None:
    opts = ReplayOptions(mode="ins-gnss", gnss_outages=[(100.0, 30.0), (120.0, 20.0), (500.0, 10.0),
                                                         (590.0, 50.0)])
    outages, notes = resolve_outages(opts, 5.0, 605.0)
    assert outages == [(105.0, 40.0), (505.0, 10.0), (595.0, 10.0)]
    assert any("merged" in n for n in notes) and any("cut" in n for n in notes)
    with pytest.raises(KinsError, match="outside the recording"):
        resolve_outages(ReplayOptions(mode="ins-gnss", gnss_outages=[(600.0, 10.0)]), 5.0, 605.0)


def test_options_validate() -> None:
    with pytest.raises(KinsError, match="--mode"):
        ReplayOptions(mode="inertial").validate()
    with pytest.raises(KinsError, match="--smooth needs"):
        ReplayOptions(mode="autonomous", smooth=True).validate()
    with pytest.raises(KinsError, match="--estimator"):
        ReplayOptions(mode="ins-gnss", estimator="kf").validate()
    with pytest.raises(KinsError, match="--output-rate"):
        ReplayOptions(mode="ins-gnss", output_rate_hz=0.0).validate()


def test_check_channels_message() -> None:
    with pytest.raises(KinsError, match=r"x.mcap: --mode baro-inertial needs /imu \+ /air.*has: /gnss, /imu"):
        check_channels("baro-inertial", "x.mcap", {"/imu": 1, "/gnss": 1})
    check_channels("autonomous", "x.mcap", {"/imu": 1})


@given(st.lists(st.integers(min_value=1, max_value=500), min_size=1, max_size=10),
       st.sampled_from([1.0, 5.0, 10.0, 50.0]))
def test_thinning_is_block_independent(cuts: list[int], rate: float) -> None:
    from kinsreplay.channels import NAV_SOLUTION, empty_records

    t = np.arange(1, 2001) * 0.005
    rec = empty_records(NAV_SOLUTION, len(t))
    rec["time_s"] = t
    rec["gnss_used"] = (np.arange(len(t)) % 20 == 7).astype(np.uint32)
    whole = Thinner(rate).thin(rec)
    th = Thinner(rate)
    idx = np.unique(np.clip(np.cumsum(cuts), 0, len(t)))
    parts = [th.thin(p) for p in np.split(rec, idx)]
    got = np.concatenate(parts)
    assert np.array_equal(got["time_s"], whole["time_s"])
    assert np.array_equal(got["gnss_used"], whole["gnss_used"])
    assert len(whole) == int(round(t[-1] * rate)) - int(np.floor(t[0] * rate)) + 1
    if rate <= 10.0:
        assert np.all(whole["gnss_used"][1:] == 1)      # a GNSS epoch every 0.1 s is never lost
