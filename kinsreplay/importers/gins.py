"""Importer for the i2Nav / KF-GINS text formats used by public GNSS/INS data sets
(KF-GINS, the i2Nav "awesome-gins-datasets", IMU-Array).

Blank- (or comma-) separated columns, no header:

- IMU (``--imu``): ``time dtheta_x dtheta_y dtheta_z dv_x dv_y dv_z`` — GPS seconds of week,
  angle increments (rad) and velocity increments (m/s) over (t_prev, t], body axes FRD as
  KF-GINS uses (x forward, y right, z down).  Extra columns (an odometer) are ignored.
  Written to ``/imu`` as mean rate dtheta/dt and mean specific force dv/dt with
  dt = t - t_prev (the first sample: the median of the first intervals).
- GNSS (``--gnss``): ``time lat lon h std_n std_e std_d`` (deg, deg, m, m) -> ``/gnss``
  (heights ellipsoidal); 13-column files that add ``vn ve vd std_vn std_ve std_vd`` give the
  velocity and its 1-sigma (the largest of the three).
- truth ``.nav`` (``--truth``): ``week sow lat lon h vn ve vd roll pitch yaw`` (deg, m, m/s,
  deg) -> ``/reference``; yaw is the heading, wrapped to [0, 360).

Time: seconds of week minus ``time_origin`` (by default the whole second at or before the
first IMU sample), recorded in the metadata; rows before the origin are rejected.  A week
rollover inside a file is not handled.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers._columns import ColumnBlock, normalise_whitespace, reject_rows, stream_rows
from kinsreplay.importers._text import DEFAULT_BLOCK_BYTES, LineBlocks, open_input
from kinsreplay.importers.csv_telemetry import wrap_2pi, wrap_pi
from kinsreplay.importers.report import SourceReport

DEG = math.pi / 180.0
#: column layouts: kind -> (names of the leading columns, minimum column count)
LAYOUTS: dict[str, tuple[tuple[str, ...], int]] = {
    "imu": (("t", "dthx", "dthy", "dthz", "dvx", "dvy", "dvz"), 7),
    "gnss": (("t", "lat", "lon", "h", "sn", "se", "sd", "vn", "ve", "vd", "svn", "sve", "svd"), 7),
    "truth": (("week", "t", "lat", "lon", "h", "vn", "ve", "vd", "roll", "pitch", "yaw"), 11),
}


def _first_fields(path: Path) -> list[str]:
    """Fields of the first non-blank line of ``path``."""
    with open_input(path) as f:
        for raw in f:
            text = normalise_whitespace(raw.replace(b",", b" ")).strip()
            if text:
                return text.decode("ascii", "replace").split(" ")
    raise InputError(f"{path}: empty file")


def default_time_origin(imu_path: str | os.PathLike[str]) -> float:
    """The whole GPS second of week at or before the first IMU sample of ``imu_path``."""
    path = Path(imu_path)
    fields = _first_fields(path)
    try:
        return float(math.floor(float(fields[0])))
    except ValueError:
        raise InputError(f"{path}: line 1: first field {fields[0]!r} is not a time in seconds") from None


def read_gins(path: str | os.PathLike[str], kind: str, report: SourceReport, time_origin: float,
              block_bytes: int = DEFAULT_BLOCK_BYTES) -> Iterator[np.ndarray]:
    """Stream the records of one KF-GINS text file (``kind``: imu, gnss or truth)."""
    if kind not in LAYOUTS:
        raise InputError(f"unknown KF-GINS file kind {kind!r} (imu, gnss or truth)")
    path = Path(path)
    names_all, minimum = LAYOUTS[kind]
    n_fields = len(_first_fields(path))
    if n_fields < minimum:
        raise InputError(f"{path}: line 1: {n_fields} columns, a KF-GINS {kind} file has at least {minimum}")
    if kind == "gnss" and n_fields not in (7, 13):
        raise InputError(f"{path}: line 1: {n_fields} columns; a KF-GINS GNSS file has 7 or 13")
    names = list(names_all[:n_fields]) + [f"_extra{i}" for i in range(n_fields - len(names_all))]
    wanted = [n for n in names if not n.startswith("_extra")]
    blocks = LineBlocks(path, block_bytes=block_bytes)
    comma = b"," in _peek(path)

    def validate(block: ColumnBlock) -> ColumnBlock:
        for c in wanted:
            block = reject_rows(block, ~np.isfinite(block.columns[c]), f"missing or non-finite {c}", report)
        block.columns["t"] = block.columns["t"] - time_origin
        block = reject_rows(block, block.columns["t"] < 0, "time before the time origin", report)
        if kind != "imu":
            bad = np.abs(block.columns["lat"]) > 90
            block = reject_rows(block, bad, "latitude outside [-90, 90]", report)
            bad = np.abs(block.columns["lon"]) > 360
            block = reject_rows(block, bad, "longitude outside [-360, 360]", report)
        return block

    source = ((first, data.replace(b",", b" ")) for first, data in blocks) if comma else blocks
    for block, dt in stream_rows(source, names, wanted, report, validate, time_column="t", whitespace=True):
        yield _convert(kind, block.columns, dt)
    report.read = blocks.lines
    report.notes["sha256"] = blocks.sha256
    report.notes["time origin"] = f"GPS second of week {time_origin!r} is recording time 0"


def _peek(path: Path) -> bytes:
    with open_input(path) as f:
        return f.read(4096)


def _convert(kind: str, c: dict[str, np.ndarray], dt: np.ndarray) -> np.ndarray:
    n = dt.size
    if kind == "imu":
        out = channels.empty_records(channels.IMU, n)
        out["time_s"], out["dt_s"] = c["t"], dt
        for ours, theirs in (("gyro_x", "dthx"), ("gyro_y", "dthy"), ("gyro_z", "dthz"),
                             ("acc_x", "dvx"), ("acc_y", "dvy"), ("acc_z", "dvz")):
            out[ours] = c[theirs] / dt
        return out
    if kind == "gnss":
        out = channels.empty_records(channels.GNSS, n)
        out["time_s"] = c["t"]
        out["lat_rad"], out["lon_rad"], out["alt_m"] = c["lat"] * DEG, c["lon"] * DEG, c["h"]
        out["pos_std_n_m"], out["pos_std_e_m"], out["pos_std_d_m"] = c["sn"], c["se"], c["sd"]
        if "vn" in c:
            out["vn_mps"], out["ve_mps"], out["vd_mps"] = c["vn"], c["ve"], c["vd"]
            out["vel_std_mps"] = np.maximum(np.maximum(c["svn"], c["sve"]), c["svd"])
        out["fix_type"] = 1
        return out
    out = channels.empty_records(channels.REFERENCE, n)
    out["time_s"] = c["t"]
    out["lat_rad"], out["lon_rad"], out["alt_m"] = c["lat"] * DEG, c["lon"] * DEG, c["h"]
    out["vn_mps"], out["ve_mps"], out["vd_mps"] = c["vn"], c["ve"], c["vd"]
    out["roll_rad"] = wrap_pi(c["roll"] * DEG)
    out["pitch_rad"] = c["pitch"] * DEG
    out["heading_rad"] = wrap_2pi(c["yaw"] * DEG)
    return out
