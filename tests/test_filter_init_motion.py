"""The heading-pending state machine of the filter kernel (nav/_filter_kernels._pending_heading)
on hand-made fixes: exact positions, velocities and covariance resets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinsreplay.nav import _filter_kernels as K  # noqa: N812 (as in nav/_fusion_mode.py)
from kinsreplay.nav._error_state import ATT, N_STATES, POS, VEL
from kinsreplay.nav.attitude import euler_to_quat, quat_to_euler
from kinsreplay.nav.earth import radii

LAT, LON, H = math.radians(55.39), math.radians(43.84), 160.0


def _state(heading_deg: float = 10.0):
    nav = np.zeros(10)
    nav[0:4] = euler_to_quat(0.01, -0.02, math.radians(heading_deg))
    nav[4:7] = (1.0, 0.5, 0.0)
    nav[7:10] = (LAT, LON, H)
    P = np.eye(N_STATES) * 0.01
    cfg = np.zeros(K.N_CFG)
    cfg[K.C_INIT_SPEED] = 3.0
    cfg[K.C_INIT_COAST_SPEED] = 0.3
    cfg[K.C_INIT_COAST_MAX] = 30.0
    cfg[K.C_INIT_HEAD_STD] = math.radians(5.0)
    cfg[K.C_INIT_VEL_STD] = 0.05
    misc = np.zeros(K.N_MISC)
    misc[K.M_HEADING_PENDING] = 1.0
    active = np.ones(N_STATES)
    active[ATT + 2] = 0.0
    return nav, P, cfg, misc, active


def _fix(t: float, north_m: float, east_m: float, vel: tuple[float, float, float]) -> np.ndarray:
    RM, RN = radii(LAT)
    f = np.full(12, np.nan)
    f[0] = t
    f[1] = LAT + north_m / (RM + H)
    f[2] = LON + east_m / ((RN + H) * math.cos(LAT))
    f[3] = H
    f[4:7] = vel
    f[7:10] = (1.5, 1.5, 3.0)
    return f


def _step(nav, P, cfg, misc, active, fix, ev, n_ev):
    vel = fix[4:7].copy()
    return K._pending_heading(nav, P, vel, fix, fix[0], fix[0], np.zeros(3), np.array([1.5, 1.5, 3.0]),
                              np.zeros(3), np.zeros(14), np.zeros(6), np.zeros((6, N_STATES)), np.zeros(6),
                              active, misc, cfg, ev, n_ev)


def test_coasting_then_stopping_puts_position_and_velocity_onto_the_fix() -> None:
    nav, P, cfg, misc, active = _state()
    ev = np.zeros((8, 4))
    n = _step(nav, P, cfg, misc, active, _fix(10.0, 0.0, 0.0, (0.1, 0.0, 0.0)), ev, 0)
    assert n == 0 and misc[K.M_PEND_MOVING] == 0.0                  # slow: nothing happens
    n = _step(nav, P, cfg, misc, active, _fix(11.0, 0.0, 0.0, (0.5, 0.2, 0.0)), ev, n)
    assert n == 1 and ev[0, 1] == 5.0 and ev[0, 2] == pytest.approx(math.hypot(0.5, 0.2))
    assert misc[K.M_PEND_MOVING] == 1.0 and misc[K.M_COAST_T0] == 11.0
    nav[7] += 4.0 / 6.4e6                                           # dead reckoning drifted ~4 m north
    n = _step(nav, P, cfg, misc, active, _fix(15.0, 1.0, -2.0, (0.1, -0.05, 0.0)), ev, n)
    assert n == 2 and ev[1, 1] == 6.0 and ev[1, 2] == pytest.approx(4.0) and ev[1, 3] == 0.0   # stopped
    assert misc[K.M_PEND_MOVING] == 0.0 and misc[K.M_HEADING_PENDING] == 1.0
    RM, RN = radii(LAT)
    assert (nav[7] - LAT) * (RM + H) == pytest.approx(1.0, abs=1e-6)
    assert (nav[8] - LON) * (RN + H) * math.cos(LAT) == pytest.approx(-2.0, abs=1e-6)
    assert np.allclose(nav[4:7], (0.1, -0.05, 0.0))
    # position and velocity rows reset: the fix's variances and the configured velocity sigma
    for i in range(3):
        assert P[POS + i, POS + i] == pytest.approx((1.5, 1.5, 3.0)[i] ** 2)
        assert P[VEL + i, VEL + i] == pytest.approx(0.05**2)
        assert np.count_nonzero(P[POS + i]) == 1 and np.count_nonzero(P[VEL + i]) == 1
    assert active[ATT + 2] == 0.0                                   # heading still unknown


def test_alignment_turns_to_the_track_and_ends_the_pending_state() -> None:
    nav, P, cfg, misc, active = _state(heading_deg=10.0)
    ev = np.zeros((8, 4))
    n = _step(nav, P, cfg, misc, active, _fix(20.0, 0.0, 0.0, (1.0, 0.0, 0.0)), ev, 0)   # coasting
    RM0, _ = radii(LAT)
    nav[7] += 10.0 / (RM0 + H)                   # dead-reckoned 10 m north along the wrong heading
    n = _step(nav, P, cfg, misc, active, _fix(22.0, 5.0, 5.0, (0.0, 4.0, 0.0)), ev, n)   # 4 m/s east
    assert n == 3 and ev[1, 1] == 3.0 and ev[2, 1] == 7.0
    # the gap the smoother bridges: the fix minus the dead reckoning turned by the 80 deg change
    c, s_ = math.cos(math.radians(80.0)), math.sin(math.radians(80.0))
    assert ev[2, 2] == pytest.approx(5.0 - 10.0 * c, abs=1e-5)
    assert ev[2, 3] == pytest.approx(5.0 - 10.0 * s_, abs=1e-5)
    roll, pitch, head = quat_to_euler(nav[0:4])
    assert head == pytest.approx(math.pi / 2, abs=1e-12)            # the track: due east
    assert ev[1, 2] == pytest.approx(math.radians(80.0), abs=1e-9)  # the change applied
    assert roll == pytest.approx(0.01, abs=1e-12) and pitch == pytest.approx(-0.02, abs=1e-12)
    assert misc[K.M_HEADING_PENDING] == 0.0 and misc[K.M_PEND_MOVING] == 0.0 and active[ATT + 2] == 1.0
    RM, _RN = radii(LAT)
    assert (nav[7] - LAT) * (RM + H) == pytest.approx(5.0, abs=1e-6)   # coasted: onto the fix
    assert P[ATT + 2, ATT + 2] == pytest.approx(math.radians(5.0) ** 2)
