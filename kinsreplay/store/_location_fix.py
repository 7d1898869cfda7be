"""Vectorised protobuf encoder of ``foxglove.LocationFix`` messages from numpy columns.

Follows the protobuf wire format (https://protobuf.dev/programming-guides/encoding/) and the
protobuf library's canonical proto3 serialization, so the bytes equal
``LocationFix(...).SerializeToString()``: fields in field-number order, a scalar field left out
when its value is the default (all-zero bits: ``-0.0`` is written), the ``timestamp`` message
always present (``seconds``/``nanos`` left out when 0), ``position_covariance`` packed.

Field numbers (foxglove.LocationFix): latitude 1, longitude 2, altitude 3 (double);
position_covariance 4 (repeated double, packed); position_covariance_type 5 (enum);
timestamp 6 (google.protobuf.Timestamp: seconds 1 int64, nanos 2 int32); frame_id 7 (string).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _varint_len(v: np.uint64) -> int:
    n = 1
    while v >= np.uint64(0x80):
        v >>= np.uint64(7)
        n += 1
    return n


@numba.njit(cache=True)
def _put_varint(out: np.ndarray, pos: int, v: np.uint64) -> int:
    while v >= np.uint64(0x80):
        out[pos] = np.uint8((v & np.uint64(0x7F)) | np.uint64(0x80))
        v >>= np.uint64(7)
        pos += 1
    out[pos] = np.uint8(v)
    return pos + 1


@numba.njit(cache=True)
def _put_double(out: np.ndarray, pos: int, tag: int, bits: np.uint64) -> int:
    out[pos] = tag
    for b in range(8):
        out[pos + 1 + b] = np.uint8((bits >> np.uint64(8 * b)) & np.uint64(0xFF))
    return pos + 9


@numba.njit(cache=True)
def _encode(
    lat: np.ndarray,
    lon: np.ndarray,
    alt: np.ndarray,
    cov: np.ndarray,
    has_cov: bool,
    cov_type: np.ndarray,
    sec: np.ndarray,
    nanos: np.ndarray,
    frame: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Payload bytes of every message (one flat array) and their offsets (n + 1)."""
    n = lat.shape[0]
    offsets = np.empty(n + 1, dtype=np.int64)
    offsets[0] = 0
    for i in range(n):
        size = 0
        if lat[i] != 0:
            size += 9
        if lon[i] != 0:
            size += 9
        if alt[i] != 0:
            size += 9
        if has_cov:
            size += 2 + 72
        if cov_type[i] != 0:
            size += 1 + _varint_len(np.uint64(cov_type[i]))
        ts = 0
        if sec[i] != 0:
            ts += 1 + _varint_len(sec[i])
        if nanos[i] != 0:
            ts += 1 + _varint_len(nanos[i])
        size += 2 + ts
        if frame.shape[0]:
            size += 2 + frame.shape[0]
        offsets[i + 1] = offsets[i] + size
    out = np.empty(offsets[n], dtype=np.uint8)
    for i in range(n):
        p = offsets[i]
        if lat[i] != 0:
            p = _put_double(out, p, 0x09, lat[i])
        if lon[i] != 0:
            p = _put_double(out, p, 0x11, lon[i])
        if alt[i] != 0:
            p = _put_double(out, p, 0x19, alt[i])
        if has_cov:
            out[p] = 0x22
            out[p + 1] = 72
            p += 2
            for k in range(9):
                bits = cov[i, k]
                for b in range(8):
                    out[p + b] = np.uint8((bits >> np.uint64(8 * b)) & np.uint64(0xFF))
                p += 8
        if cov_type[i] != 0:
            out[p] = 0x28
            p = _put_varint(out, p + 1, np.uint64(cov_type[i]))
        ts = 0
        if sec[i] != 0:
            ts += 1 + _varint_len(sec[i])
        if nanos[i] != 0:
            ts += 1 + _varint_len(nanos[i])
        out[p] = 0x32
        out[p + 1] = ts
        p += 2
        if sec[i] != 0:
            out[p] = 0x08
            p = _put_varint(out, p + 1, sec[i])
        if nanos[i] != 0:
            out[p] = 0x10
            p = _put_varint(out, p + 1, nanos[i])
        if frame.shape[0]:
            out[p] = 0x3A
            out[p + 1] = frame.shape[0]
            p += 2
            for k in range(frame.shape[0]):
                out[p + k] = frame[k]
    return out, offsets


def encode_location_fixes(
    time_s: np.ndarray,
    latitude_deg: np.ndarray,
    longitude_deg: np.ndarray,
    altitude_m: np.ndarray,
    covariance: np.ndarray | None,
    covariance_type: np.ndarray,
    frame_id: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Serialized ``foxglove.LocationFix`` payloads: (bytes, offsets) with message ``i`` at
    ``bytes[offsets[i]:offsets[i + 1]]``.

    Args:
        time_s: message timestamps, s >= 0 (split into whole seconds and nanoseconds,
            nanoseconds rounded and capped at 999,999,999).
        latitude_deg, longitude_deg: WGS-84 degrees; altitude_m: metres above the ellipsoid.
        covariance: (N, 9) position covariance, m², ENU, row-major; None leaves it out.
        covariance_type: (N,) 0 unknown, 1 approximated, 2 diagonal known, 3 known.
        frame_id: frame name (under 128 UTF-8 bytes).
    """
    t = np.asarray(time_s, dtype=np.float64)
    sec = np.floor(t)
    nanos = np.minimum(np.round((t - sec) * 1e9), 999_999_999)
    frame = np.frombuffer(frame_id.encode(), dtype=np.uint8)
    if len(frame) >= 128:
        raise ValueError("frame_id must be under 128 bytes")

    def bits(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)

    has_cov = covariance is not None
    cov = bits(covariance) if has_cov else np.zeros((len(t), 9), dtype=np.uint64)
    return _encode(
        bits(latitude_deg),
        bits(longitude_deg),
        bits(altitude_m),
        cov.reshape(len(t), 9),
        has_cov,
        np.ascontiguousarray(covariance_type, dtype=np.int64),
        sec.astype(np.uint64),
        nanos.astype(np.uint64),
        frame,
    )
