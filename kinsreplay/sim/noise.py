"""Random processes of the sensor error models: first-order Gauss-Markov sequences and the
exact discretisation of a first-order lag.

A first-order Gauss-Markov process x' = -x / tau + w with stationary standard deviation sigma
sampled every dt is x_k = phi x_{k-1} + sqrt(1 - phi^2) sigma n_k with phi = exp(-dt / tau)
and n_k ~ N(0, 1) (Groves, 2nd ed., sec. 14.2.2 and app. J; Gelb, *Applied Optimal
Estimation*, sec. 3.8).  It starts from its stationary distribution.  A first-order lag
y' = (u - y) / tau driven by a piecewise-constant u is y_k = phi y_{k-1} + (1 - phi) u_k,
started settled at u_0.  Both recursions run in scipy's compiled ``lfilter``.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter


def gauss_markov(rng: np.random.Generator, n: int, sigma: float | np.ndarray, tau_s: float,
                 dt_s: float, dims: int = 1) -> np.ndarray:
    """(n, dims) samples of a stationary first-order Gauss-Markov process (units of sigma)."""
    sigma = np.broadcast_to(np.asarray(sigma, dtype=float), (dims,))
    if n == 0:
        return np.zeros((0, dims))
    phi = float(np.exp(-dt_s / tau_s)) if tau_s > 0 else 0.0
    x0 = rng.standard_normal(dims)
    drive = np.sqrt(1.0 - phi**2) * rng.standard_normal((n, dims))
    out = np.empty((n, dims))
    for k in range(dims):
        # x_0 = x0 ~ N(0, 1) (stationary); x_i = phi x_{i-1} + drive_i for i >= 1
        seq, _ = lfilter([1.0], [1.0, -phi], drive[1:, k], zi=[phi * x0[k]])
        out[0, k] = x0[k]
        out[1:, k] = seq
    return out * sigma


def first_order_lag(u: np.ndarray, tau_s: float, dt_s: float) -> np.ndarray:
    """Exact discrete first-order lag of ``u`` (n,) with time constant ``tau_s`` (settled start)."""
    u = np.asarray(u, dtype=float)
    if tau_s <= 0.0 or u.size == 0:
        return u.copy()
    phi = float(np.exp(-dt_s / tau_s))
    y, _ = lfilter([1.0 - phi], [1.0, -phi], u, zi=[phi * u[0]])
    return y


def quantize(x: np.ndarray, resolution: float) -> np.ndarray:
    """``x`` rounded to a multiple of the binary LSB nearest to ``resolution`` (same units);
    ``resolution <= 0`` leaves it unchanged.  A power-of-two LSB keeps the values' low mantissa
    bits zero, as a converter's output is, so recordings compress well."""
    if resolution <= 0.0:
        return np.asarray(x, dtype=float)
    lsb = float(np.ldexp(1.0, int(np.round(np.log2(resolution)))))
    return np.round(np.asarray(x, dtype=float) / lsb) * lsb
