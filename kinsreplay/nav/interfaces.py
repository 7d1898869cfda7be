"""Contracts between the navigation modes and the replay engine.

The engine (``kinsreplay.replay``) owns I/O and the order of blocks; a navigation mode owns
the per-sample loop (a compiled kernel) for its algorithm.  Every mode is a class with the
shape of :class:`NavigationMode`: built from the effective configuration and an
:class:`InitialState`, fed time-ordered blocks of input records (numpy structured arrays with
the dtypes of ``kinsreplay.channels``), returning output records for the replay channels.

Frames and units: position geodetic WGS-84 (lat, lon in rad, ellipsoidal height in m),
velocity NED in m/s, attitude as the body(FRD)-to-NED quaternion [w, x, y, z].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass
class InitialState:
    """Where the navigation starts: the result of alignment (or of the configuration).

    ``method`` says how it was obtained, e.g. ``"stationary-level+magnetic"``,
    ``"stationary-level+configured-heading"``, ``"gnss-velocity-in-motion"``, ``"configured"``;
    it goes into the output metadata.
    """

    time_s: float
    lat_rad: float
    lon_rad: float
    alt_m: float
    v_ned_mps: np.ndarray            # (3,)
    q_nb: np.ndarray                 # (4,) body FRD -> NED, scalar first, unit norm
    gyro_bias_rps: np.ndarray        # (3,) start-up gyro zero signal b0 written off, rad/s, FRD
    method: str
    stationary: bool = True          # whether the alignment interval was in fact still
    #: roll, pitch, heading 1-sigma, rad
    att_std_rad: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    notes: list[str] = field(default_factory=list)
    declination_rad: float = float("nan")  # magnetic declination used by the alignment (east +), rad


@dataclass
class BlockResult:
    """What a mode returns for one block of input.

    ``records`` maps an output channel (``/nav/solution``, ``/nav/sensor_bias``,
    ``/nav/innovation``) to its structured array; ``events`` are ``(time_s, kind, detail)``.
    """

    records: dict[str, np.ndarray]
    events: list[tuple[float, str, str]] = field(default_factory=list)


class NavigationMode(Protocol):
    """One replay mode (autonomous, baro-inertial, ins-gnss), stepped block by block."""

    name: str

    def step_block(self, imu: np.ndarray, aids: dict[str, np.ndarray]) -> BlockResult:
        """Integrate the IMU records of one block and apply the aiding records in it.

        ``imu`` holds ``kins.Imu`` records (already gyro-compensated when asked); ``aids``
        maps input channels (``/gnss`` with outage epochs removed, ``/air``, ``/mag``) to the
        records whose time of validity falls inside this block. Returns the solution at every
        IMU epoch (thinned by the engine if asked).
        """
        ...

    def finish(self) -> BlockResult | None:
        """End of the recording: remaining outputs, or None."""
        ...

    def metadata(self) -> dict[str, Any]:
        """What to record about the run (initialisation method, counts of rejected updates...)."""
        ...
