"""The autonomous mode, the paper's baseline: attitude from the gyros with relay-regulator
correction of the vertical toward the accelerometers' apparent vertical, heading corrected
from the magnetometer; position and velocity free inertial (and reported as such).

Literature: the paper (Kornilov et al., Trudy MAI 117, 2021, the "autonomous" mode and the
relay correction that Algorithm 2 improves on); Titterton & Weston, 2nd ed., ch. 10 (AHRS);
Savage, *Strapdown Analytics* (the mechanization).  Equations: :mod:`kinsreplay.nav.relay`;
per-sample loop: :mod:`kinsreplay.nav._autonomous_kernels`.

Configuration: section ``autonomous`` (relay rate and switch-off limits, heading law) and the
``alignment`` section's magnetometer iron model and declination.  Without a magnetometer the
heading starts from the alignment (configured or reference heading) and is free-gyro after
that; a ``warning`` event says so.

Output: ``/nav/solution`` at every IMU epoch after the start of navigation, mode 0, the
standard-deviation fields NaN (this mode estimates none), gnss_used 0, in_outage 0 (the engine
marks outages).

Python API (what the engine calls)::

    mode = AutonomousMode(config, initial)          # initial: InitialState from align_stationary
    result = mode.step_block(imu_records, {"/mag": mag_records})   # repeatedly, time order
    mode.finish(); mode.metadata()
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay.channels import MAG, MODE_CODES, NAV_SOLUTION, empty_records
from kinsreplay.errors import ConfigError
from kinsreplay.nav._autonomous_kernels import (
    FLAG_MAG,
    FLAG_RELAY,
    N_PARAMS,
    P_ACC_TAU,
    P_DECLINATION,
    P_HEADING_LAW,
    P_HEADING_RATE,
    P_HEADING_TAU,
    P_MAG_MAX_TILT,
    P_MAG_NORM_TOL,
    P_MAX_ACC_DEV,
    P_MAX_DEV,
    P_MAX_MAG_DT,
    P_RELAY_RATE,
    P_RESUME_DELAY,
    autonomous_block,
)
from kinsreplay.nav.attitude import quat_to_euler_array
from kinsreplay.nav.interfaces import BlockResult, InitialState
from kinsreplay.nav.magnetic import correct_iron, declination
from kinsreplay.nav.relay import HEADING_LINEAR, HEADING_RELAY
from kinsreplay.nav.strapdown import make_state


def solution_records(t: np.ndarray, states: np.ndarray, mode: int) -> np.ndarray:
    """``/nav/solution`` records from (N, 10) strapdown states at times ``t`` (std fields NaN)."""
    out = empty_records(NAV_SOLUTION, t.shape[0])
    out["time_s"] = t
    out["lat_rad"] = states[:, 7]
    out["lon_rad"] = states[:, 8]
    out["alt_m"] = states[:, 9]
    out["vn_mps"] = states[:, 4]
    out["ve_mps"] = states[:, 5]
    out["vd_mps"] = states[:, 6]
    roll, pitch, heading = quat_to_euler_array(states[:, :4])
    out["roll_rad"] = roll
    out["pitch_rad"] = pitch
    out["heading_rad"] = heading
    out["mode"] = mode
    out["gnss_used"] = 0
    out["in_outage"] = 0
    return out


class AutonomousMode:
    """Autonomous navigation mode (implements :class:`kinsreplay.nav.interfaces.NavigationMode`).

    ``config``: the effective configuration; ``initial``: where navigation starts; ``date``:
    the recording's date for the WMM declination when ``alignment.declination_deg`` is not set
    (if None: the declination the alignment used, ``initial.declination_rad``, else today).
    """

    name = "autonomous"

    def __init__(self, config: dict[str, Any], initial: InitialState, date: Any = None) -> None:
        ac = config["autonomous"]
        al = config["alignment"]
        law = {"linear": HEADING_LINEAR, "relay": HEADING_RELAY}.get(ac["heading_law"])
        if law is None:
            raise ConfigError(f"autonomous.heading_law must be 'linear' or 'relay', "
                              f"got {ac['heading_law']!r}")
        for key in ("relay_rate_dps", "heading_time_constant_s", "max_vertical_dev_deg",
                    "max_accel_dev_mps2"):
            if not ac[key] > 0:
                raise ConfigError(f"autonomous.{key} must be positive, got {ac[key]}")
        self.initial = initial
        mu0 = float(al["declination_deg"])
        mu_align = float(getattr(initial, "declination_rad", math.nan))
        if math.isfinite(mu0):
            self.declination_rad = math.radians(mu0)
        elif math.isfinite(mu_align) and date is None:
            self.declination_rad = mu_align            # the alignment's (WMM at the recording's date)
        else:
            self.declination_rad = declination(initial.lat_rad, initial.lon_rad, initial.alt_m, date)
        self.hard_iron = np.asarray(al["mag_hard_iron_t"], dtype=float)
        self.soft_iron = np.asarray(al["mag_soft_iron"], dtype=float).reshape(3, 3)
        p = np.zeros(N_PARAMS)
        p[P_RELAY_RATE] = math.radians(ac["relay_rate_dps"])
        p[P_ACC_TAU] = float(ac["acc_filter_s"])
        p[P_MAX_DEV] = math.radians(ac["max_vertical_dev_deg"])
        p[P_MAX_ACC_DEV] = float(ac["max_accel_dev_mps2"])
        p[P_RESUME_DELAY] = float(ac["resume_delay_s"])
        p[P_HEADING_LAW] = law
        p[P_HEADING_TAU] = float(ac["heading_time_constant_s"])
        p[P_HEADING_RATE] = math.radians(ac["heading_rate_dps"])
        p[P_MAG_NORM_TOL] = float(ac["mag_norm_tolerance"])
        p[P_MAG_MAX_TILT] = math.radians(ac["mag_max_tilt_deg"])
        p[P_DECLINATION] = self.declination_rad
        p[P_MAX_MAG_DT] = 1.0
        self.params = p
        self.state = make_state(initial.q_nb, initial.v_ned_mps, initial.lat_rad, initial.lon_rad,
                                initial.alt_m)
        self.prev = np.zeros(6)
        self.filt = np.zeros(3)
        self.ctrl = np.array([-math.inf, math.nan, math.nan, 0.0, 0.0])
        self.b0 = np.asarray(initial.gyro_bias_rps, dtype=float).copy()
        self.t_last = float(initial.time_s)
        self._mag_left = np.zeros(0, dtype=empty_records(MAG, 0).dtype)
        self.samples = 0
        self.relay_samples = 0
        self.mag_used = 0
        self.mag_rejected = 0
        self.relay_switches = 0
        self._last_relay = True
        self._warned_no_mag = False
        self._saw_mag_channel = False
        self.last_flags = np.zeros(0, dtype=np.uint8)

    def step_block(self, imu: np.ndarray, aids: dict[str, np.ndarray]) -> BlockResult:
        """Integrate one block of ``kins.Imu`` records (checked; time order) with the ``/mag``
        records of the block; returns ``/nav/solution`` at each IMU epoch after the start."""
        events: list[tuple[float, str, str]] = []
        imu = imu[np.asarray(imu["time_s"], dtype=float) > self.t_last]
        mag_new = aids.get(MAG)
        if mag_new is not None:
            self._saw_mag_channel = True
            mag = np.concatenate([self._mag_left, mag_new]) if self._mag_left.size else mag_new
        else:
            mag = self._mag_left
        if not self._saw_mag_channel and not self._warned_no_mag:
            self._warned_no_mag = True
            events.append((self.t_last, "warning", "autonomous mode without a magnetometer: heading from "
                           f"the alignment ({self.initial.method}), free-gyro after that"))
        n = imu.shape[0]
        if n == 0:
            self._mag_left = mag
            return BlockResult({NAV_SOLUTION: empty_records(NAV_SOLUTION, 0)}, events)
        t = np.ascontiguousarray(imu["time_s"], dtype=float)
        t_end = float(t[-1])
        mt = np.asarray(mag["time_s"], dtype=float) if mag.size else np.zeros(0)
        now = mt <= t_end
        self._mag_left = mag[~now]
        mag_now = mag[now]
        m = correct_iron(np.stack([mag_now["mag_x_t"], mag_now["mag_y_t"], mag_now["mag_z_t"]], axis=1),
                         self.hard_iron, self.soft_iron) if mag_now.size else np.zeros((0, 3))
        gyro = np.ascontiguousarray(np.stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]], axis=1),
                                    dtype=float)
        acc = np.ascontiguousarray(np.stack([imu["acc_x"], imu["acc_y"], imu["acc_z"]], axis=1),
                                   dtype=float)
        states = np.empty((n, 10))
        flags = np.empty(n, dtype=np.uint8)
        used, rejected = autonomous_block(self.state, self.prev, self.filt, self.ctrl, t,
                                          np.ascontiguousarray(imu["dt_s"], dtype=float), gyro, acc, self.b0,
                                          np.ascontiguousarray(mt[now]), np.ascontiguousarray(m, dtype=float),
                                          self.params, states, flags)
        self.samples += n
        relay_on = (flags & FLAG_RELAY) != 0
        self.relay_samples += int(relay_on.sum())
        changes = np.diff(np.concatenate([[self._last_relay], relay_on]).astype(np.int8))
        self.relay_switches += int(np.count_nonzero(changes))
        self._last_relay = bool(relay_on[-1])
        self.mag_used += used
        self.mag_rejected += rejected
        self.t_last = t_end
        self.last_flags = flags
        return BlockResult({NAV_SOLUTION: solution_records(t, states, MODE_CODES["autonomous"])}, events)

    def finish(self) -> BlockResult | None:
        """Nothing is held back: no output at the end."""
        return None

    def relay_active(self) -> np.ndarray:
        """Per-sample relay flags of the last block (True where the vertical was corrected)."""
        return (self.last_flags & FLAG_RELAY) != 0

    def mag_corrected(self) -> np.ndarray:
        """Per-sample flags of the last block: True where a magnetic sample corrected the heading."""
        return (self.last_flags & FLAG_MAG) != 0

    def metadata(self) -> dict[str, Any]:
        """Initialisation and counts: relay activity, magnetometer use."""
        return {
            "mode": self.name,
            "initial_method": self.initial.method,
            "initial_stationary": self.initial.stationary,
            "gyro_bias_b0_dph": [math.degrees(x) * 3600.0 for x in self.b0],
            "imu_samples": self.samples,
            "relay_active_fraction": self.relay_samples / self.samples if self.samples else 0.0,
            "relay_switches": self.relay_switches,
            "magnetometer_samples_used": self.mag_used,
            "magnetometer_samples_rejected": self.mag_rejected,
            "declination_deg": math.degrees(self.declination_rad),
            "heading": "magnetic-corrected" if self.mag_used else "free-gyro",
            "position": "free-inertial",
        }
