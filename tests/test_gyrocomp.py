"""Gyro error compensation (kinsreplay.nav.gyrocomp): tables, search, clamping, file format."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.channels import IMU, empty_records
from kinsreplay.errors import InputError
from kinsreplay.nav._gyrocomp_kernels import find_interval
from kinsreplay.nav.gyrocomp import (
    DPH,
    DPS,
    AxisCalibration,
    GyroCalibration,
    GyroCompensator,
    load_gyro_calibration,
    parse_gyro_calibration,
)

FC = np.array([4990.0, 5000.0, 5010.0])
C_DPH = np.array([10.0, 20.0, 40.0])
RC_DPS = np.array([1.0, 10.0, 100.0])
MK_POS = np.array([[1.001, 1.002, 1.004], [1.000, 1.000, 1.000], [0.999, 0.998, 0.996]])
MK_NEG = np.array([[1.003, 1.004, 1.006], [1.001, 1.001, 1.001], [0.997, 0.996, 0.994]])


def _cal() -> GyroCalibration:
    ax = AxisCalibration(FC.copy(), C_DPH * DPH, RC_DPS * DPS, MK_POS.copy(), MK_NEG.copy())
    # y: a coarser grid (two points each) to exercise per-axis grid sizes
    ay = AxisCalibration(np.array([4900.0, 5100.0]), np.array([0.0, 100.0]) * DPH,
                         np.array([0.0, 200.0]) * DPS, np.array([[1.0, 1.01], [1.02, 1.03]]),
                         np.array([[1.0, 1.01], [1.02, 1.03]]))
    return GyroCalibration([ax, ay, ax], {"source": "test"})


def _imu(gyro: np.ndarray, freq: np.ndarray, dt: float = 0.005) -> np.ndarray:
    n = len(gyro)
    rec = empty_records(IMU, n)
    rec["time_s"] = dt * np.arange(1, n + 1)
    rec["dt_s"] = dt
    for k, a in enumerate("xyz"):
        rec[f"gyro_{a}"] = gyro[:, k]
        rec[f"gyro_freq_{a}"] = freq[:, k]
    return rec


def _one(u_x: float, f_x: float, comp: GyroCompensator | None = None) -> float:
    comp = comp or GyroCompensator(_cal())
    out = comp.process(_imu(np.array([[u_x, 0.0, 0.0]]), np.array([[f_x, 5000.0, 5000.0]])))
    return float(out["gyro_x"][0])


def test_hand_computed_grid_points() -> None:
    # f = 5000 (a grid point): b = 20 deg/h; rate 10 deg/s (a grid point): mk+ = 1.000, mk- = 1.001
    b = 20.0 * DPH
    assert _one(b + 10.0 * DPS, 5000.0) == pytest.approx(10.0 * DPS, rel=1e-14)
    assert _one(b - 10.0 * DPS, 5000.0) == pytest.approx(-1.001 * 10.0 * DPS, rel=1e-14)
    # f = 4990, rate 100 deg/s: mk+ = 1.004
    assert _one(10.0 * DPH + 100.0 * DPS, 4990.0) == pytest.approx(1.004 * 100.0 * DPS, rel=1e-14)


def test_hand_computed_mid_points() -> None:
    # f = 5005: b = 30 deg/h; rate 55 deg/s: rows 1..2 averaged, columns 10..100 averaged
    b = 30.0 * DPH
    mk = 0.25 * (1.000 + 1.000 + 0.998 + 0.996)
    assert _one(b + 55.0 * DPS, 5005.0) == pytest.approx(mk * 55.0 * DPS, rel=1e-14)
    mk_neg = 0.25 * (1.001 + 1.001 + 0.996 + 0.994)
    assert _one(b - 55.0 * DPS, 5005.0) == pytest.approx(-mk_neg * 55.0 * DPS, rel=1e-14)
    # f = 4992.5 (a quarter into the first interval): b = 12.5 deg/h; rate 5.5 deg/s
    b = 12.5 * DPH
    row = 0.75 * MK_POS[0] + 0.25 * MK_POS[1]
    mk = 0.5 * (row[0] + row[1])
    assert _one(b + 5.5 * DPS, 4992.5) == pytest.approx(mk * 5.5 * DPS, rel=1e-13)


def test_sign_dependent_scale_factors() -> None:
    b = 20.0 * DPH
    pos = _one(b + 50.0 * DPS, 5000.0)
    neg = _one(b - 50.0 * DPS, 5000.0)
    assert pos == pytest.approx(50.0 * DPS, rel=1e-14)
    assert neg == pytest.approx(-1.001 * 50.0 * DPS, rel=1e-14)


def test_clamping_at_the_edges_is_counted() -> None:
    comp = GyroCompensator(_cal())
    u = np.array([[10.0 * DPH + 5.0 * DPS, 0, 0], [40.0 * DPH + 300.0 * DPS, 0, 0],
                  [40.0 * DPH + 0.1 * DPS, 0, 0], [20.0 * DPH + 5.0 * DPS, 0, 0]])
    f = np.array([[4950.0, 5000.0, 5000.0], [5100.0, 5000.0, 5000.0], [5020.0, 5000.0, 5000.0],
                  [5000.0, 5000.0, 5000.0]])
    out = comp.process(_imu(u, f))["gyro_x"]
    # f below FC0 uses the FC0 row and bias; above FC_last the last row; |r| > 100 deg/s uses 100
    # f = 4950 -> 4990: b = 10 deg/h, row 0, rate 5 deg/s is 4/9 of the way from 1 to 10
    assert out[0] == pytest.approx((1.001 + 0.001 * 4.0 / 9.0) * 5.0 * DPS, rel=1e-13)
    assert out[1] == pytest.approx(0.996 * 300.0 * DPS, rel=1e-14)
    # below RC0 = 1 deg/s the RC0 column applies: not counted as clamped
    assert out[2] == pytest.approx(0.999 * 0.1 * DPS, rel=1e-14)
    assert out[3] == pytest.approx(5.0 * DPS, rel=1e-14)
    c = comp.counts
    assert c["freq_clamped"]["x"] == 3 and c["rate_clamped"]["x"] == 1
    assert c["freq_clamped"]["y"] == 0 and c["rate_clamped"]["y"] == 0


@given(st.lists(st.floats(min_value=-10.0, max_value=10.0), min_size=2, max_size=12, unique=True),
       st.lists(st.floats(min_value=-20.0, max_value=20.0), min_size=1, max_size=60),
       st.integers(min_value=-3, max_value=15))
def test_incremental_search_equals_searchsorted(grid: list[float], xs: list[float], start: int) -> None:
    g = np.sort(np.asarray(grid))
    n = g.size
    i = start
    for x in xs:
        i = find_interval(g, n, x, i)
        assert i == int(np.clip(np.searchsorted(g, x, side="right") - 1, 0, n - 2))
    # also exactly at the grid points
    for x in g:
        i = find_interval(g, n, float(x), i)
        assert i == int(np.clip(np.searchsorted(g, x, side="right") - 1, 0, n - 2))


def _reference_compensation(cal: GyroCalibration, gyro: np.ndarray, freq: np.ndarray) -> np.ndarray:
    """Plain vectorised full-search implementation (np.searchsorted), no start-up write-off."""
    out = np.empty_like(gyro)
    for k, ax in enumerate(cal.axes):
        fc, rc = ax.freq_hz, ax.rate_rps
        f = np.clip(freq[:, k], fc[0], fc[-1])
        i = np.clip(np.searchsorted(fc, f, side="right") - 1, 0, fc.size - 2)
        wf = np.clip((f - fc[i]) / (fc[i + 1] - fc[i]), 0.0, 1.0)
        b = ax.bias_rps[i] + wf * (ax.bias_rps[i + 1] - ax.bias_rps[i])
        r = gyro[:, k] - b
        a = np.clip(np.abs(r), rc[0], rc[-1])
        j = np.clip(np.searchsorted(rc, a, side="right") - 1, 0, rc.size - 2)
        wr = np.clip((a - rc[j]) / (rc[j + 1] - rc[j]), 0.0, 1.0)
        tab = np.where((r >= 0)[:, None, None], ax.scale_pos[None], ax.scale_neg[None])
        n = np.arange(len(r))
        mk = ((1 - wf) * ((1 - wr) * tab[n, i, j] + wr * tab[n, i, j + 1])
              + wf * ((1 - wr) * tab[n, i + 1, j] + wr * tab[n, i + 1, j + 1]))
        out[:, k] = mk * r
    return out


def test_block_compensation_equals_full_search_reference() -> None:
    rng = np.random.default_rng(5)
    n = 5000
    # slowly drifting f with occasional jumps; rates sweeping both signs past the grid ends
    f = 5000.0 + np.cumsum(rng.normal(0.0, 0.3, (n, 3)), axis=0)
    f[::997] += rng.normal(0.0, 30.0, (len(f[::997]), 3))
    u = np.radians(150.0) * np.sin(np.linspace(0, 20, n))[:, None] * np.array([1.0, 0.7, -1.3])
    u += rng.normal(0.0, 0.01, (n, 3))
    cal = _cal()
    comp = GyroCompensator(cal)
    parts = [comp.process(_imu(u[s], f[s])) for s in np.array_split(np.arange(n), 7)]
    got = np.column_stack([np.concatenate([p[f"gyro_{a}"] for p in parts]) for a in "xyz"])
    np.testing.assert_allclose(got, _reference_compensation(cal, u, f), rtol=1e-14, atol=1e-18)


def test_startup_write_off_with_earth_rate() -> None:
    rng = np.random.default_rng(2)
    n = 4000                                        # 20 s at 200 Hz
    earth = np.array([8.0, 0.0, -12.0]) * DPH
    extra = np.array([5.0, -3.0, 2.0]) * DPH        # run-to-run bias the tables do not know
    f = np.full((n, 3), 5000.0)
    table_bias = np.array([20.0, 50.0, 20.0]) * DPH
    u = table_bias + earth + extra + rng.normal(0.0, 1e-5, (n, 3))
    comp = GyroCompensator(_cal(), startup_s=10.0, earth_rate_body_rps=earth)
    out = comp.process(_imu(u, f))
    assert comp.startup_status == "done"
    np.testing.assert_allclose(comp.b0_rps, extra, atol=1e-6)
    late = np.column_stack([out[f"gyro_{a}"][2100:] for a in "xyz"])
    # after start-up: the Earth rate is what is left (scale factors at these tiny rates ~1)
    np.testing.assert_allclose(late.mean(axis=0), earth * np.array([1.000, 1.01, 1.001]), atol=1e-6)
    # a moving start is refused
    u2 = u + np.radians(10.0) * np.sin(np.linspace(0, 30, n))[:, None]
    comp2 = GyroCompensator(_cal(), startup_s=10.0)
    comp2.process(_imu(u2, f))
    assert comp2.startup_status == "refused (not still)" and np.all(comp2.b0_rps == 0.0)


def test_missing_frequency_refused_and_held() -> None:
    comp = GyroCompensator(_cal())
    with pytest.raises(InputError, match="gyro_freq"):
        comp.process(_imu(np.zeros((3, 3)), np.full((3, 3), np.nan)))
    f = np.array([[5000.0] * 3, [np.nan] * 3, [5005.0] * 3])
    out = comp.process(_imu(np.full((3, 3), 20.0 * DPH), f))
    assert out["gyro_x"][1] == pytest.approx(0.0, abs=1e-15)     # held f = 5000: bias 20 deg/h
    assert comp.counts["freq_held"]["x"] == 1


def test_toml_round_trip(tmp_path: Path) -> None:
    cal = _cal()
    path = tmp_path / "cal.toml"
    cal.save(path)
    back = load_gyro_calibration(path)
    for a, b in zip(cal.axes, back.axes, strict=True):
        np.testing.assert_allclose(b.freq_hz, a.freq_hz)
        np.testing.assert_allclose(b.bias_rps, a.bias_rps, rtol=1e-15)
        np.testing.assert_allclose(b.rate_rps, a.rate_rps, rtol=1e-15)
        np.testing.assert_array_equal(b.scale_pos, a.scale_pos)
        np.testing.assert_array_equal(b.scale_neg, a.scale_neg)
    assert back.info["source"] == "test"


@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace("freq_hz = [\n    4990.0,\n    5000.0,", "freq_hz = [\n    5000.0,\n    4990.0,", 1),
     "'freq_hz' must be strictly increasing"),
    (lambda t: t.replace("bias_dph = [\n    10.0,", "bias_dph = [\n    nan,", 1), "NaN"),
    (lambda t: t.replace("bias_dph = [\n    10.0,\n", "bias_dph = [\n", 1), "'bias_dph' has 2 values"),
    (lambda t: t.replace("1.004,\n", "", 1), "'scale_pos[0]' must have 3 values"),
    (lambda t: t.replace('format = "kins-gyro-calibration"', 'format = "other"'), "not a gyro calibration"),
    (lambda t: t.replace("rate_dps = [\n    1.0,", "rate_dps = [\n    -1.0,", 1), ">= 0"),
    (lambda t: t + "\n[w]\nfreq_hz = [1.0]\n", "unknown key 'w'"),
    (lambda t: t.replace("1.004", "3.0", 1), "(0.5, 2)"),
    (lambda t: t[:-40], "not valid TOML"),
])
def test_bad_calibration_files_refused(tmp_path: Path, edit, message: str) -> None:
    text = _cal().to_toml()
    path = tmp_path / "bad.toml"
    bad = edit(text)
    assert bad != text
    path.write_text(bad)
    with pytest.raises(InputError, match=re.escape(message)) as err:
        load_gyro_calibration(path)
    assert str(path) in str(err.value)


def test_missing_file() -> None:
    with pytest.raises(InputError, match="not found"):
        load_gyro_calibration("/nonexistent/cal.toml")


@given(st.integers(min_value=1, max_value=5), st.integers(min_value=1, max_value=4),
       st.integers(0, 2**32 - 1))
def test_toml_round_trip_random_tables(kf: int, kr: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    axes = []
    for _ in range(3):
        fc = np.sort(rng.uniform(4900.0, 5100.0, kf)) + np.arange(kf) * 1e-3
        rc = np.sort(rng.uniform(0.0, 7.0, kr)) + np.arange(kr) * 1e-6
        axes.append(AxisCalibration(fc, rng.normal(0, 5e-4, kf), rc, rng.uniform(0.99, 1.01, (kf, kr)),
                                    rng.uniform(0.99, 1.01, (kf, kr))))
    cal = GyroCalibration(axes, {"seed": str(seed)})
    back = parse_gyro_calibration(tomllib.loads(cal.to_toml()), "memory")
    for a, b in zip(cal.axes, back.axes, strict=True):
        np.testing.assert_allclose(b.freq_hz, a.freq_hz, rtol=1e-15)
        np.testing.assert_allclose(b.bias_rps, a.bias_rps, rtol=1e-14)
        np.testing.assert_allclose(b.rate_rps, a.rate_rps, rtol=1e-14)
        np.testing.assert_array_equal(b.scale_pos, a.scale_pos)
        np.testing.assert_array_equal(b.scale_neg, a.scale_neg)
    # and the compensator runs on any valid table shape (1-point grids included)
    comp = GyroCompensator(back)
    out = comp.process(_imu(rng.normal(0, 0.5, (20, 3)), rng.uniform(4850.0, 5150.0, (20, 3))))
    assert np.all(np.isfinite(np.column_stack([out[f"gyro_{a}"] for a in "xyz"])))


_values = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 3) | st.floats(allow_nan=True) | st.text(max_size=3),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=12)


@given(st.dictionaries(st.sampled_from(["x", "y", "z", "freq_hz", "bias_dph", "rate_dps", "scale_pos"]),
                       _values, max_size=4),
       st.sampled_from(["x", "y", "z"]))
def test_malformed_documents_give_one_line_errors(section: dict, axis: str) -> None:
    doc = {"format": "kins-gyro-calibration", "version": 1, **{a: {} for a in "xyz"}}
    good = _cal().to_toml()
    doc.update({k: v for k, v in tomllib.loads(good).items() if k in "xyz"})
    doc[axis] = {**doc[axis], **section}
    try:
        parse_gyro_calibration(doc, "fuzz.toml")
    except InputError as exc:
        assert str(exc).startswith("fuzz.toml") and "\n" not in str(exc)
