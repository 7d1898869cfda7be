"""Shared plumbing of the filter benchmarks (``benchmarks/filter_*.py``).

Data: engineer G's simulator (``kinsreplay.sim.recording.simulate``) -- the KINS sensor set of
``config_defaults/sensors.toml``: wave gyros with a 90 deg/h-class turn-on bias (drawn per
axis), 10 deg/h Gauss-Markov in-run bias, 0.3 deg/sqrt(h) ARW, 500 ppm scale factor (+ sign
asymmetry), 0.5 mrad misalignment and thermal bias through the resonator frequency;
accelerometers 1 mg bias, 0.05 m/s/sqrt(h) VRW, 200 ppm scale factor; GNSS 10 Hz with 1.5 m
horizontal / 3 m vertical white noise plus 0.3 m Gauss-Markov, 0.05 m/s velocity noise.
Errors are evaluated against ``/truth`` (50 Hz), not the MRK-32-like ``/reference``.

Initial state: B's stationary alignment (``kinsreplay.nav.alignment.align_stationary``) on the
static start when that module exists; otherwise (stated in the output) the truth at the end
of the static start with 0.1 deg level and 1 deg heading errors and no start-up gyro bias
write-off (the filter's initial gyro-bias sigma is then raised to 300 deg/h).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinsreplay import channels
from kinsreplay.nav.interfaces import InitialState

DEG = math.pi / 180.0


@dataclass
class Errors:
    t: np.ndarray
    north: np.ndarray
    east: np.ndarray
    down: np.ndarray
    hor: np.ndarray
    roll: np.ndarray      # deg
    pitch: np.ndarray     # deg
    heading: np.ndarray   # deg
    speed: np.ndarray     # true speed, m/s


def simulate(scenario: str, seed: int, duration_s: float | None, config: dict[str, Any]) -> Any:
    from kinsreplay.sim.recording import simulate as sim

    return sim(scenario, config, seed=seed, duration_s=duration_s)


def initial_state(rec: Any, config: dict[str, Any], window_s: float = 100.0) -> tuple[InitialState, str]:
    """The start of navigation and a sentence saying how it was obtained."""
    imu = rec.channels[channels.IMU]
    t0 = float(imu["time_s"][0])
    truth = rec.channels[channels.TRUTH]
    try:
        from kinsreplay.nav.alignment import align_stationary
    except ImportError:
        align_stationary = None
    if align_stationary is not None:
        sel = imu["time_s"] <= t0 + window_s
        mag = rec.channels.get(channels.MAG)
        mag = mag[mag["time_s"] <= t0 + window_s] if mag is not None else None
        tr = truth[0]
        init = align_stationary(imu[sel], mag, float(tr["lat_rad"]), float(tr["lon_rad"]), float(tr["alt_m"]),
                                config, date=rec.start_utc)
        return init, f"B's align_stationary over the first {window_s:g} s ({init.method})"
    k = int(np.searchsorted(truth["time_s"], t0 + window_s))
    tr = truth[k]
    from kinsreplay.nav.attitude import euler_to_quat

    q = euler_to_quat(float(tr["roll_rad"]) + 0.1 * DEG, float(tr["pitch_rad"]) - 0.1 * DEG,
                      float(tr["heading_rad"]) + 1.0 * DEG)
    init = InitialState(time_s=float(tr["time_s"]), lat_rad=float(tr["lat_rad"]),
                        lon_rad=float(tr["lon_rad"]), alt_m=float(tr["alt_m"]),
                        v_ned_mps=np.array([tr["vn_mps"], tr["ve_mps"], tr["vd_mps"]]), q_nb=q,
                        gyro_bias_rps=np.zeros(3), method="configured (benchmark: truth + errors)",
                        att_std_rad=np.array([0.2, 0.2, 2.0]) * DEG)
    config["ins_gnss"]["init_gyro_bias_std_dph"] = 300.0
    return init, ("truth at the end of the static start + 0.1 deg level / 1 deg heading errors "
                  "(nav.alignment not available); initial gyro-bias sigma 300 deg/h")


def run(mode: Any, rec: Any, start_s: float, block_s: float = 10.0,
        outages: list[tuple[float, float]] = (), with_air: bool = True) -> tuple[np.ndarray, list, float]:
    """Feed the recording to ``mode`` from ``start_s``; GNSS epochs inside ``outages`` (start,
    duration) are withheld.  Returns (forward /nav/solution, events, wall seconds of the mode)."""
    import time

    imu = rec.channels[channels.IMU]
    imu = imu[imu["time_s"] > start_s]
    gnss = rec.channels[channels.GNSS]
    keep = np.ones(len(gnss), bool)
    for a, d in outages:
        keep &= ~((gnss["time_s"] >= a) & (gnss["time_s"] < a + d))
    gnss = gnss[keep & (gnss["time_s"] > start_s)]
    air = rec.channels.get(channels.AIR) if with_air else None
    if air is not None:
        air = air[air["time_s"] > start_s]
    t = imu["time_s"]
    edges = np.arange(start_s, t[-1] + block_s, block_s)
    ii = np.searchsorted(t, edges, side="right")
    ig = np.searchsorted(gnss["time_s"], edges, side="right")
    ia = np.searchsorted(air["time_s"], edges, side="right") if air is not None else None
    sols, events = [], []
    wall = 0.0
    for b in range(len(edges) - 1):
        if ii[b] == ii[b + 1]:
            continue
        aids = {channels.GNSS: gnss[ig[b]:ig[b + 1]]}
        if air is not None:
            aids[channels.AIR] = air[ia[b]:ia[b + 1]]
        t0 = time.perf_counter()
        res = mode.step_block(imu[ii[b]:ii[b + 1]], aids)
        wall += time.perf_counter() - t0
        sols.append(res.records[channels.NAV_SOLUTION])
        events.extend(res.events)
    t0 = time.perf_counter()
    mode.finish()
    wall += time.perf_counter() - t0
    return np.concatenate(sols), events, wall


def smoothed(mode: Any, sol: np.ndarray, block: int = 100_000) -> np.ndarray:
    return np.concatenate([mode.smoothed(sol[i:i + block]) for i in range(0, len(sol), block)])


def errors(sol: np.ndarray, truth: np.ndarray) -> Errors:
    """Solution minus truth at the truth epochs (50 Hz) that coincide with solution epochs."""
    from kinsreplay.nav.earth import radii

    ts = sol["time_s"]
    idx = np.clip(np.searchsorted(ts, truth["time_s"] - 1e-6), 0, len(ts) - 1)
    ok = np.abs(ts[idx] - truth["time_s"]) < 1e-6
    s = sol[idx[ok]]
    tr = truth[ok]
    lat = np.asarray(tr["lat_rad"])
    rr = np.array([radii(x) for x in lat])
    north = (s["lat_rad"] - lat) * (rr[:, 0] + tr["alt_m"])
    east = (s["lon_rad"] - tr["lon_rad"]) * (rr[:, 1] + tr["alt_m"]) * np.cos(lat)
    down = -(s["alt_m"] - tr["alt_m"])

    def wrap(a: np.ndarray) -> np.ndarray:
        return ((a + math.pi) % (2 * math.pi) - math.pi) / DEG

    return Errors(t=np.asarray(tr["time_s"]), north=north, east=east, down=down, hor=np.hypot(north, east),
                  roll=wrap(s["roll_rad"] - tr["roll_rad"]), pitch=wrap(s["pitch_rad"] - tr["pitch_rad"]),
                  heading=wrap(s["heading_rad"] - tr["heading_rad"]),
                  speed=np.sqrt(tr["vn_mps"] ** 2 + tr["ve_mps"] ** 2 + tr["vd_mps"] ** 2))


def recovery_from_fixes_s(sigma_m: float, rate_hz: float, threshold_m: float, prob: float = 0.5) -> float:
    """Time after an outage by which averaging the fixes *alone* puts the horizontal error
    within ``threshold_m`` with probability ``prob``: an offset estimated from N fixes of white
    noise ``sigma_m`` per axis, with no prior, has sigma / sqrt(N) per axis (the INS carries the
    relative motion), and a 2-D Gaussian of that sigma is within r with probability
    1 - exp(-r^2 / (2 sigma_N^2)) (Rayleigh); N / ``rate_hz`` s.  A filter also has its own
    prior from before the outage, so it can be faster when that prior is good, but this is the
    scale of re-learning an offset the INS does not know."""
    n = sigma_m**2 * (-2.0 * math.log(1.0 - prob)) / threshold_m**2
    return float(n / rate_hz)


def recovery_s(t: np.ndarray, err: np.ndarray, outage_end: float, threshold: float,
               hold_s: float = 5.0) -> float:
    """Seconds after ``outage_end`` until |err| is within ``threshold`` and stays there ``hold_s``
    (the DESIGN.md definition); NaN if never."""
    sel = t >= outage_end
    tt, ee = t[sel], np.abs(err[sel])
    bad = ee > threshold
    for i in range(len(tt)):
        if bad[i]:
            continue
        j = np.searchsorted(tt, tt[i] + hold_s)
        if j >= len(tt):
            return float("nan")
        if not bad[i:j].any():
            return float(tt[i] - outage_end)
    return float("nan")
