"""Importer for NMEA 0183 logs of a GNSS receiver (``/gnss``) or a GNSS attitude receiver
such as the MRK-32 (``/reference``).

Sentences (any talker id): GGA (position, fix quality, satellites, HDOP, height = MSL altitude
+ geoid separation, i.e. ellipsoidal), GNS (the same for multi-constellation receivers; mode
characters R -> RTK fixed, F -> RTK float, D/P -> differential, A -> autonomous, else no fix),
RMC (position, speed and course, date; status V = no fix), ZDA (date), VTG (speed and
course), GST (1-sigma latitude/longitude/altitude errors in metres -> ``pos_std_n/e/d``),
HDT (true heading), and the dual-antenna attitude sentences PASHR
(Ashtech/Trimble ``$PASHR,time,heading,T,roll,pitch,...``), ``$PASHR,HPR`` (Ashtech),
``$PSAT,HPR`` (Hemisphere) and ``$--HPR`` (time, heading, pitch, roll, quality).  Attitude
angles are taken with aerospace signs (roll right wing down, pitch nose up positive).
Horizontal velocity is speed over ground along the course: vn = s cos(c), ve = s sin(c);
vd is not in NMEA and stays NaN.  pynmea2 parses the standard sentences; the HPR forms it does
not know are split by hand.  Other sentences (GSV, GSA, ...) are counted as ignored.

Every sentence's checksum is verified.  Sentences with the same UTC time make one epoch (HDT
and VTG, which carry no time, join the current epoch).  An epoch whose fix is invalid (GGA
quality 0 or 6, RMC status V, HPR quality 0) is kept out and counted.

Time: a line may start with a recorder timestamp ``time_s,`` (seconds of the recording
clock) before the sentence; the epoch then gets the timestamp of its first line (the arrival
time; receiver latency is not removed).  Without prefixes, time_s = UTC of the epoch (date
from RMC, or ``date``) minus ``time_base`` (the UTC instant of recording time 0), an explicit
alignment that is recorded in the metadata.
"""

from __future__ import annotations

import datetime as dt
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import reduce
from operator import xor
from pathlib import Path

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import InputError
from kinsreplay.importers._limits import MAX_TIME_S, TOO_LATE
from kinsreplay.importers._text import DEFAULT_BLOCK_BYTES, LineBlocks
from kinsreplay.importers.report import SourceReport

KNOT_MPS = 1852.0 / 3600.0
DEG = math.pi / 180.0
#: GGA quality indicator -> GnssFix.fix_type (0 none, 1 autonomous, 2 differential, 4 RTK fixed, 5 RTK float)
GGA_FIX_TYPE = {1: 1, 2: 2, 3: 2, 4: 4, 5: 5, 7: 1, 8: 1, 9: 2}
#: epochs flushed per yielded block
BLOCK_EPOCHS = 4096

_PREFIX = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*[,;\s]\s*(?=[$!])")


@dataclass
class _Epoch:
    """What the sentences of one epoch said (SI units, NaN where not said)."""

    line: int
    utc_key: str | None = None
    utc_sod: float = math.nan
    recorder_s: float = math.nan
    date: dt.date | None = None
    lat: float = math.nan
    lon: float = math.nan
    alt: float = math.nan
    fix_type: int = -1
    num_sats: int = 0
    hdop: float = math.nan
    speed: float = math.nan
    course: float = math.nan
    std: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    heading: float = math.nan
    pitch: float = math.nan
    roll: float = math.nan
    invalid: str | None = None
    invalid_line: int = 0
    has_position: bool = False
    has_attitude: bool = False
    lines: list[int] = field(default_factory=list)


class _NoTimeError(Exception):
    """A sentence whose UTC time field is empty (receivers send these before the first fix)."""


def checksum_ok(sentence: str) -> bool | None:
    """True/False for a sentence ``$...*hh`` whose checksum matches / does not; None if it has none."""
    star = sentence.rfind("*")
    if star < 0:
        return None
    given = sentence[star + 1: star + 3]
    try:
        want = int(given, 16)
    except ValueError:
        return False
    calc = reduce(xor, sentence[1:star].encode("latin-1"), 0)
    return calc == want and len(given) == 2


def utc_seconds(field_text: str) -> float:
    """``hhmmss[.sss]`` to seconds of the UTC day; ValueError if malformed."""
    f = field_text.strip()
    if len(f) < 6 or not f[:6].isdigit():
        raise ValueError(f"bad UTC time {field_text!r}")
    h, m, s = int(f[0:2]), int(f[2:4]), float(f[4:])
    if h > 23 or m > 59 or not 0 <= s < 61:
        raise ValueError(f"bad UTC time {field_text!r}")
    return h * 3600.0 + m * 60.0 + s


def _count(text: str) -> int:
    """A satellite count field (0 when empty); ValueError unless 0 <= n < 1000."""
    text = text.strip()
    n = int(text) if text else 0
    if not 0 <= n < 1000:
        raise ValueError(f"satellite count {text!r} out of range")
    return n


def _f(text: str) -> float:
    """A numeric field, NaN when empty; ValueError if not a number."""
    text = text.strip()
    if not text:
        return math.nan
    value = float(text)
    if math.isinf(value):
        raise ValueError(f"infinite value {text!r}")
    return value


def _latlon(value: str, hemi: str, degree_digits: int) -> float:
    """``ddmm.mmmm``/``dddmm.mmmm`` with N/S/E/W to signed degrees; ValueError if malformed or
    empty (a sentence that claims a fix must give its position)."""
    value = value.strip()
    if not value:
        raise ValueError("empty latitude or longitude")
    deg = float(value[:degree_digits])
    minutes = float(value[degree_digits:])
    if minutes >= 60 or deg < 0:
        raise ValueError(f"bad coordinate {value!r}")
    out = deg + minutes / 60.0
    if out > (90.0 if degree_digits == 2 else 180.0):
        raise ValueError(f"coordinate {value!r} out of range")
    hemi = hemi.strip().upper()
    if hemi in ("S", "W"):
        return -out
    if hemi not in ("N", "E"):
        raise ValueError(f"bad hemisphere {hemi!r}")
    return out


@dataclass
class NmeaOptions:
    """How to read an NMEA log: role (``gnss`` or ``reference``), date, time base."""

    role: str = "gnss"
    date: dt.date | None = None
    time_base: dt.datetime | None = None


class _Decoder:
    """Turns lines into epochs, keeping the state between lines (date, current epoch)."""

    def __init__(self, opts: NmeaOptions, report: SourceReport) -> None:
        self.opts = opts
        self.report = report
        self.epoch: _Epoch | None = None
        self.done: list[_Epoch] = []
        self.prefixed: bool | None = None
        self.counts: dict[str, int] = {}

    # -- lines ---------------------------------------------------------------------------
    def line(self, number: int, raw: bytes) -> None:
        rep = self.report
        text = raw.strip()
        if not text:
            rep.ignored += 1
            return
        try:
            line = text.decode("ascii")
        except UnicodeDecodeError:
            rep.reject("not ASCII text", number)
            return
        m = _PREFIX.match(line)
        recorder = math.nan
        if m:
            recorder = float(m.group(1))
            line = line[m.end():]
        if self.prefixed is None and line.startswith(("$", "!")):
            self.prefixed = m is not None
        if not line.startswith("$"):
            rep.reject("not an NMEA sentence", number)
            return
        if self.prefixed and m is None:
            rep.reject("no recorder time prefix (other lines have one)", number)
            return
        if not self.prefixed and m is not None:
            rep.reject("recorder time prefix where the first lines had none", number)
            return
        ok = checksum_ok(line)
        if ok is None:
            rep.reject("no checksum", number)
            return
        if not ok:
            rep.reject("checksum mismatch", number)
            return
        if self.prefixed and not math.isfinite(recorder):
            rep.reject("recorder time prefix is not finite", number)
            return
        body = line[1: line.rfind("*")]
        fields = body.split(",")
        address = fields[0].upper()
        try:
            kind = self._dispatch(address, fields, line, number, recorder)
        except _NoTimeError:
            rep.reject(f"{address} without UTC time (no fix yet)", number)
            return
        except (ValueError, IndexError, TypeError, ArithmeticError) as exc:
            rep.reject(f"malformed {address} sentence ({_short(exc)})", number)
            if self.epoch is not None and self.epoch.lines == [number]:
                self.epoch = None  # the epoch this bad sentence opened holds nothing else
            return
        if kind is None:
            rep.ignored += 1
        else:
            self.counts[kind] = self.counts.get(kind, 0) + 1

    def _dispatch(self, address: str, fields: list[str], line: str, number: int,
                  recorder: float) -> str | None:
        import pynmea2

        kind = address[2:] if len(address) == 5 and not address.startswith("P") else address
        if address == "PASHR" and len(fields) > 1 and fields[1].upper() == "HPR":
            kind = "PASHR,HPR"
        elif address == "PSAT" and len(fields) > 1 and fields[1].upper() == "HPR":
            kind = "PSAT,HPR"
        if kind not in ("GGA", "GNS", "RMC", "ZDA", "VTG", "GST", "HDT", "HPR", "PASHR", "PASHR,HPR",
                        "PSAT,HPR"):
            return None
        if self.opts.role == "gnss" and kind in ("HDT", "HPR", "PASHR", "PASHR,HPR", "PSAT,HPR"):
            return None  # attitude is not part of a /gnss record
        if kind in ("GGA", "GNS", "RMC", "ZDA", "VTG", "GST", "HDT"):
            try:
                msg = pynmea2.parse(line, check=False)
            except pynmea2.ParseError as exc:
                raise ValueError(_short(exc)) from None
            data = [""] + list(msg.data)  # data[i] = field i, as in fields
        else:
            data = fields
        if kind == "GGA":
            ep = self._timed(data[1], number, recorder)
            quality = int(data[6]) if data[6].strip() else 0
            if quality == 0 or quality == 6:
                self._invalid(ep, f"invalid fix (GGA quality {quality})", number)
                return kind
            ep.lat = _latlon(data[2], data[3], 2)
            ep.lon = _latlon(data[4], data[5], 3)
            alt, sep = _f(data[9]), _f(data[11]) if len(data) > 11 else math.nan
            if math.isnan(sep) and math.isfinite(alt):
                self.report.notes["geoid separation"] = "missing in some GGA: MSL altitude used as height"
                sep = 0.0
            ep.alt = alt + sep
            ep.fix_type = GGA_FIX_TYPE.get(quality, 1)
            ep.num_sats = _count(data[7])
            ep.hdop = _f(data[8])
            ep.has_position = True
        elif kind == "RMC":
            ep = self._timed(data[1], number, recorder)
            day = data[9].strip()
            if day:
                if len(day) != 6 or not day.isdigit():
                    raise ValueError(f"bad date {day!r}")
                year = int(day[4:6])
                ep.date = dt.date(2000 + year if year < 80 else 1900 + year, int(day[2:4]), int(day[0:2]))
            if data[2].strip().upper() != "A":
                self._invalid(ep, "invalid fix (RMC status V)", number)
                return kind
            if not ep.has_position:
                ep.lat = _latlon(data[3], data[4], 2)
                ep.lon = _latlon(data[5], data[6], 3)
                ep.has_position = True
                if ep.fix_type < 0:
                    ep.fix_type = 1
            self._velocity(ep, _f(data[7]) * KNOT_MPS, _f(data[8]))
        elif kind == "GNS":  # time, lat, N/S, lon, E/W, mode per constellation, sats, HDOP, MSL alt, sep
            ep = self._timed(data[1], number, recorder)
            fix = _gns_fix_type(data[6])
            if fix == 0:
                self._invalid(ep, f"invalid fix (GNS mode {data[6].strip() or 'empty'})", number)
                return kind
            if not ep.has_position:  # GGA, when there is one, gives the same position
                ep.lat = _latlon(data[2], data[3], 2)
                ep.lon = _latlon(data[4], data[5], 3)
                alt, sep = _f(data[9]), _f(data[10])
                if math.isnan(sep) and math.isfinite(alt):
                    self.report.notes["geoid separation"] = "missing in some GNS: MSL altitude used as height"
                    sep = 0.0
                ep.alt = alt + sep
                ep.fix_type = fix
                ep.num_sats = _count(data[7])
                ep.hdop = _f(data[8])
                ep.has_position = True
        elif kind == "ZDA":  # time, day, month, year, zone hours, zone minutes
            ep = self._timed(data[1], number, recorder)
            if data[2].strip() and data[3].strip() and data[4].strip():
                ep.date = dt.date(int(data[4]), int(data[3]), int(data[2]))
        elif kind == "VTG":
            ep = self._current(number, recorder)
            kmh = _f(data[7])
            speed = kmh / 3.6 if math.isfinite(kmh) else _f(data[5]) * KNOT_MPS
            self._velocity(ep, speed, _f(data[1]))
        elif kind == "GST":
            ep = self._timed(data[1], number, recorder)
            ep.std = (_f(data[6]), _f(data[7]), _f(data[8]))
        elif kind == "HDT":
            ep = self._current(number, recorder)
            if math.isnan(ep.heading):
                ep.heading = _f(data[1]) * DEG
                ep.has_attitude = True
        elif kind == "PASHR":  # time, heading, T, roll, pitch, heave, accuracies, GNSS quality, IMU status
            ep = self._timed(data[1], number, recorder)
            self._attitude(ep, _f(data[2]), _f(data[5]), _f(data[4]))
        elif kind == "PASHR,HPR":  # PASHR,HPR,time,heading,pitch,roll,...
            ep = self._timed(data[2], number, recorder)
            self._attitude(ep, _f(data[3]), _f(data[4]), _f(data[5]))
        elif kind == "PSAT,HPR":  # PSAT,HPR,time,heading,pitch,roll,N|G
            ep = self._timed(data[2], number, recorder)
            self._attitude(ep, _f(data[3]), _f(data[4]), _f(data[5]))
        else:  # --HPR,time,heading,pitch,roll,quality,...
            ep = self._timed(data[1], number, recorder)
            if len(data) > 5 and data[5].strip() == "0":
                self._invalid(ep, "invalid attitude (HPR quality 0)", number)
                return kind
            self._attitude(ep, _f(data[2]), _f(data[3]), _f(data[4]))
        return kind

    # -- epochs --------------------------------------------------------------------------
    def _timed(self, utc_field: str, number: int, recorder: float) -> _Epoch:
        key = utc_field.strip()
        if not key:
            raise _NoTimeError
        sod = utc_seconds(key)
        ep = self.epoch
        if ep is not None and ep.utc_key is None:
            ep.utc_key, ep.utc_sod = key, sod  # VTG/HDT came first: the epoch takes this time
        elif ep is None or abs(ep.utc_sod - sod) > 1e-6:
            self._flush()
            ep = self.epoch = _Epoch(line=number, utc_key=key, utc_sod=sod, recorder_s=recorder)
        ep.lines.append(number)
        return ep

    def _current(self, number: int, recorder: float) -> _Epoch:
        if self.epoch is None:
            self.epoch = _Epoch(line=number, recorder_s=recorder)
        self.epoch.lines.append(number)
        return self.epoch

    @staticmethod
    def _invalid(ep: _Epoch, reason: str, number: int) -> None:
        if ep.invalid is None:
            ep.invalid, ep.invalid_line = reason, number

    @staticmethod
    def _velocity(ep: _Epoch, speed: float, course_deg: float) -> None:
        if math.isfinite(speed):
            ep.speed = speed
            ep.course = course_deg * DEG if math.isfinite(course_deg) else (0.0 if speed == 0 else math.nan)

    @staticmethod
    def _attitude(ep: _Epoch, heading: float, pitch: float, roll: float) -> None:
        ep.heading, ep.pitch, ep.roll = heading * DEG, pitch * DEG, roll * DEG
        ep.has_attitude = True

    def _flush(self) -> None:
        if self.epoch is not None:
            self.done.append(self.epoch)
            self.epoch = None

    def finish(self) -> None:
        self._flush()


#: GNS mode indicator characters (one per constellation), best first -> GnssFix.fix_type
_GNS_MODES = (("R", 4), ("F", 5), ("D", 2), ("P", 2), ("A", 1))


def _gns_fix_type(mode: str) -> int:
    """GnssFix.fix_type of a GNS mode indicator (0: no valid fix, e.g. all N, or E estimated)."""
    mode = mode.strip().upper()
    for ch, fix in _GNS_MODES:
        if ch in mode:
            return fix
    return 0


def _short(exc: BaseException) -> str:
    text = str(exc).split("\n")[0]
    return text[:60]


def read_nmea(path: str | os.PathLike[str], opts: NmeaOptions, report: SourceReport,
              block_bytes: int = DEFAULT_BLOCK_BYTES) -> Iterator[np.ndarray]:
    """Stream the epochs of an NMEA log as records of ``/gnss`` (role gnss) or ``/reference``.

    Yields structured arrays of the channel's dtype in time order; counts go to ``report``
    (``notes`` get the time source, the sentence counts and the file's SHA-256).
    """
    if opts.role not in ("gnss", "reference"):
        raise InputError(f"--role must be gnss or reference, not {opts.role!r}")
    path = Path(path)
    dec = _Decoder(opts, report)
    state = _TimeState()
    blocks = LineBlocks(path, block_bytes=block_bytes)
    for first, data in blocks:
        lines = data.split(b"\n")
        if data.endswith(b"\n"):
            lines.pop()
        for i, raw in enumerate(lines):
            dec.line(first + i, raw)
        if dec.prefixed is False and opts.time_base is None:
            raise InputError(f"{path}: the lines have no recorder time prefix (time_s,$...): give "
                             "--time-base, the UTC instant of recording time 0, to align receiver UTC")
        if len(dec.done) >= 1:
            out = _records(dec.done, opts, report, state, dec.prefixed is True)
            dec.done = []
            report.check()
            if out.size:
                yield out
    dec.finish()
    out = _records(dec.done, opts, report, state, dec.prefixed is True)
    report.check()
    if out.size:
        yield out
    report.read = blocks.lines
    report.notes["sha256"] = blocks.sha256
    report.notes["sentences"] = ", ".join(f"{k} {v}" for k, v in sorted(dec.counts.items()))
    if dec.prefixed:
        report.notes["time"] = "recorder time prefix of each epoch's first line (arrival time)"
    else:
        tb = opts.time_base.isoformat() if opts.time_base else "?"
        report.notes["time"] = f"receiver UTC minus time base {tb}"
        report.notes["date"] = "from RMC or ZDA" + (f", else {opts.date.isoformat()}" if opts.date else "")


@dataclass
class _TimeState:
    last_time: float = -math.inf
    date: dt.date | None = None
    last_sod: float = math.nan


def _records(epochs: list[_Epoch], opts: NmeaOptions, report: SourceReport, state: _TimeState,
             prefixed: bool) -> np.ndarray:
    """Epochs to channel records: time alignment, validity, order."""
    topic = channels.GNSS if opts.role == "gnss" else channels.REFERENCE
    rows: list[tuple[float, _Epoch]] = []
    if state.date is None:
        state.date = opts.date
    for ep in epochs:
        if ep.date is not None:
            state.date = ep.date
        elif state.date is not None and math.isfinite(ep.utc_sod) and math.isfinite(state.last_sod) \
                and ep.utc_sod < state.last_sod - 43200.0:
            state.date = state.date + dt.timedelta(days=1)  # midnight passed without an RMC
        if math.isfinite(ep.utc_sod):
            state.last_sod = ep.utc_sod
        if ep.invalid is not None:
            report.reject(ep.invalid, ep.invalid_line)
            continue
        wanted = ep.has_position if opts.role == "gnss" else (ep.has_position or ep.has_attitude)
        if not wanted:
            report.reject("epoch without a position fix" if opts.role == "gnss" else
                          "epoch without position or attitude", ep.line)
            continue
        if prefixed:
            t = ep.recorder_s
        else:
            if not math.isfinite(ep.utc_sod):
                report.reject("epoch without UTC time", ep.line)
                continue
            day = state.date
            if day is None:
                report.reject("no date for the epoch (no RMC yet; give --date)", ep.line)
                continue
            utc = dt.datetime.combine(day, dt.time(0), tzinfo=dt.UTC) + dt.timedelta(seconds=ep.utc_sod)
            assert opts.time_base is not None
            t = (utc - opts.time_base).total_seconds()
        if t < 0:
            report.reject("time before the recording start (negative time_s)", ep.line)
            continue
        if t > MAX_TIME_S:
            report.reject(TOO_LATE, ep.line)
            continue
        if t <= state.last_time:
            report.reject("time not after the previous epoch", ep.line)
            continue
        state.last_time = t
        rows.append((t, ep))
    out = channels.empty_records(topic, len(rows))
    for i, (t, ep) in enumerate(rows):
        r = out[i]
        r["time_s"] = t
        r["lat_rad"], r["lon_rad"], r["alt_m"] = ep.lat * DEG, ep.lon * DEG, ep.alt
        if math.isfinite(ep.speed):
            r["vn_mps"] = ep.speed * math.cos(ep.course)
            r["ve_mps"] = ep.speed * math.sin(ep.course)
        if topic == channels.GNSS:
            r["pos_std_n_m"], r["pos_std_e_m"], r["pos_std_d_m"] = ep.std
            r["hdop"] = ep.hdop
            r["fix_type"] = max(ep.fix_type, 0)
            r["num_sats"] = ep.num_sats
        else:
            r["heading_rad"] = math.fmod(ep.heading, 2 * math.pi) % (2 * math.pi) \
                if math.isfinite(ep.heading) else math.nan
            r["pitch_rad"] = ep.pitch
            r["roll_rad"] = ep.roll
    return out
