"""Least-squares fit of the wave gyros' calibration tables from a rate-table session.

Input: ``/imu`` records of a session (see ``kinsreplay.sim.gyro_calibration`` for the layout)
and its segment list: for each axis, static intervals and constant-rate intervals in both
directions at several temperatures, with the true rate along the tested axis (table rate +
Earth rate).  Per axis (body FRD), with segment means of the measured rate u and of the
resonant frequency f over each segment less ``settle_s`` at both ends:

1. bias table c(FC): static segments give c_i = mean(u) - true rate at f_i; c is the
   piecewise-linear function on the grid FC that fits them in least squares (hat-function
   basis, a light second-difference regularisation keeps unsupported nodes well defined);
2. scale tables mk+(FC, RC), mk-(FC, RC): rate segments give mk_i = true rate / (mean(u) -
   c(f_i)) at (f_i, |mean(u) - c(f_i)|); for each sign, mk is the bilinear function on FC x RC
   fitting them in least squares (tensor hat basis).

Grids: FC defaults to the mean f of each temperature plateau (so the tables hold the
calibration points themselves), or ``freq_points`` equally spaced over the measured range;
RC defaults to the magnitudes of the table rates.  The fit report gives, per axis, the RMS
and maximum residuals of the bias (deg/h) and of the scale factor (ppm) at the segments (zero
when the grid has one node per data point: then the tables interpolate the points) and the
largest standard error of a segment mean (white-noise std / sqrt(samples)), which bounds how
well each table value is known.
Method: the multi-position rate-table calibration of Titterton & Weston (Strapdown Inertial
Navigation Technology, 2nd ed., sec. 8.3), with the tables of the paper's Algorithm 1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinsreplay.errors import InputError
from kinsreplay.nav.gyrocomp import AXES, DPH, DPS, AxisCalibration, GyroCalibration


def hat_basis(grid: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Design matrix (len(x), len(grid)) of piecewise-linear interpolation on ``grid`` (clamped)."""
    x = np.asarray(x, dtype=float)
    A = np.zeros((x.size, grid.size))
    if grid.size == 1:
        A[:, 0] = 1.0
        return A
    xc = np.clip(x, grid[0], grid[-1])
    i = np.clip(np.searchsorted(grid, xc, side="right") - 1, 0, grid.size - 2)
    w = (xc - grid[i]) / (grid[i + 1] - grid[i])
    rows = np.arange(x.size)
    A[rows, i] = 1.0 - w
    A[rows, i + 1] = w
    return A


def _second_difference(n: int) -> np.ndarray:
    if n < 3:
        return np.zeros((0, n))
    D = np.zeros((n - 2, n))
    for k in range(n - 2):
        D[k, k:k + 3] = [1.0, -2.0, 1.0]
    return D


def _lsq(A: np.ndarray, y: np.ndarray, reg: np.ndarray, lam: float) -> np.ndarray:
    """min |A p - y|^2 + lam^2 |reg p|^2 (lam scaled to A's norm)."""
    scale = lam * max(float(np.linalg.norm(A)), 1e-300) / max(A.shape[0], 1) ** 0.5
    M = np.vstack([A, scale * reg]) if reg.size else A
    rhs = np.concatenate([y, np.zeros(reg.shape[0])]) if reg.size else y
    p, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    return p


class SegmentAccumulator:
    """Per-segment sums of the measured rate and frequency, fed block by block (bounded memory).

    ``segments``: the session log (dicts with ``t0_s``, ``t1_s``); samples with time in
    (t0 + settle_s, t1 - settle_s] count, samples with a NaN rate or frequency are skipped.
    Sums are taken about the first sample of each segment, so the variance keeps its precision.
    """

    def __init__(self, segments: list[dict[str, Any]], settle_s: float) -> None:
        self.segments = segments
        self.lo = np.array([s["t0_s"] + settle_s for s in segments], dtype=float)
        self.hi = np.array([s["t1_s"] - settle_s for s in segments], dtype=float)
        m = len(segments)
        self.n = np.zeros(m, dtype=np.int64)
        self.shift = np.full((m, 3), np.nan)
        self.su = np.zeros((m, 3))
        self.suu = np.zeros((m, 3))
        self.sf = np.zeros((m, 3))

    def add(self, imu: np.ndarray) -> None:
        """Accumulate one time-ordered block of ``/imu`` records."""
        if len(imu) == 0:
            return
        t = np.asarray(imu["time_s"], dtype=float)
        gyro = np.column_stack([imu[f"gyro_{a}"] for a in AXES]).astype(float)
        freq = np.column_stack([imu[f"gyro_freq_{a}"] for a in AXES]).astype(float)
        good = np.all(np.isfinite(gyro), axis=1) & np.all(np.isfinite(freq), axis=1)
        for i in np.flatnonzero((self.hi >= t[0]) & (self.lo < t[-1])):
            a = np.searchsorted(t, self.lo[i], side="right")
            b = np.searchsorted(t, self.hi[i], side="right")
            sel = good[a:b]
            g, f = gyro[a:b][sel], freq[a:b][sel]
            if len(g) == 0:
                continue
            if np.isnan(self.shift[i, 0]):
                self.shift[i] = g[0]
            d = g - self.shift[i]
            self.n[i] += len(g)
            self.su[i] += d.sum(axis=0)
            self.suu[i] += (d * d).sum(axis=0)
            self.sf[i] += f.sum(axis=0)

    def result(self) -> list[dict[str, Any]]:
        """Segments with at least 2 samples: the log entry plus mean rate ``u`` (3,), mean
        frequency ``f`` (3,), rate standard deviation ``u_std`` (3,) and sample count ``n``."""
        out = []
        for i, seg in enumerate(self.segments):
            n = int(self.n[i])
            if n < 2:
                continue
            mean_d = self.su[i] / n
            var = np.maximum(self.suu[i] / n - mean_d**2, 0.0)
            out.append({**seg, "u": self.shift[i] + mean_d, "f": self.sf[i] / n, "u_std": np.sqrt(var),
                        "n": n})
        return out


def segment_means(imu: np.ndarray, segments: list[dict[str, Any]], settle_s: float) -> list[dict[str, Any]]:
    """Per segment: mean rate and frequency (3,), std of the rate, sample count (settling trimmed)."""
    acc = SegmentAccumulator(segments, settle_s)
    acc.add(imu)
    return acc.result()


def _fit_scale(fc: np.ndarray, rc: np.ndarray, c: np.ndarray, rate: list[dict[str, Any]], k: int,
               reg: float) -> tuple[dict[float, np.ndarray], list[np.ndarray]]:
    """Scale-factor tables per sign given the bias table c on fc: (tables, residuals per sign)."""
    tabs, res = {}, []
    for sign in (1.0, -1.0):
        sel = [s for s in rate if np.sign(s["true_rate_rps"]) == sign]
        fr = np.array([s["f"][k] for s in sel])
        Af = hat_basis(fc, fr)
        r = np.array([s["u"][k] for s in sel]) - Af @ c
        mk = np.array([s["true_rate_rps"] for s in sel]) / r
        Ar = hat_basis(rc, np.abs(r))
        A2 = (Af[:, :, None] * Ar[:, None, :]).reshape(len(sel), -1)
        D = np.vstack([np.kron(_second_difference(fc.size), np.eye(rc.size)),
                       np.kron(np.eye(fc.size), _second_difference(rc.size))]) \
            if (fc.size > 2 or rc.size > 2) else np.zeros((0, fc.size * rc.size))
        p = _lsq(A2, mk, D, reg)
        tabs[sign] = p.reshape(fc.size, rc.size)
        res.append(mk - A2 @ p)
    return tabs, res


def _fit_axis(k: int, segs: list[dict[str, Any]], freq_points: int | None, rate_grid_rps: np.ndarray | None,
              reg: float, origin: str) -> tuple[AxisCalibration, dict[str, float]]:
    name = AXES[k]
    own = [s for s in segs if s["axis"] == name]
    static = [s for s in own if s["kind"] == "static"]
    rate = [s for s in own if s["kind"] == "rate"]
    if not static:
        raise InputError(f"{origin}: no static segments for gyro axis {name}")
    if not any(s["true_rate_rps"] > 0 for s in rate) or not any(s["true_rate_rps"] < 0 for s in rate):
        raise InputError(f"{origin}: gyro axis {name} needs rate segments in both directions")
    # frequency grid
    if freq_points is None:
        temps = sorted({s["temp_c"] for s in segs})
        fc = np.sort(np.array([np.mean([s["f"][k] for s in segs if s["temp_c"] == T]) for T in temps]))
    else:
        f_all = np.array([s["f"][k] for s in own])
        fc = np.linspace(f_all.min(), f_all.max(), freq_points)
    if fc.size > 1 and np.any(np.diff(fc) <= 0):
        raise InputError(f"{origin}: gyro axis {name}: temperature plateaus with the same resonant frequency")
    rc = (np.array(sorted({abs(s["table_rate_rps"]) for s in rate})) if rate_grid_rps is None
          else np.asarray(rate_grid_rps, dtype=float))
    fs = np.array([s["f"][k] for s in static])
    us = np.array([s["u"][k] for s in static])
    ws = np.array([s["true_rate_rps"] for s in static])
    A = hat_basis(fc, fs)
    # pass 1: bias with a unit scale factor; pass 2: the static true rate (the Earth rate)
    # scaled by the fitted scale factor, u = b + w / mk
    mk_static = np.ones_like(ws)
    for _ in range(2):
        cs = us - ws / mk_static
        c = _lsq(A, cs, _second_difference(fc.size), reg)
        tabs, res_s = _fit_scale(fc, rc, c, rate, k, reg)
        Af, Ar = hat_basis(fc, fs), hat_basis(rc, np.abs(ws))
        A2 = (Af[:, :, None] * Ar[:, None, :]).reshape(len(ws), -1)
        mk_static = np.where(ws >= 0, A2 @ tabs[1.0].ravel(), A2 @ tabs[-1.0].ravel())
    res_b = cs - A @ c
    rs = np.concatenate(res_s)
    # standard errors of the segment means (white noise): how well each point is known
    se_b = np.array([s["u_std"][k] / np.sqrt(s["n"]) for s in static])
    se_s = np.array([s["u_std"][k] / np.sqrt(s["n"]) / abs(s["true_rate_rps"]) for s in rate])
    report = {"static_segments": float(len(static)), "rate_segments": float(len(rate)),
              "bias_rms_dph": float(np.sqrt(np.mean(res_b**2)) / DPH),
              "bias_max_dph": float(np.max(np.abs(res_b)) / DPH),
              "scale_rms_ppm": float(np.sqrt(np.mean(rs**2)) * 1e6),
              "scale_max_ppm": float(np.max(np.abs(rs)) * 1e6),
              "bias_stderr_dph": float(np.max(se_b) / DPH), "scale_stderr_ppm": float(np.max(se_s) * 1e6)}
    return AxisCalibration(fc, c, rc, tabs[1.0], tabs[-1.0]), report


def fit_gyro_calibration(imu: np.ndarray, segments: list[dict[str, Any]], *, settle_s: float = 1.0,
                         **options: Any) -> tuple[GyroCalibration, dict[str, dict[str, float]]]:
    """Fit the tables of all three axes from the whole ``/imu`` of a session (see
    :func:`fit_segment_means` for the options): ``(GyroCalibration, report per axis)``."""
    return fit_segment_means(segment_means(imu, segments, settle_s), **options)


def fit_segment_means(segs: list[dict[str, Any]], *, freq_points: int | None = None,
                      rate_grid_dps: list[float] | None = None, reg: float = 1e-6,
                      origin: str = "calibration", info: dict[str, str] | None = None,
                      ) -> tuple[GyroCalibration, dict[str, dict[str, float]]]:
    """Fit the tables of all three axes from segment means (:class:`SegmentAccumulator`).

    ``freq_points``: number of FC points (None: one per temperature plateau);
    ``rate_grid_dps``: the RC grid in deg/s (None: the table-rate magnitudes); ``reg`` the
    relative weight of the smoothing term.
    """
    if freq_points is not None and freq_points < 1:
        raise InputError(f"{origin}: --freq-points must be at least 1")
    if not segs:
        raise InputError(f"{origin}: no calibration segment holds data "
                         "(check the schedule against the /imu times)")
    rate_grid = None if rate_grid_dps is None else np.asarray(sorted(rate_grid_dps), dtype=float) * DPS
    axes, report = [], {}
    for k in range(3):
        ax, rep = _fit_axis(k, segs, freq_points, rate_grid, reg, origin)
        axes.append(ax)
        report[AXES[k]] = rep
    meta = dict(info or {})
    for name, rep in report.items():
        meta[f"residual_{name}"] = (f"bias rms {rep['bias_rms_dph']:.3f} deg/h max {rep['bias_max_dph']:.3f} "
                                    f"(point std error {rep['bias_stderr_dph']:.3f}); scale rms "
                                    f"{rep['scale_rms_ppm']:.1f} ppm max {rep['scale_max_ppm']:.1f} "
                                    f"(point std error {rep['scale_stderr_ppm']:.1f})")
    return GyroCalibration(axes, meta), report
