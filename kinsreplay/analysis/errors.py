"""Solution-minus-reference errors at the solution epochs, computed block by block.

The reference (``/reference``: an MRK-32 GNSS attitude receiver or an aircraft's main INS, or
the simulator's ``/truth``) comes at its own rate; it is interpolated linearly to each solution
epoch (Groves, *Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems*,
2nd ed., §15.1 on evaluating a navigation solution against a truth reference):

* position (lat, lon, height) and NED velocity linearly; longitude across ±180° through its
  wrapped difference;
* roll and heading along their wrapped (shortest) difference, pitch linearly (Euler angles,
  aerospace 3-2-1, body FRD to NED); the result wrapped back to roll (−π, π], heading [0, 2π);
* no value (NaN) outside the reference's time span, or between two reference epochs more than
  ``max_gap_s`` apart (a reference dropout is not bridged).

Errors are the solution minus the interpolated reference (channel ``/nav/error``,
``kins.NavError``): position in the local NED frame **at the reference position** (WGS-84,
through ECEF, :func:`ned_at_origins`), velocity NED, attitude as Euler-angle
differences with every angle wrapped to (−π, π]. Units SI (m, m/s, rad). Near pitch ±90°
(loops, vertical climbs) a rotation has two Euler triples, (φ, θ, ψ) and (φ+π, ±π−θ, ψ+π);
the error is taken against whichever of the reference's two is nearer the solution's, so a
solution and a reference on different branches do not show a spurious 180° error. Within a
couple of degrees of ±90° roll and heading are individually ill-defined (only φ ∓ ψ is), so
their separate errors there can be large although the rotation error is small.

:class:`ErrorStream` does this streaming: reference and solution records are pushed as they
come (time-ordered within each channel); errors are returned for every solution epoch the
reference already covers, so memory stays bounded by one block.  (The CSV export uses it: one
row per solution epoch.)

:class:`ReferenceEpochErrors` is the other direction, used for ``/nav/error`` and the
statistics: the errors at the **reference's own epochs**, the (IMU-rate) solution interpolated
to them by the same rules (no value across a solution gap longer than ``max_gap_s``; reference
epochs outside the solution's span give no row). The reference is where the truth is known, so
no reference value is made up between its 10 Hz (MRK-32) or 50 Hz (simulator truth) epochs;
where the two clocks share an epoch the two classes give the same error.
"""

from __future__ import annotations

import numpy as np

from kinsreplay.channels import NAV_ERROR, REFERENCE, empty_records

TWO_PI = 2.0 * np.pi


def wrap_pi(x: np.ndarray | float) -> np.ndarray:
    """Angles (rad) wrapped to (−π, π]."""
    x = np.asarray(x, dtype=np.float64)
    return x - TWO_PI * np.ceil((x - np.pi) / TWO_PI)


def wrap_2pi(x: np.ndarray | float) -> np.ndarray:
    """Angles (rad) wrapped to [0, 2π)."""
    y = np.mod(np.asarray(x, dtype=np.float64), TWO_PI)
    return np.where(y >= TWO_PI, 0.0, y)


def clean_reference(ref: np.ndarray) -> tuple[np.ndarray, int]:
    """Reference records with strictly increasing, finite times; returns (records, dropped)."""
    t = ref["time_s"]
    keep = np.isfinite(t)
    if keep.any():
        # strictly increasing: drop records not later than the running maximum before them
        tt = np.where(keep, t, -np.inf)
        prev_max = np.concatenate(([-np.inf], np.maximum.accumulate(tt)[:-1]))
        keep &= tt > prev_max
    return ref[keep], int(len(ref) - keep.sum())


def _columns(recs: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Fields of structured records as one float64 (n, len(names)) array, columns contiguous."""
    out = np.empty((len(recs), len(names)), order="F")
    for c, name in enumerate(names):
        out[:, c] = recs[name]
    return out


def interpolate_reference(ref: np.ndarray, t: np.ndarray, max_gap_s: float) -> np.ndarray:
    """The reference (``kins.Reference`` records, strictly increasing time) at times ``t`` (s,
    increasing).

    Returns ``kins.Reference`` records with ``time_s = t``; NaN outside the reference's span or
    across a gap longer than ``max_gap_s`` seconds.
    """
    return _as_reference(t, _interpolated(ref, t, max_gap_s))


def _interpolated(ref: np.ndarray, t: np.ndarray, max_gap_s: float) -> np.ndarray:
    """The interpolated reference values, (len(t), 9) in :data:`_error_kernels.REF_COLUMNS` order."""
    from kinsreplay.analysis._error_kernels import REF_COLUMNS, REF_WRAP, interpolate_kernel

    t = np.ascontiguousarray(t, dtype=np.float64)
    vals = np.full((len(t), len(REF_COLUMNS)), np.nan, order="F")       # columns contiguous
    if len(ref) and len(t):
        interpolate_kernel(np.ascontiguousarray(ref["time_s"], dtype=np.float64), _columns(ref, REF_COLUMNS),
                           t, float(max_gap_s), REF_WRAP, vals)
    return vals


def _as_reference(t: np.ndarray, vals: np.ndarray) -> np.ndarray:
    from kinsreplay.analysis._error_kernels import REF_COLUMNS

    out = empty_records(REFERENCE, len(t))
    out["time_s"] = t
    for c, name in enumerate(REF_COLUMNS):
        out[name] = vals[:, c]
    return out


def ned_at_origins(lat: np.ndarray, lon: np.ndarray, h: np.ndarray, lat0: np.ndarray, lon0: np.ndarray,
                   h0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """North, east, down (m) of points (lat, lon, h) each in the NED frame at its own origin.

    Exact: the ECEF difference (WGS-84, :func:`kinsreplay.nav.earth.ecef_from_geodetic`) resolved
    in NED at the origin with C_e^n (Groves eq. 2.150), element by element. (The earth module's
    ``geodetic_to_ned`` takes one origin for all points; a reference moves.)
    """
    from kinsreplay.analysis._error_kernels import ned_at_origins_kernel

    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (lat, lon, h, lat0, lon0, h0)))
    shape = arrs[0].shape
    out = np.empty((arrs[0].size, 3))
    ned_at_origins_kernel(*(np.ascontiguousarray(a).ravel() for a in arrs), out)
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def solution_errors(sol: np.ndarray, ref_at: np.ndarray) -> np.ndarray:
    """``kins.NavError`` records: solution (``kins.NavSolution``) minus the reference at its epochs.

    Position errors in NED (m) at the reference position; velocity errors NED (m/s); attitude
    errors as wrapped Euler-angle differences (rad, (−π, π]). NaN where the reference is NaN.
    """
    from kinsreplay.analysis._error_kernels import REF_COLUMNS

    return _errors_from(sol, _columns(ref_at, REF_COLUMNS))


_MOTION = ("vn_mps", "ve_mps", "vd_mps", "roll_rad", "pitch_rad", "heading_rad")


def _errors_from(sol: np.ndarray, ra: np.ndarray) -> np.ndarray:
    """:func:`solution_errors` with the reference as a (n, 9) value array."""
    from kinsreplay.analysis._error_kernels import motion_errors_kernel, position_errors_kernel

    n = len(sol)
    err = empty_records(NAV_ERROR, n)
    err["time_s"] = sol["time_s"]
    if n == 0:
        return err
    pos = np.empty((n, 4))
    position_errors_kernel(np.ascontiguousarray(sol["lat_rad"], dtype=np.float64),
                           np.ascontiguousarray(sol["lon_rad"], dtype=np.float64),
                           np.ascontiguousarray(sol["alt_m"], dtype=np.float64), ra, pos)
    for c, name in enumerate(("north_m", "east_m", "down_m", "horizontal_m")):
        err[name] = pos[:, c]
    motion = np.empty((n, 6), order="F")
    motion_errors_kernel(_columns(sol, _MOTION), ra, motion)
    for c, name in enumerate(_MOTION):
        err[name] = motion[:, c]
    return err


def _append_reference(buf: np.ndarray, ref: np.ndarray,
                      last_t: float) -> tuple[np.ndarray, float, int, int]:
    """``buf`` with the reference records of ``ref`` later than ``last_t`` appended (cleaned to
    strictly increasing times); returns (buffer, its last time, records kept, records dropped)."""
    if len(ref) == 0:
        return buf, last_t, 0, 0
    n_in = len(ref)
    ref, _ = clean_reference(ref[ref["time_s"] > last_t])
    if len(ref) == 0:
        return buf, last_t, 0, n_in
    buf = np.concatenate([buf, ref]) if len(buf) else ref
    return buf, float(ref["time_s"][-1]), len(ref), n_in - len(ref)


class ErrorStream:
    """Streaming solution errors: push reference and solution blocks, get errors back.

    Both channels must be pushed in time order (the reference is cleaned of non-increasing
    epochs, counted in ``reference_dropped``). ``push_solution`` returns the solution records
    whose epochs the reference already covers together with their errors; the rest wait for
    more reference (or for :meth:`finish`, which gives them NaN beyond the reference's end).
    """

    def __init__(self, max_gap_s: float, keep_reference: bool = True) -> None:
        """``keep_reference``: also keep :attr:`last_reference` (the interpolated reference records)."""
        self.max_gap_s = float(max_gap_s)
        self.keep_reference = bool(keep_reference)
        self._ref: np.ndarray = empty_records(REFERENCE, 0)
        self._pending: np.ndarray | None = None
        self._last_ref_t = -np.inf
        self.reference_dropped = 0
        self.reference_count = 0
        #: the reference interpolated to the epochs of the last records returned
        self.last_reference: np.ndarray = empty_records(REFERENCE, 0)

    def push_reference(self, ref: np.ndarray) -> None:
        """Add reference records (``kins.Reference``), later than those pushed before."""
        self._ref, self._last_ref_t, kept, dropped = _append_reference(self._ref, ref, self._last_ref_t)
        self.reference_count += kept
        self.reference_dropped += dropped

    def push_solution(self, sol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add solution records; return (solution records ready, their ``kins.NavError`` records)."""
        if self._pending is not None and len(self._pending):
            sol = np.concatenate([self._pending, sol]) if len(sol) else self._pending
        if len(sol) == 0:
            self._pending = sol
            return sol, empty_records(NAV_ERROR, 0)
        n_ready = int(np.searchsorted(sol["time_s"], self._last_ref_t, side="right"))
        ready, self._pending = sol[:n_ready], sol[n_ready:]
        return ready, self._errors(ready)

    def finish(self) -> tuple[np.ndarray, np.ndarray]:
        """The solution records still waiting, with their errors (NaN past the reference's end)."""
        sol = self._pending if self._pending is not None else None
        self._pending = None
        if sol is None or len(sol) == 0:
            from kinsreplay.channels import NAV_SOLUTION

            return empty_records(NAV_SOLUTION, 0), empty_records(NAV_ERROR, 0)
        return sol, self._errors(sol)

    def _errors(self, sol: np.ndarray) -> np.ndarray:
        vals = _interpolated(self._ref, sol["time_s"], self.max_gap_s)
        if self.keep_reference:
            self.last_reference = _as_reference(sol["time_s"], vals)
        if len(sol) == 0:
            return empty_records(NAV_ERROR, 0)
        err = _errors_from(sol, vals)
        # keep only the reference epoch just before the last solution epoch handled, onwards
        k = int(np.searchsorted(self._ref["time_s"], sol["time_s"][-1], side="right")) - 1
        if k > 0:
            self._ref = self._ref[k:]
        return err


class ReferenceEpochErrors:
    """Streaming errors at the reference's epochs: the solution interpolated to each of them.

    Push both channels in time order (reference epochs are cleaned of non-increasing times,
    counted in ``reference_dropped``); :meth:`push_solution` returns the ``kins.NavError``
    records of every pending reference epoch the solution now covers.  Reference epochs before
    the first solution epoch or after the last one (at :meth:`finish`) give no row; memory is
    bounded by one block of each channel.
    """

    def __init__(self, max_gap_s: float) -> None:
        """``max_gap_s``: solution epochs further apart are not interpolated across (NaN errors)."""
        from kinsreplay.analysis._error_kernels import REF_COLUMNS

        self.max_gap_s = float(max_gap_s)
        self._pending: np.ndarray = empty_records(REFERENCE, 0)
        self._last_ref_t = -np.inf
        self._tail_t = np.empty(0)                     # the last solution epoch pushed, and its values
        self._tail_v = np.empty((0, len(REF_COLUMNS)))
        self._first_solution_t: float | None = None
        self.reference_dropped = 0
        self.reference_count = 0
        self.reference_outside = 0

    def push_reference(self, ref: np.ndarray) -> None:
        """Add reference records (``kins.Reference``), later than those pushed before."""
        self._pending, self._last_ref_t, kept, dropped = _append_reference(self._pending, ref,
                                                                            self._last_ref_t)
        self.reference_count += kept
        self.reference_dropped += dropped

    def push_solution(self, sol: np.ndarray) -> np.ndarray:
        """Add solution records (``kins.NavSolution``); return the errors now computable."""
        from kinsreplay.analysis._error_kernels import REF_COLUMNS, REF_WRAP, interpolate_kernel

        if len(sol) == 0:
            return empty_records(NAV_ERROR, 0)
        if self._first_solution_t is None:
            self._first_solution_t = float(sol["time_s"][0])
            early = self._pending["time_s"] < self._first_solution_t
            self.reference_outside += int(early.sum())
            self._pending = self._pending[~early]
        st = np.concatenate([self._tail_t, np.asarray(sol["time_s"], dtype=np.float64)])
        sv = np.concatenate([self._tail_v, _columns(sol, REF_COLUMNS)])
        self._tail_t, self._tail_v = st[-1:].copy(), sv[-1:].copy()
        n_ready = int(np.searchsorted(self._pending["time_s"], st[-1], side="right"))
        if n_ready == 0:
            return empty_records(NAV_ERROR, 0)
        ref, self._pending = self._pending[:n_ready], self._pending[n_ready:]
        rt = np.ascontiguousarray(ref["time_s"], dtype=np.float64)
        vals = np.full((len(rt), len(REF_COLUMNS)), np.nan, order="F")
        interpolate_kernel(np.ascontiguousarray(st), np.ascontiguousarray(sv), rt, self.max_gap_s,
                           REF_WRAP, vals)
        return _errors_from(_as_reference(rt, vals), _columns(ref, REF_COLUMNS))

    def finish(self) -> np.ndarray:
        """End of the recording: reference epochs after the last solution epoch give no row."""
        self.reference_outside += len(self._pending)
        self._pending = empty_records(REFERENCE, 0)
        return empty_records(NAV_ERROR, 0)
