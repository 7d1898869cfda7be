"""Compiled per-sample kernel of the gyro error compensation (see ``nav/gyrocomp.py``).

The paper's Algorithm 1 (Kornilov et al., 2021, Figs. 4-5): per tick and axis, find the
frequency interval and the rate interval starting from the previous ones, interpolate the
bias and the scale factor, write off bias and start-up zero signal, scale.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def find_interval(grid: np.ndarray, n: int, x: float, start: int) -> int:
    """Left index i of the grid interval holding x, searched from ``start`` (the previous interval).

    Returns i in [0, n-2] with grid[i] <= x < grid[i+1] inside the grid, 0 below it and
    n-2 at or above its last point: exactly ``clip(searchsorted(grid[:n], x, 'right') - 1, 0, n-2)``.
    A one-point grid gives 0.
    """
    if n < 2:
        return 0
    i = start
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    while i > 0 and x < grid[i]:
        i -= 1
    while i < n - 2 and x >= grid[i + 1]:
        i += 1
    return i


@njit(cache=True)
def _weight(grid: np.ndarray, n: int, i: int, x: float) -> float:
    if n < 2:
        return 0.0
    w = (x - grid[i]) / (grid[i + 1] - grid[i])
    if w < 0.0:
        return 0.0
    if w > 1.0:
        return 1.0
    return w


@njit(cache=True)
def compensate_block(t: np.ndarray, gyro: np.ndarray, freq: np.ndarray,
                     fc: np.ndarray, nfc: np.ndarray, c: np.ndarray,
                     rc: np.ndarray, nrc: np.ndarray, mk_pos: np.ndarray, mk_neg: np.ndarray,
                     state: np.ndarray, istate: np.ndarray, startup_s: float, still_max_rps: float,
                     earth_body: np.ndarray, out: np.ndarray, counts: np.ndarray) -> None:
    """Compensate one block of gyro samples in place of ``out`` (N, 3), rad/s.

    Per axis k (tables padded to the longest grid; ``nfc[k]``, ``nrc[k]`` the real lengths):
      fc (3, KF) Hz, c (3, KF) rad/s, rc (3, KR) rad/s (rate magnitudes), mk_pos/mk_neg (3, KF, KR).
    ``state`` float64[14]: [t_first, startup (0 running, 1 done, 2 refused: not still), sum_r x3,
    b0 x3, last_f x3, sum_r^2 x3] (t_first NaN = not started); ``istate`` int64[6]:
    [I_f x3, J_r x3], the previous intervals.  ``counts`` int64[15]: [f clamped x3,
    rate clamped x3, f held x3, no f x3, start-up samples x3].

    For each sample: f (held from the previous valid one when NaN) clamped to [FC0, FC_last]
    (counted) -> interval I_f (search from the previous) -> b = c[I] + w (c[I+1] - c[I]);
    r = u - b - b0; |r| clamped to [RC0, RC_last] (counted above RC_last) -> interval J_r;
    mk = bilinear in (f, |r|) from mk_pos (r >= 0) or mk_neg; output mk r.  During the first
    ``startup_s`` seconds b0 = 0 and u - b is accumulated; at the end b0 = mean - earth_body,
    unless the standard deviation on some axis exceeds ``still_max_rps`` (not standing still:
    b0 stays 0 and state[1] = 2).
    """
    n = t.shape[0]
    for s in range(n):
        if np.isnan(state[0]):
            state[0] = t[s]
        in_startup = startup_s > 0.0 and state[1] == 0.0
        if in_startup and t[s] - state[0] >= startup_s:
            still = True
            for k in range(3):
                m = counts[12 + k]
                if m > 1:
                    mean = state[2 + k] / m
                    var = state[11 + k] / m - mean * mean
                    if var > still_max_rps * still_max_rps:
                        still = False
            for k in range(3):
                m = counts[12 + k]
                state[5 + k] = (state[2 + k] / m - earth_body[k]) if (m > 0 and still) else 0.0
            state[1] = 1.0 if still else 2.0
            in_startup = False
        for k in range(3):
            f = freq[s, k]
            if np.isnan(f):
                f = state[8 + k]
                if np.isnan(f):
                    counts[9 + k] += 1
                    out[s, k] = np.nan
                    continue
                counts[6 + k] += 1
            else:
                state[8 + k] = f
            kf = nfc[k]
            if f < fc[k, 0]:
                f = fc[k, 0]
                counts[k] += 1
            elif f > fc[k, kf - 1]:
                f = fc[k, kf - 1]
                counts[k] += 1
            i = find_interval(fc[k], kf, f, istate[k])
            istate[k] = i
            wf = _weight(fc[k], kf, i, f)
            i1 = i + 1 if kf > 1 else i
            b = c[k, i] + wf * (c[k, i1] - c[k, i])
            r0 = gyro[s, k] - b
            if in_startup:
                state[2 + k] += r0
                state[11 + k] += r0 * r0
                counts[12 + k] += 1
                r = r0
            else:
                r = r0 - state[5 + k]
            kr = nrc[k]
            a = abs(r)
            if a < rc[k, 0]:
                a = rc[k, 0]
            elif a > rc[k, kr - 1]:
                a = rc[k, kr - 1]
                counts[3 + k] += 1
            j = find_interval(rc[k], kr, a, istate[3 + k])
            istate[3 + k] = j
            wr = _weight(rc[k], kr, j, a)
            j1 = j + 1 if kr > 1 else j
            tab = mk_pos if r >= 0.0 else mk_neg
            m00 = tab[k, i, j]
            m01 = tab[k, i, j1]
            m10 = tab[k, i1, j]
            m11 = tab[k, i1, j1]
            mk = (1.0 - wf) * ((1.0 - wr) * m00 + wr * m01) + wf * ((1.0 - wr) * m10 + wr * m11)
            out[s, k] = mk * r
