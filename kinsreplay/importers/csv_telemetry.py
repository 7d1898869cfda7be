"""Importer for the KINS raw telemetry CSV files (imu.csv, gnss.csv, air.csv, mag.csv, ref.csv).

Columns are those of DESIGN.md ("CSV input formats"): a header row is required, column order
is free, extra columns are ignored.  Values are converted to the SI units of the channels
(``schemas/kins/*.proto``): deg/s -> rad/s, deg -> rad, degC -> K, microtesla -> T.  Body-axis
columns (IMU rates and specific forces, magnetometer) are FRD, or the paper's GOST body axes
(X forward, Y up, Z right) with ``axes="gost"``, mapped to FRD with B's
:data:`kinsreplay.nav.attitude.GOST_BODY_TO_FRD`.

Reading is streamed in blocks of whole lines (pyarrow CSV, vectorised conversion).  A row is
rejected (and counted with its line number) when a value it needs is empty or not a number,
its time is negative or not after the previous kept row's, or (gnss.csv) its fix is 0 or its
latitude/longitude is out of range.  IMU ``dt_s`` is the difference to the previous kept
sample; the first sample gets the median interval of the first block.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers._columns import ColumnBlock, reject_rows, stream_rows
from kinsreplay.importers._text import DEFAULT_BLOCK_BYTES, LineBlocks
from kinsreplay.importers.report import SourceReport

DEG = np.pi / 180.0
CELSIUS_ZERO_K = 273.15
MICROTESLA = 1e-6


@dataclass(frozen=True)
class CsvSpec:
    """One CSV file kind: its channel, columns, the values a row must have, and its conversion."""

    kind: str
    topic: str
    required: tuple[str, ...]
    optional: tuple[str, ...]
    needed_values: tuple[str, ...]
    convert: Callable[[dict[str, np.ndarray], np.ndarray, str], np.ndarray]


def _body(cols: dict[str, np.ndarray], names: tuple[str, str, str], scale: float,
          axes: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three body-axis columns, scaled, as FRD x, y, z."""
    x, y, z = (cols[n] * scale for n in names)
    if axes == "gost":
        from kinsreplay.nav.attitude import GOST_BODY_TO_FRD

        m = np.asarray(GOST_BODY_TO_FRD, dtype=np.float64)
        v = np.column_stack([x, y, z]) @ m.T
        return v[:, 0], v[:, 1], v[:, 2]
    return x, y, z


def _opt(cols: dict[str, np.ndarray], name: str, n: int) -> np.ndarray:
    return cols[name] if name in cols else np.full(n, np.nan)


def _imu(cols: dict[str, np.ndarray], dt: np.ndarray, axes: str) -> np.ndarray:
    n = dt.size
    out = np.empty(n, dtype=channels.channel_dtype(channels.IMU))  # every field is set below
    out["time_s"] = cols["time_s"]
    out["dt_s"] = dt
    out["gyro_x"], out["gyro_y"], out["gyro_z"] = _body(cols, ("gyro_x_dps", "gyro_y_dps", "gyro_z_dps"),
                                                        DEG, axes)
    out["acc_x"], out["acc_y"], out["acc_z"] = _body(cols, ("acc_x_mps2", "acc_y_mps2", "acc_z_mps2"),
                                                     1.0, axes)
    # resonator frequencies belong to the physical gyros, not to axes: x, y, z follow the body columns
    freq = np.column_stack([_opt(cols, f"gyro_freq_{c}_hz", n) for c in "xyz"])
    if axes == "gost":
        freq = freq[:, [0, 2, 1]]
    out["gyro_freq_x"], out["gyro_freq_y"], out["gyro_freq_z"] = freq.T
    out["temp_k"] = _opt(cols, "temp_c", n) + CELSIUS_ZERO_K
    return out


def _gnss(cols: dict[str, np.ndarray], dt: np.ndarray, axes: str) -> np.ndarray:
    n = dt.size
    out = channels.empty_records(channels.GNSS, n)
    out["time_s"] = cols["time_s"]
    out["lat_rad"] = cols["lat_deg"] * DEG
    out["lon_rad"] = cols["lon_deg"] * DEG
    out["alt_m"] = cols["alt_m"]
    for c in ("vn_mps", "ve_mps", "vd_mps"):
        out[c] = cols[c]
    std = _opt(cols, "pos_std_m", n)
    for axis in "ned":
        out[f"pos_std_{axis}_m"] = cols.get(f"pos_std_{axis}_m", std)
    out["vel_std_mps"] = _opt(cols, "vel_std_mps", n)
    out["hdop"] = _opt(cols, "hdop", n)
    fix = cols.get("fix", np.ones(n))
    out["fix_type"] = np.where(np.isnan(fix), 1, fix).astype(np.uint32)
    sats = cols.get("sats", np.zeros(n))
    out["num_sats"] = np.where(np.isnan(sats), 0, sats).astype(np.uint32)
    return out


def _air(cols: dict[str, np.ndarray], dt: np.ndarray, axes: str) -> np.ndarray:
    n = dt.size
    out = channels.empty_records(channels.AIR, n)
    out["time_s"] = cols["time_s"]
    out["p_static_pa"] = cols["p_static_pa"]
    out["p_total_pa"] = cols["p_total_pa"]
    out["t_air_k"] = _opt(cols, "t_air_c", n) + CELSIUS_ZERO_K
    return out


def _mag(cols: dict[str, np.ndarray], dt: np.ndarray, axes: str) -> np.ndarray:
    out = channels.empty_records(channels.MAG, dt.size)
    out["time_s"] = cols["time_s"]
    out["mag_x_t"], out["mag_y_t"], out["mag_z_t"] = _body(cols, ("mag_x_ut", "mag_y_ut", "mag_z_ut"),
                                                           MICROTESLA, axes)
    return out


def _ref(cols: dict[str, np.ndarray], dt: np.ndarray, axes: str) -> np.ndarray:
    n = dt.size
    out = channels.empty_records(channels.REFERENCE, n)
    out["time_s"] = cols["time_s"]
    out["lat_rad"] = cols["lat_deg"] * DEG
    out["lon_rad"] = cols["lon_deg"] * DEG
    out["alt_m"] = cols["alt_m"]
    for c in ("vn_mps", "ve_mps", "vd_mps"):
        out[c] = _opt(cols, c, n)
    out["roll_rad"] = wrap_pi(cols["roll_deg"] * DEG)
    out["pitch_rad"] = cols["pitch_deg"] * DEG
    out["heading_rad"] = wrap_2pi(cols["heading_deg"] * DEG)
    return out


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi], rad (NaN stays NaN)."""
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def wrap_2pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [0, 2 pi), rad (NaN stays NaN)."""
    w = np.mod(a, 2 * np.pi)
    return np.where(w >= 2 * np.pi, 0.0, w)


_IMU_COLS = ("time_s", "gyro_x_dps", "gyro_y_dps", "gyro_z_dps", "acc_x_mps2", "acc_y_mps2", "acc_z_mps2")

SPECS: dict[str, CsvSpec] = {
    "imu": CsvSpec("imu", channels.IMU, _IMU_COLS,
                   ("gyro_freq_x_hz", "gyro_freq_y_hz", "gyro_freq_z_hz", "temp_c"), _IMU_COLS, _imu),
    "gnss": CsvSpec("gnss", channels.GNSS,
                    ("time_s", "lat_deg", "lon_deg", "alt_m", "vn_mps", "ve_mps", "vd_mps"),
                    ("fix", "sats", "hdop", "pos_std_m", "vel_std_mps", "pos_std_n_m", "pos_std_e_m",
                     "pos_std_d_m"),
                    ("time_s", "lat_deg", "lon_deg", "alt_m"), _gnss),
    "air": CsvSpec("air", channels.AIR, ("time_s", "p_static_pa", "p_total_pa"), ("t_air_c",),
                   ("time_s", "p_static_pa"), _air),
    "mag": CsvSpec("mag", channels.MAG, ("time_s", "mag_x_ut", "mag_y_ut", "mag_z_ut"), (),
                   ("time_s", "mag_x_ut", "mag_y_ut", "mag_z_ut"), _mag),
    "ref": CsvSpec("ref", channels.REFERENCE,
                   ("time_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "heading_deg"),
                   ("vn_mps", "ve_mps", "vd_mps"), ("time_s",), _ref),
}


def read_header(path: Path, header: bytes) -> list[str]:
    """Column names of a CSV header line (BOM, blanks and quotes stripped); InputError if bad."""
    try:
        text = header.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{path}: line 1: header is not UTF-8 text") from None
    names = [n.strip().strip('"').strip() for n in text.rstrip("\r\n").split(",")]
    if not text.strip():
        raise InputError(f"{path}: empty file (a header row is required)")
    return names


def read_csv(path: str | os.PathLike[str], kind: str, report: SourceReport, axes: str = "frd",
             block_bytes: int = DEFAULT_BLOCK_BYTES) -> Iterator[np.ndarray]:
    """Stream the records of one telemetry CSV file, block by block.

    ``kind`` is one of ``imu, gnss, air, mag, ref``; yields structured arrays of
    ``channels.channel_dtype(SPECS[kind].topic)`` in SI units, FRD body axes.  Counts go to
    ``report`` (lines read, rejected with reasons, blank lines ignored); its ``notes`` get
    the file's SHA-256.
    """
    if kind not in SPECS:
        raise InputError(f"unknown CSV kind {kind!r} (one of {', '.join(SPECS)})")
    if axes not in ("frd", "gost"):
        raise InputError(f"--axes must be frd or gost, not {axes!r}")
    spec = SPECS[kind]
    path = Path(path)
    blocks = LineBlocks(path, block_bytes=block_bytes, skip_lines=1)
    if not blocks.header_lines:
        blocks.close()
        raise InputError(f"{path}: empty file (a header row is required)")
    names = read_header(path, blocks.header_lines[0])
    missing = [c for c in spec.required if c not in names]
    if missing:
        blocks.close()
        raise InputError(f"{path}: line 1: missing column(s) {', '.join(missing)} "
                         f"(a {kind} CSV needs {', '.join(spec.required)})")
    wanted = [c for c in names if c in spec.required or c in spec.optional]
    twice = sorted({c for c in wanted if wanted.count(c) > 1})
    if twice:
        blocks.close()
        raise InputError(f"{path}: line 1: column(s) {', '.join(twice)} appear more than once in the header")
    # pyarrow needs unique, non-empty names for every field: other columns get placeholders
    field_names = [n if n in wanted else f"_other_{i}" for i, n in enumerate(names)]
    for block, dt in stream_rows(blocks, field_names, wanted, report, lambda b: _validate(b, spec, report)):
        yield spec.convert(block.columns, dt, axes)
    report.read = max(blocks.lines - 1, 0)
    report.notes["sha256"] = blocks.sha256


def _validate(block: ColumnBlock, spec: CsvSpec, report: SourceReport) -> ColumnBlock:
    """Reject rows missing a needed value, with a negative time, or (gnss) without a valid fix."""
    for c in spec.needed_values:
        v = block.columns[c]
        block = reject_rows(block, np.isnan(v), f"empty value in column {c}", report)
    for c in spec.needed_values:
        v = block.columns[c]
        block = reject_rows(block, ~np.isfinite(v), f"infinite value in column {c}", report)
    block = reject_rows(block, block.columns["time_s"] < 0, "negative time_s", report)
    if spec.kind in ("gnss", "ref"):
        lat, lon = block.columns["lat_deg"], block.columns["lon_deg"]
        block = reject_rows(block, np.abs(lat) > 90, "lat_deg outside [-90, 90]", report)
        lon = block.columns["lon_deg"]
        block = reject_rows(block, (lon < -180) | (lon > 360), "lon_deg outside [-180, 360]", report)
    if spec.kind == "gnss":
        for c in ("fix", "sats"):
            if c in block.columns:
                v = block.columns[c]
                bad = ~np.isnan(v) & ~((v >= 0) & (v <= 1e6) & (v == np.round(v)))
                block = reject_rows(block, bad, f"{c} is not a non-negative integer", report)
        if "fix" in block.columns:
            block = reject_rows(block, block.columns["fix"] == 0, "no fix (fix = 0)", report)
    return block
