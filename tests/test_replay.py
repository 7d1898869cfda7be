"""The replay engine end to end, on small recordings built here.

The recording (:func:`build_recording`): 60 s standing still, then a smooth drive (speed up to
15 m/s, weaving heading), IMU at 200 Hz from the exact inverse of the strapdown mechanization
(B's ``increments_from_trajectory``) plus, optionally, a gyro bias and white noise; GNSS at
10 Hz (truth + noise), magnetometer at 50 Hz (the WMM field from pygeomag rotated into the
body), air data at 50 Hz (standard atmosphere; TAS = ground speed, calm air), ``/truth`` at
50 Hz and ``/reference`` at 10 Hz.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from kinsreplay.channels import AIR, GNSS, IMU, MAG, NAV_ERROR, NAV_SOLUTION, REFERENCE, TRUTH, empty_records
from kinsreplay.errors import KinsError

D2R = math.pi / 180.0
LAT0, LON0, H0 = 55.39 * D2R, 43.84 * D2R, 150.0


def _truth(t: np.ndarray, still_s: float) -> dict[str, np.ndarray]:
    from kinsreplay.nav.attitude import euler_to_quat_array
    from kinsreplay.nav.strapdown import positions_from_velocity

    tm = np.clip(t - still_s, 0.0, None)
    ramp = np.where(tm < 20.0, 0.5 - 0.5 * np.cos(np.pi * np.clip(tm, 0, 20) / 20.0), 1.0)
    speed = 15.0 * ramp
    heading = 0.6 + 0.5 * np.sin(2 * np.pi * tm / 90.0) * ramp
    pitch = np.zeros_like(t)
    dpsi = 0.5 * (2 * np.pi / 90.0) * np.cos(2 * np.pi * tm / 90.0) * ramp
    roll = -0.05 * np.tanh(speed * dpsi / 9.81 * 5.0)           # lean a little into turns
    v = np.column_stack([speed * np.cos(heading), speed * np.sin(heading), np.zeros_like(t)])
    lat, lon, h = positions_from_velocity(t, v, LAT0, LON0, H0)
    q = euler_to_quat_array(roll, pitch, np.mod(heading, 2 * np.pi))
    return {"t": t, "lat": lat, "lon": lon, "h": h, "v": v, "q": q, "roll": roll, "pitch": pitch,
            "heading": np.mod(heading, 2 * np.pi), "speed": speed}


def _ref_records(topic: str, tr: dict[str, np.ndarray], idx: np.ndarray, rng: np.random.Generator | None,
                 pos_sigma: float = 0.0, att_sigma: float = 0.0) -> np.ndarray:
    rec = empty_records(topic, len(idx))
    rec["time_s"] = tr["t"][idx]
    n = len(idx)
    dn = rng.normal(0, pos_sigma, n) if rng is not None and pos_sigma else 0.0
    de = rng.normal(0, pos_sigma, n) if rng is not None and pos_sigma else 0.0
    rec["lat_rad"] = tr["lat"][idx] + dn / 6.36e6
    rec["lon_rad"] = tr["lon"][idx] + de / (6.39e6 * math.cos(LAT0))
    rec["alt_m"] = tr["h"][idx]
    rec["vn_mps"], rec["ve_mps"], rec["vd_mps"] = tr["v"][idx].T
    da = (lambda: rng.normal(0, att_sigma, n)) if rng is not None and att_sigma else (lambda: 0.0)
    rec["roll_rad"] = tr["roll"][idx] + da()
    rec["pitch_rad"] = tr["pitch"][idx] + da()
    rec["heading_rad"] = np.mod(tr["heading"][idx] + da(), 2 * np.pi)
    return rec


def build_recording(path: Path, duration_s: float = 240.0, still_s: float = 60.0, seed: int = 1,
                    gyro_bias_dph: float = 0.0, gyro_noise_dpsh: float = 0.0, with_air: bool = True,
                    with_mag: bool = True, rate_hz: float = 200.0) -> dict[str, np.ndarray]:
    """Write a small recording to ``path``; returns the truth at the IMU epochs."""
    from pygeomag import GeoMag

    from kinsreplay.nav.airdata import total_pressure
    from kinsreplay.nav.atmosphere import geometric_to_geopotential, pressure, speed_of_sound, temperature
    from kinsreplay.nav.attitude import quat_to_dcm_array
    from kinsreplay.nav.strapdown import increments_from_trajectory
    from kinsreplay.store import McapWriter

    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    t = np.arange(0.0, duration_s + dt / 2, dt)
    tr = _truth(t, still_s)
    dth, dv = increments_from_trajectory(t, tr["q"], tr["v"], tr["lat"], tr["lon"], tr["h"])
    imu = empty_records(IMU, len(t) - 1)
    imu["time_s"] = t[1:]
    imu["dt_s"] = dt
    gyro = dth / dt + gyro_bias_dph * D2R / 3600.0
    if gyro_noise_dpsh:
        gyro = gyro + rng.normal(0, gyro_noise_dpsh * D2R / 60.0 / math.sqrt(dt), gyro.shape)
    imu["gyro_x"], imu["gyro_y"], imu["gyro_z"] = gyro.T
    imu["acc_x"], imu["acc_y"], imu["acc_z"] = (dv / dt).T
    imu["temp_k"] = 293.15
    g_idx = np.arange(0, len(t), int(rate_hz / 10))
    gnss = empty_records(GNSS, len(g_idx))
    gnss["time_s"] = t[g_idx]
    gnss["lat_rad"] = tr["lat"][g_idx] + rng.normal(0, 0.5, len(g_idx)) / 6.36e6
    gnss["lon_rad"] = tr["lon"][g_idx] + rng.normal(0, 0.5, len(g_idx)) / (6.39e6 * math.cos(LAT0))
    gnss["alt_m"] = tr["h"][g_idx] + rng.normal(0, 1.0, len(g_idx))
    gv = tr["v"][g_idx] + rng.normal(0, 0.03, (len(g_idx), 3))
    gnss["vn_mps"], gnss["ve_mps"], gnss["vd_mps"] = gv.T
    gnss["pos_std_n_m"] = gnss["pos_std_e_m"] = 0.5
    gnss["pos_std_d_m"] = 1.0
    gnss["vel_std_mps"] = 0.03
    gnss["hdop"] = 0.9
    gnss["fix_type"] = 1
    gnss["num_sats"] = 12
    with McapWriter(path, metadata={"test": {"builder": "tests/test_replay.py"}}) as w:
        w.write_records(IMU, imu)
        w.write_records(GNSS, gnss)
        if with_mag:
            m_idx = np.arange(0, len(t), int(rate_hz / 50))
            f = GeoMag().calculate(glat=LAT0 / D2R, glon=LON0 / D2R, alt=H0 / 1000.0, time=2026.9)
            m_ned = np.array([f.x, f.y, f.z]) * 1e-9
            c_nb = quat_to_dcm_array(tr["q"][m_idx])
            m_body = np.einsum("nji,j->ni", c_nb, m_ned) + rng.normal(0, 5e-9, (len(m_idx), 3))
            mag = empty_records(MAG, len(m_idx))
            mag["time_s"] = t[m_idx]
            mag["mag_x_t"], mag["mag_y_t"], mag["mag_z_t"] = m_body.T
            w.write_records(MAG, mag)
        if with_air:
            a_idx = np.arange(0, len(t), int(rate_hz / 50))
            hgp = geometric_to_geopotential(tr["h"][a_idx])
            ps = pressure(hgp)
            ts = temperature(hgp)
            mach = tr["speed"][a_idx] / speed_of_sound(ts)
            air = empty_records(AIR, len(a_idx))
            air["time_s"] = t[a_idx]
            air["p_static_pa"] = ps
            air["p_total_pa"] = total_pressure(mach, ps)
            air["t_air_k"] = ts * (1 + 0.2 * mach ** 2)
            w.write_records(AIR, air)
        w.write_records(TRUTH, _ref_records(TRUTH, tr, np.arange(0, len(t), int(rate_hz / 50)), None))
        w.write_records(REFERENCE, _ref_records(REFERENCE, tr, g_idx, rng, 0.3, 0.1 * D2R))
    return tr


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "drive.mcap"
    build_recording(path, duration_s=300.0, gyro_bias_dph=5.0, gyro_noise_dpsh=0.05)
    return path


def _opts(**kw):
    from kinsreplay.replay.options import ReplayOptions

    kw.setdefault("quiet", True)
    return ReplayOptions(**kw)


def test_missing_channels_named(tmp_path: Path) -> None:
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.store import McapWriter

    path = tmp_path / "imu_only.mcap"
    imu = empty_records(IMU, 10)
    imu["time_s"] = np.arange(10) * 0.005
    imu["dt_s"] = 0.005
    with McapWriter(path) as w:
        w.write_records(IMU, imu)
    with pytest.raises(KinsError, match=r"needs /imu \+ /gnss.*has: /imu"):
        run_replay(path, tmp_path / "out.mcap", _opts(mode="ins-gnss"))
    with pytest.raises(KinsError, match=r"needs /imu \+ /air"):
        run_replay(path, tmp_path / "out.mcap", _opts(mode="baro-inertial"))
    assert not (tmp_path / "out.mcap").exists()


def test_outage_outside_recording_is_an_error(recording: Path, tmp_path: Path) -> None:
    from kinsreplay.replay.engine import run_replay

    with pytest.raises(KinsError, match="outside the recording"):
        run_replay(recording, tmp_path / "o.mcap", _opts(mode="ins-gnss", gnss_outages=[(400.0, 10.0)]))
    assert not (tmp_path / "o.mcap").exists()


@pytest.fixture(scope="module")
def ins_gnss_run(recording: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, Path]:
    from kinsreplay.replay.engine import run_replay

    out_dir = tmp_path_factory.mktemp("out")
    out = out_dir / "ins.mcap"
    rrd = out_dir / "ins.rrd"
    stats = run_replay(recording, out, _opts(mode="ins-gnss", gnss_outages=[(150.0, 30.0), (170.0, 20.0)],
                                             against="truth", rrd_path=rrd))
    return out, stats, rrd


def test_ins_gnss_end_to_end_bounds(ins_gnss_run) -> None:
    out, stats, _ = ins_gnss_run
    assert stats["mode"] == "ins-gnss" and stats["estimator"] == "full"
    e = stats["errors"]
    # GNSS at 0.5 m (1 sigma) horizontal, 60 s outage included: the p95 stays within metres
    assert 14_000 < e["horizontal_m"]["count"] <= 15_001    # one per /truth epoch (50 Hz) the solution spans
    assert e["horizontal_m"]["p95_abs"] < 30.0
    assert e["roll_deg"]["max_abs"] < 1.0 and e["pitch_deg"]["max_abs"] < 1.0
    assert abs(e["heading_deg"]["mean"]) < 2.0
    # the two overlapping outages are merged into one, 150..190 s
    assert len(stats["outages"]) == 1
    o = stats["outages"][0]
    assert o["start_s"] == pytest.approx(150.0, abs=0.01) and o["duration_s"] == pytest.approx(40.0, abs=0.01)
    assert stats["throughput"]["imu_samples"] == 60_000


def test_outage_stats_match_nav_error(ins_gnss_run) -> None:
    from kinsreplay.store import McapReader

    out, stats, _ = ins_gnss_run
    with McapReader(out) as r:
        err = r.read(NAV_ERROR)
        sol = r.read(NAV_SOLUTION)
        events = r.read_messages("/replay/events")
    o = stats["outages"][0]
    inside = (err["time_s"] >= o["start_s"]) & (err["time_s"] <= o["start_s"] + o["duration_s"])
    assert o["max_horizontal_m"] == pytest.approx(np.nanmax(err["horizontal_m"][inside]), rel=1e-12)
    max_heading = np.nanmax(np.abs(err["heading_rad"][inside])) / D2R
    assert o["max_heading_deg"] == pytest.approx(max_heading, rel=1e-12)
    assert np.all(sol["in_outage"][(sol["time_s"] > 151) & (sol["time_s"] < 189)] == 1)
    assert np.all(sol["in_outage"][sol["time_s"] < 149] == 0)
    assert not np.any(sol["gnss_used"][(sol["time_s"] > 151) & (sol["time_s"] < 189)])
    kinds = [e["kind"] for e in events]
    assert "outage_start" in kinds and "outage_end" in kinds and "alignment" in kinds
    # the overall statistics are those of the written /nav/error
    h = err["horizontal_m"][np.isfinite(err["horizontal_m"])]
    assert stats["errors"]["horizontal_m"]["max_abs"] == np.max(h)
    assert stats["errors"]["horizontal_m"]["mean"] == pytest.approx(np.mean(h), rel=1e-12)


def test_stats_from_file_equals_replay(ins_gnss_run) -> None:
    from kinsreplay.analysis.report import stats_from_file

    out, stats, _ = ins_gnss_run
    again = stats_from_file(out)
    assert json.dumps(again, sort_keys=True) == json.dumps(stats, sort_keys=True)


def test_output_copies_inputs_and_metadata(ins_gnss_run, recording: Path) -> None:
    from kinsreplay.replay.engine import META_RUN, file_sha256
    from kinsreplay.store import McapReader

    out, _, _ = ins_gnss_run
    with McapReader(out) as r:
        topics = r.topics()
        meta = r.metadata()
    for t in (IMU, GNSS, MAG, AIR, TRUTH, REFERENCE, NAV_SOLUTION, NAV_ERROR, "/nav/location", "/nav/airdata",
              "/replay/events"):
        assert t in topics, t
    assert topics[GNSS].count == 3001            # withheld epochs are kept in the copy
    run = meta[META_RUN]
    assert run["input_sha256"] == file_sha256(recording)
    assert run["mode"] == "ins-gnss" and run["reference_channel"] == TRUTH
    assert json.loads(run["counts"])["gnss_withheld_in_outages"] == 401    # 150.0 ... 190.0 s inclusive
    assert "kinsreplay.config" in meta and "replay" in meta["kinsreplay.config"]["toml"]


def test_rrd_holds_the_entities(ins_gnss_run) -> None:
    from kinsreplay.viz.rerun_writer import rrd_entities

    _, _, rrd = ins_gnss_run
    ents = rrd_entities(rrd)
    for e in ("/map/solution", "/map/reference", "/world/solution", "/world/body", "/attitude/roll_deg",
              "/errors/horizontal_m", "/gnss/outage", "/events", "/airdata/ias_mps"):
        assert e in ents, (e, sorted(ents))


def test_deterministic_and_thinned(recording: Path, tmp_path: Path, ins_gnss_run) -> None:
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.store import McapReader

    a = tmp_path / "a.mcap"
    run_replay(recording, a, _opts(mode="ins-gnss", gnss_outages=[(150.0, 30.0), (170.0, 20.0)],
                                   against="truth"))
    with McapReader(a) as ra, McapReader(ins_gnss_run[0]) as rb:
        assert ra.read(NAV_SOLUTION).tobytes() == rb.read(NAV_SOLUTION).tobytes()
        assert ra.read(NAV_ERROR).tobytes() == rb.read(NAV_ERROR).tobytes()
    b = tmp_path / "b.mcap"
    run_replay(recording, b, _opts(mode="ins-gnss", output_rate_hz=10.0))
    with McapReader(b) as rb:
        sol = rb.read(NAV_SOLUTION)
    assert len(sol) == 3001                         # navigation from the first IMU sample, 300 s at 10 Hz
    assert np.all(np.diff(sol["time_s"])[1:] == pytest.approx(0.1, abs=1e-6))


def test_autonomous_end_to_end(recording: Path, tmp_path: Path) -> None:
    from kinsreplay.replay.engine import run_replay

    stats = run_replay(recording, tmp_path / "auto.mcap", _opts(mode="autonomous", against="truth"))
    e = stats["errors"]
    assert stats["mode"] == "autonomous" and stats["estimator"] is None
    assert 14_000 < e["roll_deg"]["count"] <= 15_001      # one per /truth epoch (50 Hz)
    # attitude from gyros + relay vertical correction + magnetic heading: within a few degrees
    assert e["roll_deg"]["max_abs"] < 3.0 and e["pitch_deg"]["max_abs"] < 3.0
    assert e["heading_deg"]["max_abs"] < 5.0


def test_baro_inertial_end_to_end(recording: Path, tmp_path: Path) -> None:
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.store import McapReader

    cfg = tmp_path / "ground.toml"          # a car at 15 m/s: air-velocity updates from 5 m/s on
    cfg.write_text("[baro_inertial]\nmin_tas_mps = 5.0\n")
    out = tmp_path / "baro.mcap"
    stats = run_replay(recording, out, _opts(mode="baro-inertial", against="truth", config_path=cfg))
    e = stats["errors"]
    assert stats["mode"] == "baro-inertial"
    with McapReader(out) as r:
        mode_meta = json.loads(r.metadata()["kinsreplay.replay"]["mode_metadata"])
        sol = r.read(NAV_SOLUTION)
    assert np.all(sol["mode"] == 1)
    assert mode_meta["air_velocity_updates"] > 1000          # TAS above 5 m/s for 4 minutes at 10 Hz
    # calm air, TAS along body x: the air-velocity KF holds the vertical (the start of the drive,
    # accelerating at ~1 m/s^2 before TAS reaches 5 m/s, tilts it by up to about a degree)
    assert e["roll_deg"]["max_abs"] < 1.5 and e["pitch_deg"]["max_abs"] < 1.5
    assert abs(e["roll_deg"]["mean"]) < 0.3 and abs(e["pitch_deg"]["mean"]) < 0.3
    assert e["vn_mps"]["std"] < 1.5 and e["ve_mps"]["std"] < 1.5 and e["vn_mps"]["max_abs"] < 5.0


def test_interrupted_run_leaves_no_output(recording: Path, tmp_path: Path) -> None:
    from kinsreplay.replay.engine import make_mode, run_replay

    class Interrupting:
        """The real mode, interrupted (Ctrl-C) in the third block."""

        name = "ins-gnss"

        def __init__(self, mode) -> None:
            self.mode, self.blocks = mode, 0

        def step_block(self, imu, aids):
            self.blocks += 1
            if self.blocks == 3:
                raise KeyboardInterrupt
            return self.mode.step_block(imu, aids)

        def finish(self):
            return self.mode.finish()

        def metadata(self):
            return self.mode.metadata()

    out_dir = tmp_path / "o"
    out_dir.mkdir()
    with pytest.raises(KeyboardInterrupt):
        run_replay(recording, out_dir / "x.mcap",
                   _opts(mode="ins-gnss", rrd_path=out_dir / "x.rrd", smooth=True),
                   mode_factory=lambda o, c, i: Interrupting(make_mode(o, c, i)))
    assert list(out_dir.iterdir()) == []


def test_stats_against_the_other_reference(ins_gnss_run, recording: Path, tmp_path: Path) -> None:
    from kinsreplay.analysis.report import stats_from_file
    from kinsreplay.replay.engine import run_replay

    out, stats_truth, _ = ins_gnss_run
    recomputed = stats_from_file(out, against="reference")
    direct = run_replay(recording, tmp_path / "ref.mcap",
                        _opts(mode="ins-gnss", gnss_outages=[(150.0, 30.0), (170.0, 20.0)],
                              against="reference"))
    assert recomputed["errors"] == direct["errors"]
    assert recomputed["outages"] == direct["outages"]
    # the MRK-32-like reference has its own 0.1 deg attitude noise: larger errors than against truth
    assert recomputed["errors"]["roll_deg"]["std"] > stats_truth["errors"]["roll_deg"]["std"]


def test_smooth_beats_forward_in_the_outage(recording: Path, tmp_path: Path, ins_gnss_run) -> None:
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.store import McapReader

    out = tmp_path / "smooth.mcap"
    stats = run_replay(recording, out, _opts(mode="ins-gnss", smooth=True, against="truth",
                                             gnss_outages=[(150.0, 30.0), (170.0, 20.0)]))
    forward = ins_gnss_run[1]
    assert stats["outages"][0]["max_horizontal_m"] < 0.5 * forward["outages"][0]["max_horizontal_m"]
    with McapReader(out) as r:
        topics = r.topics()
        fwd = r.read("/nav/solution_forward")
        sol = r.read(NAV_SOLUTION)
    assert topics["/nav/solution_forward"].schema_name == "kins.NavSolution"
    assert len(fwd) == len(sol) and np.array_equal(fwd["time_s"], sol["time_s"])
    with McapReader(ins_gnss_run[0]) as r:
        assert np.array_equal(r.read(NAV_SOLUTION)["lat_rad"], fwd["lat_rad"])   # forward = the plain run


def test_aiding_gate_counts_rejections() -> None:
    from kinsreplay.replay.engine import _AidGate

    g = _AidGate(start_s=1.0)
    recs = empty_records(GNSS, 7)
    recs["time_s"] = [0.5, 1.1, 1.1, np.nan, 1.3, 1.2, 1.4]
    kept = g(recs)
    assert kept["time_s"].tolist() == [1.1, 1.3, 1.4]
    assert (g.before_start, g.rejected, g.accepted) == (1, 3, 3)     # duplicate, NaN, out of order
    later = empty_records(GNSS, 2)
    later["time_s"] = [1.4, 1.5]                                      # 1.4 repeats the last block's
    assert g(later)["time_s"].tolist() == [1.5] and g.rejected == 4


def test_nav_error_is_at_the_reference_epochs(ins_gnss_run) -> None:
    """/nav/error rows sit exactly on the reference's (here /truth's, 50 Hz) epochs inside the
    solution's span, one per epoch, and equal the solution interpolated there minus the truth."""
    from kinsreplay.analysis.errors import ned_at_origins
    from kinsreplay.store import McapReader

    out, _, _ = ins_gnss_run
    with McapReader(out) as r:
        err, sol, truth = r.read(NAV_ERROR), r.read(NAV_SOLUTION), r.read(TRUTH)
    inside = (truth["time_s"] >= sol["time_s"][0]) & (truth["time_s"] <= sol["time_s"][-1])
    np.testing.assert_array_equal(err["time_s"], truth["time_s"][inside])
    tr = truth[inside]
    lat = np.interp(tr["time_s"], sol["time_s"], sol["lat_rad"])
    lon = np.interp(tr["time_s"], sol["time_s"], sol["lon_rad"])
    h = np.interp(tr["time_s"], sol["time_s"], sol["alt_m"])
    n, e, d = ned_at_origins(lat, lon, h, tr["lat_rad"], tr["lon_rad"], tr["alt_m"])
    np.testing.assert_allclose(err["north_m"], n, atol=1e-6)
    np.testing.assert_allclose(err["east_m"], e, atol=1e-6)
    np.testing.assert_allclose(err["down_m"], d, atol=1e-6)
    vn = np.interp(tr["time_s"], sol["time_s"], sol["vn_mps"]) - tr["vn_mps"]
    np.testing.assert_allclose(err["vn_mps"], vn, atol=1e-9)


def test_in_motion_heading_end_to_end(recording: Path, tmp_path: Path) -> None:
    """alignment.heading_source = 'in-motion': the heading comes from the GNSS track once the
    vehicle moves; --smooth carries it back to the stationary start."""
    from kinsreplay.replay.engine import run_replay
    from kinsreplay.store import McapReader

    cfg = tmp_path / "in-motion.toml"
    cfg.write_text('[alignment]\nheading_source = "in-motion"\n')
    with pytest.raises(KinsError, match="needs --mode ins-gnss"):
        run_replay(recording, tmp_path / "a.mcap", _opts(mode="autonomous", config_path=cfg))
    out = tmp_path / "in-motion.mcap"
    stats = run_replay(recording, out, _opts(mode="ins-gnss", smooth=True, against="truth", config_path=cfg))
    with McapReader(out) as r:
        events = [m for m in r.read_messages("/replay/events")]
        fwd = r.read("/nav/solution_forward")
        err = r.read("/nav/error")
    kinds = [e["kind"] for e in events]
    t_align = [e["time_s"] for e in events if e["kind"] == "init_motion"]
    assert "init_motion_coasting" in kinds and len(t_align) == 1
    assert 60.0 < t_align[0] < 70.0                     # 60 s still, then moving off
    assert np.all(np.isnan(fwd["heading_std_rad"][fwd["time_s"] < t_align[0] - 0.1]))
    # smoothed: the whole run, the stationary start included, within a fraction of a degree
    assert stats["errors"]["heading_deg"]["max_abs"] < 0.3
    assert stats["errors"]["horizontal_m"]["p95_abs"] < 0.6
    before = err["time_s"] < t_align[0]
    assert np.max(np.abs(np.degrees(err["heading_rad"][before]))) < 0.3
