"""Compiled kernel of :mod:`kinsreplay.analysis.stats`: one chunk's moments and log histogram.

The rules (chunk merging, histogram bins 2^(1/1024) wide) are documented in that module; this is
the per-sample pass over one chunk, the same code for ``replay`` and ``kins-replay stats`` so
their figures stay bit-identical.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def chunk_moments(x: np.ndarray, hist: np.ndarray, bins_per_octave: int, min_exp: int,
                  nbins: int) -> tuple[float, float, float, float]:
    """(mean, Σ(x − mean)², Σx², max |x|) of the finite values ``x`` (n > 0); |x| counted into
    ``hist`` in place: bin 0 for exact zero, else 1 + clip(floor(bins_per_octave·(log2|x| −
    min_exp)), 0, nbins − 3)."""
    n = x.shape[0]
    s = 0.0
    for i in range(n):
        s += x[i]
    mean = s / n
    m2 = 0.0
    sq = 0.0
    mx = 0.0
    top = nbins - 3
    for i in range(n):
        v = x[i]
        d = v - mean
        m2 += d * d
        sq += v * v
        a = abs(v)
        if a > mx:
            mx = a
        if a == 0.0:
            hist[0] += 1
        else:
            k = math.floor((math.log2(a) - min_exp) * bins_per_octave)
            if k < 0:
                k = 0
            elif k > top:
                k = top
            hist[int(k) + 1] += 1
    return mean, m2, sq, mx
