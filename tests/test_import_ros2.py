"""ROS 2 bag importer: a bag written by the test with mcap-ros2-support; FLU/ENU -> FRD/NED."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers.report import SourceReport
from kinsreplay.importers.ros2 import Ros2Topics, plan_ros2, read_ros2

SEP = "\n" + "=" * 80 + "\n"
HEADER = (
    "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id"
    + SEP
    + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
)
VEC3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z"
IMU_DEF = (
    "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
    "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
    "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance"
    + SEP
    + HEADER
    + SEP
    + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w"
    + SEP
    + VEC3
)
FIX_DEF = (
    "std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\nfloat64 longitude\n"
    "float64 altitude\nfloat64[9] position_covariance\nuint8 position_covariance_type"
    + SEP
    + HEADER
    + SEP
    + "MSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service"
)
MAG_DEF = (
    "std_msgs/Header header\ngeometry_msgs/Vector3 magnetic_field\n"
    "float64[9] magnetic_field_covariance" + SEP + HEADER + SEP + VEC3
)
TWIST_DEF = (
    "std_msgs/Header header\ngeometry_msgs/Twist twist"
    + SEP
    + HEADER
    + SEP
    + "MSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular"
    + SEP
    + VEC3
)
PRESS_DEF = "std_msgs/Header header\nfloat64 fluid_pressure\nfloat64 variance" + SEP + HEADER

T0 = 1_700_000_000_000_000_000  # ns


def _hdr(ns: int) -> dict:
    return {"stamp": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, "frame_id": "base_link"}


def _v(x, y, z):
    return {"x": x, "y": y, "z": z}


def write_bag(path, n_imu=300, extra_imu_topic=False):
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        s_imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU_DEF)
        s_fix = w.register_msgdef("sensor_msgs/msg/NavSatFix", FIX_DEF)
        s_mag = w.register_msgdef("sensor_msgs/msg/MagneticField", MAG_DEF)
        s_p = w.register_msgdef("sensor_msgs/msg/FluidPressure", PRESS_DEF)
        s_tw = w.register_msgdef("geometry_msgs/msg/TwistStamped", TWIST_DEF)
        z9 = [0.0] * 9
        for i in range(n_imu):
            ns = T0 + i * 5_000_000
            w.write_message(
                "/imu/data",
                s_imu,
                {
                    "header": _hdr(ns),
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    "orientation_covariance": z9,
                    "angular_velocity": _v(0.1, 0.2, 0.3),
                    "angular_velocity_covariance": z9,
                    "linear_acceleration": _v(0.5, -0.25, 9.81),
                    "linear_acceleration_covariance": z9,
                },
                log_time=ns + 1_000_000,
            )
            if extra_imu_topic:
                w.write_message(
                    "/imu/other",
                    s_imu,
                    {
                        "header": _hdr(ns),
                        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                        "orientation_covariance": z9,
                        "angular_velocity": _v(0, 0, 0),
                        "angular_velocity_covariance": z9,
                        "linear_acceleration": _v(0, 0, 0),
                        "linear_acceleration_covariance": z9,
                    },
                    log_time=ns + 1_000_000,
                )
            if i % 20 == 0:
                status = -1 if i == 20 else 0
                w.write_message(
                    "/fix",
                    s_fix,
                    {
                        "header": _hdr(ns),
                        "status": {"status": status, "service": 1},
                        "latitude": 55.75,
                        "longitude": 37.6,
                        "altitude": 150.0,
                        "position_covariance": [4.0, 0, 0, 0, 9.0, 0, 0, 0, 16.0],
                        "position_covariance_type": 2,
                    },
                    log_time=ns + 2_000_000,
                )
                if i != 40:  # one fix without a velocity
                    w.write_message(
                        "/vel",
                        s_tw,
                        {
                            "header": _hdr(ns + 10_000_000),
                            "twist": {"linear": _v(3.0, 4.0, 0.5), "angular": _v(0, 0, 0)},
                        },
                        log_time=ns + 3_000_000,
                    )
                w.write_message(
                    "/mag",
                    s_mag,
                    {
                        "header": _hdr(ns),
                        "magnetic_field": _v(2e-5, 1e-6, -4.5e-5),
                        "magnetic_field_covariance": z9,
                    },
                    log_time=ns + 2_000_000,
                )
            if i % 10 == 0:
                w.write_message(
                    "/static",
                    s_p,
                    {"header": _hdr(ns), "fluid_pressure": 101325.0 - i, "variance": 0.0},
                    log_time=ns + 2_000_000,
                )
                w.write_message(
                    "/pitot",
                    s_p,
                    {"header": _hdr(ns + 1_000_000), "fluid_pressure": 101500.0, "variance": 0.0},
                    log_time=ns + 3_000_000,
                )
        w.finish()


def _read(path, topics):
    rep = SourceReport(str(path), unit="messages")
    plan = plan_ros2(path, topics)
    out: dict[str, list] = {}
    for topic, recs in read_ros2(path, plan, rep):
        out.setdefault(topic, []).append(recs)
    return {k: np.concatenate(v) for k, v in out.items()}, rep, plan


def test_frames_units_and_time(tmp_path):
    bag = tmp_path / "bag.mcap"
    write_bag(bag)
    ch, rep, plan = _read(bag, Ros2Topics(pressure="/static", total_pressure="/pitot"))
    assert plan.chosen == {
        "imu": "/imu/data",
        "gnss": "/fix",
        "mag": "/mag",
        "pressure": "/static",
        "total_pressure": "/pitot",
    }
    imu = ch[channels.IMU]
    assert imu.size == 300 and imu["time_s"][0] == 0.0
    np.testing.assert_allclose(imu["dt_s"], 0.005, atol=1e-12)
    # FLU -> FRD: (x, -y, -z); level and still, specific force is -9.81 on FRD z
    assert (imu["gyro_x"][0], imu["gyro_y"][0], imu["gyro_z"][0]) == (0.1, -0.2, -0.3)
    assert (imu["acc_x"][0], imu["acc_y"][0], imu["acc_z"][0]) == (0.5, 0.25, -9.81)
    g = ch[channels.GNSS]
    assert g.size == 14 and rep.rejected["gnss: no fix (NavSatStatus -1)"].count == 1
    assert g["lat_rad"][0] == pytest.approx(math.radians(55.75))
    # ENU covariance diag (4, 9, 16) -> sigma north 3, east 2, down 4
    assert (g["pos_std_n_m"][0], g["pos_std_e_m"][0], g["pos_std_d_m"][0]) == (3.0, 2.0, 4.0)
    m = ch[channels.MAG]
    assert (m["mag_x_t"][0], m["mag_y_t"][0], m["mag_z_t"][0]) == (2e-5, -1e-6, 4.5e-5)
    air = ch[channels.AIR]
    assert air.size == 30 and air["p_static_pa"][1] == 101315.0
    assert np.isnan(air["p_total_pa"][0])  # before the first pitot sample
    np.testing.assert_allclose(air["p_total_pa"][1:], 101500.0)
    assert rep.read == 300 + 15 + 15 + 30 + 30


def test_topic_choice_errors(tmp_path):
    bag = tmp_path / "bag.mcap"
    write_bag(bag, n_imu=20, extra_imu_topic=True)
    with pytest.raises(InputError, match="several sensor_msgs/msg/Imu topics"):
        plan_ros2(bag, Ros2Topics())
    with pytest.raises(InputError, match="no topic /nope"):
        plan_ros2(bag, Ros2Topics(imu="/nope"))
    with pytest.raises(InputError, match="is sensor_msgs/msg/MagneticField, not sensor_msgs/msg/Imu"):
        plan_ros2(bag, Ros2Topics(imu="/mag"))
    with pytest.raises(InputError, match="several sensor_msgs/msg/FluidPressure"):
        plan_ros2(bag, Ros2Topics(imu="/imu/data"))
    plan = plan_ros2(bag, Ros2Topics(imu="/imu/other", pressure="/static"))
    assert plan.chosen["imu"] == "/imu/other" and "total_pressure" not in plan.chosen
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    with pytest.raises(InputError, match="junk.mcap"):
        plan_ros2(junk, Ros2Topics())


@pytest.fixture(scope="module")
def bag_bytes(tmp_path_factory):
    p = tmp_path_factory.mktemp("bag") / "bag.mcap"
    write_bag(p, n_imu=60)
    return p.read_bytes()


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=25, deadline=None)
@given(data=st.data())
def test_corrupted_bag_gives_records_or_input_error(tmp_path, bag_bytes, data):
    cut = data.draw(st.integers(min_value=0, max_value=len(bag_bytes)))
    flips = data.draw(
        st.lists(st.tuples(st.integers(0, len(bag_bytes) - 1), st.integers(1, 255)), max_size=4)
    )
    raw = bytearray(bag_bytes[:cut])
    for pos, x in flips:
        if pos < len(raw):
            raw[pos] ^= x
    p = tmp_path / "bad.mcap"
    p.write_bytes(bytes(raw))
    try:
        ch, rep, _ = _read(p, Ros2Topics(pressure="/static", total_pressure="/pitot"))
    except InputError:
        return
    for recs in ch.values():
        assert (np.diff(recs["time_s"]) > 0).all() and (recs["time_s"] >= 0).all()


def test_gnss_velocity_topic(tmp_path):
    bag = tmp_path / "bag.mcap"
    write_bag(bag, n_imu=100)
    ch, rep, plan = _read(bag, Ros2Topics(pressure="/static", gnss_velocity="/vel"))
    g = ch[channels.GNSS]
    assert plan.chosen["gnss_velocity"] == "/vel" and g.size == 4  # fix 20 has no fix
    # ENU (3, 4, 0.5) -> NED (4, 3, -0.5); stamps 10 ms apart match; the fix at i = 40 has none
    assert (g["vn_mps"][0], g["ve_mps"][0], g["vd_mps"][0]) == (4.0, 3.0, -0.5)
    assert np.isnan(g["vn_mps"][1]) and g["vn_mps"][2] == 4.0
    assert "3 of 4 fixes" in rep.notes["gnss velocity"]
    assert "gnss_velocity" not in plan_ros2(bag, Ros2Topics(pressure="/static")).chosen
