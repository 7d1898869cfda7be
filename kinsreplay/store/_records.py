"""Validation and conversion of user records to a channel's numpy record dtype.

A record set breaking its schema (unknown or missing required columns, wrong field types,
bad times) is refused with a :class:`kinsreplay.errors.KinsError` naming the channel and the
problem.  Required columns: ``time_s`` and every integer (``fixed32``) field; float columns
that are missing are filled with NaN.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kinsreplay.errors import KinsError

#: the largest time representable as an MCAP uint64 nanosecond log time, s
MAX_TIME_S = float(np.iinfo(np.uint64).max) / 1e9 * 0.999


def _coerce_column(topic: str, name: str, value: Any, kind: np.dtype, n: int | None) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1:
        raise KinsError(f"{topic}: column {name!r} must be one-dimensional, got shape {arr.shape}")
    if n is not None and len(arr) != n:
        raise KinsError(f"{topic}: column {name!r} has {len(arr)} values, expected {n}")
    if kind.kind == "f":
        if arr.dtype.kind not in "fiub":
            raise KinsError(f"{topic}: column {name!r} must be numeric (double), got dtype {arr.dtype}")
        return arr.astype(np.float64, copy=False)
    # fixed32
    if arr.dtype.kind == "b":
        return arr.astype(np.uint32)
    if arr.dtype.kind not in "iu":
        raise KinsError(f"{topic}: column {name!r} must be integer (fixed32), got dtype {arr.dtype}")
    if len(arr) and (arr.min() < 0 or arr.max() > 0xFFFFFFFF):
        raise KinsError(f"{topic}: column {name!r} has values outside the fixed32 range [0, 2**32)")
    return arr.astype(np.uint32)


def coerce_records(topic: str, records: Any, dtype: np.dtype) -> np.ndarray:
    """``records`` (structured array of ``dtype`` or a mapping of equal-length columns) as a
    contiguous structured array of ``dtype``; KinsError when it breaks the schema."""
    if isinstance(records, np.ndarray) and records.dtype.names is not None:
        fields = records.dtype.fields or {}
        if (
            records.dtype != dtype
            and set(fields) == set(dtype.names)
            and all(fields[f][0] == dtype[f] for f in dtype.names)
        ):
            # same fields and types in another order or with padding: repack
            repacked = np.empty(records.shape, dtype=dtype)
            for f in dtype.names:
                repacked[f] = records[f]
            records = repacked
        if records.dtype != dtype:
            have = dict(records.dtype.fields or {})
            missing = [f for f in dtype.names if f not in have]
            extra = [f for f in have if f not in dtype.fields]
            wrong = [
                f"{f} is {have[f][0]} not {dtype[f]}"
                for f in dtype.names
                if f in have and have[f][0] != dtype[f]
            ]
            detail = (
                "; ".join(
                    p
                    for p in (
                        f"missing {missing}" if missing else "",
                        f"unknown {extra}" if extra else "",
                        ", ".join(wrong),
                    )
                    if p
                )
                or "field order differs"
            )
            raise KinsError(f"{topic}: records do not match the channel schema dtype: {detail}")
        if records.ndim != 1:
            raise KinsError(f"{topic}: records must be one-dimensional, got shape {records.shape}")
        out = np.ascontiguousarray(records)
    elif isinstance(records, Mapping):
        unknown = [k for k in records if k not in dtype.fields]
        if unknown:
            raise KinsError(f"{topic}: unknown columns {unknown}; the schema has {list(dtype.names)}")
        required = ["time_s"] + [f for f in dtype.names if dtype[f].kind != "f"]
        missing = [f for f in required if f not in records]
        if missing:
            raise KinsError(f"{topic}: missing required columns {missing}")
        n = len(np.asarray(records["time_s"]).reshape(-1))
        out = np.empty(n, dtype=dtype)
        for name in dtype.names:
            if name in records:
                out[name] = _coerce_column(topic, name, records[name], dtype[name], n)
            else:
                out[name] = np.nan
    else:
        raise KinsError(
            f"{topic}: records must be a numpy structured array or a dict of columns, "
            f"got {type(records).__name__}"
        )
    t = out["time_s"]
    bad = ~np.isfinite(t) | (t < 0) | (t > MAX_TIME_S)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise KinsError(f"{topic}: record {i} has time_s = {t[i]!r}; times must be finite and >= 0 s")
    return out


def check_times(topic: str, times_s: Any, n: int) -> np.ndarray:
    """``times_s`` as a float64 array of ``n`` finite, non-negative times (s)."""
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    if len(t) != n:
        raise KinsError(f"{topic}: {n} messages but {len(t)} times")
    bad = ~np.isfinite(t) | (t < 0) | (t > MAX_TIME_S)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise KinsError(f"{topic}: message {i} has time {t[i]!r} s; times must be finite and >= 0 s")
    return t
