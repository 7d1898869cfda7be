"""Validation and repair of IMU records before they reach the mechanization.

No bad sample is ever integrated silently.  The rules, applied in this order to ``kins.Imu``
records (time_s = end of the interval, dt_s = its length, rates in rad/s, specific force in
m/s^2, body FRD):

1. **Time not finite** -> the sample is dropped (it cannot be placed), counted.
2. **Non-increasing time** -> a sample whose time is not later than the last kept one is
   dropped: "duplicate" when equal, "out of order" when earlier; counted.
3. **Bad values** -- a gyro or accelerometer component that is NaN/inf or beyond the sensor's
   range (``max_gyro_dps``, ``max_acc_mps2``) -> the sample's six values are replaced by linear
   interpolation in time between the nearest good samples (held at a block edge), counted as
   repaired, provided the bad run lasts at most ``max_bad_run_s``; a longer run is refused
   with an :class:`~kinsreplay.errors.InputError` naming the first bad sample's index and time.
4. **dt_s not finite or <= 0** -> replaced by the time step from the previous kept sample
   (the block's median step for the very first sample), counted.
5. **Gaps** (lost samples: a time step longer than 1.5 dt_s) -> if the step is at most
   ``max_gap_s`` it is bridged: dt_s is stretched to the step, i.e. the sample's mean rate is
   held over the missing interval, counted; a longer gap is refused with an InputError naming
   the sample index, its time and the gap length.

Sample indices in messages count from the first record ever given to the checker, so they
match the recording.  :class:`ImuChecker` keeps its state across blocks; :func:`check_imu` is
the one-shot form.  The limits come from the ``[alignment.imu]`` configuration table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinsreplay.errors import InputError

_VALUE_FIELDS = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")
_GYRO_FIELDS = _VALUE_FIELDS[:3]
_ACC_FIELDS = _VALUE_FIELDS[3:]


@dataclass
class IMUCheckReport:
    """Counts of what the checks found and did (all counts are samples)."""

    read: int = 0
    kept: int = 0
    dropped_bad_time: int = 0
    dropped_duplicate: int = 0
    dropped_out_of_order: int = 0
    repaired_values: int = 0
    repaired_dt: int = 0
    bridged_gaps: int = 0
    longest_bridged_gap_s: float = 0.0
    warnings: list[str] = field(default_factory=list)

    @property
    def rejected(self) -> int:
        """Samples dropped (bad time, duplicate, out of order)."""
        return self.dropped_bad_time + self.dropped_duplicate + self.dropped_out_of_order

    def as_dict(self) -> dict[str, Any]:
        """Plain counts for the run metadata and the stats output."""
        return {"read": self.read, "kept": self.kept, "rejected": self.rejected,
                "dropped_bad_time": self.dropped_bad_time, "dropped_duplicate": self.dropped_duplicate,
                "dropped_out_of_order": self.dropped_out_of_order, "repaired_values": self.repaired_values,
                "repaired_dt": self.repaired_dt, "bridged_gaps": self.bridged_gaps,
                "longest_bridged_gap_s": self.longest_bridged_gap_s}

    def summary(self) -> str:
        """One line for the log: read/kept/rejected and the repairs."""
        return (f"imu: {self.read} read, {self.kept} kept, {self.rejected} rejected "
                f"({self.dropped_duplicate} duplicate, {self.dropped_out_of_order} out of order, "
                f"{self.dropped_bad_time} bad time); repaired {self.repaired_values} values, "
                f"{self.repaired_dt} dt; bridged {self.bridged_gaps} gaps "
                f"(longest {self.longest_bridged_gap_s:.3f} s)")


class ImuChecker:
    """Stateful IMU checker: feed blocks in time order with :meth:`process`.

    ``max_gap_s``: longest time step bridged (s); ``max_bad_run_s``: longest run of bad values
    repaired by interpolation (s); ``max_gyro_dps``/``max_acc_mps2``: sensor ranges (a value
    beyond is bad).
    """

    def __init__(self, max_gap_s: float, max_bad_run_s: float | None = None,
                 max_gyro_dps: float = math.inf, max_acc_mps2: float = math.inf) -> None:
        self.max_gap_s = float(max_gap_s)
        self.max_bad_run_s = float(max_gap_s if max_bad_run_s is None else max_bad_run_s)
        self.max_gyro_rps = math.radians(max_gyro_dps)
        self.max_acc_mps2 = float(max_acc_mps2)
        self.report = IMUCheckReport()
        self._last_time: float = -math.inf
        self._last_good: np.ndarray | None = None     # (7,) time + six values of the last good sample
        self._seen = 0

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ImuChecker:
        """Built from the effective configuration's ``alignment.imu`` table."""
        c = config["alignment"]["imu"]
        return cls(c["max_gap_s"], c["max_bad_run_s"], c["max_gyro_dps"], c["max_acc_mps2"])

    def process(self, records: np.ndarray) -> np.ndarray:
        """Check one block; returns the kept, repaired records (a new array)."""
        rep = self.report
        n = records.shape[0]
        index = np.arange(self._seen, self._seen + n)
        self._seen += n
        rep.read += n
        out = records.copy()
        t = out["time_s"].astype(float)

        finite_t = np.isfinite(t)
        n_finite = int(finite_t.sum())
        rep.dropped_bad_time += n - n_finite
        if n_finite < n:                      # (the usual all-good block is not copied again)
            out, t, index = out[finite_t], t[finite_t], index[finite_t]
        if out.shape[0] == 0:
            return out

        prev_max = np.maximum.accumulate(np.concatenate([[self._last_time], t[:-1]]))
        later = t > prev_max
        if not later.all():
            rep.dropped_duplicate += int(np.sum(t == prev_max))
            rep.dropped_out_of_order += int(np.sum(t < prev_max))
            out, t, index = out[later], t[later], index[later]
        if out.shape[0] == 0:
            return out

        self._repair_values(out, t, index)
        self._repair_dt_and_gaps(out, t, index)
        self._last_time = float(t[-1])
        rep.kept += out.shape[0]
        return out

    # -- rule 3 ------------------------------------------------------------------------------
    def _bad_mask(self, out: np.ndarray) -> np.ndarray:
        bad = np.zeros(out.shape[0], dtype=bool)
        for name in _GYRO_FIELDS:
            v = out[name]
            bad |= ~np.isfinite(v) | (np.abs(v) > self.max_gyro_rps)
        for name in _ACC_FIELDS:
            v = out[name]
            bad |= ~np.isfinite(v) | (np.abs(v) > self.max_acc_mps2)
        return bad

    def _repair_values(self, out: np.ndarray, t: np.ndarray, index: np.ndarray) -> None:
        bad = self._bad_mask(out)
        if bad.any():
            self._check_bad_runs(bad, t, index)
            good = ~bad
            t_good = t[good]
            cols = {name: out[name][good] for name in _VALUE_FIELDS}
            if self._last_good is not None:
                t_good = np.concatenate([[self._last_good[0]], t_good])
                for i, name in enumerate(_VALUE_FIELDS):
                    cols[name] = np.concatenate([[self._last_good[1 + i]], cols[name]])
            if t_good.size == 0:
                i0 = int(np.argmax(bad))
                raise InputError(f"/imu sample {index[i0]} at t={t[i0]:.6f} s: gyro/accelerometer "
                                 "values not finite or out of range, and no good sample yet to "
                                 "repair them from")
            for name in _VALUE_FIELDS:
                out[name][bad] = np.interp(t[bad], t_good, cols[name])
            self.report.repaired_values += int(bad.sum())
        good_idx = np.flatnonzero(~bad)
        if good_idx.size:
            k = int(good_idx[-1])
            self._last_good = np.array([t[k], *(float(out[name][k]) for name in _VALUE_FIELDS)])

    def _check_bad_runs(self, bad: np.ndarray, t: np.ndarray, index: np.ndarray) -> None:
        # run boundaries within the block, continuing a run left open by the previous block
        edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
        starts = np.flatnonzero(edges == 1)
        ends = np.flatnonzero(edges == -1)          # exclusive
        for s, e in zip(starts, ends, strict=True):
            before = t[s - 1] if s > 0 else (self._last_good[0] if self._last_good is not None else t[s])
            after = t[e] if e < t.size else t[e - 1]
            if after - before > self.max_bad_run_s + 1e-12:
                raise InputError(
                    f"/imu sample {index[s]} at t={t[s]:.6f} s: {e - s} consecutive samples with "
                    f"non-finite or out-of-range gyro/accelerometer values over {after - before:.3f} s, "
                    f"more than alignment.imu.max_bad_run_s = {self.max_bad_run_s} s")

    # -- rules 4 and 5 -----------------------------------------------------------------------
    def _repair_dt_and_gaps(self, out: np.ndarray, t: np.ndarray, index: np.ndarray) -> None:
        rep = self.report
        prev = np.concatenate([[self._last_time], t[:-1]])
        step = t - prev                                 # inf for the very first sample
        dt = out["dt_s"].astype(float)
        bad_dt = ~np.isfinite(dt) | (dt <= 0.0)
        if bad_dt.any():
            finite_steps = step[np.isfinite(step)]
            fallback = float(np.median(finite_steps)) if finite_steps.size else math.nan
            repl = np.where(np.isfinite(step), step, fallback)
            if np.any(bad_dt & ~np.isfinite(repl)):
                k = int(np.argmax(bad_dt & ~np.isfinite(repl)))
                raise InputError(f"/imu sample {index[k]} at t={t[k]:.6f} s: dt_s is {dt[k]} and "
                                 "cannot be recovered from neighbouring timestamps")
            dt = np.where(bad_dt, repl, dt)
            rep.repaired_dt += int(bad_dt.sum())
        gap = np.isfinite(step) & (step > 1.5 * dt + 1e-9)
        if gap.any():
            too_long = gap & (step > self.max_gap_s + 1e-12)
            if too_long.any():
                k = int(np.argmax(too_long))
                raise InputError(f"/imu sample {index[k]} at t={t[k]:.6f} s: gap of {step[k]:.3f} s "
                                 f"after the previous sample, more than alignment.imu.max_gap_s = "
                                 f"{self.max_gap_s} s")
            dt = np.where(gap, step, dt)
            rep.bridged_gaps += int(gap.sum())
            rep.longest_bridged_gap_s = max(rep.longest_bridged_gap_s, float(step[gap].max()))
        out["dt_s"] = dt


def check_imu(records: np.ndarray, max_gap_s: float, max_bad_run_s: float | None = None,
              max_gyro_dps: float = math.inf,
              max_acc_mps2: float = math.inf) -> tuple[np.ndarray, IMUCheckReport]:
    """Check and repair a whole IMU channel (rules in the module docstring); returns the kept
    records and the report.  Raises InputError for what cannot be repaired."""
    checker = ImuChecker(max_gap_s, max_bad_run_s, max_gyro_dps, max_acc_mps2)
    out = checker.process(records)
    rep = checker.report
    if rep.rejected or rep.repaired_values or rep.repaired_dt or rep.bridged_gaps:
        rep.warnings.append(rep.summary())
    return out, rep
