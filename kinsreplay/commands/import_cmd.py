"""``kins-replay import csv|nmea|ulog|gins|ros2``: raw recordings into one MCAP recording.

Each subcommand streams its inputs through the importer of its format
(:mod:`kinsreplay.importers`), writes the channels to ``-o OUT.mcap`` or adds them to an
existing recording with ``--into``, and prints what it read, imported and rejected.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(
    help="Import raw telemetry, NMEA, PX4 ULog, KF-GINS text or ROS 2 bags into MCAP.", no_args_is_help=True
)

Out = Annotated[Path | None, typer.Option("-o", "--output", help="New recording to write (MCAP).")]
Into = Annotated[
    Path | None,
    typer.Option("--into", help="Existing recording to add the channels to (rewritten in place)."),
]
Replace = Annotated[bool, typer.Option("--replace", help="With --into: replace channels already there.")]
Strict = Annotated[bool, typer.Option("--strict", help="Any rejected line or message is an error.")]
Json = Annotated[bool, typer.Option("--json", help="Print the import report as JSON on stdout.")]


def _finish(report, as_json: bool) -> None:  # noqa: ANN001 - ImportReport, imported lazily
    import json
    import sys

    if as_json:
        print(json.dumps(report.to_dict(), indent=2, sort_keys=True))
        print(report.summary(), file=sys.stderr)
    else:
        print(report.summary())


def _need_output(output: Path | None, into: Path | None) -> None:
    from kinsreplay.errors import KinsError

    if output is None and into is None:
        raise KinsError("give an output file (-o OUT.mcap) or an existing recording (--into FILE.mcap)")


def _write(
    fmt: str,
    output: Path | None,
    into: Path | None,
    replace: bool,
    report,
    plan,  # noqa: ANN001
    sources: list[str],
    options: dict[str, str],
    extra_metadata: dict | None = None,
) -> None:
    """Run ``plan`` (an iterable of (topic, records)) into the recording."""
    from kinsreplay.importers.sink import import_metadata, open_recording

    topics, stream = plan
    with open_recording(output, into, topics, replace=replace, drop_metadata=list(extra_metadata or {})) as w:
        for topic, recs, src in stream:
            if recs.size:
                w.write_records(topic, recs)
                src.add_imported(topic, recs.size)
        for name, values in (extra_metadata or {}).items():
            w.add_metadata(name, values)
        name, meta = import_metadata(fmt, sources, options, report.metadata(), topics)
        w.add_metadata(name, meta)


@app.command("csv")
def csv_command(
    imu: Annotated[
        Path | None,
        typer.Option("--imu", help="imu.csv: time_s, gyro_*_dps, acc_*_mps2 [, gyro_freq_*_hz, temp_c]"),
    ] = None,
    gnss: Annotated[
        Path | None,
        typer.Option("--gnss", help="gnss.csv: time_s, lat_deg, lon_deg, alt_m, vn/ve/vd_mps [...]"),
    ] = None,
    air: Annotated[
        Path | None, typer.Option("--air", help="air.csv: time_s, p_static_pa, p_total_pa [, t_air_c]")
    ] = None,
    mag: Annotated[Path | None, typer.Option("--mag", help="mag.csv: time_s, mag_x/y/z_ut")] = None,
    reference: Annotated[
        Path | None,
        typer.Option("--reference", help="ref.csv: time_s, lat/lon_deg, alt_m, roll/pitch/heading_deg"),
    ] = None,
    axes: Annotated[
        str, typer.Option("--axes", help="Body axes of the files: frd, or gost (X fwd, Y up, Z right).")
    ] = "frd",
    output: Out = None,
    into: Into = None,
    replace: Replace = False,
    strict: Strict = False,
    as_json: Json = False,
) -> None:
    """Import KINS telemetry CSV files (DESIGN.md formats) into /imu /gnss /air /mag /reference."""
    _need_output(output, into)
    from kinsreplay.errors import KinsError
    from kinsreplay.importers.csv_telemetry import SPECS, read_csv
    from kinsreplay.importers.report import ImportReport

    files = {
        k: p
        for k, p in (("imu", imu), ("gnss", gnss), ("air", air), ("mag", mag), ("ref", reference))
        if p is not None
    }
    if not files:
        raise KinsError("import csv: give at least one of --imu, --gnss, --air, --mag, --reference")
    report = ImportReport("csv")

    def stream():
        for kind, path in files.items():
            src = report.source(str(path), strict=strict)
            for recs in read_csv(path, kind, src, axes=axes):
                yield SPECS[kind].topic, recs, src

    topics = [SPECS[k].topic for k in files]
    extra = {"reference": {"kind": "independent", "source": f"CSV {reference.name}"}} if reference else None
    _write(
        "csv",
        output,
        into,
        replace,
        report,
        (topics, stream()),
        [str(p) for p in files.values()],
        {"axes": axes},
        extra,
    )
    _finish(report, as_json)


def _parse_time_base(text: str | None) -> dt.datetime | None:
    from kinsreplay.errors import KinsError

    if text is None:
        return None
    try:
        t = dt.datetime.fromisoformat(text)
    except ValueError:
        raise KinsError(
            f"--time-base {text!r}: not an ISO 8601 date and time (e.g. 2024-05-01T10:00:00Z)"
        ) from None
    return t if t.tzinfo is not None else t.replace(tzinfo=dt.UTC)


@app.command("nmea")
def nmea_command(
    file: Annotated[
        Path, typer.Argument(help="NMEA 0183 log; lines may start with a recorder time 'time_s,'.")
    ],
    role: Annotated[
        str, typer.Option("--role", help="gnss (receiver -> /gnss) or reference (MRK-32 -> /reference).")
    ],
    date: Annotated[
        str | None, typer.Option("--date", help="UTC date YYYY-MM-DD for epochs before the first RMC.")
    ] = None,
    time_base: Annotated[
        str | None,
        typer.Option(
            "--time-base", help="UTC instant of recording time 0 (ISO 8601), for logs without prefixes."
        ),
    ] = None,
    output: Out = None,
    into: Into = None,
    replace: Replace = False,
    strict: Strict = False,
    as_json: Json = False,
) -> None:
    """Import an NMEA log of the GNSS receiver (--role gnss) or the reference receiver (--role reference)."""
    _need_output(output, into)
    from kinsreplay import channels
    from kinsreplay.errors import KinsError
    from kinsreplay.importers.nmea import NmeaOptions, read_nmea
    from kinsreplay.importers.report import ImportReport

    if role not in ("gnss", "reference"):
        raise KinsError(f"--role must be gnss or reference, not {role!r}")
    day = None
    if date is not None:
        try:
            day = dt.date.fromisoformat(date)
        except ValueError:
            raise KinsError(f"--date {date!r}: not a date YYYY-MM-DD") from None
    opts = NmeaOptions(role=role, date=day, time_base=_parse_time_base(time_base))
    topic = channels.GNSS if role == "gnss" else channels.REFERENCE
    report = ImportReport("nmea")

    def stream():
        src = report.source(str(file), strict=strict)
        for recs in read_nmea(file, opts, src):
            yield topic, recs, src

    options = {"role": role, "date": date or "", "time_base": time_base or ""}
    extra = (
        {"reference": {"kind": "independent", "source": f"NMEA log {file.name}"}}
        if role == "reference"
        else None
    )
    _write("nmea", output, into, replace, report, ([topic], stream()), [str(file)], options, extra)
    _finish(report, as_json)


@app.command("ulog")
def ulog_command(
    file: Annotated[Path, typer.Argument(help="PX4 flight log (.ulg).")],
    output: Out = None,
    into: Into = None,
    replace: Replace = False,
    strict: Strict = False,
    as_json: Json = False,
) -> None:
    """Import a PX4 ULog: IMU, magnetometer, baro, airspeed, GNSS, and the onboard estimate as /reference."""
    _need_output(output, into)
    from kinsreplay.importers.report import ImportReport
    from kinsreplay.importers.ulog import load_ulog

    report = ImportReport("ulog")
    src = report.source(str(file), unit="messages", strict=strict)
    data = load_ulog(file, src)
    stream = ((topic, recs, src) for topic, recs in data.channels.items())
    _write(
        "ulog", output, into, replace, report, (list(data.channels), stream), [str(file)], {}, data.metadata
    )
    _finish(report, as_json)


@app.command("gins")
def gins_command(
    imu: Annotated[
        Path | None, typer.Option("--imu", help="KF-GINS IMU text: time_s, dtheta_xyz rad, dv_xyz m/s (FRD).")
    ] = None,
    gnss: Annotated[
        Path | None, typer.Option("--gnss", help="KF-GINS GNSS text: time_s, lat, lon deg, h m, std n/e/d m.")
    ] = None,
    truth: Annotated[
        Path | None,
        typer.Option("--truth", help="Truth .nav: week, sow, lat, lon, h, vn, ve, vd, roll, pitch, yaw deg."),
    ] = None,
    time_origin: Annotated[
        float | None,
        typer.Option(
            "--time-origin",
            help="GPS seconds of week of recording time 0 (default: whole second "
            "before the first IMU sample).",
        ),
    ] = None,
    output: Out = None,
    into: Into = None,
    replace: Replace = False,
    strict: Strict = False,
    as_json: Json = False,
) -> None:
    """Import i2Nav / KF-GINS text files (IMU increments, GNSS positions, truth .nav)."""
    _need_output(output, into)
    from kinsreplay import channels
    from kinsreplay.errors import KinsError
    from kinsreplay.importers.gins import default_time_origin, read_gins
    from kinsreplay.importers.report import ImportReport

    files = {k: p for k, p in (("imu", imu), ("gnss", gnss), ("truth", truth)) if p is not None}
    if not files:
        raise KinsError("import gins: give at least one of --imu, --gnss, --truth")
    if time_origin is None and imu is None and into is not None:
        time_origin = _earlier_gins_origin(into)
    if time_origin is None:
        if imu is None:
            raise KinsError("import gins: without --imu, give --time-origin (GPS seconds of week of time 0)")
        time_origin = default_time_origin(imu)
    report = ImportReport("gins")
    topic_of = {"imu": channels.IMU, "gnss": channels.GNSS, "truth": channels.REFERENCE}

    def stream():
        for kind, path in files.items():
            src = report.source(str(path), strict=strict)
            for recs in read_gins(path, kind, src, time_origin):
                yield topic_of[kind], recs, src

    extra = {"reference": {"kind": "independent", "source": f"KF-GINS truth {truth.name}"}} if truth else None
    _write(
        "gins",
        output,
        into,
        replace,
        report,
        ([topic_of[k] for k in files], stream()),
        [str(p) for p in files.values()],
        {"time_origin_gps_sow": repr(time_origin)},
        extra,
    )
    _finish(report, as_json)


def _earlier_gins_origin(into: Path) -> float | None:
    """The time origin an earlier ``import gins`` recorded in ``into`` (None if there is none)."""
    from kinsreplay.store import McapReader

    with McapReader(into) as r:
        for name, values in sorted(r.metadata().items()):
            if name.startswith("import ") and values.get("format") == "gins":
                return float(values["option.time_origin_gps_sow"])
    return None


@app.command("ros2")
def ros2_command(
    bag: Annotated[Path, typer.Argument(help="ROS 2 bag in MCAP format.")],
    topic_imu: Annotated[
        str | None, typer.Option("--topic-imu", help="sensor_msgs/msg/Imu topic (default: the only one).")
    ] = None,
    topic_gnss: Annotated[
        str | None, typer.Option("--topic-gnss", help="sensor_msgs/msg/NavSatFix topic.")
    ] = None,
    topic_mag: Annotated[
        str | None, typer.Option("--topic-mag", help="sensor_msgs/msg/MagneticField topic.")
    ] = None,
    topic_pressure: Annotated[
        str | None,
        typer.Option("--topic-pressure", help="sensor_msgs/msg/FluidPressure static pressure topic."),
    ] = None,
    topic_total_pressure: Annotated[
        str | None,
        typer.Option("--topic-total-pressure", help="FluidPressure topic of total (pitot) pressure, if any."),
    ] = None,
    topic_gnss_velocity: Annotated[
        str | None,
        typer.Option("--topic-gnss-velocity", help="geometry_msgs/msg/TwistStamped GNSS velocity (ENU)."),
    ] = None,
    output: Out = None,
    into: Into = None,
    replace: Replace = False,
    strict: Strict = False,
    as_json: Json = False,
) -> None:
    """Import a ROS 2 MCAP bag (Imu, NavSatFix, MagneticField, FluidPressure), FLU/ENU -> FRD/NED."""
    _need_output(output, into)
    from kinsreplay.importers.report import ImportReport
    from kinsreplay.importers.ros2 import Ros2Topics, plan_ros2, read_ros2

    report = ImportReport("ros2")
    src = report.source(str(bag), unit="messages", strict=strict)
    plan = plan_ros2(
        bag,
        Ros2Topics(
            imu=topic_imu,
            gnss=topic_gnss,
            mag=topic_mag,
            pressure=topic_pressure,
            total_pressure=topic_total_pressure,
            gnss_velocity=topic_gnss_velocity,
        ),
    )
    stream = ((topic, recs, src) for topic, recs in read_ros2(bag, plan, src))
    _write("ros2", output, into, replace, report, (plan.kins_topics(), stream), [str(bag)], plan.options())
    _finish(report, as_json)
