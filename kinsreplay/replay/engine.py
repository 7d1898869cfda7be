"""The replay engine: one recording through one navigation mode, streamed block by block.

Order of operations (DESIGN.md; the engine owns it, the modes own the numerics):

1. open the input, check that it has the channels the mode needs
   (:data:`kinsreplay.replay.options.MODE_NEEDS`), resolve the simulated GNSS outages;
2. initial state (:mod:`kinsreplay.replay.initialise`): position from the first GNSS fix /
   reference / configuration, stationary alignment on the first IMU seconds (gyro-compensated
   first when ``--gyro-cal`` is given);
3. for each time-ordered block ``[t0, t1)`` of ``replay.block_s`` seconds
   (:meth:`kinsreplay.store.McapReader.iter_blocks`): IMU checks
   (:func:`kinsreplay.nav.imu_checks.check_imu`, with the previous block's last sample so gaps
   across blocks are seen) → gyro compensation (:class:`kinsreplay.nav.gyrocomp.GyroCompensator`)
   (the compensated samples written as ``/imu/compensated``, schema ``kins.Imu``; ``/imu`` is
   copied raw) → the aiding records gated (below) → ``mode.step_block`` → outputs
   (:class:`kinsreplay.replay.outputs.OutputSink`), air data
   (:class:`kinsreplay.nav.airdata.AirDataComputer`) in every mode when ``/air`` exists, its
   vertical-speed loop aided by the solution's vertical acceleration at the air epochs
   (:mod:`kinsreplay.replay.vertical_accel`; ``replay.airdata_inertial``);
4. ``mode.finish()``; with ``--smooth`` the forward solution is read back block by block and
   passed through ``mode.smoothed`` (the RTS pass), and that is the written ``/nav/solution``;
5. the input channels are copied, the metadata and the statistics written.

Measurement gating: aiding records (``/gnss``, ``/air``, ``/mag``) are handed to the mode at
their time of validity (the record's ``time_s``; MCAP keeps each channel in that order). A
record is rejected, and counted, when its time is not finite, not later than the previous
accepted one of its channel (duplicated or out of order), or before the start of navigation.
GNSS records inside a simulated outage are withheld from the mode (and counted) but stay in the
copied ``/gnss`` channel for comparison; outage start and end are ``/replay/events``.

Memory is bounded by one block (plus ``--smooth``'s own history, held by the filter); outputs
are deterministic for a given input and options. OUT.mcap (and the .rrd) are written under
temporary names and renamed only when complete.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from kinsreplay import __version__
from kinsreplay.channels import (
    AIR,
    GNSS,
    IMU,
    IMU_COMPENSATED,
    NAV_AIRDATA,
    NAV_SOLUTION,
    REFERENCE,
    REPLAY_EVENTS,
    TRUTH,
)
from kinsreplay.errors import KinsError
from kinsreplay.nav.interfaces import BlockResult, InitialState, NavigationMode
from kinsreplay.replay.options import (
    MODE_USES,
    ReplayOptions,
    check_channels,
    check_stats_from,
    resolve_outages,
)
from kinsreplay.replay.outputs import NAV_SOLUTION_FORWARD, OutputSink, outage_mask
from kinsreplay.replay.vertical_accel import VerticalAcceleration

ModeFactory = Callable[[ReplayOptions, dict[str, Any], InitialState], NavigationMode]

#: metadata record names written into OUT.mcap
META_RUN = "kinsreplay.replay"
META_CONFIG = "kinsreplay.config"


def make_mode(options: ReplayOptions, config: dict[str, Any], initial: InitialState,
              metadata: dict[str, dict[str, str]] | None = None) -> NavigationMode:
    """The navigation mode object for ``options.mode``.

    ``metadata`` (the input recording's MCAP metadata) lets the INS/GNSS filter tell a ground
    vehicle from an air vehicle (``ins_gnss.vehicle = "auto"``: simulator scenario, PX4 log).
    """
    if options.mode == "autonomous":
        from kinsreplay.nav.autonomous import AutonomousMode

        return AutonomousMode(config, initial)
    if options.mode == "baro-inertial":
        from kinsreplay.nav.baro_inertial import BaroInertialMode

        return BaroInertialMode(config, initial)
    from kinsreplay.nav.ins_gnss import InsGnssMode

    return InsGnssMode(config, initial, estimator=options.estimator, smooth=options.smooth, metadata=metadata)


def resolve_reference(against: str | None, topics: dict[str, Any]) -> str | None:
    """The channel errors are computed against: ``--against``, else /reference, else /truth."""
    if against == "truth":
        if TRUTH not in topics:
            raise KinsError(f"--against truth: the file has no {TRUTH} channel "
                            f"(it has: {', '.join(sorted(topics))})")
        return TRUTH
    if against == "reference":
        if REFERENCE not in topics:
            raise KinsError(
                f"--against reference: the file has no {REFERENCE} channel "
                f"(it has: {', '.join(sorted(topics))})"
            )
        return REFERENCE
    if REFERENCE in topics:
        return REFERENCE
    if TRUTH in topics:
        return TRUTH
    return None


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class _AidGate:
    """Rejects aiding records that are not finite in time, repeated, out of order or too early."""

    def __init__(self, start_s: float) -> None:
        self.start_s = start_s
        self.last = -math.inf
        self.rejected = 0          # not finite, repeated or out of order
        self.before_start = 0      # valid, but before navigation starts (the alignment interval)
        self.accepted = 0

    def __call__(self, recs: np.ndarray) -> np.ndarray:
        if len(recs) == 0:
            return recs
        t = recs["time_s"]
        tt = np.where(np.isfinite(t), t, -np.inf)
        prev = np.maximum.accumulate(np.concatenate(([self.last], tt[:-1])))
        ordered = np.isfinite(t) & (tt > prev)
        early = ordered & (tt <= self.start_s)
        keep = ordered & ~early
        self.before_start += int(early.sum())
        self.rejected += int(len(recs) - ordered.sum())
        self.accepted += int(keep.sum())
        if keep.any():
            self.last = max(self.last, float(tt[keep][-1]))
        return recs[keep]


class _ImuStage:
    """IMU checks (stateful across blocks: :class:`kinsreplay.nav.imu_checks.ImuChecker`, limits
    from ``[alignment.imu]``), then gyro compensation when a calibration is given."""

    def __init__(self, config: dict[str, Any], compensator: Any = None) -> None:
        from kinsreplay.nav.imu_checks import ImuChecker

        self.checker = ImuChecker.from_config(config)
        self.compensator = compensator
        self.samples_in = 0
        self.samples_out = 0

    def __call__(self, imu: np.ndarray) -> np.ndarray:
        self.samples_in += len(imu)
        if len(imu) == 0:
            return imu
        checked = self.checker.process(imu)
        if self.compensator is not None and len(checked):
            checked = self.compensator.process(checked)
        self.samples_out += len(checked)
        return checked

    def counts(self) -> dict[str, Any]:
        """The IMU check report's counts."""
        return self.checker.report.as_dict()


#: mode events that come in floods (one per gated measurement): summarised per block and source
REJECTION_KIND = "measurement_rejected"


def summarise_rejections(events: list[tuple[float, str, str]]
                         ) -> tuple[list[tuple[float, str, str]], dict[str, int]]:
    """One block's mode events with the ``measurement_rejected`` ones folded into one event per
    source (the text before ``:`` in the detail), at the first rejection's time:
    ``"<source>: N rejected in T0..T1 s (NIS lo..hi)"``; the rejections per source are returned
    for the counts. Other events (mode switches, outages, alignment) pass unchanged."""
    keep: list[tuple[float, str, str]] = []
    groups: dict[str, list[tuple[float, float]]] = {}
    for t, kind, detail in events:
        if kind != REJECTION_KIND:
            keep.append((t, kind, detail))
            continue
        source, _, rest = detail.partition(":")
        nis = math.nan
        if "NIS " in rest:
            with contextlib.suppress(ValueError):
                nis = float(rest.split("NIS ", 1)[1].split()[0])
        groups.setdefault(source.strip() or "measurement", []).append((float(t), nis))
    counts: dict[str, int] = {}
    for source, items in groups.items():
        counts[source] = len(items)
        ts = [t for t, _ in items]
        nis = [x for _, x in items if math.isfinite(x)]
        nis_text = f" (NIS {min(nis):.1f}..{max(nis):.1f})" if nis else ""
        keep.append((min(ts), REJECTION_KIND,
                     f"{source}: {len(items)} rejected in {min(ts):.3f}..{max(ts):.3f} s{nis_text}"))
    return keep, counts


class _EventStream:
    """``/replay/events`` written block by block in time order (memory does not grow with them).

    The engine's own events (alignment, outage start/end, notes) are known up front and held
    until the blocks pass their time; the mode's events come with each block, the measurement
    rejections among them summarised (:func:`summarise_rejections`) and counted per source.
    """

    def __init__(self, writer: Any, rrd: Any, engine_events: list[tuple[float, str, str]]) -> None:
        self.w = writer
        self.rrd = rrd
        self._pending = sorted(engine_events, key=lambda e: e[0])
        self.count = 0
        self.kinds: dict[str, int] = {}
        self.rejections: dict[str, int] = {}

    def add(self, events: list[tuple[float, str, str]]) -> None:
        """Engine events found later (they are written with the next block)."""
        self._pending = sorted(self._pending + list(events), key=lambda e: e[0])

    def block(self, events: list[tuple[float, str, str]], upto_s: float) -> None:
        """Write this block's mode events and the engine events before ``upto_s``."""
        k = 0
        while k < len(self._pending) and self._pending[k][0] < upto_s:
            k += 1
        mode_events, rejected = summarise_rejections([(float(t), str(a), str(b)) for t, a, b in events])
        for source, n in rejected.items():
            self.rejections[source] = self.rejections.get(source, 0) + n
        batch = sorted(self._pending[:k] + mode_events, key=lambda e: e[0])
        self._pending = self._pending[k:]
        if not batch:
            return
        batch = [(max(t, 0.0), a, b) for t, a, b in batch]
        self.w.write_messages(REPLAY_EVENTS, [{"time_s": t, "kind": a, "detail": b} for t, a, b in batch],
                              [t for t, _, _ in batch])
        if self.rrd is not None:
            self.rrd.log_events(batch)
        self.count += len(batch)
        for _t, a, _b in batch:
            self.kinds[a] = self.kinds.get(a, 0) + 1

    def finish(self) -> None:
        """Everything still held."""
        self.block([], math.inf)


def _compensator(options: ReplayOptions) -> Any:
    if options.gyro_cal is None:
        return None
    from kinsreplay.nav.gyrocomp import GyroCompensator, load_gyro_calibration

    return GyroCompensator(load_gyro_calibration(options.gyro_cal))


def _progress(quiet: bool, total: float) -> Any:
    if quiet:
        return contextlib.nullcontext(None)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("replay"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f} s"),
                    TimeRemainingColumn(), console=Console(stderr=True), transient=True)


def _blocks(reader: Any, topics: list[str], block_s: float, bar: Any, t_start: float
            ) -> Iterator[tuple[float, float, dict[str, np.ndarray]]]:
    task = bar.add_task("replay", total=max(reader.topics()[IMU].end_s - t_start, 1e-9)) if bar else None
    for t0, t1, block in reader.iter_blocks(topics, block_s=block_s):
        yield t0, t1, block
        if bar is not None:
            bar.update(task, completed=min(t1 - t_start, bar.tasks[0].total))


def run_replay(input_path: str | Path, output_path: str | Path, options: ReplayOptions,
               mode_factory: ModeFactory | None = None) -> dict[str, Any]:
    """Replay ``input_path`` in ``options.mode``, write ``output_path``; return the stats JSON object."""
    from kinsreplay.analysis.stats import build_stats
    from kinsreplay.config import dump_config, load_config
    from kinsreplay.store import McapReader, McapWriter

    wall0 = time.perf_counter()
    options.validate()
    config = load_config(options.config_path)
    rc = config["replay"]
    factory = mode_factory or make_mode
    input_path = Path(input_path)
    output_path = Path(output_path)
    if output_path.resolve() == input_path.resolve():
        raise KinsError(f"{output_path}: the output must not overwrite the input")

    with McapReader(input_path) as reader:
        topics = reader.topics()
        check_channels(options.mode, input_path, topics)
        if topics[IMU].count == 0:
            raise KinsError(f"{input_path}: /imu has no samples")
        inputs = [i for t, i in topics.items() if i.count and not t.startswith(("/nav/", "/replay/"))]
        rec_start = min(i.start_s for i in inputs)            # the recording's start: its first message
        rec_end = topics[IMU].end_s
        outages, outage_notes = resolve_outages(options, rec_start, rec_end, rc["outage_margin_s"])
        if options.stats_from_s is None:
            stats_from = check_stats_from(rc["stats_from_s"], "replay.stats_from_s")
        else:
            stats_from = check_stats_from(options.stats_from_s)
        if stats_from > 0 and stats_from >= rec_end - rec_start:
            raise KinsError(f"--stats-from {stats_from:g}: the recording {input_path} lasts only "
                            f"{rec_end - rec_start:.1f} s")
        ref_topic = resolve_reference(options.against, topics)
        aid_topics = [c for c in MODE_USES[options.mode] if c != IMU and c in topics]

        align_comp = _compensator(options)
        initial, events = _initialise_with(reader, input_path, topics, options.mode, config, align_comp)
        mode = (make_mode(options, config, initial, reader.metadata()) if factory is make_mode
                else factory(options, config, initial))
        events += [(initial.time_s, "note", n) for n in outage_notes]
        for start, dur in outages:
            events.append((start, "outage_start", f"GNSS withheld for {dur:g} s"))
            events.append((start + dur, "outage_end", "GNSS restored"))

        imu_stage = _ImuStage(config, _compensator(options))
        gates = {c: _AidGate(initial.time_s) for c in aid_topics}
        withheld = 0
        airdata = None
        if AIR in topics:
            from kinsreplay.nav.airdata import AirDataComputer

            airdata = AirDataComputer(config)
        vacc = VerticalAcceleration() if rc["airdata_inertial"] else None
        read_topics = [IMU, *aid_topics, *([ref_topic] if ref_topic else [])]
        if AIR in topics and AIR not in read_topics:
            read_topics.append(AIR)

        rrd = None
        if options.rrd_path is not None:
            from kinsreplay.viz.rerun_writer import RerunWriter

            rrd = RerunWriter(options.rrd_path, rate_hz=rc["rrd_rate_hz"],
                              track_interval_s=rc["rrd_track_interval_s"])
        forward_tmp = output_path.with_name(f".{output_path.name}.forward-{os.getpid()}.mcap")
        try:
            with McapWriter(output_path, metadata={META_CONFIG: {"toml": dump_config(config)}}) as w:
                sink = OutputSink(w, rc, outages, options.output_rate_hz, ref_topic is not None, rrd,
                                  stats_from_time_s=rec_start + stats_from)
                evs = _EventStream(w, rrd, events)
                with contextlib.ExitStack() as stack:
                    bar = stack.enter_context(_progress(options.quiet, rec_end - rec_start))
                    fwd_writer = stack.enter_context(McapWriter(forward_tmp)) if options.smooth else None
                    for _t0, t1, block in _blocks(reader, read_topics, rc["block_s"], bar, rec_start):
                        imu = imu_stage(block[IMU])
                        if imu_stage.compensator is not None and len(imu):
                            w.write_records(IMU_COMPENSATED, imu, schema="kins.Imu")
                        imu = imu[imu["time_s"] > initial.time_s]
                        aids = {c: gates[c](block[c]) for c in aid_topics}
                        if GNSS in aids and outages and len(aids[GNSS]):
                            inside = outage_mask(aids[GNSS]["time_s"], outages)
                            withheld += int(inside.sum())
                            aids[GNSS] = aids[GNSS][~inside]
                        if ref_topic and not options.smooth:
                            sink.reference(block[ref_topic])
                        result = (mode.step_block(imu, aids)
                                  if len(imu) or any(len(a) for a in aids.values()) else None)
                        if airdata is not None and len(block[AIR]):
                            sink.records(NAV_AIRDATA, _airdata_block(airdata, vacc, block[AIR], result))
                        evs.block(_handle(result, sink, fwd_writer), t1)
                    evs.block(_handle(mode.finish(), sink, fwd_writer), math.inf)
                rep = imu_stage.checker.report
                if rep.rejected or rep.repaired_values or rep.repaired_dt or rep.bridged_gaps:
                    evs.add([(rec_end, "imu_check", rep.summary())])
                if options.smooth:
                    _smooth_pass(mode, forward_tmp, input_path, ref_topic, sink, rc["block_s"])
                sink.finish()
                evs.finish()
                if rrd is not None:
                    rrd.log_outages(outages, rec_start)
                produced = {IMU_COMPENSATED} if imu_stage.compensator is not None else set()
                w.copy_channels(reader, [t for t in topics
                                         if not t.startswith(("/nav/", "/replay/")) and t not in produced])
                imu_counts = imu_stage.counts()
                counts = {
                    "imu_samples_read": imu_stage.samples_in, "imu_samples_kept": imu_stage.samples_out,
                    "written_imu_compensated": (imu_stage.samples_out
                                                if imu_stage.compensator is not None else 0),
                    "gnss_withheld_in_outages": withheld,
                    "airdata_accel_given": vacc.given if vacc is not None else 0,
                    "airdata_accel_missing": vacc.missing if vacc is not None else 0,
                    **{f"{c.strip('/')}_accepted": g.accepted for c, g in gates.items()},
                    **{f"{c.strip('/')}_rejected": g.rejected for c, g in gates.items()},
                    **{f"{c.strip('/')}_before_start": g.before_start for c, g in gates.items()},
                    **{f"imu_check_{k}": v for k, v in imu_counts.items()},
                    **{f"written_{k}": v for k, v in sink.counts.items()},
                    "events": evs.count,
                    **{f"events_{k}": v for k, v in sorted(evs.kinds.items())},
                    **{f"rejected_{k.replace(' ', '_')}": v for k, v in sorted(evs.rejections.items())},
                }
                if rrd is not None:
                    rrd.close()
                    rrd = None
                wall_s = time.perf_counter() - wall0
                duration = (sink.last_t - sink.first_t) if sink.first_t is not None else 0.0
                estimator = options.estimator if options.mode == "ins-gnss" else None
                stats = build_stats(options.mode, estimator, duration, sink.stats, imu_stage.samples_in,
                                    wall_s, stats_from)
                w.add_metadata(META_RUN, {
                    "version": __version__,
                    "input": str(input_path),
                    "input_sha256": file_sha256(input_path),
                    **{f"option.{k}": v for k, v in options.as_metadata().items()},
                    "mode": options.mode,
                    "estimator": estimator or "",
                    "reference_channel": ref_topic or "",
                    "reference_max_gap_s": repr(float(rc["reference_max_gap_s"])),
                    "airdata_hold_s": repr(float(rc["airdata_hold_s"])),
                    "recovery": json.dumps([rc["recovery_window_s"], rc["recovery_factor"],
                                            rc["recovery_hold_s"]]),
                    "outages": json.dumps(outages),
                    "recording_start_s": repr(float(rec_start)),
                    "stats_from_s": repr(float(stats_from)),
                    "initialisation": initial.method,
                    "initial_state": json.dumps(_initial_json(initial)),
                    "mode_metadata": json.dumps(mode.metadata(), default=str),
                    "gyro_compensation": (json.dumps(imu_stage.compensator.metadata())
                                          if imu_stage.compensator is not None else ""),
                    "counts": json.dumps(counts),
                    "solution_start_s": repr(sink.first_t if sink.first_t is not None else 0.0),
                    "solution_end_s": repr(sink.last_t if sink.last_t is not None else 0.0),
                    "imu_samples": str(imu_stage.samples_in),
                    "wall_s": repr(wall_s),
                    "stats": json.dumps(stats),
                })
        except BaseException:
            if rrd is not None:
                rrd.abort()
            raise
        finally:
            with contextlib.suppress(FileNotFoundError):
                forward_tmp.unlink()
    return stats


def _initialise_with(reader: Any, path: Path, topics: dict[str, Any], mode: str, config: dict[str, Any],
                     compensator: Any) -> tuple[InitialState, list[tuple[float, str, str]]]:
    from kinsreplay.replay.initialise import initialise

    if compensator is None:
        return initialise(reader, path, topics, mode, config)

    class _Compensated:
        """The reader, with /imu gyro-compensated for the alignment window."""

        def read(self, topic: str, start_s: float | None = None, end_s: float | None = None) -> np.ndarray:
            recs = reader.read(topic, start_s=start_s, end_s=end_s)
            return compensator.process(recs) if topic == IMU else recs

        def metadata(self) -> dict[str, dict[str, str]]:
            return reader.metadata()

    return initialise(_Compensated(), path, topics, mode, config)


def _airdata_block(airdata: Any, vacc: VerticalAcceleration | None, air: np.ndarray,
                   result: BlockResult | None) -> np.ndarray:
    """``/nav/airdata`` of one block, the vertical-speed loop aided by the solution's vertical
    acceleration (:mod:`kinsreplay.replay.vertical_accel`) unless ``replay.airdata_inertial`` is off."""
    if vacc is None:
        return airdata.process(air)
    sol = result.records.get(NAV_SOLUTION) if result is not None else None
    if sol is not None and len(sol):
        vacc.push_solution(sol["time_s"], sol["vd_mps"])
    return airdata.process(air, accel_up=vacc.at(air["time_s"]))


def _handle(result: BlockResult | None, sink: OutputSink, fwd_writer: Any) -> list[tuple[float, str, str]]:
    """Route one block's records; returns its events."""
    if result is None:
        return []
    for topic, recs in result.records.items():
        if topic == NAV_SOLUTION:
            if fwd_writer is not None:
                sink.mark_outages(recs)
                fwd_writer.write_records(NAV_SOLUTION_FORWARD, recs, schema="kins.NavSolution")
                sink.forward_solution(recs)
            else:
                sink.solution(recs)
        else:
            sink.records(topic, recs)
    return list(result.events)


def _smooth_pass(mode: Any, forward_path: Path, input_path: Path, ref_topic: str | None, sink: OutputSink,
                 block_s: float) -> None:
    """Read the forward solution back in time order through ``mode.smoothed``; write the result."""
    from kinsreplay.store import McapReader

    with McapReader(forward_path) as fwd, McapReader(input_path) as inp:
        if NAV_SOLUTION_FORWARD not in fwd.topics():
            return
        refs = inp.iter_blocks([ref_topic], block_s=block_s) if ref_topic else None
        ref_done = refs is None
        ref_upto = -math.inf
        for _t0, _t1, block in fwd.iter_blocks([NAV_SOLUTION_FORWARD], block_s=block_s):
            fwd_sol = block[NAV_SOLUTION_FORWARD]
            if len(fwd_sol) == 0:
                continue
            sm = mode.smoothed(fwd_sol)
            while not ref_done and ref_upto <= float(fwd_sol["time_s"][-1]):
                try:
                    _r0, r1, rblock = next(refs)
                except StopIteration:
                    ref_done = True
                    break
                sink.reference(rblock[ref_topic])
                ref_upto = r1
            sink.solution(sm)
        while not ref_done:
            try:
                _r0, _r1, rblock = next(refs)
            except StopIteration:
                break
            sink.reference(rblock[ref_topic])


def _initial_json(initial: InitialState) -> dict[str, Any]:
    return {
        "time_s": float(initial.time_s), "lat_deg": math.degrees(initial.lat_rad),
        "lon_deg": math.degrees(initial.lon_rad), "alt_m": float(initial.alt_m),
        "v_ned_mps": [float(x) for x in initial.v_ned_mps], "q_nb": [float(x) for x in initial.q_nb],
        "gyro_bias_dph": [float(x) * 180.0 / math.pi * 3600.0 for x in initial.gyro_bias_rps],
        "method": initial.method, "stationary": bool(initial.stationary), "notes": list(initial.notes),
    }

