"""Shared driver of the Kalman-filter navigation modes (private).

Builds the persistent arrays of :func:`kinsreplay.nav._filter_kernels.filter_block` from the
configuration and the :class:`~kinsreplay.nav.interfaces.InitialState`, converts each block's
records into the kernel's arrays and the kernel's output rows into channel records and events.
:class:`kinsreplay.nav.ins_gnss.InsGnssMode` and :class:`kinsreplay.nav.baro_inertial.BaroInertialMode`
are thin subclasses choosing the estimator (active error states, process noise) and the mode.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kinsreplay import channels
from kinsreplay.errors import ConfigError
from kinsreplay.nav import _filter_kernels as K  # noqa: N812
from kinsreplay.nav._error_state import ATT, BA, BG, GB, N_SENSOR, N_STATES, POS, SG, VEL, WIND
from kinsreplay.nav.interfaces import BlockResult, InitialState
from kinsreplay.nav.kalman import gate_thresholds
from kinsreplay.nav.measurements import (
    SRC_AIR_VEL,
    SRC_BARO,
    SRC_GNSS_POS,
    SRC_GNSS_VEL,
    SRC_NHC,
    SRC_ZUPT,
)

DEG = math.pi / 180.0
MODE_NAMES = {v: k for k, v in channels.MODE_CODES.items()}
SOURCE_NAMES = {SRC_GNSS_POS: "gnss position", SRC_GNSS_VEL: "gnss velocity", SRC_AIR_VEL: "air velocity",
                SRC_NHC: "non-holonomic", SRC_ZUPT: "zero velocity", SRC_BARO: "baro altitude"}

#: the float columns of /nav/solution in the kernel's row order
SOLUTION_FIELDS = ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad",
                   "pitch_rad", "heading_rad", "pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "vel_std_n_mps",
                   "vel_std_e_mps", "vel_std_d_mps", "roll_std_rad", "pitch_std_rad", "heading_std_rad")

#: active error states per estimator (see nav/_filter_kernels.py)
ACTIVE = {
    "full": np.array([1] * 21 + [0] * 2, dtype=float),
    "paper": np.array([1, 1, 0, 1, 1, 1, 1, 1, 1] + [0] * 14, dtype=float),
    "baro": np.array([0, 0, 1, 1, 1, 1, 1, 1, 0] + [0] * 14, dtype=float),
}

VEHICLES = ("auto", "ground", "air")


def resolve_vehicle(setting: str, metadata: dict[str, dict[str, str]] | None = None,
                    aids: dict[str, np.ndarray] | None = None) -> tuple[str | None, str]:
    """The vehicle type (``"ground"`` or ``"air"``) for ``ins_gnss.vehicle`` and how it was
    decided; ``(None, ...)`` when ``"auto"`` cannot decide yet (no metadata and no block seen).

    ``"auto"``: the recording's ``simulation`` metadata record names the scenario (``drive`` and
    ``static`` are ground vehicles, ``flight`` an aircraft); a ``ulog`` record (imported PX4
    flight log: a drone or aircraft, which may move sideways) is air; otherwise the first block's aids:
    no ``/air`` channel, or ``/air`` without a total (pitot) pressure, is a ground vehicle (an
    aircraft has a pitot-static system), ``/air`` with total pressures an aircraft.
    """
    if setting not in VEHICLES:
        raise ConfigError(f"ins_gnss.vehicle must be one of {', '.join(VEHICLES)}, got '{setting}'")
    if setting != "auto":
        return setting, "configured"
    scenario = (metadata or {}).get("simulation", {}).get("scenario")
    if scenario in ("drive", "static"):
        return "ground", f"auto: simulated scenario '{scenario}'"
    if scenario == "flight":
        return "air", "auto: simulated scenario 'flight'"
    if "ulog" in (metadata or {}):
        return "air", "auto: PX4 ULog recording"
    if aids is None:
        return None, "auto: undecided"
    air = aids.get(channels.AIR)
    if air is None:
        return "ground", "auto: no /air channel"
    if len(air) and "p_total_pa" in air.dtype.names and np.any(np.isfinite(air["p_total_pa"])):
        return "air", "auto: /air has total (pitot) pressures"
    if len(air) == 0:
        return None, "auto: undecided"
    return "ground", "auto: /air without total (pitot) pressure"


def _add_unestimated_std(records: np.ndarray, att_std_rad: float, pos_std_m: float) -> None:
    """Add errors the filter follows but does not estimate, in quadrature, to the 1-sigma fields
    of ``/nav/solution`` records (in place): ``att_std_rad`` (the IMU-to-body misalignment, per
    axis) to roll, pitch and heading, ``pos_std_m`` (the GNSS time-correlated position error,
    per axis) to the position sigmas."""
    if att_std_rad > 0.0:
        for f in ("roll_std_rad", "pitch_std_rad", "heading_std_rad"):
            records[f] = np.hypot(records[f], att_std_rad)
    if pos_std_m > 0.0:
        for f in ("pos_std_n_m", "pos_std_e_m", "pos_std_d_m"):
            records[f] = np.hypot(records[f], pos_std_m)


def _finite(a: Any) -> np.ndarray:
    return np.asarray(a, dtype=float)


def _pack(topic: str, floats: np.ndarray, uints: np.ndarray | None, n_uint: int) -> np.ndarray:
    """Structured records of ``topic`` from float columns (its leading float64 fields, in order)
    and uint32 columns (its trailing fields; missing trailing columns are 0), by one byte copy
    per part instead of one strided copy per field."""
    dtype = channels.channel_dtype(topic)
    n = floats.shape[0]
    nf = floats.shape[1]
    names = dtype.names
    assert all(dtype[f] == np.float64 and dtype.fields[f][1] == 8 * i for i, f in enumerate(names[:nf]))
    out = np.zeros(n, dtype)
    raw = out.view(np.uint8).reshape(n, dtype.itemsize)
    raw[:, :8 * nf] = np.ascontiguousarray(floats, dtype="<f8").view(np.uint8).reshape(n, 8 * nf)
    if n_uint:
        assert len(names) == nf + n_uint and dtype.itemsize == 8 * nf + 4 * n_uint
        u = np.zeros((n, n_uint), dtype="<u4")
        if uints is not None:
            u[:, :uints.shape[1]] = uints
        raw[:, 8 * nf:] = u.view(np.uint8).reshape(n, 4 * n_uint)
    return out


def _pack_innovations(inn: np.ndarray) -> np.ndarray:
    ir = np.zeros(inn.shape[0], channels.channel_dtype(channels.NAV_INNOVATION))
    for col, f in ((0, "time_s"), (3, "nis"), (5, "r0"), (6, "r1"), (7, "r2")):
        ir[f] = inn[:, col]
    for col, f in ((1, "source"), (2, "dim"), (4, "rejected")):
        ir[f] = inn[:, col].astype(np.uint32)
    return ir


class FusionMode:
    """One Kalman-filter mode run block by block (see the subclasses for the public API)."""

    name = "fusion"

    def __init__(self, config: dict[str, Any], initial: InitialState, estimator: str,
                 normal_mode: int, smooth: bool,
                 metadata: dict[str, dict[str, str]] | None = None) -> None:
        if estimator not in ACTIVE:
            raise ConfigError(f"unknown estimator '{estimator}' (known: full, paper)")
        self.estimator = estimator
        self.config = config
        self.initial = initial
        ig = config["ins_gnss"]
        bi = config["baro_inertial"]
        sg = config["sensors"]["gyro"]
        sa = config["sensors"]["accel"]
        sn = config["sensors"]["gnss"]
        cfg = np.zeros(K.N_CFG)
        cfg[K.C_PROP_DT] = (bi if estimator == "baro" else ig)["propagation_interval_s"]
        cfg[K.C_TAU_G] = sg["bias_corr_time_s"]
        cfg[K.C_TAU_A] = sa["bias_corr_time_s"]
        arw = sg["arw_dpsh"] * DEG / 60.0            # rad / sqrt(s)
        vrw = sa["vrw_mpsh"] / 60.0                  # m/s / sqrt(s)
        bg = sg["bias_instability_dph"] * DEG / 3600.0
        ba = sa["bias_instability_mg"] * 1e-3 * 9.80665
        if estimator == "full":
            cfg[K.C_Q_ATT] = arw ** 2
            cfg[K.C_Q_VEL] = vrw ** 2
        elif estimator == "paper":
            cfg[K.C_Q_ATT] = (ig["paper_attitude_rw_dpsh"] * DEG / 60.0) ** 2
            cfg[K.C_Q_VEL] = (ig["paper_velocity_rw_mpsh"] / 60.0) ** 2
        else:
            cfg[K.C_Q_ATT] = (bi["attitude_rw_dpsh"] * DEG / 60.0) ** 2
            cfg[K.C_Q_VEL] = (bi["velocity_rw_mpsh"] / 60.0) ** 2
        cfg[K.C_Q_BG] = 2.0 * bg ** 2 / sg["bias_corr_time_s"]
        cfg[K.C_Q_BA] = 2.0 * ba ** 2 / sa["bias_corr_time_s"]
        cfg[K.C_Q_POS] = ig["position_psd_m2ps"] if estimator != "baro" else 0.0
        gnss_states = estimator == "full" and ig["estimate_gnss_bias"]
        scale_states = estimator == "full" and ig["estimate_gyro_scale"]
        corr = sn["pos_corr_sigma_m"]
        # white part only when the correlated part is a state, else both in R
        h_std = sn["pos_noise_h_m"] if gnss_states else math.hypot(sn["pos_noise_h_m"], corr)
        v_std = sn["pos_noise_v_m"] if gnss_states else math.hypot(sn["pos_noise_v_m"], corr)
        cfg[K.C_TAU_GB] = sn["pos_corr_time_s"]
        cfg[K.C_Q_GB_H] = 2.0 * corr ** 2 / sn["pos_corr_time_s"]
        cfg[K.C_Q_GB_V] = 2.0 * corr ** 2 / sn["pos_corr_time_s"]
        cfg[K.C_Q_SG] = (ig["gyro_scale_rw_ppm_per_sqrth"] * 1e-6 / 60.0) ** 2
        cfg[K.C_POS_STD_H] = ig["gnss_pos_std_h_m"] or h_std
        cfg[K.C_POS_STD_V] = ig["gnss_pos_std_v_m"] or v_std
        cfg[K.C_VEL_STD] = ig["gnss_vel_std_mps"] or sn["vel_noise_mps"]
        lever = ig["lever_arm_m"]
        if len(lever) != 3:
            raise ConfigError("ins_gnss.lever_arm_m must have 3 elements (FRD, m)")
        cfg[K.C_LEVER:K.C_LEVER + 3] = [float(v) for v in lever]
        use_pos = ig["use_gnss_position"] if estimator == "full" else ig["paper_use_position"]
        cfg[K.C_USE_POS] = float(use_pos)
        cfg[K.C_USE_VEL] = float(ig["use_gnss_velocity"] or estimator == "paper")
        cfg[K.C_GNSS_TIMEOUT] = ig["gnss_timeout_s"]
        if ig["outage_mode"] not in ("baro-inertial", "free-inertial"):
            raise ConfigError(f"ins_gnss.outage_mode must be 'baro-inertial' or 'free-inertial', "
                              f"got '{ig['outage_mode']}'")
        self.outage_air_wanted = ig["outage_mode"] == "baro-inertial"
        cfg[K.C_AIR_STD] = bi["air_velocity_std_mps"]
        cfg[K.C_BARO_STD] = bi["baro_altitude_std_m"]
        cfg[K.C_AIR_DT] = bi["air_update_interval_s"]
        cfg[K.C_MIN_TAS] = bi["min_tas_mps"]
        cfg[K.C_AOA0] = bi["aoa_zero_lift_deg"] * DEG
        cfg[K.C_AOA_PER_G] = bi["aoa_per_g_deg"] * DEG
        cfg[K.C_AOA_VREF] = bi["aoa_ref_speed_mps"]
        # the non-holonomic constraint: full estimator, ground vehicles (decided now or at the
        # first block, see resolve_vehicle), unless nhc_enabled = false
        self.nhc_wanted = bool(ig["nhc_enabled"] and estimator == "full")
        self.vehicle, self.vehicle_source = resolve_vehicle(ig["vehicle"], metadata)
        self._vehicle_switches(cfg)
        cfg[K.C_NHC_STD] = ig["nhc_std_mps"]
        cfg[K.C_NHC_MIN_SPEED] = ig["nhc_min_speed_mps"]
        for key in ("nhc_std_mps", "nhc_pitch_per_g_deg", "nhc_min_speed_mps", "init_motion_speed_mps",
                    "init_motion_coast_speed_mps", "init_motion_coast_max_s"):
            if not ig[key] >= 0.0:
                raise ConfigError(f"ins_gnss.{key} must not be negative, got {ig[key]}")
        cfg[K.C_NHC_PITCH_G] = ig["nhc_pitch_per_g_deg"] * DEG
        cfg[K.C_ZUPT] = float(ig["zupt_enabled"])
        cfg[K.C_ZUPT_STD] = ig["zupt_std_mps"]
        cfg[K.C_ZUPT_SPEED] = ig["zupt_speed_mps"]
        cfg[K.C_AUX_DT] = ig["aux_update_interval_s"]
        cfg[K.C_STILL_GYRO] = ig["still_gyro_dps"] * DEG
        cfg[K.C_STILL_ACC] = ig["still_acc_mps2"]
        cfg[K.C_STILL_TIME] = ig["still_time_s"]
        cfg[K.C_INIT_SPEED] = ig["init_motion_speed_mps"]
        cfg[K.C_INIT_HEAD_STD] = ig["init_motion_heading_std_deg"] * DEG
        cfg[K.C_INIT_COAST_SPEED] = ig["init_motion_coast_speed_mps"]
        cfg[K.C_INIT_COAST_MAX] = ig["init_motion_coast_max_s"]
        cfg[K.C_INIT_VEL_STD] = cfg[K.C_VEL_STD]
        cfg[K.C_GATING] = float(ig["gating"])
        cfg[K.C_MAX_STREAK] = ig["max_rejection_streak"]
        cfg[K.C_NORMAL_MODE] = normal_mode
        cfg[K.C_SMOOTH] = float(smooth)
        cfg[K.C_SM_DT] = ig["smoother_store_interval_s"]
        self.estimate_wind = bool(estimator == "baro" and bi["estimate_wind"])
        cfg[K.C_Q_WIND] = (bi["wind_rw_mps_per_sqrth"] / 60.0) ** 2
        self.mounting_std = ig["imu_body_misalignment_mrad"] * 1e-3 if estimator == "full" else 0.0
        # without GNSS error states the position follows the GNSS correlated error: a consider term
        self.gnss_corr_std = (corr if estimator == "full" and not gnss_states
                              and ig["consider_gnss_correlated_error"] else 0.0)
        # with the GNSS error states, a fix's own 1-sigma (white + correlated parts, as receivers
        # report it) keeps only its white part in R: the correlated part is the states' job
        self.gnss_corr_var = corr ** 2 if gnss_states else 0.0
        self.cfg = cfg
        self.gates = gate_thresholds(ig["gate_probability"], 6)

        # persistent state
        self.nav = np.empty(10)
        self.nav[0:4] = _finite(initial.q_nb) / np.linalg.norm(_finite(initial.q_nb))
        self.nav[4:7] = _finite(initial.v_ned_mps)
        self.nav[7] = initial.lat_rad
        self.nav[8] = initial.lon_rad
        self.nav[9] = initial.alt_m
        self.prev = np.zeros(6)
        self.bias = np.zeros(N_SENSOR)
        b0 = _finite(initial.gyro_bias_rps)
        self.bias[0:3] = np.where(np.isfinite(b0), b0, 0.0)
        self.active = ACTIVE[estimator].copy()
        if estimator == "full":
            self.active[SG:SG + 3] = float(scale_states)
            self.active[GB:GB + 3] = float(gnss_states)
        self.active[WIND:WIND + 2] = float(self.estimate_wind)
        att_std = _finite(initial.att_std_rad)
        level_key = bi["init_level_std_deg"] if estimator == "baro" else ig["init_level_std_deg"]
        level = np.nanmax(att_std[:2]) if np.any(np.isfinite(att_std[:2])) else level_key * DEG
        heading_std = att_std[2] if math.isfinite(att_std[2]) else ig["init_heading_std_deg"] * DEG
        self.heading_unknown = ("heading-unknown" in initial.method or "in-motion" in initial.method
                                or heading_std > ig["heading_unknown_std_deg"] * DEG)
        P = np.zeros((N_STATES, N_STATES))
        pos_std = bi["init_alt_std_m"] if estimator == "baro" else ig["init_pos_std_m"]
        vel_std = bi["init_vel_std_mps"] if estimator == "baro" else ig["init_vel_std_mps"]
        for i in range(3):
            P[POS + i, POS + i] = pos_std ** 2
            P[VEL + i, VEL + i] = vel_std ** 2
            P[BG + i, BG + i] = (ig["init_gyro_bias_std_dph"] * DEG / 3600.0) ** 2
            P[BA + i, BA + i] = (ig["init_acc_bias_std_mg"] * 1e-3 * 9.80665) ** 2
            P[SG + i, SG + i] = (config["sensors"]["gyro"]["scale_factor_ppm"] * 1e-6) ** 2
            P[GB + i, GB + i] = corr ** 2
        P[WIND, WIND] = P[WIND + 1, WIND + 1] = bi["init_wind_std_mps"] ** 2
        P[ATT, ATT] = P[ATT + 1, ATT + 1] = level ** 2
        P[ATT + 2, ATT + 2] = heading_std ** 2
        self.misc = np.zeros(K.N_MISC)
        self.misc[K.M_T_LAST_GNSS] = initial.time_s
        self.misc[K.M_MODE] = normal_mode
        self.misc[K.M_GRAVITY] = 9.80665
        self.misc[K.M_AIR_T] = -1e300
        self.misc[K.M_AIR_USED] = -1e300
        self.misc[K.M_T_LAST_AIR] = -1e300
        self.misc[K.M_T_LAST_AUX] = -1e300
        self.misc[K.M_T_LAST_STORE] = -1e300
        if self.heading_unknown and estimator != "baro":
            self.misc[K.M_HEADING_PENDING] = 1.0
            self.active[ATT + 2] = 0.0
        P *= np.outer(self.active, self.active)
        self.P = P
        self.Phi_acc = np.eye(N_STATES)
        self.P_minus = P.copy()
        self.airdata = None
        self.alt0 = float(initial.alt_m)
        self.smoother = None
        if smooth:
            from kinsreplay.nav.smoother import RtsSmoother

            self.smoother = RtsSmoother()
        self._smoothed_ready = False
        self.counts = {"imu_samples": 0, "blocks": 0}
        self._sol_dtype = channels.channel_dtype(channels.NAV_SOLUTION)

    # -- helpers -------------------------------------------------------------------------------
    def _vehicle_switches(self, cfg: np.ndarray) -> None:
        """What the vehicle type decides: the non-holonomic constraint (ground vehicles) and the
        baro-inertial outage fallback (air vehicles only: the reserve mode needs the true
        airspeed of a pitot-static system; a car's static pressure alone, with its weather and
        elevation errors, made 60 s outages worse than free-inertial + NHC on the simulated
        drive: 15.8 / 10.9 m against 8.2 / 2.9 m, seeds 1 and 3)."""
        cfg[K.C_NHC] = float(self.nhc_wanted and self.vehicle == "ground")
        cfg[K.C_OUTAGE_AIR] = float(self.outage_air_wanted and self.vehicle != "ground")

    def _air_arrays(self, air: np.ndarray | None) -> np.ndarray:
        if air is None or len(air) == 0:
            return np.zeros((0, 3))
        if self.airdata is None:
            from kinsreplay.nav.airdata import AirDataComputer

            self.airdata = AirDataComputer(self.config)
        ad = self.airdata.process(air)
        out = np.empty((len(ad), 3))
        out[:, 0] = ad["time_s"]
        out[:, 1] = ad["tas_mps"]
        alt0 = self.alt0 if math.isfinite(self.alt0) else 0.0
        out[:, 2] = alt0 + ad["h_rel_m"]
        return out

    @staticmethod
    def _gnss_arrays(gnss: np.ndarray | None) -> np.ndarray:
        if gnss is None or len(gnss) == 0:
            return np.zeros((0, 12))
        out = np.full((len(gnss), 12), np.nan)
        for i, f in enumerate(("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps",
                               "pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "vel_std_mps")):
            out[:, i] = gnss[f]
        ok = np.isfinite(out[:, 0])
        if "fix_type" in gnss.dtype.names:
            ok &= np.asarray(gnss["fix_type"]) != 0
        return out[ok][np.argsort(out[ok, 0], kind="stable")]

    # -- NavigationMode ------------------------------------------------------------------------
    def step_block(self, imu: np.ndarray, aids: dict[str, np.ndarray]) -> BlockResult:
        """Run the filter over one block of ``kins.Imu`` records with its aiding records."""
        if self.vehicle is None:
            self.vehicle, self.vehicle_source = resolve_vehicle("auto", None, aids)
            self._vehicle_switches(self.cfg)
        n = len(imu)
        t = np.ascontiguousarray(imu["time_s"], dtype=float)
        dt = np.ascontiguousarray(imu["dt_s"], dtype=float)
        gyro = np.ascontiguousarray(np.column_stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]]), float)
        acc = np.ascontiguousarray(np.column_stack([imu["acc_x"], imu["acc_y"], imu["acc_z"]]), float)
        if self.estimator == "baro":
            gnss = np.zeros((0, 12))
        else:
            gnss = self._gnss_arrays(aids.get(channels.GNSS))
            if self.gnss_corr_var > 0.0 and gnss.shape[0]:
                s2 = gnss[:, 7:10] ** 2   # NaN (no std in the fix) stays NaN: the configured white std
                gnss[:, 7:10] = np.sqrt(np.maximum(s2 - self.gnss_corr_var, 0.25 * s2))
        # air data feeds only the baro-inertial updates (mode 1): none for a ground vehicle in ins-gnss
        uses_air = self.estimator == "baro" or self.cfg[K.C_OUTAGE_AIR] != 0.0
        air = self._air_arrays(aids.get(channels.AIR) if uses_air else None)
        n_aux = int(np.ceil((t[-1] - t[0]) / max(self.cfg[K.C_AUX_DT], 1e-3))) + 2 if n else 0
        n_air = air.shape[0]
        n_inn = 2 * gnss.shape[0] + 2 * n_air + n_aux + 4
        n_sm = (gnss.shape[0] + n_air + n_aux + 2 + int(np.ceil((t[-1] - t[0]) / self.cfg[K.C_SM_DT]))
                if (self.smoother is not None and n) else 1)
        sol = np.empty((n, K.SOL_COLS))
        inn = np.empty((n_inn, K.INN_COLS))
        bias = np.empty((gnss.shape[0] + 1, K.BIAS_COLS))
        ev = np.empty((n_inn + 8, K.EV_COLS))
        ns = N_STATES
        sm_t = np.empty(n_sm)
        sm_phi = np.empty((n_sm, ns, ns))
        sm_pm = np.empty((n_sm, ns, ns))
        sm_pp = np.empty((n_sm, ns, ns))
        sm_x = np.empty((n_sm, ns))
        counts = np.zeros(4, dtype=np.int64)
        if n:
            K.filter_block(t, dt, gyro, acc, gnss, air, self.nav, self.prev, self.P, self.bias, self.active,
                           self.misc, self.cfg, self.gates, self.Phi_acc, self.P_minus, sol, inn, bias, ev,
                           sm_t, sm_phi, sm_pm, sm_pp, sm_x, counts)
        self.counts["imu_samples"] += n
        self.counts["blocks"] += 1
        if self.smoother is not None:
            j = int(counts[3])
            self.smoother.add_block(sm_t[:j], sm_phi[:j], sm_pm[:j], sm_pp[:j], sm_x[:j])
            for t_ev, code, a, _b in ev[:counts[2]]:
                if code == 5:
                    self.smoother.note_coasting(float(t_ev))
                elif code == 6:
                    self.smoother.note_coasting_end(float(t_ev))
                elif code == 3:
                    self.smoother.note_heading_reset(float(t_ev), float(a))
                elif code == 7:
                    self.smoother.note_coasting_gap(float(a), float(_b))
        return BlockResult(records=self._records(sol, inn[:counts[0]], bias[:counts[1]]),
                           events=self._events(ev[:counts[2]]))

    def _records(self, sol: np.ndarray, inn: np.ndarray, bias: np.ndarray) -> dict[str, np.ndarray]:
        records = {channels.NAV_SOLUTION: _pack(channels.NAV_SOLUTION, sol[:, :19], sol[:, 19:21], 3)}
        _add_unestimated_std(records[channels.NAV_SOLUTION], self.mounting_std, self.gnss_corr_std)
        records[channels.NAV_INNOVATION] = _pack_innovations(inn)
        if self.estimator == "full":
            records[channels.NAV_SENSOR_BIAS] = _pack(channels.NAV_SENSOR_BIAS, bias, None, 0)
        return records

    def _events(self, ev: np.ndarray) -> list[tuple[float, str, str]]:
        events: list[tuple[float, str, str]] = []
        for t, code, a, b in ev:
            if code == 1:
                events.append((float(t), "mode_switch",
                               f"{MODE_NAMES.get(int(b), int(b))} -> {MODE_NAMES.get(int(a), int(a))}"))
            elif code == 2:
                events.append((float(t), "measurement_rejected",
                               f"{SOURCE_NAMES.get(int(a), int(a))}: NIS {b:.1f} above the chi-square gate"))
            elif code == 3:
                events.append((float(t), "init_motion",
                               f"heading aligned to the GNSS track (change {math.degrees(a):+.2f} deg)"))
            elif code == 5:
                events.append((float(t), "init_motion_coasting",
                               f"moving at {a:.2f} m/s with the heading unknown: GNSS updates withheld "
                               "until the in-motion alignment"))
            elif code == 6:
                why = "stopped" if b == 0 else "too long"
                events.append((float(t), "init_motion_coasting_end",
                               f"coasting ended without the alignment after {a:.1f} s ({why}): position "
                               "and velocity put onto the fix, GNSS updates resumed"))
            elif code == 7:
                events.append((float(t), "init_motion_coasting_gap",
                               f"the coasting's dead reckoning, turned to the track, missed the fix by "
                               f"{math.hypot(a, b):.2f} m (N {a:+.2f}, E {b:+.2f})"))
            elif code == 4:
                events.append((float(t), "gate_bypassed",
                               f"{SOURCE_NAMES.get(int(a), int(a))}: accepted after a streak of rejections "
                               f"(NIS {b:.1f})"))
        return events

    def finish(self) -> BlockResult | None:
        """End of the recording: run the smoother's backward pass (when asked)."""
        if self.smoother is not None and not self._smoothed_ready:
            self.smoother.run_backward()
            self._smoothed_ready = True
        return None

    def smoothed(self, solution_block: np.ndarray) -> np.ndarray:
        """RTS-smoothed copy of forward ``/nav/solution`` records (after :meth:`finish`)."""
        if self.smoother is None:
            raise RuntimeError("this mode was built with smooth=False")
        if not self._smoothed_ready:
            self.finish()
        out = self.smoother.apply(solution_block)
        _add_unestimated_std(out, self.mounting_std, self.gnss_corr_std)
        return out

    def _heading_source(self) -> str:
        if not self.heading_unknown:
            return "alignment"
        if self.misc[K.M_HEADING_PENDING] == 0:
            return "gnss-velocity-in-motion"
        return "unknown (the vehicle never reached the in-motion alignment speed)"

    def metadata(self) -> dict[str, Any]:
        """Initialisation method, estimator and the update/rejection counts."""
        m = self.misc
        md: dict[str, Any] = {
            "estimator": self.estimator,
            "initialisation": self.initial.method,
            "heading": self._heading_source(),
            "gnss_position_updates": int(m[K.M_N_GNSS_POS]),
            "gnss_position_rejected": int(m[K.M_N_REJ_POS]),
            "gnss_velocity_updates": int(m[K.M_N_GNSS_VEL]),
            "gnss_velocity_rejected": int(m[K.M_N_REJ_VEL]),
            "air_velocity_updates": int(m[K.M_N_AIR]),
            "air_velocity_rejected": int(m[K.M_N_REJ_AIR]),
            "baro_altitude_updates": int(m[K.M_N_BARO]),
            "nhc_updates": int(m[K.M_N_NHC]),
            "zupt_updates": int(m[K.M_N_ZUPT]),
            "gnss_epochs_coasted_before_alignment": int(m[K.M_N_COAST]),
            "other_rejected": int(m[K.M_N_REJ_OTHER]),
            "imu_samples": self.counts["imu_samples"],
            "gyro_bias_final_dph": [round(float(v) * 3600.0 / DEG, 3) for v in self.bias[:3]],
            "acc_bias_final_mg": [round(float(v) / 9.80665e-3, 4) for v in self.bias[3:6]],
            "gyro_scale_final_ppm": [round(float(v) * 1e6, 1) for v in self.bias[6:9]],
            "gnss_error_final_m": [round(float(v), 3) for v in self.bias[9:12]],
            "vehicle": f"{self.vehicle or 'undecided'} ({self.vehicle_source})",
            "nhc": bool(self.cfg[K.C_NHC]),
        }
        if self.estimate_wind:
            w = self.bias[12:14]
            md["wind_final_mps"] = [round(float(v), 2) for v in w]
            md["wind_final_std_mps"] = [round(math.sqrt(max(float(self.P[WIND + i, WIND + i]), 0.0)), 2)
                                        for i in range(2)]
        if self.smoother is not None:
            md["smoother_epochs"] = self.smoother.epochs
            md["smoother_stored_mb"] = round(self.smoother.stored_bytes() / 1e6, 2)
        if self.airdata is not None:
            md["airdata"] = self.airdata.metadata()
        return md
