"""Residual in-run gyro drift after table compensation (issue 5).

Run: ``.venv/bin/python -m benchmarks.gyrocomp_bench [--seed N]``.

Data: one simulated wave-gyro unit (``kinsreplay.sim.gyro_model.WaveGyroModel``, defaults of
``sensors.gyro``: 90 deg/h turn-on bias, thermal bias of order +-100 deg/h over -55..+60 degC,
nonlinear in temperature, scale factor 500 ppm + thermal + 100 ppm sign asymmetry + rate
nonlinearity, ARW 0.3 deg/sqrt(h), 5 deg/h run-to-run bias).  It is calibrated on a simulated
rate table (``kinsreplay.sim.gyro_calibration``; default: 9 plateaus -55..+60 degC, static 100 s,
rates +-5..300 deg/s, 8 s each), the tables are fitted (``kinsreplay.calibration.gyro_fit``),
then the unit is powered on again (new run-to-run bias) for an in-run test: one hour standing
still, level, heading north at 56 deg N, warming from -40 degC to +50 degC (exponential
warm-up); the first 60 s are the start-up write-off interval (b0, Earth rate known).

Drift metric: residual rate error = output - true rate, averaged over a sliding 100-s
window; the figure is max |.| over the run after the start-up interval, deg/h, per axis.
"raw" is the uncompensated gyro; "tables" subtracts b(f) and scales; "+b0" adds the start-up
write-off.  The in-run Gauss-Markov bias instability (sensors.gyro.bias_instability_dph,
10 deg/h, tau 300 s) is not a function of f, so no table can remove it: rows marked GM
include it, the others isolate the thermal residual.  Paper: <= 100 deg/h after compensation;
aim <= 10 deg/h.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from kinsreplay.calibration.gyro_fit import fit_gyro_calibration
from kinsreplay.channels import IMU, empty_records
from kinsreplay.config import load_config
from kinsreplay.nav.gyrocomp import DPH, GyroCompensator
from kinsreplay.sim.gyro_calibration import OMEGA_E, CalibrationSchedule, simulate_gyro_calibration
from kinsreplay.sim.gyro_model import WaveGyroModel

RATE_HZ = 200.0
LAT = np.radians(56.0)


def moving_max(err: np.ndarray, window: int) -> np.ndarray:
    """Max over time of |sliding mean of ``err`` (N, 3) over ``window`` samples|, per axis."""
    c = np.cumsum(np.vstack([np.zeros((1, err.shape[1])), err]), axis=0)
    return np.max(np.abs((c[window:] - c[:-window]) / window), axis=0)


def in_run(model: WaveGyroModel, cal, rotate: bool, startup_s: float = 60.0,
           duration_s: float = 3600.0) -> dict[str, np.ndarray]:
    """Residual drift (deg/h per axis) raw / tables / tables+b0 for one in-run hour."""
    n = int(duration_s * RATE_HZ)
    t = np.arange(1, n + 1) / RATE_HZ
    temp = -40.0 + 90.0 * (1.0 - np.exp(-t / 1200.0)) / (1.0 - np.exp(-3.0))
    earth = np.array([OMEGA_E * np.cos(LAT), 0.0, -OMEGA_E * np.sin(LAT)])
    omega = np.tile(earth, (n, 1))
    if rotate:
        # +-100 deg/s oscillation about each axis (0.05 Hz), after the start-up interval
        osc = np.radians(100.0) * np.sin(2 * np.pi * 0.05 * t) * (t > startup_s + 20.0)
        omega += osc[:, None] * np.array([1.0, -0.8, 0.6])
    model.power_on()
    gyro, freq = model.measure(omega, temp, 1.0 / RATE_HZ)
    rec = empty_records(IMU, n)
    rec["time_s"] = t
    rec["dt_s"] = 1.0 / RATE_HZ
    for k, a in enumerate("xyz"):
        rec[f"gyro_{a}"] = gyro[:, k]
        rec[f"gyro_freq_{a}"] = freq[:, k]
    win = int(100.0 * RATE_HZ)
    # windows after the start-up; when rotating, only windows wholly inside the rotation (a
    # window over its onset would hold a partial period of the cross-axis misalignment error,
    # which per-axis tables cannot remove)
    after = t > (startup_s + 20.0 + 100.0 if rotate else startup_s)
    out = {"raw": moving_max((gyro - omega)[after], win) / DPH}
    for label, s in (("tables", 0.0), ("+b0", startup_s)):
        comp = GyroCompensator(cal, startup_s=s, earth_rate_body_rps=earth)
        res = np.concatenate([comp.process(rec[i:i + 100_000]) for i in range(0, n, 100_000)])
        got = np.column_stack([res[f"gyro_{a}"] for a in "xyz"])
        out[label] = moving_max((got - omega)[after], win) / DPH
    return out


def scenario(cfg: dict, seed: int, schedule: CalibrationSchedule, calib_changes: dict, gm_in_run: bool,
             rotate: bool = False, runs: int = 1, duration_s: float = 3600.0
             ) -> tuple[dict[str, np.ndarray], dict, float]:
    c = dict(cfg)
    c.update(calib_changes)
    model = WaveGyroModel(c, np.random.default_rng(seed))
    t0 = time.perf_counter()
    imu, segs = simulate_gyro_calibration(model, schedule, RATE_HZ)
    cal, report = fit_gyro_calibration(imu, segs)
    # the same unit in its own run: in-run noise at the specification
    model.arw_rps_rthz = np.radians(cfg["arw_dpsh"]) / 60.0
    model.gm_sigma_rps = (cfg["bias_instability_dph"] if gm_in_run else 0.0) * DPH
    results = [in_run(model, cal, rotate, duration_s=duration_s) for _ in range(runs)]
    res = {key: np.mean([r[key] for r in results], axis=0) for key in results[0]}
    return res, report, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--runs", type=int, default=1, help="in-run hours per scenario (new power-on and "
                    "noise each); the figures are the mean of the per-run maxima")
    args = ap.parse_args()
    cfg = load_config()["sensors"]["gyro"]
    print(f"gyro compensation benchmark: one simulated unit (seed {args.seed}), calibrated on a simulated "
          "rate table,")
    print("  then 1 h still at 56 N warming -40 -> +50 degC; residual = 100-s sliding mean of the rate "
          "error,")
    print(f"  max over the run after the 60-s start-up, deg/h per axis (x y z); mean over {args.runs} run(s)")
    print(f"  gyro: bias {cfg['bias_dph']} deg/h, ARW {cfg['arw_dpsh']} deg/sqrt(h), GM "
          f"{cfg['bias_instability_dph']} deg/h / {cfg['bias_corr_time_s']} s, "
          f"SF {cfg['scale_factor_ppm']} ppm, asymmetry {cfg['scale_asymmetry_ppm']} ppm, "
          f"thermal bias {cfg['bias_temp_dph_per_c']} deg/h/degC + quadratic + cubic")
    base = CalibrationSchedule()
    rows = [
        ("9 plateaus (14 degC), no GM", base, {"bias_instability_dph": 0.0}, False, False),
        ("9 plateaus, GM in run", base, {"bias_instability_dph": 0.0}, True, False),
        ("9 plateaus, GM in cal + run", base, {}, True, False),
        ("9 plateaus, rotating +-100 dps", base, {"bias_instability_dph": 0.0}, False, True),
        ("17 plateaus (7 degC)", CalibrationSchedule(temps_c=list(np.linspace(-55, 60, 17))),
         {"bias_instability_dph": 0.0}, False, False),
        ("5 plateaus (29 degC)", CalibrationSchedule(temps_c=[-55.0, -26.25, 2.5, 31.25, 60.0]),
         {"bias_instability_dph": 0.0}, False, False),
        ("3 plateaus (57 degC)", CalibrationSchedule(temps_c=[-55.0, 2.5, 60.0]),
         {"bias_instability_dph": 0.0}, False, False),
        ("2 plateaus (115 degC)", CalibrationSchedule(temps_c=[-55.0, 60.0]),
         {"bias_instability_dph": 0.0}, False, False),
        ("9 plateaus, cal ARW x3", base, {"bias_instability_dph": 0.0, "arw_dpsh": 3 * cfg["arw_dpsh"]},
         False, False),
        ("9 plateaus, static 10 s", CalibrationSchedule(static_s=10.0), {"bias_instability_dph": 0.0},
         False, False),
        ("9 plateaus, static 40 s", CalibrationSchedule(static_s=40.0), {"bias_instability_dph": 0.0},
         False, False),
    ]
    print(f"  {'scenario':<32} {'raw':>20} {'tables':>20} {'tables + b0':>20} {'fit se dph':>10} {'s':>5}")

    def fmt(v: np.ndarray) -> str:
        return " ".join(f"{x:6.1f}" for x in v)

    for label, sched, changes, gm, rot in rows:
        res, report, wall = scenario(cfg, args.seed, sched, changes, gm, rot, args.runs)
        se = max(r["bias_stderr_dph"] for r in report.values())
        print(f"  {label:<32} {fmt(res['raw']):>20} {fmt(res['tables']):>20} {fmt(res['+b0']):>20} "
              f"{se:>10.2f} {wall:>5.1f}")
    floor = np.radians(cfg["arw_dpsh"]) / 60.0 / np.sqrt(100.0) / DPH
    print(f"  noise floor: ARW alone gives {floor:.1f} deg/h (1 sigma) per 100-s window, so a max over "
          "the hour")
    print(f"  of ~{2.5 * floor:.0f} deg/h even with perfect tables; b0 from 60 s adds "
          f"{np.radians(cfg['arw_dpsh']) / 60.0 / np.sqrt(60.0) / DPH:.1f} deg/h (1 sigma)")
    print("  paper: <= 100 deg/h after compensation; aim <= 10 deg/h.  'fit se' = largest standard error "
          "of a")
    print("  static-segment mean in the calibration (white noise); GM = in-run Gauss-Markov bias instability")


if __name__ == "__main__":
    main()
