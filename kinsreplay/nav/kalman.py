"""The Kalman toolkit shared by every KINS fusion filter (numba-callable).

Discrete linear Kalman filtering in the numerically robust forms of Groves (2013), *Principles
of GNSS, Inertial, and Multisensor Integrated Navigation Systems*, 2nd ed., ch. 3 and 14, and
Titterton & Weston (2004), *Strapdown Inertial Navigation Technology*, ch. 12:

- covariance propagation ``P = Phi P Phi^T + Qd``, symmetrised;
- continuous-to-discrete conversion: :func:`discretize` is the *stated approximation* used on
  the hot path -- ``Phi = I + F dt + (F dt)^2 / 2`` and the trapezoidal process noise
  ``Qd = (Phi Qc Phi^T + Qc) dt / 2`` (Groves eq. 3.46 / 14.82 to second order); it agrees with
  the exact Van Loan construction (:func:`van_loan`, Python/scipy, used as the reference in
  the tests) to O((|F| dt)^3), i.e. to 1e-6 relative for the 50 ms propagation intervals the
  filters use;
- measurement update in the **Joseph form** ``P = (I-KH) P (I-KH)^T + K R K^T``, which keeps
  P symmetric positive semi-definite with a sub-optimal or rounded gain; for uncorrelated
  measurement noise the vector update is done as **sequential scalar updates** (no matrix
  inverse; exactly equivalent for diagonal R);
- **chi-square innovation gating**: the normalised innovation squared
  ``NIS = nu^T S^-1 nu`` with ``S = H P H^T + R`` is compared with the chi-square quantile of
  the measurement dimension (thresholds from :func:`gate_thresholds`); NIS is recorded per
  update and rejections are counted by the caller.

All matrices are float64 numpy arrays; functions marked ``@njit`` work inside other numba
kernels.  State and measurement units are whatever the calling filter uses (documented there).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def symmetrize(P: np.ndarray) -> None:
    """Replace P by (P + P^T) / 2 in place."""
    n = P.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            a = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = a
            P[j, i] = a


@njit(cache=True)
def sparse_left_multiply(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """``out = A @ B`` skipping the zero entries of ``A`` (error-state transition matrices are
    about 60 % zeros); ``out`` must not alias ``B``."""
    n, m = A.shape[0], B.shape[1]
    for i in range(n):
        for j in range(m):
            out[i, j] = 0.0
        for k in range(A.shape[1]):
            a = A[i, k]
            if a != 0.0:
                for j in range(m):
                    out[i, j] += a * B[k, j]


@njit(cache=True)
def discretize(F: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition matrix and process noise of ``x' = F x + w``, E[w w^T] = Qc delta(t).

    Second-order Taylor transition ``Phi = I + F dt + (F dt)^2/2`` and trapezoidal noise
    ``Qd = (Phi Qc Phi^T + Qc) dt / 2``.  ``Qc`` is the spectral density (units of the state
    squared per second).  Returns ``(Phi, Qd)``.  Products skip the zeros of F and Phi.
    """
    n = F.shape[0]
    Fdt = F * dt
    F2 = np.empty((n, n))
    sparse_left_multiply(Fdt, Fdt, F2)
    Phi = np.eye(n) + Fdt + 0.5 * F2
    T = np.empty((n, n))
    sparse_left_multiply(Phi, Qc, T)
    Qd = np.empty((n, n))
    sparse_left_multiply(Phi, np.ascontiguousarray(T.T), Qd)   # Phi (Phi Qc)^T = Phi Qc Phi^T (Qc symmetric)
    for i in range(n):
        for j in range(n):
            Qd[i, j] = 0.5 * dt * (Qd[i, j] + Qc[i, j])
    symmetrize(Qd)
    return Phi, Qd


@njit(cache=True)
def _nonzeros(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Row, column and value of the non-zero entries of A (row-major order) and their count."""
    n, m = A.shape
    rows = np.empty(n * m, dtype=np.int64)
    cols = np.empty(n * m, dtype=np.int64)
    vals = np.empty(n * m)
    c = 0
    for i in range(n):
        for j in range(m):
            v = A[i, j]
            if v != 0.0:
                rows[c] = i
                cols[c] = j
                vals[c] = v
                c += 1
    return rows, cols, vals, c


@njit(cache=True)
def discretize_diag(F: np.ndarray, qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`discretize` for a diagonal spectral density ``Qc = diag(qc)`` (the filters' case):
    the same ``Phi`` and ``Qd``, computed over the non-zero entries of F and Phi only."""
    n = F.shape[0]
    fr, fc, fv, nf = _nonzeros(F)
    rowptr = np.zeros(n + 1, dtype=np.int64)
    for e in range(nf):
        rowptr[fr[e] + 1] += 1
    for i in range(n):
        rowptr[i + 1] += rowptr[i]
    Phi = np.zeros((n, n))
    half = 0.5 * dt * dt
    for e in range(nf):
        i, k, a = fr[e], fc[e], fv[e]
        Phi[i, k] += a * dt
        ah = a * half                                  # + (F dt)^2 / 2 = row i of F times F
        for e2 in range(rowptr[k], rowptr[k + 1]):
            Phi[i, fc[e2]] += ah * fv[e2]
    for i in range(n):
        Phi[i, i] += 1.0
    # Qd = (Phi Qc Phi^T + Qc) dt / 2, column by column of Phi (only columns with q_k != 0)
    Qd = np.zeros((n, n))
    idx = np.empty(n, dtype=np.int64)
    for k in range(n):
        q = qc[k]
        if q == 0.0:
            continue
        c = 0
        for i in range(n):
            if Phi[i, k] != 0.0:
                idx[c] = i
                c += 1
        for a in range(c):
            i = idx[a]
            aq = Phi[i, k] * q
            for b in range(c):
                j = idx[b]
                Qd[i, j] += aq * Phi[j, k]
    for i in range(n):
        for j in range(n):
            Qd[i, j] *= 0.5 * dt
        Qd[i, i] += 0.5 * dt * qc[i]
    return Phi, Qd


def van_loan(F: np.ndarray, Qc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation by Van Loan's matrix exponential (Van Loan 1978; Groves eq. 3.43).

    Reference implementation (scipy ``expm``) for tests and off-line tuning; returns
    ``(Phi, Qd)`` with ``Qd = int_0^dt Phi(s) Qc Phi(s)^T ds``.
    """
    from scipy.linalg import expm

    n = F.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -F
    M[:n, n:] = Qc
    M[n:, n:] = F.T
    E = expm(M * dt)
    Phi = np.ascontiguousarray(E[n:, n:].T)
    Qd = Phi @ E[:n, n:]
    return Phi, np.ascontiguousarray(0.5 * (Qd + Qd.T))


@njit(cache=True)
def propagate(P: np.ndarray, Phi: np.ndarray, Qd: np.ndarray) -> None:
    """Covariance prediction ``P <- Phi P Phi^T + Qd`` in place (exactly symmetric), computed
    over the non-zero entries of Phi only."""
    n = P.shape[0]
    pr, pc, pv, npz = _nonzeros(Phi)
    T = np.zeros((n, n))                 # Phi P
    for e in range(npz):
        i, k, a = pr[e], pc[e], pv[e]
        for j in range(n):
            T[i, j] += a * P[k, j]
    U = np.zeros((n, n))                 # (Phi P) Phi^T
    for e in range(npz):
        j, k, a = pr[e], pc[e], pv[e]
        for i in range(n):
            U[i, j] += a * T[i, k]
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (U[i, j] + U[j, i]) + 0.5 * (Qd[i, j] + Qd[j, i])
            P[i, j] = v
            P[j, i] = v


@njit(cache=True)
def innovation_nis(P: np.ndarray, H: np.ndarray, R: np.ndarray, nu: np.ndarray) -> float:
    """Normalised innovation squared ``nu^T (H P H^T + R)^-1 nu`` (dimensionless)."""
    S = H @ P @ H.T + R
    return float(nu @ np.linalg.solve(S, nu))


@njit(cache=True)
def joseph_update(x: np.ndarray, P: np.ndarray, H: np.ndarray, R: np.ndarray, nu: np.ndarray) -> float:
    """Vector Kalman update in the Joseph form, in place; returns the NIS.

    ``nu`` is the innovation ``z - H x`` (already formed by the caller), ``R`` the full
    measurement covariance.  ``x <- x + K nu``; ``P <- (I-KH) P (I-KH)^T + K R K^T``.
    """
    S = H @ P @ H.T + R
    PHt = P @ H.T
    K = np.linalg.solve(S, PHt.T).T
    nis = float(nu @ np.linalg.solve(S, nu))
    x += K @ nu
    A = np.eye(P.shape[0]) - K @ H
    P[:, :] = A @ P @ A.T + K @ R @ K.T
    symmetrize(P)
    return nis


@njit(cache=True)
def scalar_update(x: np.ndarray, P: np.ndarray, h: np.ndarray, r: float, nu: float) -> float:
    """One scalar measurement update in the Joseph form, in place, O(n^2).

    ``h`` is the (n,) measurement row, ``r`` its noise variance, ``nu`` the innovation
    ``z - h x``.  Returns the scalar NIS ``nu^2 / (h P h^T + r)``.  With ``Ph = P h``,
    ``s = h P h^T + r`` and ``k = Ph / s``, the Joseph form reduces to
    ``P - k Ph^T - Ph k^T + s k k^T`` (equal to it for any k, exact for this one); it is
    evaluated on the upper triangle and mirrored, so P stays exactly symmetric.
    """
    n = P.shape[0]
    Ph = np.zeros(n)
    for j in range(n):
        hj = h[j]
        if hj != 0.0:
            for i in range(n):
                Ph[i] += P[i, j] * hj
    s = r
    for j in range(n):
        s += h[j] * Ph[j]
    if s <= 0.0:
        return np.inf
    k = Ph / s
    for i in range(n):
        x[i] += k[i] * nu
    for i in range(n):
        ki = k[i]
        pi = Ph[i]
        for j in range(i, n):
            v = P[i, j] - ki * Ph[j] - pi * k[j] + s * ki * k[j]
            P[i, j] = v
            P[j, i] = v
    return nu * nu / s


@njit(cache=True)
def solve_spd_small(S: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``S^-1 b`` for a small symmetric positive-definite S (Cholesky, no LAPACK call)."""
    m = S.shape[0]
    L = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            v = S[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = np.sqrt(v) if v > 0.0 else 1e-300
            else:
                L[i, j] = v / L[j, j]
    z = np.empty(m)
    for i in range(m):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * z[k]
        z[i] = v / L[i, i]
    out = np.empty(m)
    for i in range(m - 1, -1, -1):
        v = z[i]
        for k in range(i + 1, m):
            v -= L[k, i] * out[k]
        out[i] = v / L[i, i]
    return out


@njit(cache=True)
def sequential_update(x: np.ndarray, P: np.ndarray, H: np.ndarray, r: np.ndarray, nu: np.ndarray) -> None:
    """Vector update with diagonal noise ``diag(r)`` as ``len(r)`` scalar Joseph updates.

    ``nu`` is the innovation of the whole vector against the *prior* state; each scalar step
    re-forms its own innovation against the state updated so far (exactly equivalent to the
    vector update when R is diagonal).
    """
    x0 = x.copy()
    for i in range(H.shape[0]):
        nu_i = nu[i] - H[i] @ (x - x0)
        scalar_update(x, P, H[i].copy(), r[i], nu_i)


def gate_thresholds(probability: float, max_dim: int = 6) -> np.ndarray:
    """Chi-square gate per measurement dimension: ``out[d] = chi2.ppf(probability, d)``.

    Index 0 is unused (inf).  A measurement of dimension d is rejected when its NIS exceeds
    ``out[d]``; ``probability`` is the fraction of consistent measurements kept (e.g. 0.9999).
    """
    from scipy.special import chdtri  # inverse survival function of chi-square (light import)

    out = np.full(max_dim + 1, np.inf)
    for d in range(1, max_dim + 1):
        out[d] = chdtri(d, 1.0 - probability)
    return out


def nees(err: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared ``e^T P^-1 e`` per epoch: err (N,n), P (N,n,n)."""
    sol = np.linalg.solve(P, err[..., None])[..., 0]
    return np.einsum("ij,ij->i", err, sol)


def chi2_mean_bounds(dof: int, count: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided bounds of the average of ``count`` independent chi-square(dof) values.

    The sum of ``count`` values is chi-square with ``count * dof`` degrees of freedom (Bar-Shalom
    et al. 2001, sec. 5.4); returns the bounds of the average that contain it with ``probability``.
    """
    from scipy.special import chdtri

    tail = (1.0 - probability) / 2.0
    lo = chdtri(dof * count, 1.0 - tail) / count
    hi = chdtri(dof * count, tail) / count
    return float(lo), float(hi)
