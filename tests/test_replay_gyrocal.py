"""``replay --gyro-cal``: the whole loop of issue 5 through the CLI, and ``/imu/compensated``.

simulate gyro-calibration (--quick) -> calibrate gyro -> simulate drive with the same seed (the
same simulated gyro unit, README "Gyro calibration") -> replay --gyro-cal. The drive starts
standing still, so the true body rate there is the Earth rate C_bn ω_ie (Groves eq. 2.123);
the compensated gyros must be much closer to it than the raw ones, and equal C's compensator
applied to the raw ``/imu`` directly.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_replay_cli import _run

DPH = math.pi / 180.0 / 3600.0


@pytest.fixture(scope="module")
def gyro_loop(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("gyrocal")
    paths = {k: d / n for k, n in (("cal", "cal.mcap"), ("toml", "cal.toml"), ("drive", "drive.mcap"),
                                   ("out", "out.mcap"), ("plain", "plain.mcap"))}
    for args in (("simulate", "gyro-calibration", "--quick", "--seed", "3", "-o", str(paths["cal"])),
                 ("calibrate", "gyro", str(paths["cal"]), "-o", str(paths["toml"])),
                 ("simulate", "drive", "--seed", "3", "--duration", "60", "-o", str(paths["drive"])),
                 ("replay", str(paths["drive"]), "--mode", "autonomous", "--gyro-cal", str(paths["toml"]),
                  "-o", str(paths["out"]), "--quiet", "--json"),
                 ("replay", str(paths["drive"]), "--mode", "autonomous", "-o", str(paths["plain"]),
                  "--quiet", "--json")):
        r = _run(*args)
        assert r.returncode == 0, (args, r.stdout, r.stderr)
    return paths


def _gyro(recs: np.ndarray) -> np.ndarray:
    return np.column_stack([recs["gyro_x"], recs["gyro_y"], recs["gyro_z"]])


def test_compensated_channel_written_raw_kept(gyro_loop: dict[str, Path]) -> None:
    from kinsreplay.nav.gyrocomp import GyroCompensator, load_gyro_calibration
    from kinsreplay.store import McapReader

    with McapReader(gyro_loop["drive"]) as r:
        inp = r.read("/imu")
    with McapReader(gyro_loop["out"]) as r:
        topics = r.topics()
        raw, comp = r.read("/imu"), r.read("/imu/compensated")
        counts = r.metadata()["kinsreplay.replay"]["counts"]
    assert topics["/imu/compensated"].schema_name == "kins.Imu"
    assert len(comp) == len(raw) == len(inp) == 12000
    assert '"written_imu_compensated": 12000' in counts
    np.testing.assert_array_equal(raw, inp)                      # /imu stays raw
    direct = GyroCompensator(load_gyro_calibration(gyro_loop["toml"])).process(inp)
    np.testing.assert_array_equal(comp["time_s"], inp["time_s"])
    np.testing.assert_array_equal(_gyro(comp), _gyro(direct))   # exactly C's b(f)/mk(f, r) compensation
    np.testing.assert_array_equal(comp["acc_x"], inp["acc_x"])   # accelerometers untouched
    with McapReader(gyro_loop["plain"]) as r:
        assert "/imu/compensated" not in r.topics()             # only with --gyro-cal


def test_compensated_gyro_error_against_truth(gyro_loop: dict[str, Path]) -> None:
    from kinsreplay.nav.attitude import euler_to_quat, quat_to_dcm
    from kinsreplay.nav.earth import omega_ie_ned
    from kinsreplay.store import McapReader

    with McapReader(gyro_loop["out"]) as r:
        raw, comp, truth = r.read("/imu"), r.read("/imu/compensated"), r.read("/truth")
    # standing still for the whole minute: the true rate is the Earth rate in body axes
    assert float(np.ptp(truth["vn_mps"])) == 0.0 and float(np.ptp(truth["heading_rad"])) < 1e-12
    c_nb = quat_to_dcm(euler_to_quat(float(truth["roll_rad"][0]), float(truth["pitch_rad"][0]),
                                     float(truth["heading_rad"][0])))
    w_true = c_nb.T @ omega_ie_ned(float(truth["lat_rad"][0]))
    err_raw = (_gyro(raw).mean(axis=0) - w_true) / DPH
    err_comp = (_gyro(comp).mean(axis=0) - w_true) / DPH
    # raw: the unit's bias at its temperature (≈ 180 deg/h here); compensated: the calibration's
    # point standard error (≈ 6.5 deg/h per axis) plus one minute of noise
    assert np.linalg.norm(err_raw) > 100.0
    assert np.all(np.abs(err_comp) < 15.0)
    assert np.linalg.norm(err_comp) < 0.1 * np.linalg.norm(err_raw)
