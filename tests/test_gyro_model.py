"""The wave-gyro error model (kinsreplay.sim.gyro_model) against its closed forms."""

from __future__ import annotations

import numpy as np

from kinsreplay.config import load_config
from kinsreplay.sim.gyro_model import DPH, WaveGyroModel


def _quiet_config() -> dict:
    c = dict(load_config()["sensors"]["gyro"])
    c.update(arw_dpsh=0.0, bias_instability_dph=0.0, freq_noise_hz=0.0, misalignment_mrad=0.0)
    return c


def test_noise_free_measurement_is_the_closed_form() -> None:
    g = WaveGyroModel(_quiet_config(), np.random.default_rng(1))
    temp = np.array([-55.0, -10.0, 20.0, 60.0])
    w = np.array([[0.5, -0.5, 0.0], [1.0, 2.0, -3.0], [-0.1, 0.0, 0.1], [6.0, -6.0, 0.01]])
    gyro, freq = g.measure(w, temp, 0.005)
    dT = temp - 20.0
    for k in range(3):
        f = g.f0_hz[k] + g.k1_hz_per_c[k] * dT + g.k2_hz_per_c2[k] * dT**2
        np.testing.assert_allclose(freq[:, k], f, rtol=0, atol=1e-9)
        b = g.bias_unit_rps[k] + g.bias_run_rps[k] + g.s1[k] * dT + g.s2[k] * dT**2 + g.s3[k] * dT**3
        e = (g.e0[k] + g.p1[k] * dT + g.p2[k] * dT**2 + 0.5 * g.asym[k] * np.sign(w[:, k])
             + g.nonlin[k] * (np.abs(w[:, k]) / np.radians(400.0)) ** 2)
        np.testing.assert_allclose(gyro[:, k], (1 + e) * w[:, k] + b, rtol=0, atol=1e-15)


def test_frequency_is_monotonic_over_the_operating_range() -> None:
    g = WaveGyroModel(_quiet_config(), np.random.default_rng(2))
    f = g.frequency_hz(np.linspace(-55.0, 60.0, 500))
    assert np.all(np.diff(f, axis=0) < 0)
    # about -0.35 Hz/degC: ~40 Hz over the range
    assert np.all(np.ptp(f, axis=0) > 30.0)


def test_sign_asymmetry_of_the_scale_factor() -> None:
    g = WaveGyroModel(_quiet_config(), np.random.default_rng(3))
    r = np.radians(100.0)
    temp = np.full(2, 20.0)
    gyro, _ = g.measure(np.array([[r, r, r], [-r, -r, -r]]), temp, 0.005)
    b = g.bias_rps(temp)[0]
    sf_pos = (gyro[0] - b) / r
    sf_neg = (gyro[1] - b) / -r
    np.testing.assert_allclose(sf_pos - sf_neg, g.asym, rtol=1e-9, atol=1e-15)


def test_noise_levels_match_the_specification() -> None:
    c = load_config()["sensors"]["gyro"]
    g = WaveGyroModel(c, np.random.default_rng(4))
    n, dt = 400_000, 0.005
    gyro, freq = g.measure(np.zeros((n, 3)), np.full(n, 20.0), dt)
    resid = gyro - g.bias_rps(np.full(n, 20.0))
    white = np.diff(resid, axis=0) / np.sqrt(2.0)         # removes the slow Gauss-Markov part
    arw = np.radians(c["arw_dpsh"]) / 60.0 / np.sqrt(dt)
    np.testing.assert_allclose(white.std(axis=0), arw, rtol=0.02)
    # Gauss-Markov: 1-s means keep the bias process (tau 300 s); its variance about sigma^2
    # (2000 s of record = ~7 correlation times, so a loose bound)
    slow = resid.reshape(-1, 200, 3).mean(axis=1)
    assert np.all(slow.std(axis=0) < 3.0 * c["bias_instability_dph"] * DPH)
    assert np.all(slow.std(axis=0) > 0.2 * c["bias_instability_dph"] * DPH)
    np.testing.assert_allclose((freq - g.frequency_hz(np.full(n, 20.0))).std(axis=0),
                               c["freq_noise_hz"], rtol=0.02)
