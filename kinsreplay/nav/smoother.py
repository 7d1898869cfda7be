"""Rauch-Tung-Striebel fixed-interval smoother over the closed-loop error-state filter.

Rauch, Tung & Striebel (1965); Groves (2013) sec. 3.4.2; for the closed-loop (feedback)
error-state form the smoother runs on the error of the forward trajectory, as in Titterton &
Weston sec. 12.6 and pyins.

Forward pass (inside the filter kernel) stores, at every measurement epoch j and at least
every ``smoother_store_interval_s`` (so outages are bridged by stored epochs too):
``t_j``, the transition ``Phi_j`` from epoch j-1 (after feedback) to epoch j, the prior
covariance ``P_j^-``, the posterior ``P_j^+`` and the update ``x_j`` (the error of the forward
trajectory just before feedback; zero where nothing was measured).  That is
``3 * 23^2 + 24`` float64 = 12.9 kB per epoch (23 error states); a 1-hour recording with
10 Hz GNSS has about 36 000 epochs = **463 MB** on disk, written block by block to temporary
``.npy`` files, so the RAM held by the smoother is one block's share (about 1.1 MB per second
of recording at 10 Hz) during the forward pass and during the backward pass.

Backward pass (:func:`_backward_kernel`), with ``s_j`` the smoothed error of the forward
trajectory *after* the feedback at j (its value just before is ``s_j + x_j``)::

    s_last = 0,   Ps_last = P_last^+
    C_j    = P_j^+ Phi_{j+1}^T (P_{j+1}^-)^-1
    s_j    = C_j (s_{j+1} + x_{j+1})
    Ps_j   = P_j^+ + C_j (Ps_{j+1} - P_{j+1}^-) C_j^T

The smoothed solution at a forward solution epoch t between stored epochs j and j+1
(:meth:`RtsSmoother.apply`) corrects the forward record by the error interpolated linearly in
time between ``s_j`` (at t_j) and ``s_{j+1} + x_{j+1}`` (at t_{j+1}); its 1-sigma fields are
interpolated from ``Ps`` likewise.  Kept in RAM per epoch after the backward pass: 2 x 23 errors
and 24 variances (0.6 kB; 20 MB for the hour).

Resets of the forward trajectory outside the error model -- the in-motion heading alignment
and the end of a coasting (:mod:`kinsreplay.nav.init_motion`) -- end a segment: the recursion
drops what comes after each for the position, velocity and heading (the level and the sensor
errors carry on) and :meth:`RtsSmoother.apply` does not interpolate across it.  The
alignment's smoothed heading is carried back to the rows before it by rotating them about the
down axis (the gyros hold the heading relative to the alignment; 1-sigma grows with the
residual z-gyro bias over the time to it); rows of the coasting interval also get their
displacement from its start and their velocity rotated, and what that still misses at the
alignment bridged in quadratically in time.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from numba import njit

from kinsreplay.nav._error_state import ATT, BG, N_STATES, POS, VEL
from kinsreplay.nav.attitude import euler_to_quat, quat_from_rotvec, quat_mul, quat_normalize, quat_to_euler
from kinsreplay.nav.earth import radii

_N_VAR = N_STATES + 1  # diag of P + cov(psi_N, psi_E)


@njit(cache=True)
def _backward_kernel(phi: np.ndarray, pm: np.ndarray, pp: np.ndarray, x: np.ndarray,
                     restart: np.ndarray, s_next: np.ndarray, ps_next: np.ndarray,
                     phi_next: np.ndarray, pm_next: np.ndarray, x_next: np.ndarray, have_next: bool,
                     s_out: np.ndarray, var_out: np.ndarray) -> None:
    """Backward recursion over one stored block (epochs in time order, processed last to first).

    ``s_next``/``ps_next`` (in place) carry the smoothed error and covariance of the epoch after
    the block (``have_next`` False at the very end); ``phi_next``, ``pm_next``, ``x_next`` are
    that epoch's stored transition, prior and update.  ``restart[j]`` True: epoch j is the last
    one before a reset of the forward trajectory's position, velocity and heading, which the
    error model does not describe; those states get nothing from after it (their smoothed
    error and covariance gain are dropped), the level and the sensor errors carry on.
    Writes ``s_out`` (J, N_STATES) and ``var_out`` (J, 24).
    """
    J = phi.shape[0]
    n = N_STATES
    for jj in range(J):
        j = J - 1 - jj
        if have_next and restart[j]:
            for i in range(3):
                for idx in (POS + i, VEL + i):
                    s_next[idx] = 0.0
                    x_next[idx] = 0.0
                    for b in range(n):
                        ps_next[idx, b] = pm_next[idx, b]
                        ps_next[b, idx] = pm_next[b, idx]
            s_next[ATT + 2] = 0.0
            x_next[ATT + 2] = 0.0
            for b in range(n):
                ps_next[ATT + 2, b] = pm_next[ATT + 2, b]
                ps_next[b, ATT + 2] = pm_next[b, ATT + 2]
        if not have_next:
            s = np.zeros(n)
            Ps = pp[j].copy()
            have_next = True
        else:
            M = pm_next.copy()
            for i in range(n):
                if M[i, i] <= 0.0:
                    M[i, i] = 1.0
            A = phi_next @ pp[j]
            # C = P+ Phi^T (P-)^-1  ->  C^T = (P-)^-1 Phi P+
            Ct = np.linalg.solve(M, A)
            C = Ct.T
            s = C @ (s_next + x_next)
            Ps = pp[j] + C @ (ps_next - pm_next) @ Ct
            for a in range(n):
                for b in range(a + 1, n):
                    v = 0.5 * (Ps[a, b] + Ps[b, a])
                    Ps[a, b] = v
                    Ps[b, a] = v
        s_out[j] = s
        for i in range(n):
            var_out[j, i] = Ps[i, i]
        var_out[j, N_STATES] = Ps[ATT, ATT + 1]
        s_next[:] = s
        ps_next[:, :] = Ps
        phi_next[:, :] = phi[j]
        pm_next[:, :] = pm[j]
        x_next[:] = x[j]


@njit(cache=True)
def _apply_kernel(t: np.ndarray, sol: np.ndarray, te: np.ndarray, s_plus: np.ndarray,
                  s_minus: np.ndarray, var: np.ndarray, restart: np.ndarray, transfer: np.ndarray,
                  anchor: np.ndarray, out: np.ndarray) -> None:
    """Correct forward solution rows ``sol`` (N, 19: time, lat, lon, h, v(3), roll, pitch,
    heading, 9 sigmas) with the interpolated smoothed error; result in ``out``.

    ``restart`` (per stored epoch, from :func:`_backward_kernel`): no interpolation from the
    epoch before a reset of the forward trajectory to the one after.
    ``transfer`` = [t_coast, t_reset, delta, heading variance at the reset, index of the first
    stored epoch at or after t_reset, bridge gap N, E m] carries the in-motion heading
    alignment back to the rows before it (index -1: none); ``anchor`` = [set, lat, lon, h] (in
    place, kept across calls) is the smoothed position of the last row before the coasting.
    """
    J = te.shape[0]
    e = np.zeros(N_STATES)
    vv = np.zeros(_N_VAR)
    t_coast = transfer[0]
    t_reset = transfer[1]
    delta = transfer[2]
    jb = int(transfer[4])
    cd = math.cos(delta)
    sd = math.sin(delta)
    j = 0
    for k in range(t.shape[0]):
        tk = t[k]
        while j < J and te[j] <= tk:
            j += 1
        # epochs j-1 (<= tk) and j (> tk)
        pre = jb >= 0 and tk < t_reset
        if 0 < j < J and restart[j - 1]:
            # between the last epoch before a reset and the reset: no interpolation across it
            e[:] = s_plus[j - 1]
            vv[:] = var[j - 1]
        elif j == 0:
            e[:] = s_minus[0]
            vv[:] = var[0]
        elif j == J:
            e[:] = s_plus[J - 1]
            vv[:] = var[J - 1]
        else:
            w = (tk - te[j - 1]) / (te[j] - te[j - 1])
            e[:] = (1.0 - w) * s_plus[j - 1] + w * s_minus[j]
            vv[:] = (1.0 - w) * var[j - 1] + w * var[j]
        lat = sol[k, 1]
        h = sol[k, 3]
        RM, RN = radii(lat)
        out[k, 0] = tk
        out[k, 1] = lat - e[POS] / (RM + h)
        out[k, 2] = sol[k, 2] - e[POS + 1] / ((RN + h) * math.cos(lat))
        out[k, 3] = h + e[POS + 2]
        for i in range(3):
            out[k, 4 + i] = sol[k, 4 + i] - e[VEL + i]
        q = euler_to_quat(sol[k, 7], sol[k, 8], sol[k, 9])
        q = quat_normalize(quat_mul(quat_from_rotvec(-e[ATT:ATT + 3]), q))
        roll, pitch, head = quat_to_euler(q)
        out[k, 7] = roll
        out[k, 8] = pitch
        out[k, 9] = head
        for i in range(3):
            out[k, 10 + i] = math.sqrt(max(vv[POS + i], 0.0)) if math.isfinite(sol[k, 10 + i]) else np.nan
            out[k, 13 + i] = math.sqrt(max(vv[VEL + i], 0.0)) if math.isfinite(sol[k, 13 + i]) else np.nan
        ch = math.cos(head)
        sh = math.sin(head)
        var_r = ch * ch * vv[ATT] + 2.0 * ch * sh * vv[N_STATES] + sh * sh * vv[ATT + 1]
        var_p = sh * sh * vv[ATT] - 2.0 * ch * sh * vv[N_STATES] + ch * ch * vv[ATT + 1]
        out[k, 16] = math.sqrt(max(var_r, 0.0))
        out[k, 17] = math.sqrt(max(var_p, 0.0))
        out[k, 18] = math.sqrt(max(vv[ATT + 2], 0.0)) if math.isfinite(sol[k, 18]) else np.nan
        if pre:
            _transfer_back(out, k, tk, t_coast, t_reset, cd, sd, delta, transfer[3],
                           e[BG + 2] ** 2 + vv[BG + 2], transfer[5], transfer[6], anchor)


@njit(cache=True)
def _transfer_back(out: np.ndarray, k: int, tk: float, t_coast: float, t_reset: float, cd: float,
                   sd: float, delta: float, var_head: float, ms_bgz: float, gap_n: float, gap_e: float,
                   anchor: np.ndarray) -> None:
    """Row ``k`` lies before the in-motion heading alignment: rotate it by the alignment's
    heading change ``delta`` (rad) about the down axis.  The heading relative to the alignment
    comes from the gyros, so its variance is the alignment's plus, over the time to it, the
    mean square ``ms_bgz`` (rad^2/s^2) of the residual z-gyro bias the forward pass flew with
    (the smoothed residual squared plus its variance).  (Taking that residual out as well halved
    the error after a start without the b0 write-off, but tripled it on the shipped drive,
    whose write-off at standstill knows the z bias better than the smoother's estimate carried
    back from the motion, so it is not done.)  While coasting (``tk >= t_coast``) the
    displacement from the anchor (the last row before the coasting) and the velocity were
    dead-reckoned along the wrong heading and are rotated too, and what the rotated dead
    reckoning still misses at the alignment (``gap_n``, ``gap_e``, m) is bridged in with the
    square of the time since the coasting began (a constant acceleration error); before it the
    GNSS and the stillness held them and they stay."""
    dtr = t_reset - tk
    head = out[k, 9] + delta
    out[k, 9] = head - 2.0 * math.pi * math.floor(head / (2.0 * math.pi))
    out[k, 18] = math.sqrt(max(var_head, 0.0) + max(ms_bgz, 0.0) * dtr * dtr)
    if tk < t_coast or anchor[0] == 0.0:
        anchor[0] = 1.0
        anchor[1] = out[k, 1]
        anchor[2] = out[k, 2]
        anchor[3] = out[k, 3]
        return
    RM, RN = radii(anchor[1])
    dn = (out[k, 1] - anchor[1]) * (RM + anchor[3])
    de = (out[k, 2] - anchor[2]) * (RN + anchor[3]) * math.cos(anchor[1])
    span = t_reset - t_coast
    w = (tk - t_coast) / span if span > 0.0 else 1.0
    out[k, 1] = anchor[1] + (cd * dn - sd * de + w * w * gap_n) / (RM + anchor[3])
    out[k, 2] = anchor[2] + (sd * dn + cd * de + w * w * gap_e) / ((RN + anchor[3]) * math.cos(anchor[1]))
    vn = out[k, 4]
    ve = out[k, 5]
    dw = 2.0 * w / span if span > 0.0 else 0.0
    out[k, 4] = cd * vn - sd * ve + dw * gap_n
    out[k, 5] = sd * vn + cd * ve + dw * gap_e


_SOL_FIELDS = ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad",
               "pitch_rad", "heading_rad", "pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "vel_std_n_mps",
               "vel_std_e_mps", "vel_std_d_mps", "roll_std_rad", "pitch_std_rad", "heading_std_rad")


class RtsSmoother:
    """Collects the forward pass's epochs (spilled to temporary files), runs the backward pass,
    and corrects forward ``/nav/solution`` records.

    Use: :meth:`add_block` after each forward kernel call, :meth:`run_backward` once at the end,
    then :meth:`apply` on the forward solution records in time order, block by block.
    """

    def __init__(self) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="kins-rts-")
        self._blocks: list[tuple[Path, int]] = []
        self.epochs = 0
        self._te: np.ndarray | None = None
        self._s_plus: np.ndarray | None = None
        self._s_minus: np.ndarray | None = None
        self._var: np.ndarray | None = None
        self._t_coast = math.inf
        self._reset: tuple[float, float] | None = None   # (time s, heading change rad)
        self._transfer = np.array([math.inf, math.inf, 0.0, 0.0, -1.0, 0.0, 0.0])
        self._gap = np.zeros(2)
        self._anchor = np.zeros(4)
        self._breaks: list[float] = []
        self._restart = np.zeros(0, dtype=np.bool_)

    def note_coasting(self, t: float) -> None:
        """The forward filter began coasting at ``t`` (s): moving with the heading unknown."""
        if self._reset is None:
            self._t_coast = t

    def note_coasting_end(self, t: float) -> None:
        """Coasting ended at ``t`` (s) without the alignment: the forward filter put its
        position and velocity onto the fix, so the backward pass restarts there."""
        if self._reset is None:
            self._t_coast = math.inf
            self._breaks.append(t)

    def note_coasting_gap(self, north_m: float, east_m: float) -> None:
        """At the alignment that ended a coasting, the coasting's dead reckoning turned to the
        track missed the fix by (``north_m``, ``east_m``): :meth:`apply` bridges it."""
        self._gap[:] = (north_m, east_m)

    def note_heading_reset(self, t: float, change_rad: float) -> None:
        """The forward filter aligned its heading in motion at ``t`` (s), by ``change_rad``:
        the backward pass restarts there, and :meth:`apply` carries the alignment back."""
        if self._reset is None:
            self._reset = (t, change_rad)
            self._breaks.append(t)

    def add_block(self, t: np.ndarray, phi: np.ndarray, pm: np.ndarray, pp: np.ndarray,
                  x: np.ndarray) -> None:
        """Store one block's epochs (times s, Phi, P-, P+, x, as written by the kernel)."""
        if t.shape[0] == 0:
            return
        i = len(self._blocks)
        base = Path(self._dir.name) / f"b{i:06d}"
        base.mkdir()
        for name, arr in (("t", t), ("phi", phi), ("pm", pm), ("pp", pp), ("x", x)):
            np.save(base / f"{name}.npy", np.ascontiguousarray(arr))
        self._blocks.append((base, t.shape[0]))
        self.epochs += t.shape[0]

    def stored_bytes(self) -> int:
        """Bytes of forward-pass data stored for the backward pass."""
        return self.epochs * (3 * N_STATES * N_STATES + N_STATES + 1) * 8

    def run_backward(self) -> None:
        """The backward pass over every stored epoch (last block first)."""
        n = N_STATES
        J = self.epochs
        te = np.empty(J)
        s_plus = np.zeros((J, n))
        s_minus = np.zeros((J, n))
        var = np.zeros((J, _N_VAR))
        s_next = np.zeros(n)
        ps_next = np.zeros((n, n))
        phi_next = np.eye(n)
        pm_next = np.zeros((n, n))
        x_next = np.zeros(n)
        have = False
        end = J
        if self._blocks:
            te[:] = np.concatenate([np.load(base / "t.npy") for base, _count in self._blocks])
        # each reset of the forward trajectory ends a segment: the last stored epoch before it
        restart = np.zeros(J, dtype=np.bool_)
        for t_break in self._breaks:
            j = int(np.searchsorted(te, t_break, side="left"))
            if 0 < j < J:
                restart[j - 1] = True
        jb = int(np.searchsorted(te, self._reset[0], side="left")) if self._reset is not None else J
        for base, count in reversed(self._blocks):
            start = end - count
            load = {k: np.load(base / f"{k}.npy", mmap_mode="r") for k in ("phi", "pm", "pp", "x")}
            s_blk = np.zeros((count, n))
            v_blk = np.zeros((count, _N_VAR))
            _backward_kernel(np.asarray(load["phi"]), np.asarray(load["pm"]), np.asarray(load["pp"]),
                             np.asarray(load["x"]), restart[start:end], s_next, ps_next, phi_next,
                             pm_next, x_next, have, s_blk, v_blk)
            have = True
            s_plus[start:end] = s_blk
            s_minus[start:end] = s_blk + np.asarray(load["x"])
            var[start:end] = v_blk
            end = start
        self._te, self._s_plus, self._s_minus, self._var = te, s_plus, s_minus, var
        self._restart = restart
        if self._reset is not None and jb < J:
            # the heading the smoother gives the alignment epoch, carried back by the gyros
            t_reset, change = self._reset
            # the bridge closes on the smoothed position at the alignment, not on the fix
            gap = self._gap - s_minus[jb, POS:POS + 2] if math.isfinite(self._t_coast) else np.zeros(2)
            self._transfer[:] = (min(self._t_coast, t_reset), t_reset, change - s_minus[jb, ATT + 2],
                                 var[jb, ATT + 2], jb, gap[0], gap[1])
        self._dir.cleanup()
        self._blocks = []

    def apply(self, solution: np.ndarray) -> np.ndarray:
        """The smoothed copy of forward ``/nav/solution`` records (time order)."""
        if self._te is None:
            raise RuntimeError("run_backward() must run before apply()")
        out = solution.copy()
        if solution.shape[0] == 0 or self._te.shape[0] == 0:
            return out
        sol = np.column_stack([np.asarray(solution[f], dtype=float) for f in _SOL_FIELDS])
        res = np.empty_like(sol)
        _apply_kernel(np.ascontiguousarray(sol[:, 0]), sol, self._te, self._s_plus, self._s_minus,
                      self._var, self._restart, self._transfer, self._anchor, res)
        for i, f in enumerate(_SOL_FIELDS):
            out[f] = res[:, i]
        return out
