"""The air data's vertical speed aided by the solution's vertical acceleration (issue 4's hook).

:class:`kinsreplay.replay.vertical_accel.VerticalAcceleration` against closed forms, then the
engine on a simulated take-off and climb: the aided vertical speed against the truth, with
the aiding switched off (``replay.airdata_inertial = false``) as the comparison.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_replay_cli import _run

from kinsreplay.replay.vertical_accel import VerticalAcceleration


def _feed(vacc: VerticalAcceleration, sol_t: np.ndarray, vd: np.ndarray, air_t: np.ndarray,
          edges: np.ndarray) -> np.ndarray:
    """Blocks [edges[i], edges[i+1]): solution first, then the block's air epochs, as the engine does."""
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        s = (sol_t >= a) & (sol_t < b)
        vacc.push_solution(sol_t[s], vd[s])
        out.append(vacc.at(air_t[(air_t >= a) & (air_t < b)]))
    return np.concatenate(out)


def test_mean_acceleration_over_each_air_interval() -> None:
    amp, w = 3.0, 0.7                                    # vertical speed up = amp sin(w t)
    sol_t = 10.0 + np.arange(1, 8001) / 200.0           # 200 Hz from 10.005 s
    vd = -amp * np.sin(w * sol_t)
    air_t = np.arange(0, 2100) / 50.0 + 0.013            # 50 Hz, not on the IMU grid, from before the start
    edges = np.array([0.0, 7.3, 10.0, 17.77, 25.0, 33.3, 60.0])
    a = _feed(VerticalAcceleration(), sol_t, vd, air_t, edges)
    known = np.isfinite(a)
    # NaN until there is a solution on both sides of the interval; known from the second epoch in it
    first = int(np.argmax(air_t > sol_t[0]))
    assert not known[:first + 1].any() and known[first + 1:np.searchsorted(air_t, sol_t[-1])].all()
    k = np.flatnonzero(known)
    t0, t1 = air_t[k - 1], air_t[k]
    exact = amp * (np.sin(w * t1) - np.sin(w * t0)) / (t1 - t0)     # mean of amp w cos(w t) over [t0, t1]
    # linear interpolation of vd between 200 Hz epochs: error <= amp w^2 (5 ms)^2 / 8 per end
    np.testing.assert_allclose(a[k], exact, atol=2 * amp * w**2 * 0.005**2 / 8 / 0.02 + 1e-12)
    # the telescoping sum: the integral of a_up is the solution's change of up velocity exactly
    span = slice(first + 1, int(np.searchsorted(air_t, sol_t[-1])))
    tt = air_t[first:span.stop]
    integral = float(np.sum(a[span] * np.diff(tt)))
    assert integral == pytest.approx(-(np.interp(tt[-1], sol_t, vd) - np.interp(tt[0], sol_t, vd)), abs=1e-10)


def test_gap_in_the_solution_gives_nan() -> None:
    sol_t = np.concatenate((np.arange(0, 1000) / 200.0, 8.0 + np.arange(0, 1000) / 200.0))
    vd = np.full(len(sol_t), -2.0)
    air_t = np.arange(0, 650) / 50.0 + 0.01
    a = _feed(VerticalAcceleration(max_gap_s=0.1), sol_t, vd, air_t, np.array([0.0, 20.0]))
    in_gap = (air_t > sol_t[999] + 0.1) & (air_t < 8.0)
    assert np.isnan(a[in_gap]).all()
    after = air_t > 8.05
    np.testing.assert_array_equal(a[after & (air_t < sol_t[-1])], 0.0)   # constant vd: no acceleration


@pytest.fixture(scope="module")
def climb(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("vz")
    paths = {"rec": d / "flight.mcap", "aided": d / "aided.mcap", "plain": d / "plain.mcap",
             "cfg": d / "off.toml"}
    paths["cfg"].write_text("[replay]\nairdata_inertial = false\n")
    for args in (("simulate", "flight", "--seed", "2", "--duration", "200", "-o", str(paths["rec"])),
                 ("replay", str(paths["rec"]), "--mode", "autonomous", "-o", str(paths["aided"]), "--quiet",
                  "--json"),
                 ("replay", str(paths["rec"]), "--mode", "autonomous", "-o", str(paths["plain"]), "--quiet",
                  "--json", "--config", str(paths["cfg"]))):
        r = _run(*args)
        assert r.returncode == 0, (args, r.stdout, r.stderr)
    return paths


def _vz_error(path: Path) -> tuple[np.ndarray, np.ndarray, dict]:
    import json

    from kinsreplay.store import McapReader

    with McapReader(path) as r:
        ad, truth = r.read("/nav/airdata"), r.read("/truth")
        counts = json.loads(r.metadata()["kinsreplay.replay"]["counts"])
    ok = np.isfinite(ad["vz_mps"])
    t = ad["time_s"][ok]
    return t, ad["vz_mps"][ok] + np.interp(t, truth["time_s"], truth["vd_mps"]), counts


def test_aided_vertical_speed_in_the_climb(climb: dict[str, Path]) -> None:
    t, e_aided, counts = _vz_error(climb["aided"])
    t0, e_plain, counts0 = _vz_error(climb["plain"])
    np.testing.assert_array_equal(t, t0)
    late = t > 100.0                                       # take-off roll and climb (90 s on the runway)
    two_sigma_aided = 2.0 * float(np.std(e_aided[late]))
    two_sigma_plain = 2.0 * float(np.std(e_plain[late]))
    # measured: 0.12 m/s aided, 0.65 m/s pressure only (the loop's lag in the rotation and climb)
    assert two_sigma_aided < 0.25
    assert two_sigma_aided < 0.4 * two_sigma_plain
    assert float(np.max(np.abs(e_aided[late]))) < 0.5 * float(np.max(np.abs(e_plain[late])))
    # every air epoch after the navigation start is aided; none without the option
    assert counts["airdata_accel_given"] > 0.95 * len(t) and counts["airdata_accel_missing"] < 0.05 * len(t)
    assert counts0["airdata_accel_given"] == 0
    assert math.isfinite(two_sigma_plain)
