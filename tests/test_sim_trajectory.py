"""Simulator trajectories: consistency of position, velocity and attitude, the perfect-IMU
round trip through the navigation core, and the scenarios' shape."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.config import load_config
from kinsreplay.nav.attitude import quat_from_rotvec, quat_mul, quat_to_dcm_array
from kinsreplay.nav.earth import radii
from kinsreplay.nav.strapdown import increments_from_trajectory, integrate, make_state
from kinsreplay.sim.drive import drive_trajectory, route_length_m
from kinsreplay.sim.flight import flight_trajectory
from kinsreplay.sim.static import static_trajectory
from kinsreplay.sim.trajectory import attitude_quaternion, body_rate


@pytest.fixture(scope="module")
def config() -> dict:
    return load_config()


@pytest.fixture(scope="module")
def flight(config: dict):
    return flight_trajectory(config, None)


@pytest.fixture(scope="module")
def drive(config: dict):
    return drive_trajectory(config, 700.0)


def _velocity_from_position(tr, t: np.ndarray, h: float = 1e-3) -> np.ndarray:
    plus, minus = tr.states(t + h), tr.states(t - h)
    mid = tr.states(t)
    r = np.array([radii(la) for la in mid.lat])
    dlat = (plus.lat - minus.lat) / (2 * h)
    dlon = (plus.lon - minus.lon) / (2 * h)
    dh = (plus.h - minus.h) / (2 * h)
    return np.column_stack([(r[:, 0] + mid.h) * dlat, (r[:, 1] + mid.h) * np.cos(mid.lat) * dlon, -dh])


@pytest.mark.parametrize("name", ["drive", "flight"])
def test_velocity_is_the_derivative_of_position(name: str, request: pytest.FixtureRequest) -> None:
    tr = request.getfixturevalue(name)
    t = np.linspace(tr.start_s + 1.0, tr.end_s - 1.0, 400)
    v_fd = _velocity_from_position(tr, t)
    v = tr.states(t).v_ned
    assert np.max(np.abs(v_fd - v)) < 1e-4          # central difference error at h = 1 ms
    assert np.max(np.abs(v)) > 20.0                  # and the vehicle does move


@pytest.mark.parametrize("name", ["drive", "flight"])
def test_attitude_follows_the_body_rates(name: str, request: pytest.FixtureRequest) -> None:
    """q(t + dt) = q(t) * exp(omega_nb_b(t + dt/2) dt) to third order in dt."""
    tr = request.getfixturevalue(name)
    dt = 1e-3
    t = np.linspace(tr.start_s + 1.0, tr.end_s - 1.0, 500)
    q0, q1 = tr.states(t).q_nb, tr.states(t + dt).q_nb
    w = tr.states(t + dt / 2).omega_nb_b
    worst = 0.0
    for i in range(t.size):
        pred = quat_mul(q0[i], quat_from_rotvec(w[i] * dt))
        worst = max(worst, 1.0 - abs(float(np.dot(pred, q1[i]))))
    assert worst < 1e-12
    assert np.max(np.abs(w)) > math.radians(3.0)


@given(angles=st.lists(st.floats(-3.0, 3.0), min_size=5, max_size=5),
       rates=st.lists(st.floats(-2.0, 2.0), min_size=5, max_size=5))
def test_body_rate_matches_the_quaternion_derivative(angles: list[float], rates: list[float]) -> None:
    """omega_nb_b = 2 q^-1 dq/dt, with dq/dt by central differences of the angle composition."""
    a = np.array([angles])
    r = np.array([rates])
    h = 1e-6
    qp, qm, q = attitude_quaternion(a + h * r), attitude_quaternion(a - h * r), attitude_quaternion(a)
    if np.dot(qp[0], qm[0]) < 0:
        qm = -qm
    dq = (qp[0] - qm[0]) / (2 * h)
    q_conj = q[0] * np.array([1.0, -1.0, -1.0, -1.0])
    omega = 2.0 * quat_mul(q_conj, dq)[1:]
    np.testing.assert_allclose(body_rate(a, r)[0], omega, atol=1e-7)


@pytest.mark.parametrize("name", ["drive", "flight"])
def test_perfect_imu_round_trip(name: str, request: pytest.FixtureRequest) -> None:
    """Exact increments replayed through the mechanization reproduce the truth."""
    tr = request.getfixturevalue(name)
    t = np.arange(0.0, min(tr.end_s, 400.0), 0.005)
    s = tr.states(t)
    dtheta, dv = increments_from_trajectory(s.t, s.q_nb, s.v_ned, s.lat, s.lon, s.h)
    out = integrate(make_state(s.q_nb[0], s.v_ned[0], s.lat[0], s.lon[0], s.h[0]), dtheta, dv, np.diff(t))
    assert np.max(np.abs(out[:, 4:7] - s.v_ned[1:])) < 1e-7
    assert np.max(1.0 - np.abs(np.sum(out[:, :4] * s.q_nb[1:], axis=1))) < 1e-12
    assert np.max(np.abs(out[:, 7] - s.lat[1:])) * 6.4e6 < 1e-3
    assert np.max(np.abs(out[:, 9] - s.h[1:])) < 1e-3


def test_static_gyros_read_the_earth_rate(config: dict) -> None:
    tr = static_trajectory(config, 60.0)
    s = tr.states(np.arange(0.0, 60.0, 0.005))
    dtheta, dv = increments_from_trajectory(s.t, s.q_nb, s.v_ned, s.lat, s.lon, s.h)
    rate = np.linalg.norm(dtheta / 0.005, axis=1)
    np.testing.assert_allclose(rate, 7.292115e-5, rtol=1e-6)
    assert np.allclose(np.linalg.norm(dv / 0.005, axis=1), 9.8155, atol=0.003)   # gravity at 55.4 N


def test_drive_is_the_paper_route(config: dict) -> None:
    tr = drive_trajectory(config, None)
    assert 2 * route_length_m() > 35_000.0
    s = tr.states(np.arange(0.0, tr.end_s, 0.1))
    speed = np.linalg.norm(s.v_ned, axis=1)
    horizontal = np.hypot(s.v_ned[:, 0], s.v_ned[:, 1])
    assert float(tr.info["distance_m"]) > 35_000.0
    assert speed.max() == pytest.approx(25.0, abs=0.01)                  # 90 km/h on the highway
    assert np.all(speed[s.t < config["simulation"]["drive"]["static_start_s"] - 1.0] < 1e-9)
    assert np.mean(speed < 1e-6) > 0.05                                   # stops
    # back near the plant, about 55.39 N 43.84 E
    assert abs(math.degrees(s.lat[0]) - 55.39) < 1e-9 and abs(math.degrees(s.lon[0]) - 43.84) < 1e-9
    assert abs(s.lat[-1] - s.lat[0]) * 6.4e6 < 50.0 and abs(s.lon[-1] - s.lon[0]) * 3.6e6 < 50.0
    moving = horizontal > 1.0
    track = np.arctan2(s.v_ned[moving, 1], s.v_ned[moving, 0])
    err = np.angle(np.exp(1j * (s.heading[moving] - track)))
    assert np.max(np.abs(err)) < 2e-3                                    # heading along the road
    grade = np.arctan2(-s.v_ned[moving, 2], horizontal[moving])
    assert np.max(np.abs(np.degrees(grade))) > 2.0                       # hills
    assert np.max(np.abs(np.degrees(s.pitch[moving] - grade))) < 1.0     # pitch follows the grade
    assert np.max(np.abs(np.degrees(s.roll))) < 3.0


def test_flight_air_angles_and_coordinated_turns(flight) -> None:
    calm = load_config(overrides={"simulation": {"flight": {"turbulence_mps": 0.0}}})
    tr = flight_trajectory(calm, None)
    k = np.arange(0, tr.t_knots.size, 7)
    t = tr.t_knots[k]
    s = tr.states(t)
    c_nb = quat_to_dcm_array(s.q_nb)
    air_body = np.einsum("nji,nj->ni", c_nb, s.air_velocity_ned)
    tas = s.tas_mps
    fly = tas > 50.0
    alpha = np.arctan2(air_body[fly, 2], air_body[fly, 0])
    beta = np.arcsin(air_body[fly, 1] / tas[fly])
    np.testing.assert_allclose(alpha, tr.angles[k][fly, 4], atol=2e-4)   # TAS in body axes
    np.testing.assert_allclose(beta, tr.angles[k][fly, 3], atol=2e-4)
    assert np.degrees(alpha).max() > 8.0 and np.degrees(alpha).min() < -1.0
    ground_speed = np.linalg.norm(s.v_ned, axis=1)
    assert np.max(np.abs(ground_speed[fly] - tas[fly])) > 5.0            # the wind shows
    # the steep right turn: bank = atan(V chi' / g) with beta ~ 0
    phases = dict(reversed(p.split(" ", 1)) for p in tr.info["phases_s"].split("; "))
    i = np.searchsorted(tr.t_knots, float(phases["steep right turn"]) + 20.0)
    j = np.arange(i - 20, i + 20)
    chi_dot = np.gradient(tr.angles[:, 0], tr.t_knots)[j]
    v_air = np.linalg.norm(tr.v_design[j] - tr.wind_ned[j], axis=1)
    bank = np.arctan(v_air * chi_dot / 9.80665)
    mu = np.angle(np.exp(1j * tr.angles[j, 2]))          # (after the roll, mu is 2 pi + bank)
    np.testing.assert_allclose(bank, mu, atol=2e-3)
    assert np.degrees(mu).min() > 55.0
    assert np.max(np.abs(tr.angles[j, 3])) < 1e-3
    # a loop and an aileron roll: pitch and roll pass through 360 degrees
    assert np.ptp(tr.angles[:, 1]) >= 2 * np.pi - 1e-9 and np.ptp(tr.angles[:, 2]) >= 2 * np.pi - 1e-9
    # turbulence: the gusts show as angle-of-attack changes of about sigma_w / V
    s_turb = flight.states(t)
    air_turb = np.einsum("nji,nj->ni", c_nb, s_turb.air_velocity_ned)
    alpha_turb = np.arctan2(air_turb[fly, 2], air_turb[fly, 0])
    high = (s.h[fly] - tr.h0) > 500.0
    d_alpha = (alpha_turb - alpha)[high]
    sigma = flight.info["turbulence"].split()[0]
    expected = float(sigma) / np.mean(tas[fly][high])
    assert np.std(d_alpha) == pytest.approx(expected, rel=0.35)
    np.testing.assert_allclose(s_turb.v_ned, s.v_ned, atol=1e-9)       # the path is the same
    # it lands where it took off from (the runway height)
    end = tr.states(np.array([tr.end_s]))
    assert abs(end.h[0] - tr.h0) < 0.05 and np.linalg.norm(end.v_ned) < 1e-6


@given(vmax=st.lists(st.floats(0.5, 30.0), min_size=5, max_size=200),
       stops=st.lists(st.integers(0, 199), max_size=4),
       a_acc=st.floats(0.5, 3.0), a_dec=st.floats(0.5, 3.0))
def test_speed_plan_respects_limits(vmax: list[float], stops: list[int], a_acc: float, a_dec: float) -> None:
    from kinsreplay.sim.drive import _DS, _plan_speed

    lim = np.array(vmax)
    stop_list = [(min(i, lim.size), 10.0) for i in stops]
    v = _plan_speed(lim, stop_list, a_acc, a_dec)
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.all(v[:-1] <= lim + 1e-9)
    for i, _ in stop_list:
        assert v[i] == 0.0
    dv2 = np.diff(v**2)
    assert np.all(dv2 <= 2 * a_acc * _DS + 1e-9) and np.all(-dv2 <= 2 * a_dec * _DS + 1e-9)


def test_drive_accelerations_are_a_cars(config: dict, drive) -> None:
    c = config["simulation"]["drive"]
    t = np.arange(1.0, drive.end_s - 1.0, 0.05)
    s = drive.states(t)
    speed = np.hypot(s.v_ned[:, 0], s.v_ned[:, 1])
    a_long = np.gradient(speed, t)
    yaw_rate = np.gradient(np.unwrap(np.arctan2(s.v_ned[:, 1], s.v_ned[:, 0])), t)
    moving = speed > 2.0
    assert np.max(np.abs(a_long)) < max(c["max_accel_mps2"], c["max_decel_mps2"]) + 0.25
    assert np.max(np.abs(speed * yaw_rate)[moving]) < c["max_lateral_accel_mps2"] + 0.1
    assert np.max(np.abs(speed * yaw_rate)[moving]) > 1.5                # but it does corner


def _body_velocity(tr, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from kinsreplay.nav.attitude import quat_to_dcm_array

    st_ = tr.states(t)
    C = quat_to_dcm_array(st_.q_nb)                              # body -> NED
    return np.einsum("nji,nj->ni", C, st_.v_ned), np.linalg.norm(st_.v_ned, axis=1)


def test_drive_body_stays_on_its_track_unless_asked(config: dict, drive) -> None:
    import copy

    t = np.linspace(drive.start_s + 1.0, drive.end_s - 1.0, 3000)
    vb, speed = _body_velocity(drive, t)
    assert np.max(np.abs(vb[:, 1])) < 1e-5                       # the ideal car: no sideways velocity
    cfg = copy.deepcopy(config)
    cfg["simulation"]["drive"]["sideslip_per_g_deg"] = 2.0
    slipping = drive_trajectory(cfg, 700.0)
    vb2, speed2 = _body_velocity(slipping, t)
    # closed form: sideways velocity V sin(beta), beta = 2 deg per g of lateral acceleration
    # v^2 kappa, kappa from the ideal drive's heading rate (same road, same speed profile)
    psi_rate = drive.states(t).omega_nb_b[:, 2]                  # ~ heading rate on a near-level road
    a_lat = speed * psi_rate
    expected = speed2 * np.sin(np.radians(2.0) * a_lat / 9.80665)
    moving = speed > 3.0
    assert np.max(np.abs(vb2[moving, 1])) > 0.05
    assert np.allclose(np.abs(vb2[moving, 1]), np.abs(expected[moving]), atol=0.01)
    cfg["simulation"]["drive"].pop("sideslip_per_g_deg")
    cfg["simulation"]["drive"]["body_wander_mps"] = 0.03
    wandering = drive_trajectory(cfg, 700.0)
    vb3, speed3 = _body_velocity(wandering, t)
    fast = speed3 > 5.0
    for axis in (1, 2):
        extra = vb3[fast, axis] - vb[fast, axis]
        assert 0.02 < np.sqrt(np.mean(extra**2)) < 0.04          # 0.03 m/s RMS asked
    assert np.allclose(wandering.states(t).v_ned, drive.states(t).v_ned)   # the track is unchanged
