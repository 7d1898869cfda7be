"""The comparison CSV of a replay output (``kins-replay export OUT.mcap --csv FILE``).

One row per solution epoch (``/nav/solution``; thinned with ``--rate``, see
:mod:`kinsreplay.replay.thinning`), ``time_s`` on the recording's own clock. Columns, in this
order (DESIGN.md's contract; degrees at this edge, heading in [0, 360)):

``time_s, lat_deg, lon_deg, alt_m, vn_mps, ve_mps, vd_mps, roll_deg, pitch_deg, heading_deg``;
the reference interpolated to the epoch with a ``ref_`` prefix (empty where there is none);
``err_north_m, err_east_m, err_down_m, err_horizontal_m, err_vn_mps, err_ve_mps, err_vd_mps,
err_roll_deg, err_pitch_deg, err_heading_deg`` (solution minus reference; position in NED at
the reference position; angles wrapped to (−180, 180]); ``mode`` (the mode's name:
autonomous, baro-inertial, ins-gnss, free-inertial), ``gnss_used`` (0/1), ``in_outage``
(0/1); and, when the file has ``/nav/airdata``, ``ias_mps, tas_mps, mach, h_abs_m, h_rel_m,
vz_mps`` from the latest air-data sample at or before the epoch (empty when it is more than
``replay.airdata_hold_s`` old).

The reference and its errors are those the replay used (``--against`` and the reference gap
limit, read from the file's metadata), recomputed with :class:`kinsreplay.analysis.errors.ErrorStream`:
the reference interpolated to each solution epoch (``/nav/error`` is the other way round, at the
reference's epochs; at an epoch both clocks share the two agree exactly). Streaming: bounded memory.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kinsreplay.channels import MODE_CODES, NAV_AIRDATA, NAV_SOLUTION, REFERENCE, TRUTH
from kinsreplay.errors import InputError

DEG = 180.0 / math.pi

SOLUTION_COLUMNS = ["time_s", "lat_deg", "lon_deg", "alt_m", "vn_mps", "ve_mps", "vd_mps",
                    "roll_deg", "pitch_deg", "heading_deg"]
REF_COLUMNS = ["ref_" + c for c in SOLUTION_COLUMNS[1:]]
ERR_COLUMNS = ["err_north_m", "err_east_m", "err_down_m", "err_horizontal_m", "err_vn_mps", "err_ve_mps",
               "err_vd_mps", "err_roll_deg", "err_pitch_deg", "err_heading_deg"]
FLAG_COLUMNS = ["mode", "gnss_used", "in_outage"]
AIR_COLUMNS = ["ias_mps", "tas_mps", "mach", "h_abs_m", "h_rel_m", "vz_mps"]

_MODE_NAMES = {v: k for k, v in MODE_CODES.items()}


def csv_columns(with_air: bool) -> list[str]:
    """The CSV header, in order."""
    return SOLUTION_COLUMNS + REF_COLUMNS + ERR_COLUMNS + FLAG_COLUMNS + (AIR_COLUMNS if with_air else [])


def _state_columns(rec: np.ndarray, prefix: str = "") -> dict[str, np.ndarray]:
    return {
        prefix + "lat_deg": rec["lat_rad"] * DEG,
        prefix + "lon_deg": rec["lon_rad"] * DEG,
        prefix + "alt_m": rec["alt_m"],
        prefix + "vn_mps": rec["vn_mps"],
        prefix + "ve_mps": rec["ve_mps"],
        prefix + "vd_mps": rec["vd_mps"],
        prefix + "roll_deg": rec["roll_rad"] * DEG,
        prefix + "pitch_deg": rec["pitch_rad"] * DEG,
        prefix + "heading_deg": rec["heading_rad"] * DEG,
    }


class _AirHold:
    """Latest air-data record at or before each epoch (zero-order hold, at most ``max_age_s`` old)."""

    def __init__(self, max_age_s: float) -> None:
        self.max_age_s = max_age_s
        self._last: np.ndarray | None = None

    def at(self, air: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
        src = air if self._last is None else np.concatenate([self._last, air])
        out = {c: np.full(len(t), np.nan) for c in AIR_COLUMNS}
        if len(src):
            i = np.searchsorted(src["time_s"], t, side="right") - 1
            ok = i >= 0
            ic = np.clip(i, 0, len(src) - 1)
            ok &= (t - src["time_s"][ic]) <= self.max_age_s
            for c in AIR_COLUMNS:
                out[c] = np.where(ok, src[c][ic], np.nan)
            self._last = src[-1:]
        return out


def export_csv(mcap_path: str | Path, csv_path: str | Path, rate_hz: float | None = None,
               block_s: float = 60.0) -> dict[str, int]:
    """Write the comparison CSV of replay output ``mcap_path``; returns counts (rows, epochs read)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from kinsreplay.analysis.errors import ErrorStream
    from kinsreplay.fileio import atomic_output
    from kinsreplay.replay.thinning import Thinner
    from kinsreplay.store import McapReader

    with McapReader(mcap_path) as reader:
        topics = reader.topics()
        if NAV_SOLUTION not in topics:
            raise InputError(
                f"{mcap_path}: no {NAV_SOLUTION} channel (not a replay output?); the file has: "
                f"{', '.join(sorted(topics)) or 'no channels'}"
            )
        meta = reader.metadata().get("kinsreplay.replay", {})
        ref_topic = meta.get("reference_channel") or (REFERENCE if REFERENCE in topics else
                                                       TRUTH if TRUTH in topics else "")
        if ref_topic and ref_topic not in topics:
            ref_topic = ""
        max_gap = float(meta.get("reference_max_gap_s", "1.0"))
        with_air = NAV_AIRDATA in topics
        hold = _AirHold(float(meta.get("airdata_hold_s", "1.0")))
        thinner = Thinner(rate_hz) if rate_hz else None
        stream = ErrorStream(max_gap) if ref_topic else None
        read_topics = [NAV_SOLUTION, *([ref_topic] if ref_topic else [])]
        read_topics += [NAV_AIRDATA] if with_air else []
        columns = csv_columns(with_air)
        counts = {"epochs_read": 0, "rows": 0}
        pending_air: dict[str, np.ndarray] = {c: np.empty(0) for c in AIR_COLUMNS}
        mode_codes = np.array(sorted(_MODE_NAMES), dtype=np.int64)
        mode_names = [_MODE_NAMES[int(k)] for k in mode_codes]

        schema = pa.schema([(c, pa.string() if c == "mode" else pa.int64() if c in ("gnss_used", "in_outage")
                             else pa.float64()) for c in columns])
        wopts = pacsv.WriteOptions(quoting_style="none", quoting_header="none")
        with atomic_output(csv_path) as tmp, pacsv.CSVWriter(str(tmp), schema, write_options=wopts) as f:

            def emit(sol: np.ndarray, err: np.ndarray | None, air_cols: dict[str, np.ndarray]) -> None:
                if len(sol) == 0:
                    return
                n_rows = len(sol)
                cols: dict[str, np.ndarray] = {"time_s": sol["time_s"], **_state_columns(sol)}
                if stream is not None:
                    cols.update(_state_columns(stream.last_reference, "ref_"))
                names = ("north_m", "east_m", "down_m", "horizontal_m", "vn_mps", "ve_mps", "vd_mps")
                if err is not None:
                    for c, n in zip(ERR_COLUMNS[:7], names, strict=True):
                        cols[c] = err[n]
                    for c, n in zip(ERR_COLUMNS[7:], ("roll_rad", "pitch_rad", "heading_rad"), strict=True):
                        cols[c] = err[n] * DEG
                codes = sol["mode"].astype(np.int64)
                cols["gnss_used"] = sol["gnss_used"].astype(np.int64)
                cols["in_outage"] = sol["in_outage"].astype(np.int64)
                if with_air:
                    cols.update(air_cols)
                arrays = []
                for c in columns:
                    if c == "mode":
                        idx = pa.array(np.searchsorted(mode_codes, codes))
                        names_arr = pa.DictionaryArray.from_arrays(idx, pa.array(mode_names))
                        arrays.append(names_arr.cast(pa.string()))
                    elif c in cols:
                        v = np.asarray(cols[c])
                        mask = ~np.isfinite(v) if v.dtype.kind == "f" else None
                        arrays.append(pa.array(v, mask=mask))
                    else:
                        arrays.append(pa.nulls(n_rows, pa.float64()))
                f.write_table(pa.Table.from_arrays(arrays, schema=schema))
                counts["rows"] += n_rows

            for _t0, _t1, block in reader.iter_blocks(read_topics, block_s=block_s):
                sol = block.get(NAV_SOLUTION)
                if sol is None:
                    continue
                counts["epochs_read"] += len(sol)
                if thinner is not None:
                    sol = thinner.thin(sol)
                air_cols = hold.at(block[NAV_AIRDATA], sol["time_s"]) if with_air else {}
                if stream is None:
                    emit(sol, None, air_cols)
                    continue
                stream.push_reference(block[ref_topic])
                if with_air:
                    pending_air = {c: np.concatenate([pending_air[c], air_cols[c]]) for c in AIR_COLUMNS}
                ready, err = stream.push_solution(sol)
                n = len(ready)
                emit(ready, err, {c: pending_air[c][:n] for c in AIR_COLUMNS})
                pending_air = {c: pending_air[c][n:] for c in AIR_COLUMNS}
            if stream is not None:
                ready, err = stream.finish()
                emit(ready, err, pending_air)
    return counts
