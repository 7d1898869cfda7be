"""Thinning a solution to a lower rate (``replay --output-rate``, ``export --rate``), streaming.

Rule: time is cut into bins of 1/rate seconds on the recording's clock (bin k holds
k/rate <= t < (k+1)/rate, with a tolerance of 1e-6 of a bin for rounding of the time stamps);
the first epoch in each bin is kept. ``gnss_used`` of a kept epoch is 1 if any epoch since the
previous kept one used GNSS, so no measurement goes unreported. Block boundaries do not change
the result.
"""

from __future__ import annotations

import numpy as np


class Thinner:
    """Keeps the first record of each 1/rate bin across blocks of time-ordered records."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = float(rate_hz)
        self._last_bin: float = -np.inf
        self._gnss_carry = 0

    def mask(self, t: np.ndarray) -> np.ndarray:
        """Boolean mask of the epochs (s) kept in this block."""
        b = np.floor(np.asarray(t, dtype=np.float64) * self.rate_hz + 1e-6)
        prev = np.concatenate(([self._last_bin], b[:-1])) if len(b) else b
        keep = b > prev
        if len(b):
            self._last_bin = max(self._last_bin, float(b[-1]))
        return keep

    def thin(self, records: np.ndarray) -> np.ndarray:
        """The kept records (a copy); ``gnss_used`` OR-ed over the dropped epochs if present."""
        keep = self.mask(records["time_s"])
        out = records[keep]
        names = records.dtype.names or ()
        if "gnss_used" in names and len(records):
            g = records["gnss_used"].astype(np.int64)
            k = np.flatnonzero(keep)
            if len(k) == 0:
                self._gnss_carry |= int(g.any())
                return out
            starts = np.concatenate(([0], k[:-1] + 1))
            agg = np.maximum.reduceat(g[: k[-1] + 1], starts)
            agg[0] = max(int(agg[0]), self._gnss_carry)
            self._gnss_carry = int(g[k[-1] + 1:].any())
            out["gnss_used"] = agg.astype(out["gnss_used"].dtype)
        return out
