"""A whole simulated recording: the scenario's truth, every sensor, the reference, metadata.

:func:`simulate` builds the channels of a KINS recording (``/imu`` at the gyro rate,
``/gnss``, ``/air``, ``/mag``, ``/reference`` at their configured rates, ``/truth`` at
``simulation.truth_rate_hz``) for a scenario (``drive``, ``flight``, ``static``) and a seed;
:func:`write_mcap` stores it with :class:`kinsreplay.store.McapWriter`.  Every sensor draws
from its own random stream (``numpy.random.SeedSequence(seed).spawn``), so changing one
sensor's configuration leaves the others' errors unchanged, and the same seed and
configuration give the same bytes.  The metadata record every error actually drawn (turn-on
biases, scale factors, misalignments, hard and soft iron, pressure biases, GNSS dropouts), so
tests can check estimators against them.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay import __version__
from kinsreplay.channels import AIR, GNSS, IMU, MAG, REFERENCE, TRUTH
from kinsreplay.config import dump_config, load_config
from kinsreplay.errors import ConfigError, KinsError
from kinsreplay.sim.drive import drive_trajectory
from kinsreplay.sim.flight import flight_trajectory
from kinsreplay.sim.gnss import simulate_gnss
from kinsreplay.sim.imu import simulate_imu
from kinsreplay.sim.magnetometer import simulate_mag
from kinsreplay.sim.pressure import simulate_air
from kinsreplay.sim.reference import simulate_reference, truth_records
from kinsreplay.sim.static import static_trajectory
from kinsreplay.sim.trajectory import Trajectory

#: scenario name -> trajectory generator (config, duration_s or None) -> Trajectory
SCENARIOS: dict[str, Callable[[dict[str, Any], float | None], Trajectory]] = {
    "drive": drive_trajectory,
    "flight": flight_trajectory,
    "static": static_trajectory,
}
#: whether the scenario's air data include a pitot (total) pressure
PITOT: dict[str, bool] = {"drive": False, "flight": True, "static": False}
#: zstd level of the recordings (noisy sensor data: level 9 saves ~10 % over 1 for ~1 s per 10 min)
COMPRESSION_LEVEL = 9
_STREAMS = ("gyro", "accel", "mag", "air", "gnss", "reference")


@dataclass
class Recording:
    """The channels (topic -> ``kins`` records), the metadata and the truth trajectory."""

    scenario: str
    seed: int
    trajectory: Trajectory
    channels: dict[str, np.ndarray]
    metadata: dict[str, dict[str, str]]
    start_utc: _dt.datetime

    def __repr__(self) -> str:
        counts = ", ".join(f"{topic} {len(recs)}" for topic, recs in self.channels.items())
        return f"Recording({self.scenario!r}, seed {self.seed}, {self.trajectory.end_s:.1f} s; {counts})"


def parse_utc(text: str) -> _dt.datetime:
    """``simulation.start_utc`` (ISO 8601, e.g. 2026-06-15T07:30:00Z) as an aware datetime."""
    try:
        when = _dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise KinsError(f"simulation.start_utc: not an ISO 8601 time: {text!r}") from None
    return when if when.tzinfo else when.replace(tzinfo=_dt.UTC)


#: configuration values the simulator needs positive: (section path, key)
_POSITIVE = (("sensors.gyro", "rate_hz"), ("sensors.mag", "rate_hz"), ("sensors.air", "rate_hz"),
             ("sensors.gnss", "rate_hz"), ("sensors.reference", "rate_hz"), ("simulation", "truth_rate_hz"),
             ("simulation", "knot_rate_hz"), ("sensors.gnss", "pos_corr_time_s"),
             ("sensors.gnss", "dropout_mean_s"), ("sensors.accel", "bias_corr_time_s"),
             ("sensors.reference", "corr_time_s"), ("simulation.thermal", "warmup_tau_s"),
             ("simulation", "sea_level_pressure_pa"), ("simulation.flight", "boundary_layer_m"),
             ("simulation.flight", "aoa_ref_speed_mps"))
_NON_NEGATIVE = (("sensors.gnss", "latency_s"), ("sensors.gnss", "dropout_rate_per_h"),
                 ("sensors.air", "lag_s"), ("simulation.drive", "static_start_s"),
                 ("simulation.drive", "static_end_s"), ("simulation.flight", "static_start_s"),
                 ("simulation.flight", "static_end_s"))


def check_config(config: dict[str, Any]) -> None:
    """ConfigError naming the key if a value the simulator needs is out of range."""
    def value(path: str, key: str) -> float:
        section: Any = config
        for part in path.split("."):
            section = section[part]
        return float(section[key])

    for path, key in _POSITIVE:
        if not value(path, key) > 0.0:
            raise ConfigError(f"{path}.{key} must be positive, got {value(path, key)}")
    for path, key in _NON_NEGATIVE:
        if not value(path, key) >= 0.0:
            raise ConfigError(f"{path}.{key} must not be negative, got {value(path, key)}")
    frac = value("sensors.reference", "white_fraction")
    if not 0.0 <= frac <= 1.0:
        raise ConfigError(f"sensors.reference.white_fraction must be in [0, 1], got {frac}")
    if value("sensors.gyro", "rate_hz") < value("sensors.air", "rate_hz"):
        raise ConfigError("sensors.air.rate_hz must not exceed sensors.gyro.rate_hz (the IMU rate)")


def simulate(scenario: str, config: dict[str, Any] | None = None, seed: int = 0,
             duration_s: float | None = None, perfect: bool = False) -> Recording:
    """Simulate a recording.  ``config``: the effective configuration (None: defaults);
    ``duration_s``: cut or extend the scenario (None: its natural length); ``perfect``: no
    sensor or reference errors (the IMU is then the exact inverse of the mechanization)."""
    if scenario not in SCENARIOS:
        raise KinsError(f"unknown scenario {scenario!r} (known: {', '.join(SCENARIOS)})")
    if duration_s is not None and not duration_s >= 1.0:
        raise KinsError(f"--duration must be at least 1 s, got {duration_s}")
    if seed < 0:
        raise KinsError(f"--seed must be a non-negative integer, got {seed}")
    config = load_config() if config is None else config
    check_config(config)
    sim = config["simulation"]
    start = parse_utc(sim["start_utc"])
    traj = SCENARIOS[scenario](config, duration_s)
    streams = np.random.SeedSequence(seed).spawn(len(_STREAMS))
    rngs = {name: np.random.default_rng(s) for name, s in zip(_STREAMS, streams, strict=True)}
    imu_rate = config["sensors"]["gyro"]["rate_hz"]
    n_imu = int(np.floor(traj.end_s * imu_rate + 1e-9))
    dense = traj.states(np.arange(n_imu + 1) / imu_rate)
    imu, imu_meta = simulate_imu(dense, config, (rngs["gyro"], rngs["accel"]), perfect)
    air_step = max(1, int(round(imu_rate / config["sensors"]["air"]["rate_hz"])))
    air, air_meta = simulate_air(dense, air_step, config, PITOT[scenario], rngs["air"], perfect)
    del dense
    mag_rate = config["sensors"]["mag"]["rate_hz"]
    t_mag = np.arange(int(np.floor(traj.end_s * mag_rate + 1e-9)) + 1) / mag_rate
    mag, mag_meta = simulate_mag(traj, t_mag, config, start, rngs["mag"], perfect)
    gnss, gnss_meta = simulate_gnss(traj, config, rngs["gnss"], perfect)
    ref, ref_meta = simulate_reference(traj, config, rngs["reference"], perfect)
    truth_rate = sim["truth_rate_hz"]
    t_truth = np.arange(int(np.floor(traj.end_s * truth_rate + 1e-9)) + 1) / truth_rate
    truth = truth_records(traj.states(t_truth))
    channels = {IMU: imu, GNSS: gnss, AIR: air, MAG: mag, REFERENCE: ref, TRUTH: truth}
    errors: dict[str, str] = {}
    for part in (imu_meta, air_meta, mag_meta, gnss_meta, ref_meta):
        errors.update(part)
    info = {"simulator_version": __version__, "scenario": scenario, "seed": str(seed),
            "perfect": str(perfect).lower(), "duration_s": f"{traj.end_s:.3f}",
            "start_utc": start.strftime("%Y-%m-%dT%H:%M:%S.%fZ"),
            "truth_rate_hz": f"{truth_rate:.6g}", "knot_rate_hz": f"{sim['knot_rate_hz']:.6g}",
            "geoid_undulation_m": f"{sim['geoid_undulation_m']:.6g}",
            "frames": "NED navigation, FRD body; heights ellipsoidal WGS-84"}
    info.update(traj.info)
    metadata = {
        "simulation": info,
        "simulation.errors": errors,
        "simulation.config": {"sensors": dump_config(config["sensors"]),
                              "simulation": dump_config(sim)},
        "recording": {"source": f"kins-replay simulate {scenario}", "start_utc": info["start_utc"],
                      "clock": "s since start_utc"},
    }
    return Recording(scenario, seed, traj, channels, metadata, start)


def write_mcap(rec: Recording, path: str | Path) -> None:
    """Write the recording to an MCAP file (atomically, zstd level :data:`COMPRESSION_LEVEL`)."""
    from kinsreplay.store import McapWriter

    with McapWriter(path, metadata=rec.metadata, level=COMPRESSION_LEVEL) as writer:
        for topic, records in rec.channels.items():
            writer.write_records(topic, records)
