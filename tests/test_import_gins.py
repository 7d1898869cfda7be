"""i2Nav / KF-GINS text importer: increments to rates, GNSS 7/13 columns, truth .nav, time origin."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinsreplay.errors import InputError
from kinsreplay.importers.gins import default_time_origin, read_gins
from kinsreplay.importers.report import SourceReport


def _read(path, kind, origin, strict=False, block_bytes=1 << 20):
    rep = SourceReport(str(path), strict=strict)
    out = list(read_gins(path, kind, rep, origin, block_bytes=block_bytes))
    return (np.concatenate(out) if out else None), rep


def test_imu_increments_to_rates(tmp_path):
    p = tmp_path / "imu.txt"
    n = 400
    t = 456300.005 + np.arange(n) * 0.005
    rows = [f"{t[i]:.6f}  {0.001:.9e} {-0.0005:.9e}\t{0.0:.9e} {0.0:.9e} 0 {-0.049:.9e} 1.5"
            for i in range(n)]
    rows.insert(10, "")  # blank line: ignored
    p.write_text("\n".join(rows) + "\n")
    assert default_time_origin(p) == 456300.0
    r, rep = _read(p, "imu", 456300.0, block_bytes=3000)
    assert r.size == n and rep.ignored == 1 and rep.rejected_total == 0
    np.testing.assert_allclose(r["time_s"], t - 456300.0, atol=1e-9)
    np.testing.assert_allclose(r["dt_s"], 0.005, atol=1e-9)
    np.testing.assert_allclose(r["gyro_x"], 0.2, rtol=1e-6)
    np.testing.assert_allclose(r["gyro_y"], -0.1, rtol=1e-6)
    np.testing.assert_allclose(r["acc_z"], -9.8, rtol=1e-6)
    assert np.isnan(r["temp_k"]).all()


def test_gnss_7_and_13_columns_and_truth(tmp_path):
    g = tmp_path / "gnss.txt"
    g.write_text("456301.0 30.4447873 114.4718597 20.899 0.005 0.004 0.008\n"
                 "456302.0 30.4447900 114.4718600 20.9 0.005 0.004 0.008\n"
                 "456299.0 30.4447900 114.4718600 20.9 0.005 0.004 0.008\n")
    r, rep = _read(g, "gnss", 456300.0)
    assert r.size == 2 and rep.rejected["time before the time origin"].first_lines == [3]
    assert math.degrees(r["lat_rad"][0]) == pytest.approx(30.4447873, abs=1e-12)
    assert (r["pos_std_n_m"][0], r["pos_std_e_m"][0], r["pos_std_d_m"][0]) == (0.005, 0.004, 0.008)
    assert np.isnan(r["vn_mps"]).all()
    g13 = tmp_path / "gnss13.txt"
    g13.write_text("456301.0,30.1,114.2,20.9,0.1,0.1,0.2,1.0,-2.0,0.1,0.02,0.03,0.05\n")
    r13, _ = _read(g13, "gnss", 456300.0)
    assert (r13["ve_mps"][0], r13["vel_std_mps"][0]) == (-2.0, 0.05)
    nav = tmp_path / "truth.nav"
    nav.write_text("2107 456300.010 30.4447873 114.4718597 20.899 0.001 -0.002 0.003 0.5 -1.25 -90.0\n"
                   "2107 456300.020 30.4447873 114.4718597 20.899 0.001 -0.002 0.003 0.5 -1.25 359.5\n")
    rt, _ = _read(nav, "truth", 456300.0)
    np.testing.assert_allclose(rt["time_s"], [0.01, 0.02], atol=1e-9)
    assert rt["heading_rad"][0] == pytest.approx(math.radians(270.0))
    assert rt["heading_rad"][1] == pytest.approx(math.radians(359.5))
    assert rt["pitch_rad"][0] == pytest.approx(math.radians(-1.25)) and rt["vd_mps"][0] == 0.003


def test_bad_lines_and_layouts(tmp_path):
    p = tmp_path / "imu.txt"
    p.write_text("1.0 0 0 0 0 0 0\n1.005 0 x 0 0 0 0\n1.01 0 0 0\n1.0 0 0 0 0 0 0\n1.02 0 0 0 0 0 0\n")
    r, rep = _read(p, "imu", 1.0)
    assert r.size == 2
    assert {k: v.first_lines for k, v in rep.rejected.items()} == {
        "not a number in column dthy": [2], "wrong number of fields (expected 7)": [3],
        "time not after the previous sample": [4]}
    with pytest.raises(InputError, match="line 2"):
        _read(p, "imu", 1.0, strict=True)
    short = tmp_path / "short.txt"
    short.write_text("1 2 3\n")
    with pytest.raises(InputError, match="at least 7"):
        _read(short, "imu", 0.0)
    with pytest.raises(InputError, match="7 or 13"):
        _read(_write(tmp_path, "1 2 3 4 5 6 7 8\n"), "gnss", 0.0)


def _write(tmp_path, text):
    p = tmp_path / "x.txt"
    p.write_text(text)
    return p


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=40)
@given(lines=st.lists(st.lists(st.one_of(st.floats().map(repr),
                                         st.text(alphabet="0123456789.e-x ", max_size=8)),
                               min_size=0, max_size=12).map(" ".join), min_size=1, max_size=10))
def test_random_lines_never_crash(tmp_path, lines):
    p = tmp_path / "rand.txt"
    p.write_text("0.0 0 0 0 0 0 0\n" + "\n".join(lines) + "\n")
    try:
        r, rep = _read(p, "imu", 0.0)
    except InputError:
        return
    if r is not None:
        assert (np.diff(r["time_s"]) > 0).all()
        assert (r["dt_s"][1:] > 0).all()
