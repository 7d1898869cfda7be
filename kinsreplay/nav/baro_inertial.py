"""Baro-inertial fusion: the paper's Algorithm 2 plus a barometric vertical channel.

Kornilov, Korchagin & Losev, Trudy MAI 117 (2021), Algorithm 2 (the reserve mode when GNSS is
lost): a Kalman filter over X = [dV_x, dV_z, alpha_x, alpha_z] -- the horizontal velocity and
tilt errors; the paper's GOST horizontal axes x (north) and z (east) are the NED N and E axes
here, so X = [dv_N, dv_E, psi_N, psi_E] of :mod:`kinsreplay.nav._error_state` -- with

    Z = V_ins - A [V_true, 0, 0]^T      (N and E components; A = C_b^n, TAS along body x)

(:func:`kinsreplay.nav.measurements.air_velocity`).  The estimates alpha_N, alpha_E correct A
through the small-rotation matrix dA (closed-loop feedback ``q <- q(-psi) q``).  TAS and the
relative barometric height come from engineer C's air data computer
(:class:`kinsreplay.nav.airdata.AirDataComputer`, fed the raw ``/air`` pressures).

Added to the paper (stated): the vertical channel [dr_D, dv_D] with barometric height
measurements ``h_ins - (h_start + H_rel)`` (Titterton & Weston sec. 4.3.3 style baro-inertial
damping, here as two Kalman states), so the mode holds height; and zero-velocity updates on
the ground.  Heading is not corrected (psi_D is not a state): it follows the gyros after the
start-up write-off b0.  Angle of attack, sideslip and wind are not measured and enter as
measurement error; the Q/R compromise is documented in ``config_defaults/baro_inertial.toml``.
Solution mode 1.

Optional, not in the paper (``baro_inertial.estimate_wind``, default off): the horizontal wind
[w_N, w_E] as random-walk states, ``Z = V_ins - A [V_true, 0, 0]^T - w`` (the ground velocity
is the air velocity plus the wind).  Without an absolute velocity or heading reference the wind
is separated from the INS velocity error only through the start velocity (zero-velocity updates
on the ground) and the Schuler dynamics; a heading error rotates it.  The final estimate is in
``metadata()["wind_final_mps"]``.  ``baro_inertial.wind_shear_mps_per_sqrtm`` (default 0) adds a
wind random walk per metre of height change, ``q_w = q_t + sigma_h^2 |v_D|`` (m^2/s^3): the wind
changes with height (the boundary layer), so the filter lets the wind, not the tilt, take up the
change of ``V_ins - V_air`` in climbs and descents.

Optional, not in the paper (the paper's "future work" of Algorithm 3, applied here):
``baro_inertial.estimate_gyro_bias`` / ``estimate_accel_bias`` (default off) activate the residual
gyro and accelerometer bias states [b_g, b_a] (FRD; Gauss-Markov with the ``sensors.gyro`` /
``sensors.accel`` bias instability and correlation time; initial 1-sigma
``init_gyro_bias_std_dph`` / ``init_acc_bias_std_mg`` of this section).  In turns and pull-ups
the tilt is observable through ``V_ins - V_air`` (the specific force is no longer only vertical),
and with it the horizontal gyro biases that drive the tilt; the estimates are fed back to the
gyro and accelerometer outputs like the full INS/GNSS filter's.
"""

from __future__ import annotations

from typing import Any

from kinsreplay.errors import ConfigError
from kinsreplay.nav import _filter_kernels as K  # noqa: N812
from kinsreplay.nav._error_state import BA, BG
from kinsreplay.nav._fusion_mode import DEG, FusionMode
from kinsreplay.nav.interfaces import InitialState


class BaroInertialMode(FusionMode):
    """The ``baro-inertial`` navigation mode (implements ``NavigationMode``).

    ``config``: the effective configuration (sections ``baro_inertial``, ``ins_gnss`` for the
    shared stillness/zero-velocity keys, ``sensors``, ``airdata``); ``initial``: the alignment
    result (b0 written off).  Uses ``aids['/air']``; ``/gnss`` is ignored.  Outputs
    ``/nav/solution`` (mode 1; 1-sigma NaN for the unestimated horizontal position and heading)
    and ``/nav/innovation`` (air velocity, baro altitude, zero velocity).
    """

    name = "baro-inertial"

    def __init__(self, config: dict[str, Any], initial: InitialState) -> None:
        super().__init__(config, initial, "baro", normal_mode=1, smooth=False)
        bi = config["baro_inertial"]
        shear = float(bi["wind_shear_mps_per_sqrtm"])
        if not shear >= 0.0:
            raise ConfigError(f"baro_inertial.wind_shear_mps_per_sqrtm must not be negative, got {shear}")
        self.cfg[K.C_Q_WIND_H] = shear ** 2 if self.estimate_wind else 0.0
        self.estimate_gyro_bias = bool(bi["estimate_gyro_bias"])
        self.estimate_accel_bias = bool(bi["estimate_accel_bias"])
        for on, idx, std in ((self.estimate_gyro_bias, BG, bi["init_gyro_bias_std_dph"] * DEG / 3600.0),
                             (self.estimate_accel_bias, BA, bi["init_acc_bias_std_mg"] * 1e-3 * 9.80665)):
            if on:
                if not std > 0.0:
                    raise ConfigError("baro_inertial.init_gyro_bias_std_dph and init_acc_bias_std_mg "
                                      "must be positive when their states are estimated")
                for i in range(3):
                    self.active[idx + i] = 1.0
                    self.P[idx + i, idx + i] = std ** 2
                    self.P_minus[idx + i, idx + i] = std ** 2

    def metadata(self) -> dict[str, Any]:
        """The common filter metadata plus which optional states this run estimated."""
        md = super().metadata()
        md["estimated_states"] = (["dv_N", "dv_E", "psi_N", "psi_E", "dr_D", "dv_D"]
                                  + (["w_N", "w_E"] if self.estimate_wind else [])
                                  + (["b_g"] if self.estimate_gyro_bias else [])
                                  + (["b_a"] if self.estimate_accel_bias else []))
        return md
