"""``kins-replay simulate ...``: simulated recordings (drives, flights, calibration sessions)."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Simulate recordings: drives, flights, gyro calibration sessions.",
                  no_args_is_help=True)


@app.command("gyro-calibration")
def gyro_calibration(
    output: Path = typer.Option(..., "-o", "--output", help="MCAP file to write."),
    seed: int = typer.Option(1, "--seed", help="Random seed (the gyro unit and its noise); the same seed "
                             "as `simulate drive/flight` gives the same gyro unit."),
    config: Path | None = typer.Option(None, "--config", help="User TOML merged over the defaults "
                                       "(sensors.gyro: the gyro error model)."),
    quick: bool = typer.Option(False, "--quick", help="A short session: 3 temperatures, 2 rates."),
    raw_dir: Path | None = typer.Option(None, "--raw-dir", help="Also write imu.csv (the importer's "
                                        "format) and segments.json (the rate-table log) into this folder."),
) -> None:
    """A rate-table calibration session of the wave gyros at several temperatures (-55..+60 degC)."""
    import numpy as np

    from kinsreplay.channels import IMU
    from kinsreplay.config import load_config
    from kinsreplay.errors import KinsError
    from kinsreplay.sim.gyro_calibration import (
        METADATA_NAME,
        CalibrationSchedule,
        session_metadata,
        simulate_gyro_calibration,
    )
    from kinsreplay.sim.gyro_model import WaveGyroModel
    from kinsreplay.store import McapWriter

    if raw_dir is not None and not raw_dir.is_dir():
        raise KinsError(f"{raw_dir}: --raw-dir is not an existing folder")
    if not output.parent.is_dir():
        raise KinsError(f"{output}: output folder {output.parent} does not exist")
    cfg = load_config(config)
    gyro_cfg = cfg["sensors"]["gyro"]
    schedule = CalibrationSchedule.quick() if quick else CalibrationSchedule()
    # The gyro unit is drawn from the first child of SeedSequence(seed), the stream the drive and
    # flight simulator gives its gyros: `simulate drive --seed N` flies the unit calibrated here.
    model = WaveGyroModel(gyro_cfg, np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0]))
    imu, segments = simulate_gyro_calibration(model, schedule, gyro_cfg["rate_hz"])
    with McapWriter(output, metadata={METADATA_NAME: session_metadata(segments, schedule, seed,
                                                                      gyro_cfg["rate_hz"])}) as w:
        w.write_records(IMU, imu)
    typer.echo(f"wrote {output}: {len(imu)} /imu samples ({imu['time_s'][-1]:.0f} s), {len(segments)} "
               f"segments at {len(schedule.temps_c)} temperatures", err=True)
    if raw_dir is not None:
        from kinsreplay.sim.gyro_calibration import write_raw_session

        for path in write_raw_session(imu, segments, raw_dir):
            typer.echo(f"wrote {path}", err=True)


def _simulate(scenario: str, output: Path, seed: int, duration: float | None, raw_dir: Path | None,
              config: Path | None, perfect: bool) -> None:
    import time

    from kinsreplay.channels import GNSS
    from kinsreplay.config import load_config
    from kinsreplay.errors import KinsError
    from kinsreplay.sim.recording import simulate, write_mcap

    if raw_dir is not None and not raw_dir.is_dir():
        raise KinsError(f"{raw_dir}: --raw-dir is not an existing folder")
    if not output.parent.is_dir():
        raise KinsError(f"{output}: output folder {output.parent} does not exist")
    start = time.perf_counter()
    rec = simulate(scenario, load_config(config), seed=seed, duration_s=duration, perfect=perfect)
    write_mcap(rec, output)
    counts = ", ".join(f"{topic} {len(recs)}" for topic, recs in rec.channels.items())
    info = rec.metadata["simulation"]
    extra = f", {float(info['distance_m']) / 1000:.1f} km" if "distance_m" in info else ""
    typer.echo(f"wrote {output}: {scenario}, seed {seed}, {rec.trajectory.end_s:.0f} s{extra}; {counts}",
               err=True)
    dropped = rec.metadata["simulation.errors"].get("gnss_epochs_dropped", "0")
    if dropped != "0":
        typer.echo(f"  {GNSS}: {dropped} epochs lost in natural dropouts", err=True)
    if raw_dir is not None:
        from kinsreplay.sim.raw_files import write_raw_files

        written = write_raw_files(rec, raw_dir)
        typer.echo(f"  raw files in {raw_dir}: {', '.join(p.name for p in written)}", err=True)
    typer.echo(f"  {time.perf_counter() - start:.1f} s", err=True)


_OUTPUT = typer.Option(..., "-o", "--output", help="MCAP file to write.")
_SEED = typer.Option(0, "--seed", min=0, help="Random seed of every sensor error (same seed, same bytes).")
_DURATION = typer.Option(None, "--duration", help="Seconds to simulate: cuts the scenario, or extends it "
                         "(drive: more laps; flight: holding circuits). Default: the whole scenario.")
_RAW = typer.Option(None, "--raw-dir", help="Also write imu.csv, air.csv, mag.csv, gnss.csv, ref.csv "
                    "and the GNSS / MRK-32 NMEA logs into this existing folder.")
_CONFIG = typer.Option(None, "--config", help="User TOML merged over the defaults "
                       "(sections sensors and simulation).")
_PERFECT = typer.Option(False, "--perfect", help="No sensor or reference errors (exact IMU).")


@app.command("drive")
def drive(output: Path = _OUTPUT, seed: int = _SEED, duration: float | None = _DURATION,
          raw_dir: Path | None = _RAW, config: Path | None = _CONFIG, perfect: bool = _PERFECT) -> None:
    """A road test like the paper's: Arzamas to a checkpoint and back (38 km, about 40 min)."""
    _simulate("drive", output, seed, duration, raw_dir, config, perfect)


@app.command("flight")
def flight(output: Path = _OUTPUT, seed: int = _SEED, duration: float | None = _DURATION,
           raw_dir: Path | None = _RAW, config: Path | None = _CONFIG, perfect: bool = _PERFECT) -> None:
    """A maneuvering flight with air data: take-off, turns, roll, loop, dive, landing (about 10 min)."""
    _simulate("flight", output, seed, duration, raw_dir, config, perfect)


@app.command("static")
def static(output: Path = _OUTPUT, seed: int = _SEED, duration: float | None = _DURATION,
           raw_dir: Path | None = _RAW, config: Path | None = _CONFIG, perfect: bool = _PERFECT) -> None:
    """A still unit on a bench (10 min by default)."""
    _simulate("static", output, seed, duration, raw_dir, config, perfect)
