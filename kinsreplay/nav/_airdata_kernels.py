"""Compiled per-sample kernel of the vertical-speed tracking filter (see ``nav/vertical.py``)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def vertical_filter_run(state: np.ndarray, t: np.ndarray, h: np.ndarray, valid: np.ndarray,
                        accel_up: np.ndarray, gains: np.ndarray, reset_gap_s: float,
                        h_out: np.ndarray, v_out: np.ndarray, a_out: np.ndarray) -> int:
    """Run the tracking filter over one block, updating ``state`` in place.

    state = [initialised (0/1), t_last s, h m, v m/s, a m/s^2, t_last_valid s]; ``gains`` = [k1, k2, k3]
    (k3 = 0: second-order loop).  Per sample, with dt = t - t_last:

        predict   h += v dt + (a + a_ext) dt^2 / 2;   v += (a + a_ext) dt
        correct   r = h_meas - h;  h += k1 dt r;  v += k2 dt r;  a += k3 dt r

    (the Euler-discretised continuous loop, accurate for omega dt << 1).  Invalid samples or
    NaN altitudes only predict; more than ``reset_gap_s`` without a valid sample restarts the
    filter at the next valid sample (h = h_meas, v = a = 0).  Outputs are NaN until the first valid sample.
    Returns the number of restarts.
    """
    k1 = gains[0]
    k2 = gains[1]
    k3 = gains[2]
    restarts = 0
    for i in range(t.shape[0]):
        ok = valid[i] and not np.isnan(h[i])
        ext = accel_up[i]
        if np.isnan(ext):
            ext = 0.0
        if state[0] == 0.0:
            if ok:
                state[0] = 1.0
                state[1] = t[i]
                state[2] = h[i]
                state[3] = 0.0
                state[4] = 0.0
                state[5] = t[i]
                h_out[i] = state[2]
                v_out[i] = state[3]
                a_out[i] = state[4]
            else:
                h_out[i] = np.nan
                v_out[i] = np.nan
                a_out[i] = np.nan
            continue
        dt = t[i] - state[1]
        if ok and t[i] - state[5] > reset_gap_s:
            state[1] = t[i]
            state[2] = h[i]
            state[3] = 0.0
            state[4] = 0.0
            state[5] = t[i]
            restarts += 1
        elif dt > 0.0:
            acc = state[4] + ext
            state[2] += state[3] * dt + 0.5 * acc * dt * dt
            state[3] += acc * dt
            state[1] = t[i]
            if ok:
                state[5] = t[i]
                r = h[i] - state[2]
                state[2] += k1 * dt * r
                state[3] += k2 * dt * r
                state[4] += k3 * dt * r
        h_out[i] = state[2]
        v_out[i] = state[3]
        a_out[i] = state[4]
    return restarts
