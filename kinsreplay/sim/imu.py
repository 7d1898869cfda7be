"""The simulated KINS inertial block: exact increments from the truth, then the sensor errors.

The perfect increments over each 200 Hz tick come from the navigation core's inverse
mechanization (:func:`kinsreplay.nav.strapdown.increments_from_trajectory`), so a perfect IMU
replayed through :func:`kinsreplay.nav.strapdown.integrate` reproduces the truth.  Errors:

* gyros: the wave-gyro model of :mod:`kinsreplay.sim.gyro_model` (bias of the 90 deg/h class
  with its temperature dependence observed through the resonant frequency f, scale factor and
  its sign asymmetry, misalignment, in-run Gauss-Markov bias, angle random walk);
* accelerometers (AT1104-50 class; Groves, 2nd ed., sec. 4.4.6, eq. 4.16):
  ``f_meas = (I + S + M) f + b_0 + b_GM(t) + w``, with S diagonal scale-factor errors, M the
  cross-axis misalignment, b_0 the turn-on bias, b_GM a first-order Gauss-Markov in-run bias,
  w white noise of density VRW (sigma VRW / sqrt(dt) per sample on the mean specific force);
* outputs rounded to the converters' binary resolution (``resolution_*`` keys);
* the block's temperature warms up exponentially from ambient (``simulation.thermal``).

Records are ``kins.Imu``: mean rate (rad/s) and specific force (m/s^2) over (t - dt, t], FRD,
resonator frequencies (Hz), temperature (K).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.nav.strapdown import increments_from_trajectory
from kinsreplay.sim.gyro_model import DPH, WaveGyroModel
from kinsreplay.sim.noise import gauss_markov, quantize
from kinsreplay.sim.trajectory import TrajectoryStates

MG = 9.80665e-3  #: one milli-g in m/s^2
KELVIN = 273.15


def block_temperature_c(t: np.ndarray, thermal: dict[str, Any]) -> np.ndarray:
    """Temperature of the inertial block, degC: ambient + rise (1 - exp(-t / tau))."""
    rise = 1.0 - np.exp(-np.asarray(t) / thermal["warmup_tau_s"])
    return thermal["ambient_c"] + thermal["warmup_rise_c"] * rise


class AccelerometerModel:
    """Accelerometer triad errors (``sensors.accel`` section), drawn once from ``rng``."""

    def __init__(self, c: dict[str, Any], rng: np.random.Generator) -> None:
        self.rng = rng
        self.bias_mps2 = c["bias_mg"] * MG * rng.standard_normal(3)
        self.scale = c["scale_factor_ppm"] * 1e-6 * rng.standard_normal(3)
        mis = c["misalignment_mrad"] * 1e-3 * rng.standard_normal((3, 3))
        np.fill_diagonal(mis, 0.0)
        self.misalignment = mis
        self.gm_sigma = c["bias_instability_mg"] * MG
        self.gm_tau_s = c["bias_corr_time_s"]
        self.vrw = c["vrw_mpsh"] / 60.0  # m/s/sqrt(s)

    @property
    def matrix(self) -> np.ndarray:
        """I + S + M: true specific force -> sensed, before bias."""
        return np.eye(3) + np.diag(self.scale) + self.misalignment

    def measure(self, f_true: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Measured specific force (N, 3) m/s^2 and the in-run bias process (N, 3) m/s^2."""
        n = f_true.shape[0]
        gm = gauss_markov(self.rng, n, self.gm_sigma, self.gm_tau_s, dt, 3)
        white = self.vrw / np.sqrt(dt) * self.rng.standard_normal((n, 3))
        return f_true @ self.matrix.T + self.bias_mps2 + gm + white, gm


def simulate_imu(truth: TrajectoryStates, config: dict[str, Any],
                 rngs: tuple[np.random.Generator, np.random.Generator],
                 perfect: bool = False) -> tuple[np.ndarray, dict[str, str]]:
    """``kins.Imu`` records for the intervals between consecutive truth samples (at the IMU
    rate) and the drawn errors as metadata strings.  ``perfect``: no sensor errors."""
    dtheta, dv = increments_from_trajectory(truth.t, truth.q_nb, truth.v_ned, truth.lat,
                                            truth.lon, truth.h)
    dt_arr = np.diff(truth.t)
    dt = float(np.mean(dt_arr))
    omega = dtheta / dt_arr[:, None]
    force = dv / dt_arr[:, None]
    t_end = truth.t[1:]
    temp_c = block_temperature_c(t_end, config["simulation"]["thermal"])
    rec = empty_records("/imu", t_end.size)
    rec["time_s"] = t_end
    rec["dt_s"] = dt_arr
    rec["temp_k"] = temp_c + KELVIN
    meta: dict[str, str] = {"perfect": str(perfect).lower(), "rate_hz": f"{1.0 / dt:.6g}"}
    if perfect:
        gyro, acc = omega, force
    else:
        gmodel = WaveGyroModel(config["sensors"]["gyro"], rngs[0])
        gc, ac = config["sensors"]["gyro"], config["sensors"]["accel"]
        gyro, freq = gmodel.measure(omega, temp_c, dt_arr)
        gyro = quantize(gyro, gc["resolution_rps"])
        freq = quantize(freq, gc["freq_resolution_hz"])
        for i, ax in enumerate("xyz"):
            rec[f"gyro_freq_{ax}"] = freq[:, i]
        rec["temp_k"] = quantize(rec["temp_k"], gc["temp_resolution_k"])
        amodel = AccelerometerModel(ac, rngs[1])
        acc, _ = amodel.measure(force, dt)
        acc = quantize(acc, ac["resolution_mps2"])
        meta.update(_gyro_metadata(gmodel, temp_c[0]))
        meta.update(_accel_metadata(amodel))
    for i, ax in enumerate("xyz"):
        rec[f"gyro_{ax}"] = gyro[:, i]
        rec[f"acc_{ax}"] = acc[:, i]
    meta["temp_start_c"] = f"{temp_c[0]:.3f}"
    meta["temp_end_c"] = f"{temp_c[-1]:.3f}"
    return rec, meta


def _vec(x: np.ndarray, scale: float = 1.0) -> str:
    return ",".join(f"{v * scale:.9g}" for v in np.ravel(x))


def _gyro_metadata(g: WaveGyroModel, temp0_c: float) -> dict[str, str]:
    b0 = g.bias_rps(np.array([temp0_c]))[0]
    return {
        "gyro_bias_at_start_dph": _vec(b0, 1.0 / DPH),
        "gyro_bias_unit_dph": _vec(g.bias_unit_rps, 1.0 / DPH),
        "gyro_bias_run_dph": _vec(g.bias_run_rps, 1.0 / DPH),
        "gyro_bias_temp_dph_per_c": _vec(g.s1, 1.0 / DPH),
        "gyro_bias_temp_quad_dph_per_c2": _vec(g.s2, 1.0 / DPH),
        "gyro_bias_temp_cubic_dph_per_c3": _vec(g.s3, 1.0 / DPH),
        "gyro_scale_error_ppm": _vec(g.e0, 1e6),
        "gyro_scale_temp_ppm_per_c": _vec(g.p1, 1e6),
        "gyro_scale_temp_quad_ppm_per_c2": _vec(g.p2, 1e6),
        "gyro_scale_asymmetry_ppm": _vec(g.asym, 1e6),
        "gyro_scale_nonlinearity_ppm": _vec(g.nonlin, 1e6),
        "gyro_freq_temp_hz_per_c": _vec(g.k1_hz_per_c),
        "gyro_freq_temp_quad_hz_per_c2": _vec(g.k2_hz_per_c2),
        "gyro_misalignment_mrad": _vec(g.misalignment, 1e3),
        "gyro_f0_hz": _vec(g.f0_hz),
        "gyro_arw_dpsh": f"{g.arw_rps_rthz * 60.0 * 180.0 / np.pi:.9g}",
        "gyro_bias_instability_dph": f"{g.gm_sigma_rps / DPH:.9g}",
        "gyro_bias_corr_time_s": f"{g.gm_tau_s:.9g}",
    }


def _accel_metadata(a: AccelerometerModel) -> dict[str, str]:
    return {
        "accel_bias_mg": _vec(a.bias_mps2, 1.0 / MG),
        "accel_scale_error_ppm": _vec(a.scale, 1e6),
        "accel_misalignment_mrad": _vec(a.misalignment, 1e3),
        "accel_vrw_mpsh": f"{a.vrw * 60.0:.9g}",
        "accel_bias_instability_mg": f"{a.gm_sigma / MG:.9g}",
        "accel_bias_corr_time_s": f"{a.gm_tau_s:.9g}",
    }
