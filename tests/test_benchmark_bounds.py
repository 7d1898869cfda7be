"""The closed-form figures the filter benchmarks print beside their measurements."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.filter_common import recovery_from_fixes_s, recovery_s


def test_recovery_from_fixes_closed_form() -> None:
    # 1.5 m white fixes at 10 Hz, threshold 0.4 m, median: N = 1.5^2 * 2 ln 2 / 0.4^2 = 19.5 fixes
    assert recovery_from_fixes_s(1.5, 10.0, 0.4) == pytest.approx(1.5**2 * 2 * np.log(2) / 0.16 / 10.0)
    assert recovery_from_fixes_s(1.5, 10.0, 0.4) == pytest.approx(1.9495, abs=1e-4)
    # 95 %: -2 ln 0.05 = 5.99 -> 84 fixes
    assert recovery_from_fixes_s(1.5, 10.0, 0.4, prob=0.95) == pytest.approx(8.42, abs=0.01)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.5, 3.0), st.floats(0.2, 1.5), st.sampled_from([0.5, 0.9]))
def test_recovery_from_fixes_against_monte_carlo(sigma: float, thr: float, prob: float) -> None:
    # independent check: the mean of N 2-D fixes is within thr with probability prob
    rate = 10.0
    n = max(int(round(recovery_from_fixes_s(sigma, rate, thr, prob) * rate)), 1)
    rng = np.random.default_rng(1)
    trials = 4000
    mean = rng.normal(0.0, sigma, size=(trials, n, 2)).mean(axis=1) if n <= 400 else \
        rng.normal(0.0, sigma / np.sqrt(n), size=(trials, 2))
    inside = np.mean(np.hypot(mean[:, 0], mean[:, 1]) <= thr)
    expected = 1.0 - np.exp(-thr**2 * n / (2 * sigma**2))      # at the rounded N
    assert inside == pytest.approx(expected, abs=0.03)


def test_recovery_s_definition() -> None:
    t = np.arange(0.0, 30.0, 0.1)
    err = np.where(t < 12.0, 3.0, 0.1)
    err[(t > 13.0) & (t < 13.5)] = 2.0              # a relapse: recovery is after it
    assert recovery_s(t, err, 10.0, 1.0) == pytest.approx(3.5, abs=0.051)
    assert np.isnan(recovery_s(t, np.full_like(t, 3.0), 10.0, 1.0))
