"""NMEA 0183 sentences of the simulated GNSS receiver and MRK-32 reference, with checksums.

Formats follow NMEA 0183 v4.10 (GGA, RMC, VTG, GST, HDT) and the Ashtech/Trimble proprietary
PASHR attitude sentence (time, true heading, T, roll, pitch, heave, roll / pitch / heading
accuracy, GNSS quality, IMU status).  Latitude and longitude as (d)ddmm.mmmmmmm with the
hemisphere letter, height in GGA as altitude above mean sea level plus the geoid separation
(so ellipsoidal = altitude + separation), speeds in knots and km/h, angles in degrees.
"""

from __future__ import annotations

import datetime as _dt
import math
from functools import reduce

KNOT_MPS = 1852.0 / 3600.0


def checksum(body: str) -> str:
    """The two-hex-digit XOR checksum of the characters between '$' and '*'."""
    return f"{reduce(lambda acc, ch: acc ^ ord(ch), body, 0):02X}"


def sentence(body: str) -> str:
    """``$body*CS`` for a body without '$' and '*'."""
    return f"${body}*{checksum(body)}"


def utc_fields(when: _dt.datetime) -> tuple[str, str]:
    """(hhmmss.ss, ddmmyy) of a UTC datetime (hundredths rounded)."""
    cs = int(round(when.microsecond / 10000.0))
    if cs == 100:
        when = when.replace(microsecond=0) + _dt.timedelta(seconds=1)
        cs = 0
    return f"{when:%H%M%S}.{cs:02d}", f"{when:%d%m%y}"


def _lat(lat_deg: float) -> tuple[str, str]:
    a = abs(lat_deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 7) >= 60.0:
        d, m = d + 1, 0.0
    return f"{d:02d}{m:010.7f}", "N" if lat_deg >= 0 else "S"


def _lon(lon_deg: float) -> tuple[str, str]:
    lon_deg = (lon_deg + 180.0) % 360.0 - 180.0
    a = abs(lon_deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 7) >= 60.0:
        d, m = d + 1, 0.0
    return f"{d:03d}{m:010.7f}", "E" if lon_deg >= 0 else "W"


def gga(talker: str, hms: str, lat_deg: float, lon_deg: float, alt_msl_m: float, sep_m: float,
        quality: int, sats: int, hdop: float) -> str:
    la, ns = _lat(lat_deg)
    lo, ew = _lon(lon_deg)
    return sentence(f"{talker}GGA,{hms},{la},{ns},{lo},{ew},{quality},{sats:02d},{hdop:.2f},"
                    f"{alt_msl_m:.3f},M,{sep_m:.3f},M,,")


def rmc(talker: str, hms: str, dmy: str, lat_deg: float, lon_deg: float, speed_mps: float,
        course_deg: float) -> str:
    la, ns = _lat(lat_deg)
    lo, ew = _lon(lon_deg)
    return sentence(f"{talker}RMC,{hms},A,{la},{ns},{lo},{ew},{speed_mps / KNOT_MPS:.4f},"
                    f"{course_deg:.3f},{dmy},,,A")


def gga_no_fix(talker: str, hms: str, sats: int) -> str:
    """GGA of an epoch without a fix (quality 0, no position), as receivers send in a dropout."""
    return sentence(f"{talker}GGA,{hms},,,,,0,{sats:02d},99.99,,M,,M,,")


def rmc_no_fix(talker: str, hms: str, dmy: str) -> str:
    """RMC with status V (no valid fix)."""
    return sentence(f"{talker}RMC,{hms},V,,,,,,,{dmy},,,N")


def vtg(talker: str, speed_mps: float, course_deg: float) -> str:
    return sentence(f"{talker}VTG,{course_deg:.3f},T,,M,{speed_mps / KNOT_MPS:.4f},N,"
                    f"{speed_mps * 3.6:.4f},K,A")


def gst(talker: str, hms: str, rms_m: float, std_n_m: float, std_e_m: float, std_d_m: float) -> str:
    major, minor = max(std_n_m, std_e_m), min(std_n_m, std_e_m)
    orient = 0.0 if std_n_m >= std_e_m else 90.0
    return sentence(f"{talker}GST,{hms},{rms_m:.3f},{major:.3f},{minor:.3f},{orient:.1f},"
                    f"{std_n_m:.3f},{std_e_m:.3f},{std_d_m:.3f}")


def hdt(talker: str, heading_deg: float) -> str:
    return sentence(f"{talker}HDT,{heading_deg % 360.0:.3f},T")


def pashr(hms: str, heading_deg: float, roll_deg: float, pitch_deg: float, roll_acc_deg: float,
          pitch_acc_deg: float, heading_acc_deg: float, quality: int = 2) -> str:
    return sentence(f"PASHR,{hms},{heading_deg % 360.0:.3f},T,{roll_deg:+.3f},{pitch_deg:+.3f},"
                    f"+0.00,{roll_acc_deg:.3f},{pitch_acc_deg:.3f},{heading_acc_deg:.3f},{quality},1")


def course_deg(vn: float, ve: float) -> float:
    """Course over ground, degrees in [0, 360)."""
    return math.degrees(math.atan2(ve, vn)) % 360.0
