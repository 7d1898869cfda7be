"""The simulated GNSS receiver (MNP-M7 class): position and velocity with white and
time-correlated errors, latency, a configurable rate and natural dropouts.

Position error per NED axis = white noise (``pos_noise_h_m``, ``pos_noise_v_m``) plus a
first-order Gauss-Markov term (``pos_corr_sigma_m``, ``pos_corr_time_s``), the usual model of
the slowly varying ionosphere/troposphere/orbit residuals (Groves, 2nd ed., sec. 9.4 and
14.2.7); velocity error white (``vel_noise_mps``).  The reported ``pos_std_*`` fields are the
model's own 1-sigma totals.  ``latency_s``: the message is recorded that much after its time
of validity, so the recorded ``time_s`` runs late (a replay may compensate).  Dropouts
(tunnels, bridges): a Poisson process of ``dropout_rate_per_h`` with exponential durations of
mean ``dropout_mean_s``; their intervals go into the metadata.  Configuration: ``sensors.gnss``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.sim._kernels import radii_many
from kinsreplay.sim.noise import gauss_markov
from kinsreplay.sim.trajectory import Trajectory


def ned_offset_to_geodetic(lat: np.ndarray, h: np.ndarray,
                           d_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Small NED displacements (N, 3) m -> (dlat rad, dlon rad, dh m) at (lat, h)."""
    r = radii_many(np.ascontiguousarray(lat))
    return (d_ned[:, 0] / (r[:, 0] + h), d_ned[:, 1] / ((r[:, 1] + h) * np.cos(lat)), -d_ned[:, 2])


def draw_dropouts(rng: np.random.Generator, start_s: float, end_s: float, rate_per_h: float,
                  mean_s: float) -> list[tuple[float, float]]:
    """Dropout intervals (start, end) s: Poisson arrivals, exponential durations; overlapping
    ones merged."""
    n = rng.poisson(rate_per_h * (end_s - start_s) / 3600.0) if rate_per_h > 0 else 0
    starts = np.sort(rng.uniform(start_s, end_s, n))
    lengths = rng.exponential(mean_s, n)
    merged: list[tuple[float, float]] = []
    for a, d in zip(starts, lengths, strict=True):
        b = float(min(a + d, end_s))
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((float(a), b))
    return merged


def simulate_gnss(traj: Trajectory, config: dict[str, Any], rng: np.random.Generator,
                  perfect: bool = False) -> tuple[np.ndarray, dict[str, str]]:
    """``kins.GnssFix`` records over the trajectory and the drawn errors as metadata."""
    c = config["sensors"]["gnss"]
    rate = c["rate_hz"]
    latency = 0.0 if perfect else c["latency_s"]
    t_rec = np.arange(np.ceil((traj.start_s + latency) * rate), np.floor(traj.end_s * rate) + 1) / rate
    t_rec = t_rec[(t_rec - latency >= traj.start_s) & (t_rec <= traj.end_s)]
    drops = [] if perfect else draw_dropouts(rng, float(t_rec[0]), float(t_rec[-1]),
                                             c["dropout_rate_per_h"], c["dropout_mean_s"])
    keep = np.ones(t_rec.size, dtype=bool)
    for a, b in drops:
        keep &= ~((t_rec >= a) & (t_rec < b))
    st = traj.states(t_rec - latency)
    n = t_rec.size
    sig_white = np.array([c["pos_noise_h_m"], c["pos_noise_h_m"], c["pos_noise_v_m"]])
    sig_corr = np.full(3, c["pos_corr_sigma_m"])
    if perfect:
        d_pos = np.zeros((n, 3))
        d_vel = np.zeros((n, 3))
    else:
        d_pos = (sig_white * rng.standard_normal((n, 3))
                 + gauss_markov(rng, n, sig_corr, c["pos_corr_time_s"], 1.0 / rate, 3))
        d_vel = c["vel_noise_mps"] * rng.standard_normal((n, 3))
    dlat, dlon, dh = ned_offset_to_geodetic(st.lat, st.h, d_pos)
    rec = empty_records("/gnss", n)
    rec["time_s"] = t_rec
    rec["lat_rad"], rec["lon_rad"], rec["alt_m"] = st.lat + dlat, st.lon + dlon, st.h + dh
    v = st.v_ned + d_vel
    rec["vn_mps"], rec["ve_mps"], rec["vd_mps"] = v[:, 0], v[:, 1], v[:, 2]
    total = np.sqrt(sig_white**2 + sig_corr**2)
    rec["pos_std_n_m"], rec["pos_std_e_m"], rec["pos_std_d_m"] = total
    rec["vel_std_mps"] = c["vel_noise_mps"]
    # satellites in view change slowly; HDOP follows them
    sats = 10 + np.round(2.0 * np.sin(2 * np.pi * t_rec / 900.0) + np.sin(2 * np.pi * t_rec / 217.0))
    rec["num_sats"] = sats.astype(np.uint32)
    rec["hdop"] = np.round(9.0 / sats, 2)
    rec["fix_type"] = 1
    meta = {"gnss_rate_hz": f"{rate:.6g}", "gnss_latency_s": f"{latency:.6g}",
            "gnss_dropouts_s": ";".join(f"{a:.3f}-{b:.3f}" for a, b in drops),
            "gnss_epochs_dropped": str(int(np.count_nonzero(~keep)))}
    return rec[keep], meta
