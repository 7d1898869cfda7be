"""Attitude conversions: hypothesis round trips and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinsreplay.nav import attitude as att

angles = st.tuples(st.floats(-math.pi + 1e-6, math.pi), st.floats(-1.55, 1.55),
                   st.floats(0.0, 2 * math.pi - 1e-9))
vec = st.tuples(*[st.floats(-3.0, 3.0)] * 3).map(np.array)


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@given(angles)
def test_euler_matches_3_2_1_matrices(a: tuple[float, float, float]) -> None:
    roll, pitch, heading = a
    c = att.quat_to_dcm(att.euler_to_quat(roll, pitch, heading))
    np.testing.assert_allclose(c, _rz(heading) @ _ry(pitch) @ _rx(roll), atol=1e-12)
    r, p, h = att.quat_to_euler(att.euler_to_quat(roll, pitch, heading))
    assert (r, p) == pytest.approx((roll, pitch), abs=1e-9)
    assert math.remainder(h - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert 0.0 <= h < 2 * math.pi


@given(st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(x * x for x in q) > 1e-3).map(np.array))
def test_dcm_quat_round_trip(q: np.ndarray) -> None:
    q = att.quat_normalize(q)
    c = att.quat_to_dcm(q)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(c) == pytest.approx(1.0, abs=1e-12)
    back = att.dcm_to_quat(c)
    assert back[0] >= 0.0
    # q and -q are the same rotation; with w = 0 exactly either sign is right
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-12


@given(vec, vec)
def test_rotvec_and_product(p: np.ndarray, r: np.ndarray) -> None:
    if np.linalg.norm(p) < math.pi:
        np.testing.assert_allclose(att.quat_to_rotvec(att.quat_from_rotvec(p)), p, atol=1e-10)
    # Rodrigues
    a = np.linalg.norm(p)
    k = att.skew(p / a) if a > 0 else np.zeros((3, 3))
    rod = np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k
    np.testing.assert_allclose(att.rotvec_to_dcm(p), rod, atol=1e-12)
    qp, qr = att.quat_from_rotvec(p), att.quat_from_rotvec(r)
    np.testing.assert_allclose(att.quat_to_dcm(att.quat_mul(qp, qr)),
                               att.quat_to_dcm(qp) @ att.quat_to_dcm(qr), atol=1e-12)
    np.testing.assert_allclose(att.skew(p) @ r, np.cross(p, r), atol=1e-12)


def test_small_rotvec_series_is_exact() -> None:
    p = np.array([3e-4, -2e-4, 1e-4])
    a = np.linalg.norm(p)
    q = att.quat_from_rotvec(p)
    np.testing.assert_allclose(q, [math.cos(a / 2), *(math.sin(a / 2) / a * p)], rtol=3e-16, atol=0)
    np.testing.assert_allclose(att.quat_to_rotvec(q), p, rtol=1e-14)


def test_small_angle_dcm() -> None:
    alpha = np.array([1e-3, -2e-3, 0.5e-3])
    da = att.small_angle_dcm(alpha)
    np.testing.assert_allclose(da, att.rotvec_to_dcm(alpha), atol=1e-5)   # O(alpha^2) = 3e-6
    np.testing.assert_allclose(da - np.eye(3), att.skew(alpha), atol=0)


def test_gost_mapping() -> None:
    for m in (att.GOST_BODY_TO_FRD, att.GOST_NAV_TO_NED):
        assert np.linalg.det(m) == pytest.approx(1.0)
        np.testing.assert_allclose(m @ m.T, np.eye(3))
    # GOST body: X forward, Y up, Z right  ->  FRD
    np.testing.assert_allclose(att.GOST_BODY_TO_FRD @ [0, 1, 0], [0, 0, -1])   # up -> -down
    np.testing.assert_allclose(att.GOST_BODY_TO_FRD @ [0, 0, 1], [0, 1, 0])    # right -> right
    # GOST geographic: x north, y up, z east -> NED
    np.testing.assert_allclose(att.GOST_NAV_TO_NED @ [0, 0, 1], [0, 1, 0])
    # a vehicle heading 30 deg: its GOST attitude matrix maps to the NED Euler heading
    h = math.radians(30.0)
    c_ned = _rz(h)
    a_gost = att.GOST_NAV_TO_NED.T @ c_ned @ att.GOST_BODY_TO_FRD
    np.testing.assert_allclose(a_gost @ [1, 0, 0], [math.cos(h), 0, math.sin(h)], atol=1e-15)
    np.testing.assert_allclose(a_gost @ [0, 1, 0], [0, 1, 0], atol=1e-15)


@given(st.lists(angles, min_size=1, max_size=5))
def test_array_forms(rows: list[tuple[float, float, float]]) -> None:
    a = np.array(rows)
    q = att.euler_to_quat_array(a[:, 0], a[:, 1], a[:, 2])
    for i, row in enumerate(rows):
        np.testing.assert_allclose(q[i], att.euler_to_quat(*row), atol=1e-15)
    r, p, h = att.quat_to_euler_array(q)
    np.testing.assert_allclose(r, a[:, 0], atol=1e-9)
    np.testing.assert_allclose(p, a[:, 1], atol=1e-9)
    np.testing.assert_allclose(att.quat_to_dcm_array(q)[0], att.quat_to_dcm(q[0]))
