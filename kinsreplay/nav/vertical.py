"""Vertical speed from an altitude stream: a tracking loop with stated lag and noise.

A fixed-gain (steady-state) tracking filter of the altitude h, the vertical speed v (up
positive) and, in the third-order form, the vertical acceleration a.  In continuous time,
with the measured altitude h_m and an optional external vertical acceleration a_ext (e.g.
from the accelerometers, which turns the loop into the classic baro-inertial complementary
filter of the vertical channel; Titterton & Weston, Strapdown Inertial Navigation
Technology, 2nd ed., sec. 10.6; Groves, 2nd ed., sec. 6.2):

    dh/dt = v + k1 (h_m - h)
    dv/dt = a + a_ext + k2 (h_m - h)
    da/dt =          k3 (h_m - h)                (third order only)

Gains from the bandwidth omega (rad/s) and damping zeta:
    order 2:  k1 = 2 zeta omega,        k2 = omega^2,                 k3 = 0
    order 3:  k1 = (2 zeta + 1) omega,  k2 = (2 zeta + 1) omega^2,    k3 = omega^3
(poles of s^2 + 2 zeta omega s + omega^2, times (s + omega) for order 3).

Stated properties (see :meth:`VerticalSpeedFilter.lag_s` and
:meth:`VerticalSpeedFilter.noise_std`):
  * order 2 tracks a constant climb with no error; under a constant vertical acceleration
    A (not given as a_ext) the speed lags by A * 2 zeta / omega;
  * order 3 tracks a constant acceleration with no error; under a constant jerk J the
    speed lags by J * (2 zeta + 1) / omega^2;
  * white altitude noise sigma_h at sample interval dt gives a speed noise
    sigma_v = sigma_h sqrt(dt * P_vv), P the steady-state covariance of the loop driven by
    unit-PSD white noise (continuous Lyapunov equation); for order 2 this is
    sigma_h sqrt(dt omega^3 / (4 zeta)).

The per-sample loop runs in the compiled kernel ``nav/_airdata_kernels.vertical_filter_run``.
"""

from __future__ import annotations

import numpy as np

from kinsreplay.nav._airdata_kernels import vertical_filter_run


class VerticalSpeedFilter:
    """Altitude -> (filtered altitude, vertical speed, vertical acceleration), stateful across blocks.

    ``bandwidth_rad_s`` omega, ``damping`` zeta, ``order`` 2 or 3, ``reset_gap_s``: a restart
    after that long without a valid sample.  Units: s, m, m/s, m/s^2, up positive.
    """

    def __init__(self, bandwidth_rad_s: float, damping: float = 0.7071, order: int = 2,
                 reset_gap_s: float = 5.0) -> None:
        if order not in (2, 3):
            raise ValueError(f"vertical filter order must be 2 or 3, got {order}")
        if not bandwidth_rad_s > 0.0 or not damping > 0.0:
            raise ValueError("vertical filter bandwidth and damping must be positive")
        self.omega = float(bandwidth_rad_s)
        self.zeta = float(damping)
        self.order = order
        self.reset_gap_s = float(reset_gap_s)
        w, z = self.omega, self.zeta
        if order == 2:
            self.gains = np.array([2.0 * z * w, w * w, 0.0])
        else:
            self.gains = np.array([(2.0 * z + 1.0) * w, (2.0 * z + 1.0) * w * w, w**3])
        self.state = np.zeros(6)
        self.restarts = 0

    def process(self, t: np.ndarray, h: np.ndarray, valid: np.ndarray | None = None,
                accel_up: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filter one block: times ``t`` (s, increasing), altitudes ``h`` (m); ``valid`` mask;
        ``accel_up`` external vertical acceleration (m/s^2, up positive) or None.
        Returns ``(h_filtered, v_up, a_up)`` arrays of the block's length."""
        t = np.ascontiguousarray(t, dtype=float)
        h = np.ascontiguousarray(h, dtype=float)
        n = t.shape[0]
        ok = np.ones(n, dtype=np.bool_) if valid is None else np.ascontiguousarray(valid, dtype=np.bool_)
        ext = np.full(n, np.nan) if accel_up is None else np.ascontiguousarray(accel_up, dtype=float)
        h_out = np.empty(n)
        v_out = np.empty(n)
        a_out = np.empty(n)
        self.restarts += vertical_filter_run(self.state, t, h, ok, ext, self.gains, self.reset_gap_s,
                                             h_out, v_out, a_out)
        return h_out, v_out, a_out

    def lag_s(self) -> float:
        """Speed lag per unit input: s (order 2: error = A * lag), s^2 (order 3: error = J * lag)."""
        if self.order == 2:
            return 2.0 * self.zeta / self.omega
        return (2.0 * self.zeta + 1.0) / self.omega**2

    def noise_std(self, sigma_h_m: float, dt_s: float) -> float:
        """Steady-state 1-sigma speed noise (m/s) for white altitude noise sigma_h at interval dt."""
        from scipy.linalg import solve_continuous_lyapunov

        k1, k2, k3 = self.gains
        if self.order == 2:
            A = np.array([[-k1, 1.0], [-k2, 0.0]])
            B = np.array([[k1], [k2]])
        else:
            A = np.array([[-k1, 1.0, 0.0], [-k2, 0.0, 1.0], [-k3, 0.0, 0.0]])
            B = np.array([[k1], [k2], [k3]])
        P = solve_continuous_lyapunov(A, -B @ B.T)
        return float(sigma_h_m * np.sqrt(dt_s * P[1, 1]))
