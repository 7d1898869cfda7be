"""INS/GNSS fusion: the paper's Algorithm 3 and the full error-state filter (mode ``ins-gnss``).

Kornilov, Korchagin & Losev, Trudy MAI 117 (2021), Algorithm 3 (``estimator="paper"``): a
Kalman filter over X = [phi, lambda, dV_x, dV_y, dV_z, alpha_x, alpha_y, alpha_z] -- here the
NED error states [dr_N, dr_E, dv_N, dv_E, dv_D, psi_N, psi_E, psi_D] (the paper's GOST x north,
y up, z east map to N, -D, E; coordinates as metres north/east) -- with Z = the GNSS minus INS
velocities (and, with ``ins_gnss.paper_use_position``, coordinates).  No sensor-error states:
the gyro drift is absorbed by the attitude process noise ``paper_attitude_rw_dpsh``, so errors
grow fast in GNSS outages, as the paper reports (240 m in 1 min).

``estimator="full"`` (default; the paper's "future work"): the closed-loop error-state EKF of
Groves (2013) ch. 14 / Titterton & Weston ch. 12 (:mod:`kinsreplay.nav._error_state`):
position, velocity, attitude errors, gyro and accelerometer biases (first-order Gauss-Markov,
process noise from ``[sensors.gyro]``/``[sensors.accel]``), gyro scale-factor errors and the
time-correlated GNSS position error (both optional, on by default: 21 states), GNSS position
with antenna lever arm and velocity (R from each fix's ``pos_std_*``/``vel_std_mps`` when
present; with the GNSS-error states only the white part of the fix's 1-sigma), the
non-holonomic constraint for ground vehicles (``ins_gnss.vehicle``; Groves sec. 15.4.1; its
vertical noise grows with the suspension pitch while braking and accelerating,
``nhc_pitch_per_g_deg``), zero-velocity updates when standing still, chi-square gating.  The
GNSS error is a zero-mean Gauss-Markov process, so its running estimate decays with
``exp(-dt / tau)`` between updates (the sensor-bias estimates are held: a turn-on constant
plus Gauss-Markov).  The reported 1-sigmas include two "consider" terms the solution follows
but the filter does not estimate (Schmidt's consider covariance, here added to the outputs
only): the GNSS time-correlated position error when its states are off
(``consider_gnss_correlated_error``) and the IMU-to-body misalignment on attitude
(``imu_body_misalignment_mrad``); with them the NEES is consistent.

GNSS outages: after ``gnss_timeout_s`` without a fix the solution runs free-inertial (mode 3)
or, for an air vehicle with ``outage_mode = "baro-inertial"`` and ``/air`` recorded,
baro-inertial (mode 1: the paper's air-velocity and barometric-height updates of
:mod:`kinsreplay.nav.baro_inertial` on the same filter); ground vehicles stay free-inertial (with
the NHC); the first accepted fix switches back to mode 2.  Each switch is an event.

The whole per-sample loop is one compiled kernel per block (:mod:`kinsreplay.nav._filter_kernels`).
"""

from __future__ import annotations

from typing import Any

from kinsreplay.errors import ConfigError
from kinsreplay.nav._fusion_mode import FusionMode
from kinsreplay.nav.interfaces import InitialState


class InsGnssMode(FusionMode):
    """The ``ins-gnss`` navigation mode (implements ``NavigationMode``).

    ``config``: the effective configuration (sections ``ins_gnss``, ``baro_inertial``,
    ``sensors``, ``airdata``); ``initial``: the alignment result -- its ``gyro_bias_rps`` (b0) is
    written off from the gyros, and a ``method`` containing ``"heading-unknown"`` starts the
    in-motion heading alignment of :mod:`kinsreplay.nav.init_motion`; ``estimator``: ``"full"``
    or ``"paper"``; ``smooth``: keep what the RTS smoother needs, so that after :meth:`finish`
    :meth:`smoothed` returns smoothed copies of the forward ``/nav/solution`` blocks;
    ``metadata``: the recording's metadata records (``McapReader.metadata()``), used by
    ``ins_gnss.vehicle = "auto"`` (a ``simulation`` record names the scenario); without it the
    vehicle type is decided from the first block's ``/air`` aids (see
    :func:`kinsreplay.nav._fusion_mode.resolve_vehicle`).  Ground vehicles get the
    non-holonomic constraint (``nhc_enabled``).

    Outputs per block: ``/nav/solution`` at every IMU epoch (mode 2, 3 or 1; the filter's
    1-sigma fields), ``/nav/innovation`` per measurement update, ``/nav/sensor_bias`` at each
    GNSS update (full estimator), events.
    """

    name = "ins-gnss"

    def __init__(self, config: dict[str, Any], initial: InitialState, estimator: str = "full",
                 smooth: bool = False, metadata: dict[str, dict[str, str]] | None = None) -> None:
        if estimator not in ("full", "paper"):
            raise ConfigError(f"unknown estimator '{estimator}' (known: full, paper)")
        super().__init__(config, initial, estimator, normal_mode=2, smooth=smooth, metadata=metadata)
