"""Linear interpolation of one sensor's samples to another's times, refusing to bridge gaps.

Used where a channel record needs two sources at one time (static and total pressure; the
onboard estimator's position at its attitude times).
"""

from __future__ import annotations

import numpy as np


def interp_with_gaps(t_to: np.ndarray, t_from: np.ndarray, v: np.ndarray, max_gap_s: float) -> np.ndarray:
    """``v(t_from)`` linearly interpolated at ``t_to`` (both s, ``t_from`` increasing).

    NaN outside ``[t_from[0], t_from[-1]]`` and between two samples more than ``max_gap_s``
    apart (except exactly at a sample).
    """
    t_to = np.asarray(t_to, dtype=np.float64)
    if t_from.size == 0:
        return np.full(t_to.shape, np.nan)
    out = np.interp(t_to, t_from, v)
    i = np.searchsorted(t_from, t_to)
    last = t_from.size - 1
    lo = t_from[np.clip(i - 1, 0, last)]
    hi = t_from[np.clip(i, 0, last)]
    exact = hi == t_to
    bad = ((i == 0) | (i > last) | (hi - lo > max_gap_s)) & ~exact
    out[bad] = np.nan
    return out
