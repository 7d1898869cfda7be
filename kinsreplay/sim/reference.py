"""The simulated MRK-32 reference receiver and the exact truth channel.

The MRK-32 (a certified GNSS attitude receiver; Kornilov et al., 2021) states its errors as
2 sigma: 1 m horizontal and 2 m vertical relative position, 20 arc-min heading and 40 arc-min
roll and pitch.  Each error is simulated with those 1-sigma totals, split between white noise
(``white_fraction`` of the variance) and a first-order Gauss-Markov part with correlation time
``corr_time_s`` (carrier-phase attitude errors are dominated by slowly varying multipath;
Groves, 2nd ed., sec. 10.2.5).  Velocity carries white noise ``vel_noise_mps``.
Configuration: ``sensors.reference``.  ``/truth`` is the same schema with no error at all.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.sim.gnss import ned_offset_to_geodetic
from kinsreplay.sim.noise import gauss_markov
from kinsreplay.sim.trajectory import Trajectory, TrajectoryStates

ARCMIN = math.pi / (180.0 * 60.0)


def truth_records(st: TrajectoryStates) -> np.ndarray:
    """``kins.Reference`` records of the exact states."""
    rec = empty_records("/truth", st.t.size)
    rec["time_s"] = st.t
    rec["lat_rad"], rec["lon_rad"], rec["alt_m"] = st.lat, st.lon, st.h
    rec["vn_mps"], rec["ve_mps"], rec["vd_mps"] = st.v_ned[:, 0], st.v_ned[:, 1], st.v_ned[:, 2]
    rec["roll_rad"], rec["pitch_rad"], rec["heading_rad"] = st.roll, st.pitch, st.heading
    return rec


def _mixed(rng: np.random.Generator, n: int, sigma: np.ndarray, white_fraction: float,
           tau_s: float, dt_s: float) -> np.ndarray:
    white = np.sqrt(white_fraction) * sigma * rng.standard_normal((n, sigma.size))
    corr = gauss_markov(rng, n, np.sqrt(1.0 - white_fraction) * sigma, tau_s, dt_s, sigma.size)
    return white + corr


def simulate_reference(traj: Trajectory, config: dict[str, Any], rng: np.random.Generator,
                       perfect: bool = False) -> tuple[np.ndarray, dict[str, str]]:
    """``/reference`` records (what the MRK-32 says) and the error model as metadata."""
    c = config["sensors"]["reference"]
    rate = c["rate_hz"]
    t = np.arange(np.ceil(traj.start_s * rate), np.floor(traj.end_s * rate) + 1) / rate
    st = traj.states(t)
    rec = truth_records(st)
    meta = {"reference_rate_hz": f"{rate:.6g}"}
    if perfect:
        return rec, meta
    n = t.size
    wf, tau = c["white_fraction"], c["corr_time_s"]
    sig_pos = np.array([c["pos_h_2sigma_m"], c["pos_h_2sigma_m"], c["pos_v_2sigma_m"]]) / 2.0 / np.sqrt(
        np.array([2.0, 2.0, 1.0]))  # horizontal 2-sigma is of the 2-D error: per axis / sqrt(2)
    sig_att = np.array([c["roll_pitch_2sigma_arcmin"], c["roll_pitch_2sigma_arcmin"],
                        c["heading_2sigma_arcmin"]]) / 2.0 * ARCMIN
    d_pos = _mixed(rng, n, sig_pos, wf, tau, 1.0 / rate)
    d_att = _mixed(rng, n, sig_att, wf, tau, 1.0 / rate)
    dlat, dlon, dh = ned_offset_to_geodetic(st.lat, st.h, d_pos)
    rec["lat_rad"] += dlat
    rec["lon_rad"] += dlon
    rec["alt_m"] += dh
    for name in ("vn_mps", "ve_mps", "vd_mps"):
        rec[name] += c["vel_noise_mps"] * rng.standard_normal(n)
    rec["roll_rad"] = np.angle(np.exp(1j * (rec["roll_rad"] + d_att[:, 0])))
    rec["pitch_rad"] = np.clip(rec["pitch_rad"] + d_att[:, 1], -np.pi / 2, np.pi / 2)
    rec["heading_rad"] = np.mod(rec["heading_rad"] + d_att[:, 2], 2 * np.pi)
    meta.update({"reference_pos_sigma_nedm": ",".join(f"{v:.6g}" for v in sig_pos),
                 "reference_att_sigma_rph_arcmin": ",".join(f"{v / ARCMIN:.6g}" for v in sig_att),
                 "reference_corr_time_s": f"{tau:.6g}", "reference_white_fraction": f"{wf:.6g}"})
    return rec, meta
