"""The simulated fluxgate magnetometer: the Earth's field from the World Magnetic Model at the
true position and date, rotated into body axes, with hard- and soft-iron distortion and noise.

    m_meas = (I + S) C_bn m_n + h + w

(Groves, 2nd ed., sec. 6.1.1-6.1.2, eq. 6.9: the hard-iron offset h, the soft-iron matrix S,
white noise w), rounded to the output resolution.  The NED field m_n is the navigation core's
World Magnetic Model field (:func:`kinsreplay.nav.magnetic.field_ned`, pygeomag, the WMM epoch
covering the date), in T; it is evaluated every 5 s along the track and interpolated linearly
(the field changes by about 3 nT per km).  Configuration: ``sensors.mag``.
"""

from __future__ import annotations

import datetime as _dt
from typing import Any

import numpy as np

from kinsreplay.channels import empty_records
from kinsreplay.nav.attitude import quat_to_dcm_array
from kinsreplay.nav.magnetic import field_ned
from kinsreplay.sim.noise import quantize
from kinsreplay.sim.trajectory import Trajectory

_FIELD_STEP_S = 5.0


def decimal_year(when: _dt.datetime) -> float:
    """Decimal year of a UTC datetime (what the magnetic model takes)."""
    start = _dt.datetime(when.year, 1, 1, tzinfo=when.tzinfo)
    end = _dt.datetime(when.year + 1, 1, 1, tzinfo=when.tzinfo)
    return when.year + (when - start).total_seconds() / (end - start).total_seconds()


class MagnetometerModel:
    """Hard iron (configured, T), soft iron (random symmetric matrix, drawn), white noise."""

    def __init__(self, c: dict[str, Any], rng: np.random.Generator) -> None:
        self.rng = rng
        self.hard_iron_t = np.asarray(c["hard_iron_ut"], dtype=float) * 1e-6
        s = c["soft_iron_ppm"] * 1e-6 * rng.standard_normal((3, 3))
        self.soft_iron = 0.5 * (s + s.T)
        self.noise_t = c["noise_ut"] * 1e-6

    def measure(self, field_body_t: np.ndarray) -> np.ndarray:
        n = field_body_t.shape[0]
        white = self.noise_t * self.rng.standard_normal((n, 3))
        return field_body_t @ (np.eye(3) + self.soft_iron).T + self.hard_iron_t + white


def simulate_mag(traj: Trajectory, times: np.ndarray, config: dict[str, Any],
                 start: _dt.datetime, rng: np.random.Generator,
                 perfect: bool = False) -> tuple[np.ndarray, dict[str, str]]:
    """``kins.Magnetometer`` records at ``times`` (s) and the drawn errors as metadata."""
    st = traj.states(times)
    coarse = np.arange(times[0], times[-1] + _FIELD_STEP_S, _FIELD_STEP_S)
    coarse = np.minimum(coarse, times[-1])
    cst = traj.states(coarse)
    year = decimal_year(start + _dt.timedelta(seconds=float(times[0])))
    f_coarse = np.array([field_ned(float(la), float(lo), float(al), year)
                         for la, lo, al in zip(cst.lat, cst.lon, cst.h, strict=True)])
    f_ned = np.column_stack([np.interp(times, coarse, f_coarse[:, i]) for i in range(3)])
    c_nb = quat_to_dcm_array(st.q_nb)
    f_body = np.einsum("nji,nj->ni", c_nb, f_ned)  # C_bn m_n = C_nb^T m_n
    rec = empty_records("/mag", times.size)
    rec["time_s"] = times
    meta = {"mag_field_ned_ut_at_start": ",".join(f"{v * 1e6:.6f}" for v in f_ned[0]),
            "mag_model_year": f"{year:.4f}"}
    if perfect:
        meas = f_body
    else:
        model = MagnetometerModel(config["sensors"]["mag"], rng)
        meas = quantize(model.measure(f_body), config["sensors"]["mag"]["resolution_ut"] * 1e-6)
        meta["mag_hard_iron_ut"] = ",".join(f"{v * 1e6:.6g}" for v in model.hard_iron_t)
        meta["mag_soft_iron"] = ",".join(f"{v:.9g}" for v in model.soft_iron.ravel())
        meta["mag_noise_ut"] = f"{model.noise_t * 1e6:.6g}"
    rec["mag_x_t"], rec["mag_y_t"], rec["mag_z_t"] = meas[:, 0], meas[:, 1], meas[:, 2]
    return rec, meta
