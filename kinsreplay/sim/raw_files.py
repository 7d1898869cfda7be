"""Raw files of a simulated recording in the importers' formats (``--raw-dir``).

So that ``kins-replay import`` can be exercised end to end as on real data:

* ``imu.csv``, ``air.csv``, ``mag.csv``, ``gnss.csv``, ``ref.csv``: the CSV formats of
  DESIGN.md (header row; degrees, deg/s, degC, microtesla at the edge; body axes FRD;
  ellipsoidal heights); empty cells where a value is absent (the car's total pressure);
* ``gnss.nmea``: the GNSS receiver's GGA, RMC, VTG and GST sentences per epoch; in natural
  dropouts the receiver goes on talking without a fix (GGA quality 0, RMC status V);
* ``ref.nmea``: the MRK-32's GGA, HDT and PASHR sentences per epoch;

each NMEA line prefixed by the recorder timestamp ``time_s,`` (seconds of the recording
clock; for the GNSS the arrival time, i.e. time of validity + latency), the sentence times in
UTC from ``simulation.start_utc``, GGA heights as MSL altitude + geoid separation.  Every file
is written atomically.
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np

from kinsreplay.channels import AIR, GNSS, IMU, MAG, REFERENCE
from kinsreplay.fileio import atomic_output
from kinsreplay.sim import nmea
from kinsreplay.sim.recording import Recording

DEG = 180.0 / math.pi
KELVIN = 273.15


def _write_csv(path: Path, columns: dict[str, np.ndarray], formats: dict[str, str]) -> Path:
    import pandas as pd

    frame = pd.DataFrame({name: np.asarray(col) for name, col in columns.items()})
    for name, fmt in formats.items():
        col = frame[name].to_numpy(dtype=float)
        text = np.char.mod(fmt, col).astype(object)
        text[~np.isfinite(col)] = ""
        frame[name] = text
    with atomic_output(path) as tmp:
        frame.to_csv(tmp, index=False, lineterminator="\n")
    return path


def write_raw_files(rec: Recording, folder: str | Path) -> list[Path]:
    """Write the raw files of ``rec`` into the existing ``folder``; returns their paths."""
    folder = Path(folder)
    ch = rec.channels
    out: list[Path] = []
    imu = ch[IMU]
    cols = {"time_s": imu["time_s"]}
    for ax in "xyz":
        cols[f"gyro_{ax}_dps"] = imu[f"gyro_{ax}"] * DEG
    for ax in "xyz":
        cols[f"acc_{ax}_mps2"] = imu[f"acc_{ax}"]
    for ax in "xyz":
        cols[f"gyro_freq_{ax}_hz"] = imu[f"gyro_freq_{ax}"]
    cols["temp_c"] = imu["temp_k"] - KELVIN
    fmt = {"time_s": "%.6f", **{k: "%.10g" for k in cols if k != "time_s"}}
    out.append(_write_csv(folder / "imu.csv", cols, fmt))

    air = ch[AIR]
    cols = {"time_s": air["time_s"], "p_static_pa": air["p_static_pa"], "p_total_pa": air["p_total_pa"],
            "t_air_c": air["t_air_k"] - KELVIN}
    out.append(_write_csv(folder / "air.csv", cols, {"time_s": "%.6f", "p_static_pa": "%.4f",
                                                      "p_total_pa": "%.4f", "t_air_c": "%.4f"}))
    mag = ch[MAG]
    cols = {"time_s": mag["time_s"], **{f"mag_{ax}_ut": mag[f"mag_{ax}_t"] * 1e6 for ax in "xyz"}}
    out.append(_write_csv(folder / "mag.csv", cols, dict.fromkeys(cols, "%.6f")))

    g = ch[GNSS]
    cols = {"time_s": g["time_s"], "lat_deg": g["lat_rad"] * DEG, "lon_deg": g["lon_rad"] * DEG,
            "alt_m": g["alt_m"], "vn_mps": g["vn_mps"], "ve_mps": g["ve_mps"], "vd_mps": g["vd_mps"],
            "fix": g["fix_type"].astype(float), "sats": g["num_sats"].astype(float), "hdop": g["hdop"],
            "pos_std_m": g["pos_std_n_m"], "pos_std_n_m": g["pos_std_n_m"], "pos_std_e_m": g["pos_std_e_m"],
            "pos_std_d_m": g["pos_std_d_m"], "vel_std_mps": g["vel_std_mps"]}
    fmt = {k: "%.4f" for k in cols}
    fmt.update({"time_s": "%.6f", "lat_deg": "%.11f", "lon_deg": "%.11f", "fix": "%.0f", "sats": "%.0f",
                "hdop": "%.2f"})
    out.append(_write_csv(folder / "gnss.csv", cols, fmt))

    r = ch[REFERENCE]
    cols = {"time_s": r["time_s"], "lat_deg": r["lat_rad"] * DEG, "lon_deg": r["lon_rad"] * DEG,
            "alt_m": r["alt_m"], "roll_deg": r["roll_rad"] * DEG, "pitch_deg": r["pitch_rad"] * DEG,
            "heading_deg": r["heading_rad"] * DEG, "vn_mps": r["vn_mps"], "ve_mps": r["ve_mps"],
            "vd_mps": r["vd_mps"]}
    fmt = {k: "%.4f" for k in cols}
    fmt.update({"time_s": "%.6f", "lat_deg": "%.11f", "lon_deg": "%.11f", "roll_deg": "%.6f",
                "pitch_deg": "%.6f", "heading_deg": "%.6f"})
    out.append(_write_csv(folder / "ref.csv", cols, fmt))

    out.append(_write_gnss_nmea(rec, folder / "gnss.nmea"))
    out.append(_write_ref_nmea(rec, folder / "ref.nmea"))
    return out


def _geoid(rec: Recording) -> float:
    return float(rec.metadata["simulation"]["geoid_undulation_m"])


def _write_gnss_nmea(rec: Recording, path: Path) -> Path:
    g = rec.channels[GNSS]
    latency = float(rec.metadata["simulation.errors"].get("gnss_latency_s", "0") or 0.0)
    sep = _geoid(rec)
    lines: list[str] = []
    rate = float(rec.metadata["simulation.errors"].get("gnss_rate_hz", "10"))
    no_fix = _missing_epochs(g["time_s"], rate)
    j = 0
    for k in range(g.size):
        t = float(g["time_s"][k])
        while j < no_fix.size and no_fix[j] < t:
            hms, dmy = nmea.utc_fields(rec.start_utc + _dt.timedelta(seconds=float(no_fix[j]) - latency))
            lines.append(f"{no_fix[j]:.6f}," + nmea.gga_no_fix("GN", hms, 2))
            lines.append(f"{no_fix[j]:.6f}," + nmea.rmc_no_fix("GN", hms, dmy))
            j += 1
        hms, dmy = nmea.utc_fields(rec.start_utc + _dt.timedelta(seconds=t - latency))
        lat, lon = float(g["lat_rad"][k]) * DEG, float(g["lon_rad"][k]) * DEG
        vn, ve = float(g["vn_mps"][k]), float(g["ve_mps"][k])
        speed, course = math.hypot(vn, ve), nmea.course_deg(vn, ve)
        sn, se, sd = float(g["pos_std_n_m"][k]), float(g["pos_std_e_m"][k]), float(g["pos_std_d_m"][k])
        prefix = f"{t:.6f},"
        lines.append(prefix + nmea.gga("GN", hms, lat, lon, float(g["alt_m"][k]) - sep, sep,
                                       int(g["fix_type"][k]), int(g["num_sats"][k]), float(g["hdop"][k])))
        lines.append(prefix + nmea.rmc("GN", hms, dmy, lat, lon, speed, course))
        lines.append(prefix + nmea.vtg("GN", speed, course))
        lines.append(prefix + nmea.gst("GN", hms, math.sqrt((sn**2 + se**2 + sd**2) / 3.0), sn, se, sd))
    with atomic_output(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path


def _missing_epochs(times: np.ndarray, rate_hz: float) -> np.ndarray:
    """Epochs of the receiver's grid (s) with no record: the dropouts, when it had no fix."""
    if times.size < 2:
        return np.zeros(0)
    k = np.round((times - times[0]) * rate_hz).astype(np.int64)
    missing = np.setdiff1d(np.arange(k[-1] + 1), k)
    return times[0] + missing / rate_hz


def _write_ref_nmea(rec: Recording, path: Path) -> Path:
    r = rec.channels[REFERENCE]
    errors = rec.metadata["simulation.errors"]
    sig = [float(v) / 60.0 for v in errors.get("reference_att_sigma_rph_arcmin", "0,0,0").split(",")]
    sep = _geoid(rec)
    lines: list[str] = []
    for k in range(r.size):
        t = float(r["time_s"][k])
        hms, _ = nmea.utc_fields(rec.start_utc + _dt.timedelta(seconds=t))
        heading = float(r["heading_rad"][k]) * DEG
        prefix = f"{t:.6f},"
        lines.append(prefix + nmea.gga("GN", hms, float(r["lat_rad"][k]) * DEG, float(r["lon_rad"][k]) * DEG,
                                       float(r["alt_m"][k]) - sep, sep, 4, 16, 0.7))
        lines.append(prefix + nmea.hdt("GN", heading))
        lines.append(prefix + nmea.pashr(hms, heading, float(r["roll_rad"][k]) * DEG,
                                         float(r["pitch_rad"][k]) * DEG, sig[0], sig[1], sig[2]))
    with atomic_output(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path
