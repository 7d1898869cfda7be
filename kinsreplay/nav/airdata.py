"""The air data computer (the paper's SVS): altitudes, airspeeds, Mach and vertical speed.

From static pressure Ps, total (pitot) pressure Pt and the measured total air temperature
(Kornilov et al., Trudy MAI 117, 2021; ../shared/paper/DIGEST.md, "Air data"), following the
standard compressible-flow relations (Anderson, Modern Compressible Flow, 3rd ed., ch. 3 and
8; ICAO Doc 7488 / GOST 4401-81 for the atmosphere, ``nav/atmosphere.py``):

* H_abs: pressure altitude of Ps in the standard atmosphere (geopotential m, as altimeters
  show); H_rel = H_abs(Ps) - H_abs(QFE), the reading of an altimeter set to the airfield
  pressure QFE (from the configuration, the constructor, or averaged at the recording start).
* Mach from the impact pressure q_c = Pt - Ps.  Subsonic (isentropic):
      Pt / Ps = (1 + (kappa-1)/2 M^2)^(kappa/(kappa-1))
  supersonic (a normal shock ahead of the pitot; Rayleigh pitot formula):
      Pt / Ps = [(kappa+1)^2 M^2 / (4 kappa M^2 - 2 (kappa-1))]^(kappa/(kappa-1))
                * (1 - kappa + 2 kappa M^2) / (kappa + 1)
  The two meet at M = 1 (Pt/Ps = 1.8929).  Supersonic samples carry flags bit 1.
* IAS (the paper's "pribornaya" speed; calibrated airspeed): the speed that gives the same q_c
  at sea-level standard conditions, i.e. a0 * M(q_c / P0) with the same two formulas.
* TAS = M a(T_s), static temperature T_s = T_t / (1 + r (kappa-1)/2 M^2) from the measured
  total temperature T_t and the probe recovery factor r; without a measured temperature, T_s
  is the standard temperature at H_abs (flags bit 3).
* Vertical speed (up positive) from H_abs through :class:`kinsreplay.nav.vertical.VerticalSpeedFilter`,
  converted from geopotential to geometric rate and, with a measured temperature, scaled by
  T_s / T_std(H_abs) (the hydrostatic thickness of a non-standard layer).

Sanity limits (configuration ``[airdata]``): Ps outside [static_min_pa, static_max_pa], Pt
above total_max_pa or below Ps - qc_tolerance_pa, temperature outside [temp_min_k,
temp_max_k] make the sample invalid: flags bit 0, every output NaN, counted by reason.

Output flags (``kins.AirDataSolution.flags``): bit 0 invalid input, bit 1 supersonic, bit 2
out of table (Ps beyond the -2 km .. 51 km atmosphere, reachable only with sanity limits
configured wider than that; the end layer is continued), bit 3 TAS from the
standard-atmosphere temperature (none measured), bit 4 no total pressure (airspeeds NaN).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinsreplay.channels import NAV_AIRDATA, empty_records
from kinsreplay.errors import ConfigError
from kinsreplay.nav import atmosphere as atm
from kinsreplay.nav.vertical import VerticalSpeedFilter

FLAG_INVALID = 1
FLAG_SUPERSONIC = 2
FLAG_CLAMPED = 4
FLAG_STD_TEMPERATURE = 8
FLAG_NO_TOTAL = 16

_K = atm.KAPPA
_EXP = _K / (_K - 1.0)                                  # 3.5
SONIC_RATIO = (1.0 + 0.5 * (_K - 1.0)) ** _EXP          #: Pt/Ps at M = 1 (1.892929)


def pressure_excess(mach: np.ndarray | float) -> np.ndarray:
    """Pt / Ps - 1 for Mach M (isentropic below 1, Rayleigh pitot at and above 1), accurate near 0."""
    M = np.asarray(mach, dtype=float)
    sub = np.expm1(_EXP * np.log1p(0.5 * (_K - 1.0) * M**2))
    with np.errstate(divide="ignore", invalid="ignore"):
        sup = ((_K + 1.0) ** 2 * M**2 / (4.0 * _K * M**2 - 2.0 * (_K - 1.0))) ** _EXP \
            * (1.0 - _K + 2.0 * _K * M**2) / (_K + 1.0) - 1.0
    return np.where(M < 1.0, sub, sup)


def pressure_ratio(mach: np.ndarray | float) -> np.ndarray:
    """Pt / Ps for Mach M: isentropic below 1, Rayleigh pitot at and above 1."""
    return 1.0 + pressure_excess(mach)


def mach_from_excess(x: np.ndarray | float) -> np.ndarray:
    """Mach from x = q_c / Ps = Pt / Ps - 1 (>= 0): the inverse of :func:`pressure_excess`.

    Closed form below the sonic ratio; Newton iteration on log(Pt/Ps) of the Rayleigh formula
    above it (converges to 1e-13 in a few steps from M = sqrt(ratio / 1.893)).
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        sub = np.sqrt(np.expm1(np.log1p(np.maximum(x, 0.0)) / _EXP) * 2.0 / (_K - 1.0))
    sup_mask = x >= SONIC_RATIO - 1.0
    out = np.where(sup_mask | np.isnan(x), np.nan, sub)
    if np.any(sup_mask):
        rs = 1.0 + (x[sup_mask] if x.ndim else x)
        M = np.maximum(np.sqrt(rs / SONIC_RATIO), 1.0)
        for _ in range(30):
            f = np.log(pressure_ratio(M)) - np.log(rs)
            dM = 1e-6 * M
            df = (np.log(pressure_ratio(M + dM)) - np.log(pressure_ratio(M - dM))) / (2.0 * dM)
            step = f / df
            M = np.maximum(M - step, 1.0)
            if np.all(np.abs(step) < 1e-13 * M):
                break
        if x.ndim:
            out = out.copy()
            out[sup_mask] = M
        else:
            out = np.asarray(M)
    return out


def mach_from_ratio(ratio: np.ndarray | float) -> np.ndarray:
    """Mach from Pt / Ps (>= 1)."""
    return mach_from_excess(np.asarray(ratio, dtype=float) - 1.0)


def total_pressure(mach: np.ndarray | float, p_static: np.ndarray | float) -> np.ndarray:
    """Total (pitot) pressure Pt, Pa, at Mach M and static pressure Ps (Pa)."""
    return np.asarray(p_static, dtype=float) * pressure_ratio(mach)


def indicated_airspeed(qc: np.ndarray | float) -> np.ndarray:
    """IAS (calibrated airspeed), m/s, from impact pressure q_c = Pt - Ps (Pa, >= 0)."""
    return atm.A0 * mach_from_excess(np.asarray(qc, dtype=float) / atm.P0)


def impact_pressure_from_ias(ias_mps: np.ndarray | float) -> np.ndarray:
    """Impact pressure q_c (Pa) that gives IAS (m/s): the inverse of :func:`indicated_airspeed`."""
    return atm.P0 * pressure_excess(np.asarray(ias_mps, dtype=float) / atm.A0)


def static_temperature(t_total_k: np.ndarray | float, mach: np.ndarray | float,
                       recovery: float = 1.0) -> np.ndarray:
    """Static air temperature T_s = T_t / (1 + r (kappa-1)/2 M^2), K."""
    M = np.asarray(mach, dtype=float)
    return np.asarray(t_total_k, dtype=float) / (1.0 + recovery * 0.5 * (_K - 1.0) * M**2)


def _section(config: dict[str, Any]) -> dict[str, Any]:
    if "airdata" in config:
        return config["airdata"]
    if "vz_bandwidth_rad_s" in config:
        return config
    raise ConfigError("configuration has no [airdata] section")


class AirDataComputer:
    """Stateful air data computer: ``/air`` records in, ``/nav/airdata`` records out.

    ``config``: the effective configuration (its ``[airdata]`` section is used) or that section;
    ``qfe_pa``: airfield pressure for H_rel, overriding the configuration (0/None: configured
    value, or automatic at the start).  :meth:`process` keeps the QFE and the vertical-speed
    filter between blocks; :attr:`counts` holds read / valid / invalid totals and the reasons.
    """

    def __init__(self, config: dict[str, Any], qfe_pa: float | None = None) -> None:
        c = _section(config)
        self.c = dict(c)
        qfe = qfe_pa if qfe_pa else c["qfe_pa"]
        if qfe and not (c["static_min_pa"] <= qfe <= c["static_max_pa"]):
            raise ConfigError(f"airdata: QFE {qfe} Pa is outside the static pressure limits "
                              f"[{c['static_min_pa']}, {c['static_max_pa']}] Pa")
        self.qfe_pa: float | None = float(qfe) if qfe else None
        self.qfe_source = "configured" if qfe else "automatic"
        self.vz_filter = VerticalSpeedFilter(c["vz_bandwidth_rad_s"], c["vz_damping"],
                                             c["vz_filter_order"], c["vz_reset_gap_s"])
        self.counts: dict[str, int] = {
            "read": 0, "valid": 0, "invalid": 0,
            "invalid_static_missing": 0, "invalid_static_range": 0, "invalid_total_below_static": 0,
            "invalid_total_range": 0, "invalid_temperature_range": 0, "invalid_supersonic": 0,
            "supersonic": 0, "no_total_pressure": 0, "standard_temperature": 0,
        }
        self.notes: list[str] = []

    # -- the block step ------------------------------------------------------------------------
    def process(self, air: np.ndarray, accel_up: np.ndarray | None = None) -> np.ndarray:
        """Compute ``/nav/airdata`` records (``channel_dtype('/nav/airdata')``) for a block of
        ``/air`` records (``kins.AirData``: time_s, p_static_pa, p_total_pa, t_air_k), time order.

        ``accel_up`` (optional, one per record, m/s^2, up positive, gravity removed: e.g. the
        inertial vertical acceleration interpolated to the air times) turns the vertical-speed
        loop into the baro-inertial complementary filter: the loop then follows maneuvers
        without the lag of the pressure-only loop (NaN entries: pressure only)."""
        c = self.c
        n = len(air)
        out = empty_records(NAV_AIRDATA, n)
        out["time_s"] = air["time_s"]
        self.counts["read"] += n
        if n == 0:
            return out
        ps = np.asarray(air["p_static_pa"], dtype=float)
        pt = np.asarray(air["p_total_pa"], dtype=float)
        tt = np.asarray(air["t_air_k"], dtype=float)
        if not c["use_measured_temperature"]:
            tt = np.full(n, np.nan)

        bad_ps_missing = ~np.isfinite(ps)
        bad_ps_range = np.isfinite(ps) & ((ps < c["static_min_pa"]) | (ps > c["static_max_pa"]))
        has_pt = np.isfinite(pt)
        bad_pt_below = has_pt & (pt < ps - c["qc_tolerance_pa"])
        bad_pt_range = has_pt & (pt > c["total_max_pa"])
        has_t = np.isfinite(tt)
        bad_t = has_t & ((tt < c["temp_min_k"]) | (tt > c["temp_max_k"]))
        invalid = bad_ps_missing | bad_ps_range | bad_pt_below | bad_pt_range | bad_t

        qc = np.where(has_pt, np.maximum(pt - ps, 0.0), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            excess = qc / ps
        supersonic = has_pt & (excess >= SONIC_RATIO - 1.0)
        bad_super = supersonic & ~invalid & (not c["allow_supersonic"])
        invalid |= bad_super
        ok = ~invalid
        for key, mask in (("invalid_static_missing", bad_ps_missing), ("invalid_static_range", bad_ps_range),
                          ("invalid_total_below_static", bad_pt_below), ("invalid_total_range", bad_pt_range),
                          ("invalid_temperature_range", bad_t), ("invalid_supersonic", bad_super)):
            self.counts[key] += int(np.count_nonzero(mask))

        ps_ok = np.where(ok, ps, np.nan)
        h_abs = atm.pressure_altitude(ps_ok)
        self._update_qfe(air["time_s"], ps_ok, np.where(ok, qc, np.nan))
        h_rel = h_abs - atm.pressure_altitude(self.qfe_pa) if self.qfe_pa is not None else np.full(n, np.nan)

        mach = np.where(ok & has_pt, mach_from_excess(np.where(ok, excess, np.nan)), np.nan)
        ias = np.where(ok & has_pt, indicated_airspeed(np.where(ok, qc, np.nan)), np.nan)
        t_meas = ok & has_t & has_pt
        t_std = atm.temperature(h_abs)
        t_static = np.where(t_meas, static_temperature(tt, mach, c["recovery_factor"]), t_std)
        tas = mach * atm.speed_of_sound(t_static)

        scale = (atm.R_EARTH_GOST / (atm.R_EARTH_GOST - h_abs)) ** 2
        if c["vz_temperature_correction"]:
            scale = scale * np.where(t_meas, t_static / t_std, 1.0)
        ext = None
        if accel_up is not None:
            a = np.asarray(accel_up, dtype=float)
            if a.shape != (n,):
                raise ValueError(f"accel_up must have one value per air record ({n}), got shape {a.shape}")
            ext = a / scale                   # geometric -> pressure-altitude acceleration
        _, vz_geopot, _ = self.vz_filter.process(air["time_s"], h_abs, ok, ext)
        vz = vz_geopot * scale

        flags = np.zeros(n, dtype=np.uint32)
        flags[invalid] |= FLAG_INVALID
        flags[supersonic & ok] |= FLAG_SUPERSONIC
        flags[ok & ((ps < atm.P_MIN_PA) | (ps > atm.P_MAX_PA))] |= FLAG_CLAMPED
        flags[ok & has_pt & ~t_meas] |= FLAG_STD_TEMPERATURE
        flags[ok & ~has_pt] |= FLAG_NO_TOTAL

        out["ias_mps"] = ias
        out["tas_mps"] = np.where(ok, tas, np.nan)
        out["mach"] = mach
        out["h_abs_m"] = h_abs
        out["h_rel_m"] = np.where(ok, h_rel, np.nan)
        out["vz_mps"] = np.where(ok, vz, np.nan)
        out["flags"] = flags
        nv = int(np.count_nonzero(ok))
        self.counts["valid"] += nv
        self.counts["invalid"] += n - nv
        self.counts["supersonic"] += int(np.count_nonzero(supersonic & ok))
        self.counts["no_total_pressure"] += int(np.count_nonzero(ok & ~has_pt))
        self.counts["standard_temperature"] += int(np.count_nonzero(ok & has_pt & ~t_meas))
        return out

    def _update_qfe(self, t: np.ndarray, ps_ok: np.ndarray, qc_ok: np.ndarray) -> None:
        """Automatic QFE: mean valid Ps over the first ``qfe_average_s`` of valid data in this block."""
        if self.qfe_pa is not None:
            return
        good = np.isfinite(ps_ok)
        if not np.any(good):
            return
        t_good = np.asarray(t, dtype=float)[good]
        window = t_good <= t_good[0] + self.c["qfe_average_s"]
        self.qfe_pa = float(np.mean(ps_ok[good][window]))
        qc = qc_ok[good][window]
        if np.any(np.isfinite(qc)):
            ias = float(np.nanmean(indicated_airspeed(qc)))
            if ias > self.c["ground_ias_max_mps"]:
                self.notes.append(f"automatic QFE taken at t={t_good[0]:.3f} s with IAS {ias:.1f} m/s: "
                                  "the recording did not start on the ground")
        self.qfe_source = f"automatic (mean static pressure from t={t_good[0]:.3f} s)"

    def metadata(self) -> dict[str, str]:
        """What to record in the output: QFE, its source, counts and notes."""
        md = {"qfe_pa": f"{self.qfe_pa:.2f}" if self.qfe_pa is not None else "none",
              "qfe_source": self.qfe_source,
              "vz_filter": f"order {self.vz_filter.order}, omega {self.vz_filter.omega} rad/s, "
                           f"zeta {self.vz_filter.zeta}"}
        md.update({k: str(v) for k, v in self.counts.items()})
        if self.notes:
            md["notes"] = "; ".join(self.notes)
        return md
