"""The inertial vertical acceleration at the air-data epochs, from the navigation solution.

The air data computer's vertical-speed loop (:mod:`kinsreplay.nav.vertical`) becomes the
baro-inertial complementary filter when it is given the vertical acceleration a_up (m/s², up
positive, gravity removed) at each air epoch: it predicts ``v += (a + a_up) dt`` over the step
from the previous air epoch (Titterton & Weston, 2nd ed., sec. 3.5.2 and 15.3; Groves, 2nd
ed., sec. 16.4 — the barometric-inertial height loop).

Which acceleration: the derivative of the solution's vertical velocity, taken as the mean over
each air interval,

    a_up(t_k) = −(vd(t_k) − vd(t_{k−1})) / (t_k − t_{k−1}),

with vd (m/s, NED) interpolated linearly at the air epochs from the solution epochs (every IMU
epoch of the mode's output, before any ``--output-rate`` thinning). It is the same in every
mode and carries everything the mode's mechanisation puts into vd (specific force rotated to
NED, gravity, Coriolis and transport-rate terms, the filter's corrections); being a difference
of the same interpolated series, its integral over any span equals the solution's change of
vertical speed exactly, so interpolation error does not accumulate. An air epoch without a
solution on both sides within ``max_gap_s`` (before navigation starts, across a solution gap)
gets NaN: the loop then runs on pressure alone for that step.
"""

from __future__ import annotations

import math

import numpy as np


class VerticalAcceleration:
    """Stateful across blocks: feed each block's solution, ask for a_up at its air epochs."""

    def __init__(self, max_gap_s: float = 0.1) -> None:
        self.max_gap_s = float(max_gap_s)
        self._t = np.empty(0)              # solution epochs not yet passed by the air epochs, s
        self._vd = np.empty(0)             # their vd, m/s
        self._prev_t = math.nan            # previous air epoch and vd interpolated there
        self._prev_vd = math.nan
        self.given = 0                     # air epochs with a value
        self.missing = 0                   # air epochs left NaN

    def push_solution(self, time_s: np.ndarray, vd_mps: np.ndarray) -> None:
        """Solution epochs (s, increasing) and their down velocity (m/s), in time order."""
        if len(time_s) == 0:
            return
        self._t = np.concatenate((self._t, np.asarray(time_s, dtype=float)))
        self._vd = np.concatenate((self._vd, np.asarray(vd_mps, dtype=float)))

    def at(self, air_t: np.ndarray) -> np.ndarray:
        """a_up (m/s², up positive) at air epochs ``air_t`` (s, increasing); NaN where unknown."""
        n = len(air_t)
        out = np.full(n, np.nan)
        if n == 0:
            return out
        t = np.asarray(air_t, dtype=float)
        st, sv = self._t, self._vd
        vd = np.full(n, np.nan)
        if len(st):
            k = np.searchsorted(st, t, side="left")              # st[k-1] < t <= st[k]
            hi = np.minimum(k, len(st) - 1)
            lo = np.maximum(k - 1, 0)
            inside = (k < len(st)) & (st[hi] - t <= self.max_gap_s) & (
                (st[hi] == t) | ((k > 0) & (t - st[lo] <= self.max_gap_s)))
            # held at the last solution epoch when the air epoch is a little past it
            tail = (k == len(st)) & (t - st[-1] <= self.max_gap_s)
            vd = np.where(inside, np.interp(t, st, sv), np.nan)
            vd = np.where(tail, sv[-1], vd)
        prev_t = np.concatenate(([self._prev_t], t[:-1]))
        prev_vd = np.concatenate(([self._prev_vd], vd[:-1]))
        dt = t - prev_t
        ok = np.isfinite(vd) & np.isfinite(prev_vd) & (dt > 0)
        out[ok] = -(vd[ok] - prev_vd[ok]) / dt[ok]
        self._prev_t, self._prev_vd = float(t[-1]), float(vd[-1])
        # keep the solution epochs still needed: from the last one at or before the last air epoch
        keep = max(int(np.searchsorted(st, t[-1], side="right")) - 1, 0) if len(st) else 0
        self._t, self._vd = st[keep:], sv[keep:]
        self.given += int(ok.sum())
        self.missing += int(n - ok.sum())
        return out
