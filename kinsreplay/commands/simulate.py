"""``kins-replay simulate ...``: simulated recordings (drives, flights, calibration sessions)."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Simulate recordings: drives, flights, gyro calibration sessions.",
                  no_args_is_help=True)


@app.command("gyro-calibration")
def gyro_calibration(
    output: Path = typer.Option(..., "-o", "--output", help="MCAP file to write."),
    seed: int = typer.Option(1, "--seed", help="Random seed (the gyro unit and its noise)."),
    config: Path | None = typer.Option(None, "--config", help="User TOML merged over the defaults "
                                       "(sensors.gyro: the gyro error model)."),
    quick: bool = typer.Option(False, "--quick", help="A short session: 3 temperatures, 2 rates."),
) -> None:
    """A rate-table calibration session of the wave gyros at several temperatures (-55..+60 degC)."""
    import numpy as np

    from kinsreplay.channels import IMU
    from kinsreplay.config import load_config
    from kinsreplay.sim.gyro_calibration import (
        METADATA_NAME,
        CalibrationSchedule,
        session_metadata,
        simulate_gyro_calibration,
    )
    from kinsreplay.sim.gyro_model import WaveGyroModel
    from kinsreplay.store import McapWriter

    cfg = load_config(config)
    gyro_cfg = cfg["sensors"]["gyro"]
    schedule = CalibrationSchedule.quick() if quick else CalibrationSchedule()
    model = WaveGyroModel(gyro_cfg, np.random.default_rng(seed))
    imu, segments = simulate_gyro_calibration(model, schedule, gyro_cfg["rate_hz"])
    with McapWriter(output, metadata={METADATA_NAME: session_metadata(segments, schedule, seed,
                                                                      gyro_cfg["rate_hz"])}) as w:
        w.write_records(IMU, imu)
    typer.echo(f"wrote {output}: {len(imu)} /imu samples ({imu['time_s'][-1]:.0f} s), {len(segments)} "
               f"segments at {len(schedule.temps_c)} temperatures", err=True)
