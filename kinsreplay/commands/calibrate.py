"""``kins-replay calibrate gyro``: fit the gyro calibration tables from a rate-table session."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Fit sensor calibration tables from calibration recordings.", no_args_is_help=True)


@app.command("gyro")
def gyro(
    recording: Path = typer.Argument(..., help="Calibration recording (MCAP with /imu and the "
                                     "'gyro_calibration' metadata: the rate-table segment log)."),
    output: Path = typer.Option(..., "-o", "--output", help="Calibration file to write (TOML)."),
    freq_points: int | None = typer.Option(None, "--freq-points", help="Number of frequency grid points "
                                           "(default: one per temperature plateau)."),
    rates: str | None = typer.Option(None, "--rates", help="Rate grid in deg/s, comma-separated "
                                     "(default: the table-rate magnitudes)."),
    settle_s: float = typer.Option(1.0, "--settle", help="Seconds trimmed at both ends of each segment."),
    segments_file: Path | None = typer.Option(None, "--segments", help="The rate-table log as a JSON file "
                                              "(instead of the recording's 'gyro_calibration' metadata)."),
    json_out: bool = typer.Option(False, "--json", help="Print the residual report as JSON on stdout."),
) -> None:
    """Least-squares fit of bias c(f) and scale factors mk(f, rate, sign) per gyro axis."""
    import json

    from kinsreplay.calibration.gyro_fit import SegmentAccumulator, fit_segment_means
    from kinsreplay.channels import IMU
    from kinsreplay.errors import InputError
    from kinsreplay.sim.gyro_calibration import METADATA_NAME
    from kinsreplay.store import McapReader

    rate_grid = None
    if rates:
        try:
            rate_grid = [float(v) for v in rates.split(",") if v.strip()]
        except ValueError:
            raise InputError(f"--rates: not a comma-separated list of numbers: {rates!r}") from None
    with McapReader(recording) as reader:
        if segments_file is not None:
            source = str(segments_file)
            try:
                text = segments_file.read_text()
            except OSError as exc:
                raise InputError(f"{segments_file}: cannot read the segment log: {exc}") from None
        else:
            meta = reader.metadata()
            source = f"{recording} metadata '{METADATA_NAME}'"
            if METADATA_NAME not in meta or "segments" not in meta[METADATA_NAME]:
                raise InputError(f"{recording}: no '{METADATA_NAME}' metadata with the rate-table segments "
                                 f"(metadata present: {', '.join(sorted(meta)) or 'none'}); "
                                 "give the log with --segments")
            text = meta[METADATA_NAME]["segments"]
        try:
            segments = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{source}: the segment log is not valid JSON: {exc}") from None
        if not isinstance(segments, list) or not all(isinstance(s, dict) for s in segments):
            raise InputError(f"{source}: the segment log must be a JSON list of objects")
        keys = ("axis", "kind", "t0_s", "t1_s", "temp_c", "table_rate_rps", "true_rate_rps")
        for i, seg in enumerate(segments):
            missing = [k for k in keys if k not in seg]
            if missing:
                raise InputError(f"{source}: segment {i} lacks '{missing[0]}'")
        acc = SegmentAccumulator(segments, settle_s)
        n = 0
        for _, _, block in reader.iter_blocks([IMU], block_s=60.0):
            acc.add(block[IMU])
            n += len(block[IMU])
    typer.echo(f"read {n} /imu samples, {len(segments)} segments from {recording}", err=True)
    cal, report = fit_segment_means(acc.result(), freq_points=freq_points, rate_grid_dps=rate_grid,
                                    origin=str(recording),
                                    info={"source": str(recording), "tool": "kins-replay calibrate gyro"})
    cal.save(output)
    if json_out:
        typer.echo(json.dumps(report, indent=2))
    else:
        for axis, rep in report.items():
            typer.echo(f"axis {axis}: {int(rep['static_segments'])} static, {int(rep['rate_segments'])} rate "
                       f"segments; bias residual rms {rep['bias_rms_dph']:.3f} deg/h (max "
                       f"{rep['bias_max_dph']:.3f}, point std error {rep['bias_stderr_dph']:.3f}); "
                       f"scale residual rms {rep['scale_rms_ppm']:.1f} ppm (max {rep['scale_max_ppm']:.1f}, "
                       f"point std error {rep['scale_stderr_ppm']:.1f})")
    typer.echo(f"wrote {output}", err=True)
