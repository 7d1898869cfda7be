"""A ground drive like the paper's road test: from the plant in Arzamas to a checkpoint and back.

Kornilov et al. (Trudy MAI 117, 2021) drove more than 35 km there and back from the plant
(Arzamas, about 55.39 N 43.84 E) with the MRK-32 as reference.  This generator lays out a
comparable road (:data:`ROUTE`): city streets with right-angle turns and traffic lights, a
suburban road, a highway at 90 km/h with gentle curves, an exit to the checkpoint, a U-turn
and the same road back (19.2 km each way), over hills with grades up to about 7 %.

The road is built along its arc length s on a 0.25 m grid: curvature kappa(s) with
raised-cosine turn-ins (C1, so heading is C2), heading psi(s) = integral of kappa, height from
a sum of sinusoids of the outbound road coordinate (so the return drives over the same hills),
and a speed limit from the leg's limit and the lateral-acceleration limit v^2 kappa <= a_lat.
The speed profile is planned with a forward/backward pass under acceleration and braking
limits, stops are held for their dwell time, and the speed in time is smoothed with a
compact Hann window (so a stopped car is exactly still).  The attitude follows the road:
heading along the velocity, path pitch from the grade, the body's roll from the road camber
and the lateral acceleration (body roll outward in turns), the body's pitch relative to the
road from the longitudinal acceleration (squat and dive).

Longer durations repeat the lap (with a U-turn at the plant); shorter ones cut it.
Units: m, s, rad inside; the configuration (``simulation.drive``) is in degrees and km/h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinsreplay.sim.trajectory import Trajectory

G_STD = 9.80665
_DS = 0.25  # road grid, m


@dataclass(frozen=True)
class Leg:
    """A straight stretch of ``length_m`` at up to ``speed_kmh``, then an optional stop of
    ``stop_s`` seconds, then an optional turn by ``turn_deg`` (positive = right) of radius
    ``radius_m``."""

    length_m: float
    speed_kmh: float
    turn_deg: float = 0.0
    radius_m: float = 20.0
    stop_s: float = 0.0


#: the outbound road, plant -> checkpoint (the return drives it backwards)
ROUTE: tuple[Leg, ...] = (
    Leg(400.0, 40.0, +90.0, 15.0),
    Leg(650.0, 50.0, +0.0, 20.0, stop_s=25.0),          # traffic light
    Leg(120.0, 40.0, -90.0, 12.0),
    Leg(500.0, 50.0, +90.0, 20.0, stop_s=30.0),         # traffic light, then turn right
    Leg(800.0, 60.0, -30.0, 150.0),
    Leg(1200.0, 60.0, +20.0, 300.0),
    Leg(2500.0, 70.0, -15.0, 600.0),                    # suburban road
    Leg(4000.0, 90.0, +25.0, 500.0),                    # highway
    Leg(3500.0, 90.0, -10.0, 800.0),
    Leg(2880.0, 90.0, +90.0, 25.0, stop_s=10.0),        # exit: slow down, give way, turn
    Leg(600.0, 50.0, -90.0, 15.0),
    Leg(400.0, 30.0, 0.0, 20.0, stop_s=40.0),           # the checkpoint
)
_UTURN_RADIUS_M = 8.0
_UTURN_SPEED_KMH = 12.0
#: hills: (amplitude m, wavelength m, phase rad) of the height along the outbound road
_HILLS: tuple[tuple[float, float, float], ...] = ((4.0, 1200.0, 0.3), (1.5, 350.0, 1.1),
                                                  (15.0, 6000.0, 2.0), (6.0, 2300.0, 4.0))


def route_length_m() -> float:
    """Length of one way of :data:`ROUTE`, m (straights and turn arcs)."""
    return sum(leg.length_m + _turn_width(leg.turn_deg, leg.radius_m) for leg in ROUTE)


def _turn_width(turn_deg: float, radius_m: float) -> float:
    # raised-cosine curvature over W with integral dpsi and peak 2 dpsi / W = 1 / R
    return 2.0 * radius_m * abs(math.radians(turn_deg))


class _Road:
    """The road on the s-grid: curvature, road-coordinate rate, speed limit, stops."""

    def __init__(self) -> None:
        self.kappa: list[np.ndarray] = []
        self.dxds: list[np.ndarray] = []
        self.vmax: list[np.ndarray] = []
        self.stops: list[tuple[int, float]] = []   # (grid index, dwell s)
        self.n = 0

    def _add(self, length: float, kappa: np.ndarray | float, dxds: np.ndarray | float,
             vmax: float) -> None:
        m = max(1, int(round(length / _DS)))
        self.kappa.append(np.broadcast_to(kappa, (m,)).astype(float))
        self.dxds.append(np.broadcast_to(dxds, (m,)).astype(float))
        self.vmax.append(np.full(m, vmax))
        self.n += m

    def straight(self, length: float, speed_kmh: float, direction: float) -> None:
        self._add(length, 0.0, direction, speed_kmh / 3.6)

    def turn(self, turn_deg: float, radius: float, speed_kmh: float, direction: float,
             uturn: bool = False) -> None:
        width = _turn_width(turn_deg, radius)
        m = max(1, int(round(width / _DS)))
        u = (np.arange(m) + 0.5) / m
        kappa = math.radians(turn_deg) * (1.0 - np.cos(2.0 * np.pi * u)) / (m * _DS)
        dxds = direction * np.cos(np.pi * u) if uturn else direction
        self._add(m * _DS, kappa, dxds, speed_kmh / 3.6)

    def stop(self, dwell_s: float) -> None:
        self.stops.append((self.n, dwell_s))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.concatenate(self.kappa), np.concatenate(self.dxds), np.concatenate(self.vmax))


def _build_road(laps: int, static_start_s: float, static_end_s: float) -> _Road:
    road = _Road()
    road.stop(static_start_s)
    for lap in range(laps):
        for leg in ROUTE:                                   # outbound
            road.straight(leg.length_m, leg.speed_kmh, +1.0)
            if leg.stop_s:
                road.stop(leg.stop_s)
            if leg.turn_deg:
                road.turn(leg.turn_deg, leg.radius_m, leg.speed_kmh, +1.0)
        road.turn(180.0, _UTURN_RADIUS_M, _UTURN_SPEED_KMH, +1.0, uturn=True)
        back = list(reversed(ROUTE))
        for i, leg in enumerate(back):                      # and back
            road.straight(leg.length_m, leg.speed_kmh, -1.0)
            if i + 1 < len(back):
                prev = back[i + 1]
                if prev.stop_s:
                    road.stop(prev.stop_s)
                if prev.turn_deg:
                    road.turn(-prev.turn_deg, prev.radius_m, prev.speed_kmh, -1.0)
        if lap + 1 < laps:
            road.stop(60.0)                                 # at the plant
            road.turn(180.0, _UTURN_RADIUS_M, _UTURN_SPEED_KMH, -1.0, uturn=True)
    road.stop(static_end_s)
    return road


def _plan_speed(vmax: np.ndarray, stops: list[tuple[int, float]], a_acc: float,
                a_dec: float) -> np.ndarray:
    """Speed at the s-grid points (N+1,) under the limits, zero at stops and both ends."""
    lim = np.concatenate([vmax, [0.0]])
    lim[0] = 0.0
    for idx, _ in stops:
        lim[min(idx, lim.size - 1)] = 0.0
    v = lim.copy()
    # forward (acceleration) and backward (braking) passes: v^2 grows at most 2 a ds per step;
    # done with running minima of v^2 - 2 a s between the zero points, vectorised
    s = np.arange(lim.size) * _DS
    v2 = lim**2
    fwd = np.minimum.accumulate(v2 - 2.0 * a_acc * s) + 2.0 * a_acc * s
    v2 = np.minimum(v2, fwd)
    bwd = (np.minimum.accumulate((v2 + 2.0 * a_dec * s)[::-1]))[::-1] - 2.0 * a_dec * s
    v2 = np.minimum(v2, bwd)
    v = np.sqrt(np.maximum(v2, 0.0))
    return v


def smooth_wander(t: np.ndarray, seed: int, f_lo: float = 0.1, f_hi: float = 1.5,
                  terms: int = 24) -> np.ndarray:
    """A smooth zero-mean random signal of unit RMS at times ``t`` (s): a sum of ``terms``
    sinusoids with frequencies uniform in [``f_lo``, ``f_hi``] Hz and random phases (so it can
    be differentiated twice, as the trajectory's attitude must be)."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(f_lo, f_hi, terms)
    ph = rng.uniform(0.0, 2.0 * np.pi, terms)
    return np.sqrt(2.0 / terms) * np.sin(2.0 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1)


def _hann_smooth(y: np.ndarray, width: int) -> np.ndarray:
    if width < 3:
        return y
    w = np.hanning(width + 2)[1:-1]
    w /= w.sum()
    pad = width // 2
    yp = np.concatenate([np.full(pad, y[0]), y, np.full(width - 1 - pad, y[-1])])
    return np.convolve(yp, w, mode="valid")


def drive_trajectory(config: dict[str, Any], duration_s: float | None = None) -> Trajectory:
    """The drive scenario (``config`` = the effective configuration, section ``simulation``)
    cut or extended to ``duration_s`` (None: one lap there and back)."""
    sim = config["simulation"]
    c = sim["drive"]
    rate = sim["knot_rate_hz"]
    one_lap = None
    laps = 1
    while True:
        road = _build_road(laps, c["static_start_s"], c["static_end_s"])
        kappa, dxds, vmax = road.arrays()
        n = kappa.size
        vmax = np.minimum(vmax, np.sqrt(c["max_lateral_accel_mps2"] / np.maximum(np.abs(kappa), 1e-9)))
        v_s = _plan_speed(vmax, road.stops, c["max_accel_mps2"], c["max_decel_mps2"])
        # time at each grid point (midpoint rule), with the dwell of each stop inserted after it
        dt = 2.0 * _DS / np.maximum(v_s[1:] + v_s[:-1], 1e-12)
        t_s = np.concatenate([[0.0], np.cumsum(dt)])
        dwell = np.zeros(n + 1)
        for idx, d in road.stops:
            dwell[min(idx, n)] += d
        t_arr = t_s + np.cumsum(dwell) - dwell  # arrival time at each grid point
        total = t_arr[-1] + dwell[-1]
        if one_lap is None:
            one_lap = total
        if duration_s is None or total >= duration_s:
            break
        laps += 1
    # (arrival, departure) times per grid point -> s(t) at the knots
    t_dep = t_arr + dwell
    tt = np.column_stack([t_arr, t_dep]).ravel()
    ss = np.repeat(np.arange(n + 1) * _DS, 2)
    end = total if duration_s is None else duration_s
    t_k = np.arange(0.0, end + 0.5 / rate, 1.0 / rate)
    t_k = t_k[t_k <= end + 1e-9]
    s_raw = np.interp(t_k, tt, ss)
    v_raw = np.gradient(s_raw, t_k)
    v_k = np.maximum(_hann_smooth(v_raw, int(round(1.5 * rate))), 0.0)
    s_k = np.concatenate([[0.0], np.cumsum(0.5 * (v_k[1:] + v_k[:-1]) / rate)])
    s_k = np.minimum(s_k, n * _DS)
    a_k = np.gradient(v_k, t_k)
    # road geometry at the knots
    s_grid = (np.arange(n) + 0.5) * _DS
    psi_grid = math.radians(c["start_heading_deg"]) + np.cumsum(kappa) * _DS
    x_grid = np.cumsum(dxds) * _DS
    hills = sum(a * 2 * np.pi / lam * np.cos(2 * np.pi * x_grid / lam + ph) for a, lam, ph in _HILLS)
    grade_grid = hills * dxds
    psi = np.interp(s_k, s_grid, psi_grid)
    kap = np.interp(s_k, s_grid, kappa)
    theta = np.arctan(np.interp(s_k, s_grid, grade_grid))
    roll = math.radians(c["camber_deg"]) - math.radians(c["roll_per_g_deg"]) * v_k**2 * kap / G_STD
    body_pitch = math.radians(c["pitch_per_g_deg"]) * a_k / G_STD
    v_design = v_k[:, None] * np.column_stack([np.cos(theta) * np.cos(psi),
                                               np.cos(theta) * np.sin(psi), -np.sin(theta)])
    sideslip = np.zeros_like(psi)
    info = {"scenario": "drive", "laps": str(laps), "road_length_m": f"{n * _DS:.1f}",
            "distance_m": f"{s_k[-1]:.1f}", "lap_duration_s": f"{one_lap:.1f}",
            "start": f"{c['start_lat_deg']} N {c['start_lon_deg']} E"}
    # optional, not in the shipped scenario (keys absent = the ideal car above, every recording
    # unchanged): a real car's body is not exactly on its track -- tyre slip turns it off the
    # velocity in proportion to the lateral acceleration, and suspension and road move it
    # sideways and up and down by centimetres per second -- which is what the filter's
    # non-holonomic-constraint noise stands for
    slip_per_g = c.get("sideslip_per_g_deg")
    wander = c.get("body_wander_mps")
    if slip_per_g is not None or wander is not None:
        lat_v = np.zeros_like(psi)
        up_v = np.zeros_like(psi)
        if slip_per_g is not None:
            lat_v += v_k * math.radians(float(slip_per_g)) * v_k**2 * kap / G_STD
        if wander is not None:
            if not float(wander) >= 0.0:
                raise ValueError(f"simulation.drive.body_wander_mps must not be negative, got {wander}")
            scale = float(wander) * np.minimum(v_k / 5.0, 1.0)
            lat_v += scale * smooth_wander(t_k, seed=11)
            up_v += scale * smooth_wander(t_k, seed=12)
        speed = np.maximum(v_k, 0.5)
        sideslip = np.arcsin(np.clip(lat_v / speed, -0.2, 0.2))
        body_pitch = body_pitch + np.arcsin(np.clip(up_v / speed, -0.2, 0.2))
        info["car_body"] = (f"sideslip {slip_per_g or 0:g} deg/g, wander {wander or 0:g} m/s 1-sigma "
                            "lateral and vertical")
    angles = np.column_stack([psi, theta, roll, sideslip, body_pitch])
    return Trajectory(t_k, v_design, angles, math.radians(c["start_lat_deg"]),
                      math.radians(c["start_lon_deg"]), c["start_alt_m"], None, "drive", info)
