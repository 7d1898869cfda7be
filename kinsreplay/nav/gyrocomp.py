"""Gyro error compensation from frequency- and rate-dependent calibration tables.

The paper's Algorithm 1 (Kornilov et al., Trudy MAI 117, 2021, Figs. 4 and 5;
../shared/paper/DIGEST.md), run here over blocks of ``/imu`` records instead of inside each
gyro's MCU.  Per axis (body FRD), with u the measured rate and f the resonator frequency:

    FC[KFC]            frequency grid, Hz, increasing (a temperature proxy)
    c[KFC]             zero-signal (bias) constants at FC, rad/s: b(f) piecewise linear in f
    RC[KRC]            rate grid, rad/s, magnitudes, increasing, >= 0
    mk+[KFC][KRC]      scale-factor multipliers for positive rates, bilinear in (f, |r|)
    mk-[KFC][KRC]      the same for negative rates

    b  = c(f);   r = u - b - b0;   omega = mk(f, |r|, sign r) * r

b0 is the start-up write-off: the mean of u - b while standing still for ``startup_s``
seconds at the start (the paper's accumulated zero signal), less the Earth rate projected on
the body axes when it is given.  The intervals I_f, J_r are searched from the previous ones
(f and the rate change slowly), exactly as the flow chart does; the result equals a full
search.  Outside the grids the interpolation is clamped to the end values: f below FC[0] or
above FC[-1] and |r| above RC[-1] are counted per axis (``GyroCompensator.counts``); |r|
below RC[0] uses the RC[0] values by design (the scale factor hardly matters there).

Error-model background: Titterton & Weston, Strapdown Inertial Navigation Technology, 2nd ed.,
ch. 4 (gyro error terms) and ch. 8 (calibration); Groves, 2nd ed., sec. 4.4.

The calibration file is TOML (units at the edge: Hz, deg/h, deg/s; see README "Gyro
calibration"); :func:`load_gyro_calibration` validates it with one-line errors.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay.errors import InputError

DPH = math.pi / 180.0 / 3600.0        #: 1 deg/h in rad/s
DPS = math.pi / 180.0                 #: 1 deg/s in rad/s
AXES = ("x", "y", "z")
FORMAT_NAME = "kins-gyro-calibration"
FORMAT_VERSION = 1


@dataclass
class AxisCalibration:
    """Tables of one gyro axis, SI units: Hz, rad/s; scale-factor multipliers dimensionless."""

    freq_hz: np.ndarray          # FC (KFC,)
    bias_rps: np.ndarray         # c (KFC,)
    rate_rps: np.ndarray         # RC (KRC,), magnitudes
    scale_pos: np.ndarray        # mk+ (KFC, KRC)
    scale_neg: np.ndarray        # mk- (KFC, KRC)


@dataclass
class GyroCalibration:
    """Calibration tables of the three gyros (x, y, z, body FRD) plus free-form ``info`` strings."""

    axes: list[AxisCalibration]
    info: dict[str, str] = field(default_factory=dict)

    def to_toml(self) -> str:
        """The calibration file text (the format of README "Gyro calibration")."""
        import tomli_w

        doc: dict[str, Any] = {"format": FORMAT_NAME, "version": FORMAT_VERSION,
                               "info": {k: str(v) for k, v in self.info.items()}}
        for name, ax in zip(AXES, self.axes, strict=True):
            doc[name] = {
                "freq_hz": [float(v) for v in ax.freq_hz],
                "bias_dph": [float(v) for v in ax.bias_rps / DPH],
                "rate_dps": [float(v) for v in ax.rate_rps / DPS],
                "scale_pos": [[float(v) for v in row] for row in ax.scale_pos],
                "scale_neg": [[float(v) for v in row] for row in ax.scale_neg],
            }
        return tomli_w.dumps(doc)

    def save(self, path: str | Path) -> None:
        """Write the calibration file atomically."""
        from kinsreplay.fileio import atomic_output

        with atomic_output(path) as tmp:
            Path(tmp).write_text(self.to_toml())


def _vector(where: str, value: Any, name: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise InputError(f"{where}: '{name}' must be a non-empty list of numbers")
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
        raise InputError(f"{where}: '{name}' must hold only numbers")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: '{name}' holds NaN or infinite values")
    return arr


def _table(where: str, value: Any, name: str, shape: tuple[int, int]) -> np.ndarray:
    if not isinstance(value, list) or len(value) != shape[0]:
        raise InputError(f"{where}: '{name}' must have {shape[0]} rows (one per freq_hz point), "
                         f"got {len(value) if isinstance(value, list) else type(value).__name__}")
    rows = []
    for i, row in enumerate(value):
        r = _vector(where, row, f"{name}[{i}]")
        if r.shape != (shape[1],):
            raise InputError(f"{where}: '{name}[{i}]' must have {shape[1]} values (one per rate_dps "
                             f"point), got {r.size}")
        rows.append(r)
    tab = np.vstack(rows)
    if np.any(tab <= 0.5) or np.any(tab >= 2.0):
        raise InputError(f"{where}: '{name}' scale-factor multipliers must lie in (0.5, 2)")
    return tab


def _increasing(where: str, arr: np.ndarray, name: str) -> None:
    if arr.size > 1 and not np.all(np.diff(arr) > 0):
        k = int(np.argmax(np.diff(arr) <= 0))
        raise InputError(f"{where}: '{name}' must be strictly increasing "
                         f"(element {k + 1} = {arr[k + 1]} after {arr[k]})")


def parse_gyro_calibration(doc: dict[str, Any], origin: str) -> GyroCalibration:
    """Validate a parsed calibration document; ``origin`` names it in error messages."""
    if doc.get("format") != FORMAT_NAME:
        raise InputError(f"{origin}: not a gyro calibration file (format = \"{FORMAT_NAME}\" missing)")
    if doc.get("version") != FORMAT_VERSION:
        raise InputError(f"{origin}: unsupported calibration format version {doc.get('version')!r} "
                         f"(this tool reads version {FORMAT_VERSION})")
    unknown = sorted(set(doc) - {"format", "version", "info", *AXES})
    if unknown:
        raise InputError(f"{origin}: unknown key '{unknown[0]}' (known: format, version, info, x, y, z)")
    info = doc.get("info", {})
    if not isinstance(info, dict):
        raise InputError(f"{origin}: 'info' must be a table")
    axes = []
    for name in AXES:
        where = f"{origin} [{name}]"
        sec = doc.get(name)
        if not isinstance(sec, dict):
            raise InputError(f"{origin}: missing table [{name}]")
        keys = {"freq_hz", "bias_dph", "rate_dps", "scale_pos", "scale_neg"}
        missing = sorted(keys - set(sec))
        if missing:
            raise InputError(f"{where}: missing key '{missing[0]}'")
        extra = sorted(set(sec) - keys)
        if extra:
            raise InputError(f"{where}: unknown key '{extra[0]}'")
        fc = _vector(where, sec["freq_hz"], "freq_hz")
        _increasing(where, fc, "freq_hz")
        bias = _vector(where, sec["bias_dph"], "bias_dph")
        if bias.shape != fc.shape:
            raise InputError(f"{where}: 'bias_dph' has {bias.size} values but 'freq_hz' has {fc.size}")
        rc = _vector(where, sec["rate_dps"], "rate_dps")
        if np.any(rc < 0):
            raise InputError(f"{where}: 'rate_dps' holds rate magnitudes and must be >= 0")
        _increasing(where, rc, "rate_dps")
        pos = _table(where, sec["scale_pos"], "scale_pos", (fc.size, rc.size))
        neg = _table(where, sec["scale_neg"], "scale_neg", (fc.size, rc.size))
        axes.append(AxisCalibration(fc, bias * DPH, rc * DPS, pos, neg))
    return GyroCalibration(axes, {str(k): str(v) for k, v in info.items()})


def load_gyro_calibration(path: str | Path) -> GyroCalibration:
    """Read and validate a calibration TOML file; :class:`InputError` naming the file and the problem."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise InputError(f"{p}: calibration file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read calibration file: {exc}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from None
    return parse_gyro_calibration(doc, str(p))


def _pad(arrays: list[np.ndarray], width: int, fill: float) -> np.ndarray:
    out = np.full((len(arrays), width), fill)
    for k, a in enumerate(arrays):
        out[k, : a.size] = a
        out[k, a.size:] = a[-1]
    return out


def _pad3(tables: list[np.ndarray], kf: int, kr: int) -> np.ndarray:
    out = np.empty((len(tables), kf, kr))
    for k, t in enumerate(tables):
        full = np.empty((kf, kr))
        full[: t.shape[0], : t.shape[1]] = t
        full[t.shape[0]:, : t.shape[1]] = t[-1]
        full[:, t.shape[1]:] = full[:, t.shape[1] - 1: t.shape[1]]
        out[k] = full
    return out


class GyroCompensator:
    """Apply a :class:`GyroCalibration` to blocks of ``/imu`` records (stateful across blocks).

    ``startup_s``: length of the start-up write-off interval (0: no write-off); the samples in
    it are compensated with b0 = 0, b0 applies from its end.  ``earth_rate_body_rps``: Earth
    rate in body axes during that interval (rad/s, FRD), subtracted from the averaged zero
    signal (None: zero, then b0 also absorbs the Earth rate).  ``still_max_dps``: above this
    standard deviation on any axis the start was not still and no b0 is written off.
    """

    def __init__(self, cal: GyroCalibration, startup_s: float = 0.0,
                 earth_rate_body_rps: np.ndarray | None = None, still_max_dps: float = 0.5) -> None:
        self.cal = cal
        kf = max(ax.freq_hz.size for ax in cal.axes)
        kr = max(ax.rate_rps.size for ax in cal.axes)
        self._nfc = np.array([ax.freq_hz.size for ax in cal.axes], dtype=np.int64)
        self._nrc = np.array([ax.rate_rps.size for ax in cal.axes], dtype=np.int64)
        self._fc = _pad([ax.freq_hz for ax in cal.axes], kf, np.inf)
        self._c = _pad([ax.bias_rps for ax in cal.axes], kf, 0.0)
        self._rc = _pad([ax.rate_rps for ax in cal.axes], kr, np.inf)
        self._mkp = _pad3([ax.scale_pos for ax in cal.axes], kf, kr)
        self._mkn = _pad3([ax.scale_neg for ax in cal.axes], kf, kr)
        self.startup_s = float(startup_s)
        self.still_max_rps = float(still_max_dps) * DPS
        self.earth_body = (np.zeros(3) if earth_rate_body_rps is None
                           else np.asarray(earth_rate_body_rps, dtype=float).reshape(3))
        self._state = np.full(14, 0.0)
        self._state[0] = np.nan
        self._state[8:11] = np.nan
        self._istate = np.zeros(6, dtype=np.int64)
        self._counts = np.zeros(15, dtype=np.int64)
        self.samples = 0

    def process(self, imu: np.ndarray) -> np.ndarray:
        """Compensated copy of a block of ``kins.Imu`` records (gyro_x/y/z replaced, rad/s, FRD)."""
        from kinsreplay.nav._gyrocomp_kernels import compensate_block

        n = len(imu)
        out = imu.copy()
        if n == 0:
            return out
        freq = np.column_stack([imu["gyro_freq_x"], imu["gyro_freq_y"], imu["gyro_freq_z"]]).astype(float)
        if self.samples == 0 and np.all(np.isnan(freq)):
            raise InputError("/imu: the records carry no gyro resonant frequency (gyro_freq_x/y/z are NaN); "
                             "gyro compensation needs them")
        gyro = np.column_stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]]).astype(float)
        comp = np.empty((n, 3))
        compensate_block(np.ascontiguousarray(imu["time_s"], dtype=float), gyro, freq,
                         self._fc, self._nfc, self._c, self._rc, self._nrc, self._mkp, self._mkn,
                         self._state, self._istate, self.startup_s, self.still_max_rps,
                         self.earth_body, comp, self._counts)
        out["gyro_x"], out["gyro_y"], out["gyro_z"] = comp[:, 0], comp[:, 1], comp[:, 2]
        self.samples += n
        return out

    @property
    def b0_rps(self) -> np.ndarray:
        """The start-up write-off b0 (3,), rad/s (zeros until the start-up interval is over)."""
        return self._state[5:8].copy()

    @property
    def startup_status(self) -> str:
        """'off', 'running', 'done' or 'refused (not still)'."""
        if self.startup_s <= 0.0:
            return "off"
        return {0.0: "running", 1.0: "done", 2.0: "refused (not still)"}[float(self._state[1])]

    @property
    def counts(self) -> dict[str, Any]:
        """Samples seen and, per axis, samples clamped in f / in rate, f held, f missing."""
        c = self._counts
        return {"samples": self.samples,
                "freq_clamped": dict(zip(AXES, c[0:3].tolist(), strict=True)),
                "rate_clamped": dict(zip(AXES, c[3:6].tolist(), strict=True)),
                "freq_held": dict(zip(AXES, c[6:9].tolist(), strict=True)),
                "freq_missing": dict(zip(AXES, c[9:12].tolist(), strict=True)),
                "startup_samples": int(c[12])}

    def metadata(self) -> dict[str, str]:
        """What to record about the compensation in the output file."""
        md = {"startup": self.startup_status,
              "b0_dph": ", ".join(f"{v / DPH:.3f}" for v in self.b0_rps)}
        for key, value in self.counts.items():
            md[key] = str(value)
        md.update({f"cal_{k}": v for k, v in self.cal.info.items()})
        return md
