"""The error statistics of a replay (the stats JSON of DESIGN.md), accumulated in bounded memory.

Per error channel (``horizontal_m``, ``north_m``, ``east_m``, ``down_m``, ``vn_mps``, ``ve_mps``,
``vd_mps``, ``roll_deg``, ``pitch_deg``, ``heading_deg``; angles in degrees, heading wrapped to
(−180, 180]): ``mean`` (signed: the paper's "mathematical expectation"), ``std`` (population,
ddof = 0: the paper's СКО), ``rms``, ``p95_abs`` (95th percentile of |error|), ``max_abs`` and
``count`` (NaN samples, where the reference has no value, are not counted). With ``count`` 0 the
figures are ``null``. Only errors at or after the statistics window's start count
(``--stats-from S``: S seconds after the recording's start; the issue's targets are "after the
first 300 s", alignment and convergence excluded); the outage figures are not windowed.

Bounded memory, deterministic: the values are taken in fixed chunks of :data:`CHUNK` samples
in the order pushed, whatever the block sizes, and the chunks' (n, mean, M2) are merged with
Chan, Golub & LeVeque's pairwise update — so replay (pushing errors as it computes them) and
``kins-replay stats`` (re-reading ``/nav/error``) get bit-identical figures. ``p95_abs`` comes
from a fixed logarithmic histogram of |error| with bins 2^(1/1024) wide (relative resolution
0.07 %), interpolated by rank within the bin and clipped to ``max_abs``.

Outages (:class:`OutageTracker`): the largest |error| during the outage [start, end], and the
recovery time — seconds after the outage ends until the error is back within ``factor`` (2) ×
its p95 over the ``window_s`` (60 s) before the outage, and stays there for ``hold_s`` (5 s).
Position recovery uses the horizontal error; attitude recovery needs roll, pitch and heading
all back within their thresholds. ``null`` if it never recovers before the recording ends, or
if there is no error before the outage to set the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

#: stats JSON error channel -> (``kins.NavError`` field, scale from SI)
ERROR_CHANNELS: dict[str, tuple[str, float]] = {
    "horizontal_m": ("horizontal_m", 1.0),
    "north_m": ("north_m", 1.0),
    "east_m": ("east_m", 1.0),
    "down_m": ("down_m", 1.0),
    "vn_mps": ("vn_mps", 1.0),
    "ve_mps": ("ve_mps", 1.0),
    "vd_mps": ("vd_mps", 1.0),
    "roll_deg": ("roll_rad", 180.0 / math.pi),
    "pitch_deg": ("pitch_rad", 180.0 / math.pi),
    "heading_deg": ("heading_rad", 180.0 / math.pi),
}

#: samples per accumulation chunk (fixed, so the figures do not depend on block sizes)
CHUNK = 65536
_BINS_PER_OCTAVE = 1024
_MIN_EXP = -40          # |error| below 2^-40 counts in the lowest bin
_MAX_EXP = 40           # above 2^40 in the highest
_NBINS = (_MAX_EXP - _MIN_EXP) * _BINS_PER_OCTAVE + 2   # + a bin for exact zeros and one spare


def _none_if_nan(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


class ChannelStats:
    """Mean, std, rms, p95 |x|, max |x| and count of one error channel, pushed in chunks."""

    def __init__(self) -> None:
        self.n = 0
        self.mean = 0.0
        self.m2 = 0.0
        self.sumsq = 0.0
        self.max_abs = -math.inf
        self.hist = np.zeros(_NBINS, dtype=np.int64)
        self._buf: list[np.ndarray] = []
        self._buffered = 0

    def push(self, x: np.ndarray) -> None:
        """Add values (NaN ignored)."""
        x = np.asarray(x, dtype=np.float64)
        x = x[np.isfinite(x)]
        if len(x) == 0:
            return
        self._buf.append(x)
        self._buffered += len(x)
        if self._buffered >= CHUNK:
            allx = np.concatenate(self._buf)
            full = (len(allx) // CHUNK) * CHUNK
            for k in range(0, full, CHUNK):
                self._add_chunk(allx[k:k + CHUNK])
            rest = allx[full:]
            self._buf = [rest] if len(rest) else []
            self._buffered = len(rest)

    def _add_chunk(self, x: np.ndarray) -> None:
        from kinsreplay.analysis._stats_kernels import chunk_moments

        nb = len(x)
        mb, m2b, sumsq, max_abs = chunk_moments(np.ascontiguousarray(x, dtype=np.float64), self.hist,
                                                _BINS_PER_OCTAVE, _MIN_EXP, _NBINS)
        na = self.n
        n = na + nb
        delta = mb - self.mean
        self.mean = self.mean + delta * nb / n
        self.m2 = self.m2 + m2b + delta * delta * na * nb / n
        self.n = n
        self.sumsq += sumsq
        self.max_abs = max(self.max_abs, max_abs)

    def result(self) -> dict[str, float | int | None]:
        """The figures, after flushing the last partial chunk (the accumulator stays usable)."""
        if self._buffered:
            allx = np.concatenate(self._buf)
            self._buf, self._buffered = [], 0
            self._add_chunk(allx)
        if self.n == 0:
            return {"mean": None, "std": None, "rms": None, "p95_abs": None, "max_abs": None, "count": 0}
        return {
            "mean": _none_if_nan(self.mean),
            "std": _none_if_nan(math.sqrt(max(self.m2, 0.0) / self.n)),
            "rms": _none_if_nan(math.sqrt(self.sumsq / self.n)),
            "p95_abs": _none_if_nan(min(_hist_quantile(self.hist, self.n, 0.95), self.max_abs)),
            "max_abs": _none_if_nan(self.max_abs),
            "count": int(self.n),
        }


def _bin_edges(k: int) -> tuple[float, float]:
    if k == 0:
        return 0.0, 0.0
    lo = 2.0 ** ((k - 1) / _BINS_PER_OCTAVE + _MIN_EXP)
    hi = 2.0 ** (k / _BINS_PER_OCTAVE + _MIN_EXP)
    return lo, hi


def _hist_quantile(hist: np.ndarray, n: int, q: float) -> float:
    """Quantile ``q`` (linear in rank, as numpy's default) from the histogram, within one bin."""
    rank = q * (n - 1)                       # 0-based fractional rank
    cum = np.cumsum(hist)
    k = int(np.searchsorted(cum, math.floor(rank) + 1, side="left"))   # bin of order statistic floor(rank)
    k = min(k, len(hist) - 1)
    below = int(cum[k - 1]) if k > 0 else 0
    lo, hi = _bin_edges(k)
    inside = int(hist[k])
    if inside <= 0:
        return hi
    frac = (rank - below + 0.5) / inside
    return lo + min(max(frac, 0.0), 1.0) * (hi - lo)


@dataclass
class _Recovery:
    end_s: float
    hold_s: float
    run_start: float | None = None
    found: float | None = None

    def push(self, t: np.ndarray, ok: np.ndarray) -> None:
        if self.found is not None or len(t) == 0:
            return
        n = len(t)
        idx = np.arange(n)
        last_bad = np.maximum.accumulate(np.where(~ok, idx, -1))
        first_start = self.run_start if self.run_start is not None else t[0]
        start_t = np.where(last_bad >= 0, t[np.minimum(last_bad + 1, n - 1)], first_start)
        done = ok & (t - start_t >= self.hold_s)
        if done.any():
            self.found = float(start_t[int(np.argmax(done))] - self.end_s)
            return
        self.run_start = float(start_t[-1]) if ok[-1] else None


class OutageTracker:
    """The statistics of one GNSS outage, from error samples pushed in time order."""

    _ATT = ("roll_deg", "pitch_deg", "heading_deg")

    def __init__(self, start_s: float, duration_s: float, window_s: float = 60.0,
                 factor: float = 2.0, hold_s: float = 5.0) -> None:
        self.start_s = float(start_s)
        self.duration_s = float(duration_s)
        self.end_s = self.start_s + self.duration_s
        self.window_s = float(window_s)
        self.factor = float(factor)
        self._pre: dict[str, list[np.ndarray]] = {c: [] for c in ("horizontal_m", *self._ATT)}
        self._max: dict[str, float] = {c: -math.inf for c in self._pre}
        self._thr: dict[str, float] | None = None
        self._pos = _Recovery(self.end_s, hold_s)
        self._att = _Recovery(self.end_s, hold_s)

    def push(self, t: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """Add samples: times (s) and |error|-able values per channel (m, deg)."""
        if len(t) == 0:
            return
        pre = (t >= self.start_s - self.window_s) & (t < self.start_s)
        if pre.any():
            for c in self._pre:
                v = values[c][pre]
                self._pre[c].append(np.abs(v[np.isfinite(v)]))
        during = (t >= self.start_s) & (t <= self.end_s)
        if during.any():
            for c in self._max:
                v = np.abs(values[c][during])
                v = v[np.isfinite(v)]
                if len(v):
                    self._max[c] = max(self._max[c], float(v.max()))
        if t[-1] >= self.start_s and self._thr is None:
            self._thresholds()
        after = t >= self.end_s
        if after.any() and self._thr is not None:
            ta = t[after]
            h = values["horizontal_m"][after]
            fin = np.isfinite(h)
            if np.isfinite(self._thr["horizontal_m"]):
                self._pos.push(ta[fin], np.abs(h[fin]) <= self._thr["horizontal_m"])
            att_ch = [c for c in self._ATT if np.isfinite(self._thr[c])]
            if att_ch:
                fin = np.all([np.isfinite(values[c][after]) for c in att_ch], axis=0)
                ok = np.all([np.abs(values[c][after][fin]) <= self._thr[c] for c in att_ch], axis=0)
                self._att.push(ta[fin], np.asarray(ok, dtype=bool).reshape(-1))

    def _thresholds(self) -> None:
        self._thr = {}
        for c, parts in self._pre.items():
            v = np.concatenate(parts) if parts else np.empty(0)
            self._thr[c] = self.factor * float(np.percentile(v, 95)) if len(v) else math.nan
        self._pre = {c: [] for c in self._pre}

    def result(self) -> dict[str, float | None]:
        """The outage's entry of the stats JSON."""
        if self._thr is None:
            self._thresholds()
        return {
            "start_s": self.start_s,
            "duration_s": self.duration_s,
            "max_horizontal_m": _none_if_nan(self._max["horizontal_m"]),
            "max_roll_deg": _none_if_nan(self._max["roll_deg"]),
            "max_pitch_deg": _none_if_nan(self._max["pitch_deg"]),
            "max_heading_deg": _none_if_nan(self._max["heading_deg"]),
            "position_recovery_s": self._pos.found,
            "attitude_recovery_s": self._att.found,
        }


class StatsAccumulator:
    """All the error statistics of one run, fed ``kins.NavError`` records in time order."""

    def __init__(self, outages: list[tuple[float, float]] | None = None, window_s: float = 60.0,
                 factor: float = 2.0, hold_s: float = 5.0, from_time_s: float = -math.inf) -> None:
        """``from_time_s``: the error channels count only samples at or after this time (s, the
        recording's clock; the statistics window); the outage figures see every sample."""
        self.channels = {name: ChannelStats() for name in ERROR_CHANNELS}
        self.outages = [OutageTracker(s, d, window_s, factor, hold_s) for s, d in (outages or [])]
        self.from_time_s = float(from_time_s)

    def push(self, err: np.ndarray) -> None:
        """Add ``kins.NavError`` records (SI units, time order)."""
        if len(err) == 0:
            return
        t = err["time_s"]
        cut = 0 if t[0] >= self.from_time_s else int(np.searchsorted(t, self.from_time_s, side="left"))
        values = {}
        for name, (field, scale) in ERROR_CHANNELS.items():
            v = err[field] * scale if scale != 1.0 else err[field]
            values[name] = v
            if cut < len(v):
                self.channels[name].push(v[cut:])
        for tracker in self.outages:
            tracker.push(t, values)

    def errors(self) -> dict[str, dict[str, Any]]:
        """The ``errors`` object of the stats JSON."""
        return {name: ch.result() for name, ch in self.channels.items()}

    def outage_results(self) -> list[dict[str, float | None]]:
        """The ``outages`` list of the stats JSON."""
        return [t.result() for t in self.outages]


def build_stats(mode: str, estimator: str | None, duration_s: float, acc: StatsAccumulator,
                imu_samples: int, wall_s: float, stats_from_s: float = 0.0) -> dict[str, Any]:
    """The stats JSON object of DESIGN.md; ``stats_from_s``: the statistics window's start, s
    from the recording's start (recorded as given; the accumulator applies it)."""
    rate = imu_samples / wall_s if wall_s > 0 else None
    return {
        "mode": mode,
        "estimator": estimator,
        "duration_s": float(duration_s),
        "stats_from_s": float(stats_from_s),
        "errors": acc.errors(),
        "outages": acc.outage_results(),
        "throughput": {"imu_samples": int(imu_samples), "wall_s": float(wall_s),
                       "imu_samples_per_s": None if rate is None else float(rate)},
    }
