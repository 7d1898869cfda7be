"""NMEA importer: every sentence type, epochs, time alignment, invalid fixes, checksums, properties."""

from __future__ import annotations

import datetime as dt
import math
from functools import reduce

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinsreplay.errors import InputError
from kinsreplay.importers.nmea import NmeaOptions, checksum_ok, read_nmea, utc_seconds
from kinsreplay.importers.report import SourceReport


def nmea(body: str) -> str:
    """A sentence with its checksum (XOR of the characters between $ and *)."""
    return f"${body}*{reduce(lambda a, c: a ^ ord(c), body, 0):02X}"


def _read(tmp_path, lines, role="gnss", strict=False, **kw):
    p = tmp_path / "log.nmea"
    p.write_text("\n".join(lines) + "\n")
    rep = SourceReport(str(p), strict=strict)
    out = list(read_nmea(p, NmeaOptions(role=role, **kw), rep, block_bytes=kw.pop("bb", 1 << 20)))
    return (np.concatenate(out) if out else None), rep


GGA = "GPGGA,123519.00,4807.0380,N,01131.0000,E,4,08,0.9,545.4,M,46.9,M,,"
RMC = "GPRMC,123519.00,A,4807.0380,N,01131.0000,E,010.0,090.0,230394,003.1,W"
GST = "GPGST,123519.00,1.2,2.0,1.5,30,1.8,1.6,3.0"
VTG = "GPVTG,045.0,T,034.4,M,005.5,N,036.0,K"


def test_known_checksum_and_utc():
    # the classic example sentence of the NMEA references
    assert checksum_ok("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")
    assert not checksum_ok("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48")
    assert checksum_ok("$GPGGA,123519") is None
    assert utc_seconds("123519.25") == 12 * 3600 + 35 * 60 + 19.25
    with pytest.raises(ValueError):
        utc_seconds("126019")


def test_gnss_epoch_from_gga_rmc_gst_vtg_with_prefix(tmp_path):
    lines = [f"10.020,{nmea(GGA)}", f"10.031,{nmea(RMC)}", f"10.040,{nmea(GST)}", f"10.045,{nmea(VTG)}",
             f"10.050,{nmea('GPGSV,3,1,11,03,03,111,00')}"]
    r, rep = _read(tmp_path, lines)
    assert r.size == 1
    x = r[0]
    assert x["time_s"] == pytest.approx(10.020)
    assert x["lat_rad"] == pytest.approx(math.radians(48 + 7.038 / 60))
    assert x["lon_rad"] == pytest.approx(math.radians(11 + 31 / 60))
    assert x["alt_m"] == pytest.approx(545.4 + 46.9)
    assert (x["fix_type"], x["num_sats"], x["hdop"]) == (4, 8, pytest.approx(0.9))
    assert (x["pos_std_n_m"], x["pos_std_e_m"], x["pos_std_d_m"]) == (1.8, 1.6, 3.0)
    # VTG comes last and wins: 36 km/h = 10 m/s at 45 deg true
    assert x["vn_mps"] == pytest.approx(10 / math.sqrt(2)) and x["ve_mps"] == pytest.approx(10 / math.sqrt(2))
    assert math.isnan(x["vd_mps"])
    assert rep.ignored == 1 and rep.rejected_total == 0
    assert "recorder time prefix" in rep.notes["time"]


def test_rmc_velocity_and_time_base_date(tmp_path):
    base = dt.datetime(1994, 3, 23, 12, 0, 0, tzinfo=dt.UTC)
    r, rep = _read(tmp_path, [nmea(RMC), nmea(RMC.replace("123519.00", "123520.00"))], time_base=base)
    np.testing.assert_allclose(r["time_s"], [35 * 60 + 19, 35 * 60 + 20])
    assert r["ve_mps"][0] == pytest.approx(10 * 1852 / 3600) and abs(r["vn_mps"][0]) < 1e-9
    assert np.isnan(r["alt_m"]).all()
    with pytest.raises(InputError, match="--time-base"):
        _read(tmp_path, [nmea(RMC)])


def test_gga_without_date_needs_date_and_rolls_over_midnight(tmp_path):
    base = dt.datetime(2024, 5, 1, 23, 59, 0, tzinfo=dt.UTC)
    g1 = GGA.replace("123519.00", "235959.00")
    g2 = GGA.replace("123519.00", "000001.00")
    r, rep = _read(tmp_path, [nmea(g1), nmea(g2)], time_base=base)
    assert r is None and rep.rejected["no date for the epoch (no RMC yet; give --date)"].count == 2
    r, rep = _read(tmp_path, [nmea(g1), nmea(g2)], time_base=base, date=dt.date(2024, 5, 1))
    np.testing.assert_allclose(r["time_s"], [59.0, 61.0])


def test_invalid_fixes_and_bad_lines_are_counted(tmp_path):
    bad_sum = nmea(GGA)[:-2] + "00"
    lines = [f"1.0,{nmea(GGA.replace(',4,08,', ',0,00,'))}",                # 1 quality 0
             f"2.0,{nmea(RMC.replace('123519.00,A', '123520.00,V'))}",      # 2 status V
             f"3.0,{bad_sum}",                                              # 3 checksum
             "4.0,$GPGGA,123522.00,4807.0380,N",                           # 4 no checksum
             f"5.0,{nmea('GPGGA,123523.00,48x7.0,N,01131.0,E,1,08,0.9,1,M,1,M,,')}",  # 5 malformed
             nmea(GGA.replace("123519.00", "123524.00")),                   # 6 no prefix
             "garbage",                                                      # 7
             f"8.0,{nmea(GGA.replace('123519.00', '123525.00'))}",          # 8 good
             f"7.0,{nmea(GGA.replace('123519.00', '123526.00'))}",          # 9 time going back
             f"9.0,{nmea('GPGGA,,,,,,0,00,99.99,,,,,,')}"]                   # 10 no fix, no time
    r, rep = _read(tmp_path, lines)
    assert r.size == 1 and r["time_s"][0] == 8.0
    first = {k: v.first_lines for k, v in rep.rejected.items()}
    assert first["invalid fix (GGA quality 0)"] == [1]
    assert first["invalid fix (RMC status V)"] == [2]
    assert first["checksum mismatch"] == [3]
    assert first["no checksum"] == [4]
    assert any(k.startswith("malformed GPGGA") and v == [5] for k, v in first.items())
    assert first["no recorder time prefix (other lines have one)"] == [6]
    assert first["not an NMEA sentence"] == [7]
    assert first["time not after the previous epoch"] == [9]
    assert first["GPGGA without UTC time (no fix yet)"] == [10]
    with pytest.raises(InputError, match="line 1: invalid fix"):
        _read(tmp_path, lines, strict=True)


@pytest.mark.parametrize("att", [
    "PASHR,123519.00,271.50,T,-2.50,1.25,0.00,0.02,0.02,0.05,2,1",
    "PASHR,HPR,123519.00,271.50,1.25,-2.50,0.004,0.010,0,0,2.300,1.5",
    "PSAT,HPR,123519.00,271.50,1.25,-2.50,N",
    "GPHPR,123519.00,271.50,1.25,-2.50,4,16,1.0,0000",
])
def test_reference_attitude_sentences(tmp_path, att):
    r, rep = _read(tmp_path, [f"0.5,{nmea(GGA)}", f"0.6,{nmea(att)}", f"0.7,{nmea('GPHDT,100.0,T')}"],
                   role="reference")
    assert r.size == 1 and rep.rejected_total == 0
    x = r[0]
    assert x["heading_rad"] == pytest.approx(math.radians(271.5))  # HPR wins over HDT
    assert x["pitch_rad"] == pytest.approx(math.radians(1.25))
    assert x["roll_rad"] == pytest.approx(math.radians(-2.5))
    assert x["alt_m"] == pytest.approx(592.3)


def test_reference_hdt_only_heading_and_gnss_role_ignores_attitude(tmp_path):
    r, _ = _read(tmp_path, [f"0.5,{nmea(GGA)}", f"0.6,{nmea('GPHDT,359.9,T')}"], role="reference")
    assert r["heading_rad"][0] == pytest.approx(math.radians(359.9)) and np.isnan(r["roll_rad"][0])
    r, rep = _read(tmp_path, [f"0.5,{nmea(GGA)}", f"0.6,{nmea('GPHDT,359.9,T')}",
                              f"0.7,{nmea('GPHPR,123519.00,1,2,3,0,16,1.0,0000')}"])
    assert r.size == 1 and rep.ignored == 2
    r, rep = _read(tmp_path, [f"0.5,{nmea(GGA)}", f"0.7,{nmea('GPHPR,123519.00,1,2,3,0,16,1.0,0000')}"],
                   role="reference")
    assert r is None and rep.rejected["invalid attitude (HPR quality 0)"].first_lines == [2]


def test_many_epochs_across_small_blocks(tmp_path):
    lines = []
    for k in range(300):
        t = f"1235{k // 10 % 60:02d}.{k % 10}0" if k < 600 else ""
        lines.append(f"{k * 0.1:.3f},{nmea(GGA.replace('123519.00', t))}")
        lines.append(f"{k * 0.1 + 0.01:.3f},{nmea(RMC.replace('123519.00', t))}")
    p = tmp_path / "big.nmea"
    p.write_text("\n".join(lines) + "\n")
    rep = SourceReport(str(p))
    out = np.concatenate(list(read_nmea(p, NmeaOptions(), rep, block_bytes=500)))
    assert out.size == 300 and rep.read == 600 and rep.rejected_total == 0
    np.testing.assert_allclose(out["time_s"], np.arange(300) * 0.1, atol=1e-9)


_field = st.one_of(st.text(alphabet="0123456789.,-NSEWAVT*$ ", max_size=12), st.floats().map(repr))


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60)
@given(bodies=st.lists(st.tuples(st.sampled_from(["GPGGA", "GPRMC", "GPVTG", "GPGST", "GPHDT", "PASHR",
                                                   "PSAT,HPR", "GNHPR", "PASHR,HPR", "XXABC"]),
                                 st.lists(_field, max_size=14), st.booleans()), max_size=10),
       junk=st.binary(max_size=30))
def test_random_sentences_never_crash(tmp_path, bodies, junk):
    lines = []
    for i, (addr, fields, good_sum) in enumerate(bodies):
        s = nmea(",".join([addr, *fields]))
        lines.append(f"{i}.0,{s if good_sum else s[:-1]}")
    p = tmp_path / "rand.nmea"
    p.write_bytes(("\n".join(lines) + "\n").encode() + junk)
    rep = SourceReport(str(p))
    try:
        out = list(read_nmea(p, NmeaOptions(role="reference"), rep))
    except InputError:
        return
    for r in out:
        assert (np.diff(r["time_s"]) > 0).all() and (r["time_s"] >= 0).all()


def test_gns_and_zda(tmp_path):
    base = dt.datetime(2021, 4, 21, 10, 0, 0, tzinfo=dt.UTC)
    gns = "GNGNS,100001.00,5523.4000,N,04350.4000,E,DA,14,0.7,143.2,14.0,,,V"
    zda = "GNZDA,100001.00,21,04,2021,00,00"
    r, rep = _read(tmp_path, [nmea(gns), nmea(zda), nmea("GNGNS,100002.00,,,,,NN,00,,,,,"),
                              nmea(gns.replace("100001.00", "100003.00").replace(",DA,", ",RR,"))],
                   time_base=base)
    assert r.size == 2 and rep.rejected["invalid fix (GNS mode NN)"].first_lines == [3]
    np.testing.assert_allclose(r["time_s"], [1.0, 3.0])
    assert list(r["fix_type"]) == [2, 4] and r["num_sats"][0] == 14
    assert r["alt_m"][0] == pytest.approx(157.2)
    assert r["lat_rad"][0] == pytest.approx(math.radians(55 + 23.4 / 60))


_gga_field = st.one_of(st.integers(-10, 10**6).map(str), st.floats().map(repr), st.just(""),
                       st.sampled_from(["N", "S", "E", "W", "M", "9959.9999", "18000.0", "-1"]))


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60)
@given(epochs=st.lists(st.lists(_gga_field, min_size=13, max_size=13), min_size=1, max_size=6),
       role=st.sampled_from(["gnss", "reference"]))
def test_whatever_the_nmea_parser_yields_the_store_accepts(tmp_path, epochs, role):
    from kinsreplay.store import McapWriter

    lines = []
    for i, f in enumerate(epochs):
        f[0] = f"1235{i:02d}.00"
        lines.append(f"{i}.5,{nmea('GPGGA,' + ','.join(f))}")
        lines.append(f"{i}.6,{nmea('GPGST,1235' + f'{i:02d}' + '.00,' + ','.join(f[1:8]))}")
    p = tmp_path / "g.nmea"
    p.write_text("\n".join(lines) + "\n")
    rep = SourceReport(str(p))
    out = list(read_nmea(p, NmeaOptions(role=role), rep))
    topic = "/gnss" if role == "gnss" else "/reference"
    with McapWriter(tmp_path / "g.mcap") as w:
        for r in out:
            w.write_records(topic, r)
            assert (np.abs(r["lat_rad"]) <= np.pi / 2).all()
