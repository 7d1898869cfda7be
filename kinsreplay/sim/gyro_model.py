"""Error model of the KINS solid-state wave gyros (DUS VTG-1, hemispherical-resonator family).

Each single-axis gyro reports its angular rate and the resonant frequency ``f`` of its metal
cylindrical resonator (Kornilov et al., Trudy MAI 117, 2021; ../shared/paper/DIGEST.md).  ``f``
tracks the resonator temperature, and the zero signal (bias) and the scale factor follow the
resonator's state, so the calibration tables of the paper's Algorithm 1 are written in ``f``.
The error model follows the usual gyro error budget of Titterton & Weston (Strapdown Inertial
Navigation Technology, 2nd ed., ch. 4 and 8) and Groves (Principles of GNSS, Inertial and
Multisensor Integrated Navigation Systems, 2nd ed., sec. 4.4), with the thermal terms made
deliberately nonlinear so that piecewise-linear tables are a real approximation:

    dT      = T - 20 degC                                  (T: resonator temperature, degC)
    f(T)    = f0_axis + k1 dT + k2 dT^2                    (Hz; k1 < 0, monotonic over -55..+60 degC)
    b(T)    = b_unit + b_run + s1 dT + s2 dT^2 + s3 dT^3   (rad/s)
    e(T, w) = e0 + p1 dT + p2 dT^2 + sign(w) a/2 + n (|w|/range)^2     (scale-factor error)
    u       = (1 + e) (w + M w_cross) + b + x_GM + ARW noise          (measured rate, rad/s)

per axis, body frame FRD, SI units (rad/s, Hz).  ``b_unit``, ``e0``, ``s1..s3``, ``p1, p2``,
``a``, the misalignment ``M`` and the resonator's ``f0_axis`` are drawn once per unit (the
``rng`` given to the constructor); ``b_run`` is the power-on (run-to-run) bias, drawn again by
:meth:`WaveGyroModel.power_on`; ``x_GM`` is a first-order Gauss-Markov in-run bias and the
white noise is the angle random walk.  The measured frequency carries white noise.  The state
of the Gauss-Markov process is kept between calls of :meth:`WaveGyroModel.measure`, so a long
record may be simulated in chunks.

Parameters come from the ``[gyro]`` section of ``config_defaults/sensors.toml``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.signal import lfilter

DPH = np.pi / 180.0 / 3600.0          #: 1 deg/h in rad/s
PPM = 1e-6
T_REF_C = 20.0                         #: temperature at which f = nominal_freq_hz


class WaveGyroModel:
    """A simulated triad of wave gyros (x, y, z body FRD) with temperature-dependent errors.

    ``config_section`` is the ``sensors.gyro`` configuration table (keys documented in
    ``sensors.toml``); ``rng`` draws the unit's parameters now and the noise later.
    """

    def __init__(self, config_section: dict[str, Any], rng: np.random.Generator) -> None:
        c = config_section
        self.rng = rng
        self.config = dict(c)

        def scaled(value: float) -> np.ndarray:
            # per-axis coefficient: the configured magnitude x U(0.5, 1.5), random sign
            return value * rng.uniform(0.5, 1.5, 3) * rng.choice([-1.0, 1.0], 3)

        self.f0_hz = c["nominal_freq_hz"] + c["freq_spread_hz"] * rng.standard_normal(3)
        self.k1_hz_per_c = np.full(3, c["freq_temp_coeff_hz_per_c"])
        self.k2_hz_per_c2 = np.full(3, c["freq_temp_quad_hz_per_c2"])
        self.bias_unit_rps = c["bias_dph"] * DPH * rng.standard_normal(3)
        self.s1 = scaled(c["bias_temp_dph_per_c"] * DPH)
        self.s2 = scaled(c["bias_temp_quad_dph_per_c2"] * DPH)
        self.s3 = scaled(c["bias_temp_cubic_dph_per_c3"] * DPH)
        self.e0 = c["scale_factor_ppm"] * PPM * rng.standard_normal(3)
        self.p1 = scaled(c["scale_temp_ppm_per_c"] * PPM)
        self.p2 = scaled(c["scale_temp_quad_ppm_per_c2"] * PPM)
        self.asym = c["scale_asymmetry_ppm"] * PPM * rng.standard_normal(3)
        self.nonlin = scaled(c["scale_nonlinearity_ppm"] * PPM)
        self.range_rps = np.radians(c["range_dps"])
        mis = c["misalignment_mrad"] * 1e-3 * rng.standard_normal((3, 3))
        np.fill_diagonal(mis, 0.0)
        self.misalignment = mis
        self.arw_rps_rthz = np.radians(c["arw_dpsh"]) / 60.0        # rad/s/sqrt(Hz) = rad/sqrt(s)
        self.gm_sigma_rps = c["bias_instability_dph"] * DPH
        self.gm_tau_s = c["bias_corr_time_s"]
        self.freq_noise_hz = c["freq_noise_hz"]
        self._gm_state = self.gm_sigma_rps * rng.standard_normal(3)
        self.bias_run_rps = np.zeros(3)
        self.power_on()

    # -- deterministic parts (used by tests and benchmarks as the truth) -----------------------
    def power_on(self) -> None:
        """Start a new run: draw a new run-to-run bias and restart the in-run bias process."""
        self.bias_run_rps = self.config["bias_repeatability_dph"] * DPH * self.rng.standard_normal(3)
        self._gm_state = self.gm_sigma_rps * self.rng.standard_normal(3)

    def frequency_hz(self, temp_c: np.ndarray) -> np.ndarray:
        """Noise-free resonant frequency (N, 3), Hz, at resonator temperatures ``temp_c`` (N,) degC."""
        dT = np.asarray(temp_c, dtype=float)[:, None] - T_REF_C
        return self.f0_hz + self.k1_hz_per_c * dT + self.k2_hz_per_c2 * dT**2

    def bias_rps(self, temp_c: np.ndarray) -> np.ndarray:
        """Deterministic bias (N, 3), rad/s: unit + run-to-run + thermal terms (no Gauss-Markov)."""
        dT = np.asarray(temp_c, dtype=float)[:, None] - T_REF_C
        return self.bias_unit_rps + self.bias_run_rps + self.s1 * dT + self.s2 * dT**2 + self.s3 * dT**3

    def scale_error(self, temp_c: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Scale-factor error e (N, 3), dimensionless, at temperatures (N,) and true rates (N, 3) rad/s."""
        dT = np.asarray(temp_c, dtype=float)[:, None] - T_REF_C
        w = np.asarray(omega, dtype=float)
        return (self.e0 + self.p1 * dT + self.p2 * dT**2 + 0.5 * self.asym * np.sign(w)
                + self.nonlin * (np.abs(w) / self.range_rps) ** 2)

    # -- measurement ---------------------------------------------------------------------------
    def measure(self, omega_true: np.ndarray, temp_c: np.ndarray,
                dt: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured rates and resonant frequencies.

        ``omega_true`` (N, 3): true angular rate, rad/s, body FRD (mean over each interval);
        ``temp_c`` (N,): resonator temperature, degC; ``dt``: sample interval(s), s (scalar or
        (N,)).  Returns ``(gyro (N, 3) rad/s, freq (N, 3) Hz)``.  White noise per sample has
        sigma ARW / sqrt(dt); the Gauss-Markov bias continues from the previous call.
        """
        w = np.asarray(omega_true, dtype=float)
        t = np.asarray(temp_c, dtype=float)
        n = w.shape[0]
        if w.shape != (n, 3) or t.shape != (n,):
            raise ValueError(f"omega_true must be (N, 3) and temp_c (N,), got {w.shape} and {t.shape}")
        dt_arr = np.broadcast_to(np.asarray(dt, dtype=float), (n,))
        sensed = w + w @ self.misalignment.T
        gyro = (1.0 + self.scale_error(t, w)) * sensed + self.bias_rps(t)
        gyro += self._gauss_markov(n, float(np.mean(dt_arr)) if n else 1.0)
        gyro += self.arw_rps_rthz / np.sqrt(dt_arr)[:, None] * self.rng.standard_normal((n, 3))
        freq = self.frequency_hz(t) + self.freq_noise_hz * self.rng.standard_normal((n, 3))
        return gyro, freq

    def _gauss_markov(self, n: int, dt: float) -> np.ndarray:
        """First-order Gauss-Markov samples (n, 3), rad/s, continuing from the stored state."""
        if n == 0 or self.gm_sigma_rps == 0.0:
            return np.zeros((n, 3))
        phi = np.exp(-dt / self.gm_tau_s)
        drive = self.gm_sigma_rps * np.sqrt(1.0 - phi**2) * self.rng.standard_normal((n, 3))
        out = np.empty((n, 3))
        for k in range(3):
            # x_i = phi x_{i-1} + w_i, started from the stored state x_{-1}
            out[:, k], _ = lfilter([1.0], [1.0, -phi], drive[:, k], zi=[phi * self._gm_state[k]])
        self._gm_state = out[-1].copy()
        return out
