"""Compiled per-sample helpers of the simulator (numba), calling the navigation core's scalar
functions so that the simulator and the mechanization share one Earth model and one
quaternion algebra (:mod:`kinsreplay.nav.earth`, :mod:`kinsreplay.nav.attitude`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from kinsreplay.nav.attitude import quat_mul
from kinsreplay.nav.earth import radii


@njit(cache=True)
def radii_many(lat: np.ndarray) -> np.ndarray:
    """(N, 2) meridian and prime-vertical radii R_M, R_N (m) at latitudes ``lat`` (rad)."""
    out = np.empty((lat.size, 2))
    for i in range(lat.size):
        r_m, r_n = radii(lat[i])
        out[i, 0] = r_m
        out[i, 1] = r_n
    return out


@njit(cache=True)
def quat_mul_many(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton products p[i] * q[i] of two (N, 4) scalar-first quaternion arrays."""
    out = np.empty((p.shape[0], 4))
    for i in range(p.shape[0]):
        out[i] = quat_mul(p[i], q[i])
    return out
