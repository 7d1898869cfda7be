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
``metadata()["wind_final_mps"]``.
"""

from __future__ import annotations

from typing import Any

from kinsreplay.nav._fusion_mode import FusionMode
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
