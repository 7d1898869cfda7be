"""The simulated quartz pressure-and-temperature transducers (PDTK): static and total pressure
and the total air temperature from the true altitude and the true airspeed.

* Static pressure at the true geopotential height H above mean sea level (ellipsoidal height
  minus ``simulation.geoid_undulation_m``).  On a standard day it is the standard atmosphere
  (GOST 4401-81, :mod:`kinsreplay.nav.atmosphere`) at H.  On the configured non-standard day
  (sea-level pressure ``sea_level_pressure_pa``, air temperature T_std(H) +
  ``sea_level_temp_offset_k``) the hydrostatic equation dp/dH = -p g0 / (R T(H)) is integrated
  as the pressure altitude H_p of the day, dH_p/dH = T_std(H_p) / T(H) from
  H_p(0) = H_p(QNH) (Picard iteration on a 2 m grid, then p = p_std(H_p)): warm air makes the
  pressure fall more slowly with height, as the air data computer's temperature correction
  assumes.
* Total pressure (flight only; the car has no pitot): Pt = Ps (Pt/Ps)(M) with the Mach number
  M = TAS / a(T) (:func:`kinsreplay.nav.airdata.total_pressure`: isentropic below M = 1,
  Rayleigh pitot above), TAS = |v - wind| from the truth.  Total temperature
  T_t = T_s (1 + r (kappa - 1)/2 M^2) with the probe recovery factor r of ``airdata``.
* Transducer errors (``sensors.air``): a first-order lag of the pressure lines (exact
  discretisation at the IMU rate before sampling), a constant bias drawn once, white noise,
  rounding to the output resolution ``resolution_pa`` (temperature: 2^-10 K).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.nav import atmosphere as atm
from kinsreplay.nav.airdata import total_pressure
from kinsreplay.sim.noise import first_order_lag, quantize
from kinsreplay.sim.trajectory import TrajectoryStates


def static_pressure(H: np.ndarray, qnh_pa: float, temp_offset_k: float) -> np.ndarray:
    """Static pressure (Pa) at true geopotential heights ``H`` (m) on a day with sea-level
    pressure ``qnh_pa`` and air temperature T_std(H) + ``temp_offset_k`` (K)."""
    H = np.asarray(H, dtype=float)
    if qnh_pa == atm.P0 and temp_offset_k == 0.0:
        return atm.pressure(H)
    lo = min(0.0, float(np.min(H))) - 10.0
    hi = max(0.0, float(np.max(H))) + 10.0
    grid = np.linspace(lo, hi, int(np.ceil((hi - lo) / 2.0)) + 1)
    i0 = int(np.argmin(np.abs(grid)))
    grid -= grid[i0]                                # put a node at H = 0 exactly
    t_day = atm.temperature(grid) + temp_offset_k
    hp0 = float(atm.pressure_altitude(qnh_pa))
    hp = hp0 + grid
    for _ in range(12):
        f = atm.temperature(hp) / t_day
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(grid))])
        new = hp0 + cum - cum[i0]
        done = np.max(np.abs(new - hp)) < 1e-9
        hp = new
        if done:
            break
    return atm.pressure(np.interp(H, grid, hp))


def true_air(dense: TrajectoryStates, config: dict[str, Any],
             pitot: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact static pressure (Pa), total pressure (Pa, NaN without pitot) and total air
    temperature (K) at the truth samples ``dense``."""
    sim = config["simulation"]
    H = atm.geometric_to_geopotential(dense.h - sim["geoid_undulation_m"])
    p_s = static_pressure(H, sim["sea_level_pressure_pa"], sim["sea_level_temp_offset_k"])
    t_s = atm.temperature(H) + sim["sea_level_temp_offset_k"]
    mach = dense.tas_mps / atm.speed_of_sound(t_s)
    r = config["airdata"]["recovery_factor"] if "airdata" in config else 1.0
    t_t = t_s * (1.0 + r * 0.5 * (atm.KAPPA - 1.0) * mach**2)
    p_t = total_pressure(mach, p_s) if pitot else np.full_like(p_s, np.nan)
    return p_s, p_t, t_t


def simulate_air(dense: TrajectoryStates, step: int, config: dict[str, Any], pitot: bool,
                 rng: np.random.Generator, perfect: bool = False) -> tuple[np.ndarray, dict[str, str]]:
    """``kins.AirData`` records at every ``step``-th sample of ``dense`` and the drawn errors."""
    c = config["sensors"]["air"]
    p_s, p_t, t_t = true_air(dense, config, pitot)
    dt = float(np.mean(np.diff(dense.t)))
    idx = np.arange(0, dense.t.size, step)
    rec = empty_records("/air", idx.size)
    rec["time_s"] = dense.t[idx]
    meta: dict[str, str] = {"air_pitot": str(pitot).lower()}
    if perfect:
        rec["p_static_pa"], rec["p_total_pa"], rec["t_air_k"] = p_s[idx], p_t[idx], t_t[idx]
        return rec, meta
    bias_s = c["static_bias_pa"] * rng.standard_normal()
    bias_t = c["total_bias_pa"] * rng.standard_normal()
    n = idx.size
    static_noise = c["static_noise_pa"] * rng.standard_normal(n)
    p_meas = first_order_lag(p_s, c["lag_s"], dt)[idx] + bias_s + static_noise
    rec["p_static_pa"] = quantize(p_meas, c["resolution_pa"])
    total_noise = c["total_noise_pa"] * rng.standard_normal(n)
    if pitot:
        rec["p_total_pa"] = quantize(first_order_lag(p_t, c["lag_s"], dt)[idx] + bias_t + total_noise,
                                     c["resolution_pa"])
    rec["t_air_k"] = quantize(t_t[idx] + c["temp_noise_k"] * rng.standard_normal(n), 2.0**-10)
    meta.update({"air_static_bias_pa": f"{bias_s:.6g}", "air_total_bias_pa": f"{bias_t:.6g}",
                 "air_lag_s": f"{c['lag_s']:.6g}"})
    return rec, meta
