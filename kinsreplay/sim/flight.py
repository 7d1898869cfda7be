"""A maneuvering flight: take-off roll, climb, coordinated turns, an aileron roll, a loop, a
dive, S-turns, descent and landing, with wind; angle of attack and sideslip follow the motion.

The flight is scripted (:data:`SCRIPT`) as segments that move the true airspeed V, the flight
path angle gamma and the bank angle mu smoothly (quintic smoothstep, C2) to their targets;
loops add 2 pi to gamma and rolls 2 pi to mu with a smooth rate plateau.  In coordinated
segments the air-path heading turns at chi' = g tan(mu) / V (a balanced turn, so the bank is
atan(V chi' / g)); elsewhere chi is held.  Point-mass flight mechanics (Stevens & Lewis,
*Aircraft Control and Simulation*, 3rd ed., sec. 2.3 and 3.5) give the specific force in wind
axes from V', gamma', chi', mu:

    f_path = [V' + g sin(gamma),  V cos(gamma) chi',  -V gamma' - g cos(gamma)]
    f_wy   = cos(mu) f_path_y + sin(mu) f_path_z           (lateral, zero in a balanced turn)
    n      = -(-sin(mu) f_path_y + cos(mu) f_path_z) / g   (load factor, 1/cos(mu) in a turn)

and the body follows with an angle of attack alpha = alpha_0 + k_alpha n (V_ref / V)^2 (lift
proportional to alpha q) and a sideslip beta = -k_beta f_wy / g.  On the runway the aircraft
stands on its wheels (pitch = ground attitude, no wind in the boundary layer at the surface);
the weight moves to the wings over the rotation and back at touchdown.  The wind grows with
height above ground as 1 - exp(-h / boundary_layer_m), so the true airspeed along the body x
axis differs from the ground velocity as in real flight.  Turbulence: gusts of the air mass,
first-order Gauss-Markov per axis (``turbulence_mps``, ``turbulence_time_s``; a fixed
``turbulence_seed``, so the truth does not depend on the sensors' seed), growing with the
boundary layer like the wind; the aircraft flies its path relative to the mean wind, so the
gusts show as changes of the true angle of attack, sideslip and airspeed (the simplest
frozen-path gust response; the optional ``gust_follow_s`` key, absent from the shipped
configuration, lets the aircraft also follow the gusts through first-order lags, so they move
it and show in the accelerometers).  The descent's glide angle is solved so that the touchdown is at
the runway height.

Longer durations insert holding circuits before the descent; shorter ones cut the flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from kinsreplay.sim.noise import first_order_lag, gauss_markov
from kinsreplay.sim.trajectory import Trajectory

G_STD = 9.80665


@dataclass(frozen=True)
class Segment:
    """``duration_s`` of flight moving to airspeed ``v_mps`` (TAS; ground speed on the
    runway), flight path angle ``gamma_deg`` and bank ``mu_deg`` within ``transition_s``
    (None: the whole segment); ``loops``/``rolls`` full turns added to gamma/mu;
    ``coordinated``: the heading turns with the bank; ``air``: weight on the wings (1) or on
    the wheels (0) at the end of the segment."""

    name: str
    duration_s: float
    v_mps: float
    gamma_deg: float = 0.0
    mu_deg: float = 0.0
    transition_s: float | None = 6.0
    loops: int = 0
    rolls: int = 0
    coordinated: bool = True
    air: float = 1.0


#: before the descent (the static start is prepended from the configuration)
SCRIPT: tuple[Segment, ...] = (
    Segment("take-off roll", 24.0, 62.0, transition_s=None, air=0.0),
    Segment("rotation", 4.0, 66.0, 0.0, transition_s=None, air=1.0),
    Segment("climb", 30.0, 80.0, 12.0, 0.0, transition_s=8.0),
    Segment("climbing turn", 35.0, 85.0, 8.0, 30.0),
    Segment("level off", 15.0, 110.0, 0.0, 0.0),
    Segment("left turn", 40.0, 110.0, 0.0, -45.0),
    Segment("roll out", 10.0, 110.0, 0.0, 0.0),
    Segment("aileron roll", 7.0, 110.0, 0.0, 0.0, transition_s=None, rolls=1, coordinated=False),
    Segment("straight", 10.0, 115.0),
    Segment("loop", 22.0, 115.0, 0.0, 0.0, transition_s=None, loops=1),
    Segment("straight", 8.0, 110.0),
    Segment("dive", 10.0, 130.0, -20.0, 0.0),
    Segment("pull-up", 12.0, 115.0, 0.0, 0.0),
    Segment("steep right turn", 40.0, 110.0, -2.0, 60.0),
    Segment("roll out", 10.0, 100.0, 0.0, 0.0),
    Segment("S-turn left", 15.0, 95.0, 0.0, -30.0),
    Segment("S-turn right", 15.0, 90.0, 0.0, 30.0),
    Segment("wings level", 10.0, 80.0, 0.0, 0.0),
)
_HOLDING: tuple[Segment, ...] = (
    Segment("holding straight", 30.0, 90.0),
    Segment("holding turn", 60.0, 90.0, 0.0, 30.0),
    Segment("holding straight", 30.0, 90.0, 0.0, 0.0),
    Segment("holding turn", 60.0, 90.0, 0.0, 30.0),
    Segment("holding roll out", 10.0, 90.0, 0.0, 0.0),
)
_APPROACH_V = 65.0
_APPROACH_GAMMA_DEG = 4.0
_FLARE_S = 10.0
_LANDING_ROLL_S = 25.0


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _plateau(u: np.ndarray, edge: float = 0.2) -> np.ndarray:
    """Cumulative of a rate profile that rises smoothly over ``edge``, holds, and falls; 0..1."""
    rate = _smoothstep(u / edge) * _smoothstep((1.0 - u) / edge)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]))])
    return cum / cum[-1] if cum[-1] > 0 else cum


class _Profile:
    """V, gamma, mu, coordinated flag and air weight at the knots, segment by segment."""

    def __init__(self, rate: float, static_s: float) -> None:
        self.rate = rate
        self.V = [np.zeros(max(1, int(round(static_s * rate))))]
        self.gamma = [np.zeros_like(self.V[0])]
        self.mu = [np.zeros_like(self.V[0])]
        self.coord = [np.zeros_like(self.V[0], dtype=bool)]
        self.air = [np.zeros_like(self.V[0])]
        self.names: list[tuple[float, str]] = [(0.0, "static")]

    @property
    def n(self) -> int:
        return sum(a.size for a in self.V)

    def add(self, seg: Segment) -> None:
        m = max(2, int(round(seg.duration_s * self.rate)))
        tau = np.arange(1, m + 1) / self.rate
        self.names.append((self.n / self.rate, seg.name))
        trans = seg.duration_s if seg.transition_s is None else min(seg.transition_s, seg.duration_s)
        step = _smoothstep(tau / trans)
        whole = _plateau(np.linspace(0.0, 1.0, m + 1))[1:]
        v0, g0, m0, a0 = self.V[-1][-1], self.gamma[-1][-1], self.mu[-1][-1], self.air[-1][-1]
        g_base = 2 * np.pi * round(g0 / (2 * np.pi))   # after a loop (roll), gamma (mu) is 2 pi k
        m_base = 2 * np.pi * round(m0 / (2 * np.pi))
        self.V.append(v0 + (seg.v_mps - v0) * step)
        g_target = g_base + math.radians(seg.gamma_deg)
        if seg.loops:
            self.gamma.append(g0 + (g_target + 2 * np.pi * seg.loops - g0) * whole)
        else:
            self.gamma.append(g0 + (g_target - g0) * step)
        m_target = m_base + math.radians(seg.mu_deg)
        if seg.rolls:
            self.mu.append(m0 + (m_target + 2 * np.pi * seg.rolls - m0) * whole)
        else:
            self.mu.append(m0 + (m_target - m0) * step)
        self.coord.append(np.full(m, seg.coordinated))
        self.air.append(a0 + (seg.air - a0) * step)

    def arrays(self) -> tuple[np.ndarray, ...]:
        return tuple(np.concatenate(x) for x in (self.V, self.gamma, self.mu, self.coord, self.air))


def _height_agl(V: np.ndarray, gamma: np.ndarray, rate: float) -> np.ndarray:
    climb = V * np.sin(gamma)
    return np.concatenate([[0.0], np.cumsum(0.5 * (climb[1:] + climb[:-1]) / rate)])


def _build(c: dict[str, Any], rate: float, holding: int, descent_s: float | None,
           glide_deg: float) -> tuple[_Profile, int]:
    prof = _Profile(rate, c["static_start_s"])
    for seg in SCRIPT:
        prof.add(seg)
    for _ in range(holding):
        for seg in _HOLDING:
            prof.add(seg)
    i_desc = prof.n
    if descent_s is not None:
        prof.add(Segment("descent", descent_s, _APPROACH_V, -glide_deg, 0.0, transition_s=8.0))
        prof.add(Segment("flare", _FLARE_S, _APPROACH_V - 5.0, 0.0, 0.0, transition_s=None))
        prof.add(Segment("landing roll", _LANDING_ROLL_S, 0.0, 0.0, 0.0, transition_s=None, air=0.0))
        prof.add(Segment("static", c["static_end_s"], 0.0, 0.0, 0.0, air=0.0))
    return prof, i_desc


def flight_trajectory(config: dict[str, Any], duration_s: float | None = None) -> Trajectory:
    """The flight scenario (``config``: the effective configuration, section ``simulation``)
    cut to ``duration_s``, or extended to it with holding circuits (None: the scripted flight)."""
    sim = config["simulation"]
    c = sim["flight"]
    rate = sim["knot_rate_hz"]
    holding = 0
    while True:
        prof, i_desc = _build(c, rate, holding, None, 0.0)
        V, gamma, *_ = prof.arrays()
        h_desc = _height_agl(V, gamma, rate)[i_desc - 1]
        descent_s = h_desc / (_APPROACH_V * math.sin(math.radians(_APPROACH_GAMMA_DEG))) + 8.0

        def touchdown(glide: float, hold: int = holding, d: float = descent_s) -> float:
            p, i = _build(c, rate, hold, d, glide)
            Vv, gg, *_ = p.arrays()
            return float(_height_agl(Vv, gg, rate)[i + int(round((d + _FLARE_S) * rate)) - 1])

        glide = brentq(touchdown, 0.2, 25.0, xtol=1e-12)
        prof, i_desc = _build(c, rate, holding, descent_s, glide)
        total = (prof.n - 1) / rate
        if duration_s is None or total >= duration_s or holding > 1000:
            break
        holding += int(math.ceil((duration_s - total) / sum(s.duration_s for s in _HOLDING)))
    V, gamma, mu, coord, air = prof.arrays()
    n = V.size
    t = np.arange(n) / rate
    end = total if duration_s is None else duration_s
    h_agl = np.maximum(_height_agl(V, gamma, rate), 0.0)
    # heading of the air path: balanced turns where coordinated and flying
    flying = V > 1.0
    chi_dot = np.where(coord & flying, G_STD * np.tan(mu) / np.maximum(V, 1.0), 0.0)
    chi = math.radians(c["runway_heading_deg"]) + np.concatenate(
        [[0.0], np.cumsum(0.5 * (chi_dot[1:] + chi_dot[:-1]) / rate)])
    gamma_dot = np.gradient(gamma, t)
    fy = V * np.cos(gamma) * chi_dot
    fz = -V * gamma_dot - G_STD * np.cos(gamma)
    f_wy = np.cos(mu) * fy + np.sin(mu) * fz
    load = -(-np.sin(mu) * fy + np.cos(mu) * fz) / G_STD
    v_safe = np.maximum(V, 20.0)
    alpha_fly = (math.radians(c["aoa_zero_lift_deg"])
                 + math.radians(c["aoa_per_g_deg"]) * load * (c["aoa_ref_speed_mps"] / v_safe) ** 2)
    alpha_fly = np.clip(alpha_fly, math.radians(-8.0), math.radians(18.0))
    alpha = math.radians(c["ground_pitch_deg"]) * (1.0 - air) + alpha_fly * air
    beta = np.clip(-math.radians(c["sideslip_per_g_deg"]) * f_wy / G_STD, math.radians(-6.0),
                   math.radians(6.0)) * air
    frm = math.radians(c["wind_from_deg"])
    shape = 1.0 - np.exp(-h_agl / c["boundary_layer_m"])
    wind = -c["wind_speed_mps"] * shape[:, None] * np.array([math.cos(frm), math.sin(frm), 0.0])
    x_path = np.column_stack([np.cos(gamma) * np.cos(chi), np.cos(gamma) * np.sin(chi), -np.sin(gamma)])
    v_design = V[:, None] * x_path + wind
    # turbulence: gusts of the air mass the aircraft does not follow (its path is flown relative
    # to the mean wind), so they show as true angle-of-attack, sideslip and airspeed changes
    gust_rng = np.random.default_rng(int(c["turbulence_seed"]))
    gust = gauss_markov(gust_rng, n, c["turbulence_mps"], c["turbulence_time_s"], 1.0 / rate, 3)
    air_mass = wind + shape[:, None] * gust
    # optional, not in the shipped scenario (key absent = the frozen path above, every recording
    # unchanged): ``gust_follow_s = [tau_h, tau_v]`` lets the aircraft follow the gusts with a
    # first-order lag per axis -- horizontal (drag and side force) and vertical (heave) response
    # times, s -- so the gusts also move it (translation, attitude unchanged) and show in the
    # accelerometers, as in real turbulence; the air-relative velocity keeps the rest of the gust
    follow_s = c.get("gust_follow_s")
    if follow_s is not None:
        tau_h, tau_v = (float(x) for x in follow_s)
        if not (tau_h > 0.0 and tau_v > 0.0):
            raise ValueError(f"simulation.flight.gust_follow_s must be two positive times, got {follow_s}")
        follow = np.column_stack([first_order_lag(shape * gust[:, i], tau, 1.0 / rate)
                                  for i, tau in ((0, tau_h), (1, tau_h), (2, tau_v))])
        v_design = v_design + follow
    angles = np.column_stack([chi, gamma, mu, beta, alpha])
    keep = t <= end + 1e-9
    phases = "; ".join(f"{t0:.0f} {name}" for t0, name in prof.names if t0 <= end)
    info = {"scenario": "flight", "holding_circuits": str(holding), "phases_s": phases,
            "glide_deg": f"{glide:.3f}", "max_height_agl_m": f"{h_agl[keep].max():.1f}",
            "max_load_factor": f"{load[keep].max():.2f}", "min_load_factor": f"{load[keep].min():.2f}",
            "wind": f"{c['wind_speed_mps']} m/s from {c['wind_from_deg']} deg aloft",
            "turbulence": f"{c['turbulence_mps']} m/s 1-sigma per axis, {c['turbulence_time_s']} s, "
                          f"seed {c['turbulence_seed']}"}
    if follow_s is not None:
        info["gust_follow_s"] = f"{tau_h:g} horizontal, {tau_v:g} vertical"
    return Trajectory(t[keep], v_design[keep], angles[keep], math.radians(c["start_lat_deg"]),
                      math.radians(c["start_lon_deg"]), c["start_alt_m"], air_mass[keep], "flight", info)
