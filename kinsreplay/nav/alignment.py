"""Initial alignment from a stationary interval: level from the accelerometers, heading from the
magnetometer (or a given heading), start-up gyro bias write-off b0, and a stillness test.

Literature: Groves, 2nd ed., sec. 5.6.2 (leveling from averaged specific force, eq. 5.101) and
6.1 (magnetic heading); Titterton & Weston, 2nd ed., sec. 10.2 (coarse alignment on a
stationary base); the paper (b0: the gyro zero signal accumulated while standing still at
start-up and written off).

Method, for the IMU records in [t0, t0 + duration_s] (``alignment`` configuration section):

* stillness: the interval is cut into ``window_s`` windows; the vehicle counts as still when the
  standard deviation of the window means stays below ``still_acc_std_mps2`` on every
  accelerometer axis and below ``still_gyro_std_dps`` on every gyro axis (vibration averages out
  inside a window; motion moves the means);
* level: with f the mean specific force (FRD), roll = atan2(-f_y, -f_z),
  pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))  (f = C_bn [0, 0, -g]);
* heading: the mean hard/soft-iron corrected magnetometer vector, tilt compensated
  (:mod:`kinsreplay.nav.magnetic`), plus the declination mu0 (``declination_deg``, or the WMM at the
  start position and date); or the given/configured heading;
* b0 = mean gyro - C_bn omega_ie^n: the start-up zero signal with the Earth rate removed,
  written off only when still (``write_off_gyro_bias``).

The navigation starts at the first IMU sample of the interval (the vehicle was still over it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay.errors import ConfigError, InputError
from kinsreplay.nav.attitude import euler_to_quat, quat_to_dcm
from kinsreplay.nav.earth import gravity, omega_ie_ned
from kinsreplay.nav.interfaces import InitialState
from kinsreplay.nav.magnetic import correct_iron, declination, tilt_compensated_heading

_G0 = 9.80665


def _section(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(alignment section, sensors section or {}) from a full configuration."""
    if "alignment" not in config:
        raise ConfigError("configuration has no 'alignment' section")
    return config["alignment"], config.get("sensors", {})


def _columns(rec: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    return np.stack([np.asarray(rec[n], dtype=float) for n in names], axis=1)


def level_from_specific_force(f: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) in rad of a still body from its mean specific force (FRD, m/s^2)."""
    roll = math.atan2(-f[1], -f[2])
    pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
    return roll, pitch


def stillness(t: np.ndarray, gyro: np.ndarray, acc: np.ndarray, window_s: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations (3,) of the per-window means of gyro (rad/s) and accelerometer
    (m/s^2) over windows of ``window_s`` seconds (at least two windows: halves if shorter)."""
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    n_win = max(2, int(span // window_s)) if span > 0 else 1
    edges = t[0] + (np.arange(n_win + 1) * (span / n_win) if n_win > 1 else np.array([0.0, span]))
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n_win - 1)
    counts = np.bincount(idx, minlength=n_win).astype(float)
    use = counts > 0
    if use.sum() < 2:
        return np.zeros(3), np.zeros(3)
    means_g = np.stack([np.bincount(idx, gyro[:, k], n_win)[use] / counts[use] for k in range(3)], axis=1)
    means_a = np.stack([np.bincount(idx, acc[:, k], n_win)[use] / counts[use] for k in range(3)], axis=1)
    return means_g.std(axis=0, ddof=1), means_a.std(axis=0, ddof=1)


def align_stationary(imu: np.ndarray, mag: np.ndarray | None, lat_rad: float, lon_rad: float,
                     alt_m: float, config: dict[str, Any], date: Any = None,
                     initial_heading_rad: float | None = None) -> InitialState:
    """Align on the stationary interval at the start of ``imu`` (``kins.Imu`` records, time
    order, already checked); ``mag``: ``kins.Magnetometer`` records or None; position geodetic
    (rad, rad, m); ``config``: the effective configuration; ``date`` (date, datetime, ISO
    string or decimal year) for the WMM declination; ``initial_heading_rad``: a true heading
    given by the caller (the reference's first heading, or an option), used when
    ``heading_source`` is "reference", "configured" or "auto".

    Raises InputError when the interval has too few samples or no heading can be found.
    """
    cfg, sensors = _section(config)
    for key in ("duration_s", "window_s"):
        if not cfg[key] > 0:
            raise ConfigError(f"alignment.{key} must be positive, got {cfg[key]}")
    if imu.shape[0] < 2:
        raise InputError(f"/imu: {imu.shape[0]} samples, at least 2 are needed for the alignment")
    t_all = np.asarray(imu["time_s"], dtype=float)
    t0 = float(t_all[0])
    sel = t_all <= t0 + float(cfg["duration_s"])
    rec = imu[sel]
    t = t_all[sel]
    gyro = _columns(rec, ("gyro_x", "gyro_y", "gyro_z"))
    acc = _columns(rec, ("acc_x", "acc_y", "acc_z"))
    good = np.all(np.isfinite(gyro), axis=1) & np.all(np.isfinite(acc), axis=1)
    if good.sum() < 2:
        raise InputError(f"/imu: no finite samples in the alignment interval [{t0:.3f}, "
                         f"{t0 + cfg['duration_s']:.3f}] s")
    t, gyro, acc = t[good], gyro[good], acc[good]
    notes: list[str] = []

    std_g, std_a = stillness(t, gyro, acc, float(cfg["window_s"]))
    still = bool(np.all(std_a < cfg["still_acc_std_mps2"])
                 and np.all(std_g < math.radians(cfg["still_gyro_std_dps"])))
    if not still:
        notes.append(f"alignment interval not still (window-mean std: acc {np.max(std_a):.3f} m/s^2, "
                     f"gyro {math.degrees(np.max(std_g)):.3f} deg/s); level is approximate and no "
                     "gyro bias is written off")

    f_mean = acc.mean(axis=0)
    roll, pitch = level_from_specific_force(f_mean)
    g = gravity(lat_rad, alt_m)
    if abs(np.linalg.norm(f_mean) - g) > 0.05 * g:
        notes.append(f"mean specific force {np.linalg.norm(f_mean):.3f} m/s^2 differs from gravity "
                     f"{g:.3f} m/s^2 by more than 5%")

    heading, how, heading_std, mu = _heading(cfg, mag, t0, t[-1], roll, pitch, lat_rad, lon_rad, alt_m, date,
                                             initial_heading_rad, notes)
    q_nb = euler_to_quat(roll, pitch, heading)

    b0 = np.zeros(3)
    if still and cfg["write_off_gyro_bias"]:
        c_bn = quat_to_dcm(q_nb).T
        b0 = gyro.mean(axis=0) - c_bn @ omega_ie_ned(lat_rad)

    acc_bias = float(sensors.get("accel", {}).get("bias_mg", 1.0)) * 1e-3 * _G0
    n = t.size
    level_std = math.hypot(acc_bias, float(np.max(acc.std(axis=0))) / math.sqrt(n)) / g
    return InitialState(
        time_s=t0, lat_rad=float(lat_rad), lon_rad=float(lon_rad), alt_m=float(alt_m),
        v_ned_mps=np.zeros(3), q_nb=q_nb, gyro_bias_rps=b0,
        method=f"stationary-level+{how}", stationary=still,
        att_std_rad=np.array([level_std, level_std, heading_std]), notes=notes, declination_rad=mu)


def _heading(cfg: dict[str, Any], mag: np.ndarray | None, t0: float, t1: float, roll: float, pitch: float,
             lat: float, lon: float, alt: float, date: Any, given: float | None,
             notes: list[str]) -> tuple[float, str, float, float]:
    """(true heading rad, how, 1-sigma rad, declination rad or NaN) by the configured source."""
    source = cfg["heading_source"]
    if source not in ("auto", "magnetic", "configured", "reference", "in-motion"):
        raise ConfigError(f"alignment.heading_source must be auto, magnetic, configured, reference or "
                          f"in-motion, got {source!r}")
    if source == "in-motion" and given is None:
        raise ConfigError("alignment.heading_source = 'in-motion' is for replay --mode ins-gnss (the filter "
                          "aligns the heading from the GNSS track once the vehicle moves)")
    cfg_std = math.radians(cfg["configured_heading_std_deg"])
    configured = float(cfg["initial_heading_deg"])
    mag_in = None
    if mag is not None and mag.shape[0]:
        mt = np.asarray(mag["time_s"], dtype=float)
        m = _columns(mag, ("mag_x_t", "mag_y_t", "mag_z_t"))
        keep = (mt >= t0) & (mt <= t1) & np.all(np.isfinite(m), axis=1)
        if keep.any():
            mag_in = m[keep]

    if source == "reference" or (given is not None and source in ("auto", "configured", "in-motion")):
        if given is None or not math.isfinite(given):
            raise InputError("alignment.heading_source = 'reference' but no reference heading was given")
        return float(np.mod(given, 2 * math.pi)), ("reference-heading" if source == "reference"
                                                    else "given-heading"), cfg_std, math.nan
    if source == "magnetic" or (source == "auto" and mag_in is not None):
        if mag_in is None:
            raise InputError("/mag: no magnetometer samples in the alignment interval "
                             f"[{t0:.3f}, {t1:.3f}] s (alignment.heading_source = 'magnetic')")
        m = correct_iron(mag_in, np.asarray(cfg["mag_hard_iron_t"]), np.asarray(cfg["mag_soft_iron"]))
        mm = m.mean(axis=0)
        psi_m = tilt_compensated_heading(mm[0], mm[1], mm[2], roll, pitch)
        mu0 = float(cfg["declination_deg"])
        if math.isfinite(mu0):
            mu = math.radians(mu0)
            how = "magnetic(declination configured)"
        else:
            if date is None:
                notes.append("no recording date: WMM declination evaluated for today")
            mu = declination(lat, lon, alt, date)
            how = "magnetic(declination WMM)"
        notes.append(f"magnetic heading {math.degrees(psi_m):.2f} deg, "
                     f"declination {math.degrees(mu):.2f} deg")
        return (float(np.mod(psi_m + mu, 2 * math.pi)), how, math.radians(cfg["magnetic_heading_std_deg"]),
                mu)
    if not math.isfinite(configured):
        raise InputError("no magnetometer samples in the alignment interval and no initial heading: set "
                         "alignment.initial_heading_deg (or heading_source = 'reference')")
    notes.append(f"no magnetometer: heading {configured:.2f} deg from alignment.initial_heading_deg")
    return float(np.mod(math.radians(configured), 2 * math.pi)), "configured-heading", cfg_std, math.nan


def first_reference_heading(reference: np.ndarray) -> float:
    """The first finite heading (rad) of ``/reference`` records, for heading_source = 'reference'."""
    h = np.asarray(reference["heading_rad"], dtype=float)
    finite = np.flatnonzero(np.isfinite(h))
    if finite.size == 0:
        raise InputError("/reference: no finite heading to start from")
    return float(h[finite[0]])
