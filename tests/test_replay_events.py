"""``/replay/events``: measurement rejections summarised per block and source, counted exactly;
mode switches and the engine's outage events kept one by one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from test_replay import build_recording

from kinsreplay.nav.interfaces import BlockResult
from kinsreplay.replay.engine import make_mode, run_replay, summarise_rejections
from kinsreplay.replay.options import ReplayOptions


def test_summarise_rejections_folds_per_source() -> None:
    ev = [(10.0 + 0.1 * k, "measurement_rejected",
           f"zero velocity: NIS {100.0 + k:.1f} above the chi-square gate") for k in range(50)]
    ev += [(12.0, "mode_switch", "ins-gnss -> free-inertial"),
           (13.5, "measurement_rejected", "gnss position: NIS 31.2 above the chi-square gate"),
           (13.7, "measurement_rejected", "gnss position: NIS 22.0 above the chi-square gate"),
           (14.0, "measurement_rejected", "no nis here")]
    out, counts = summarise_rejections(ev)
    assert counts == {"zero velocity": 50, "gnss position": 2, "no nis here": 1}
    assert (12.0, "mode_switch", "ins-gnss -> free-inertial") in out
    rej = {d.split(":")[0]: (t, d) for t, k, d in out if k == "measurement_rejected"}
    assert rej["zero velocity"] == (10.0, "zero velocity: 50 rejected in 10.000..14.900 s (NIS 100.0..149.0)")
    assert rej["gnss position"] == (13.5, "gnss position: 2 rejected in 13.500..13.700 s (NIS 22.0..31.2)")
    assert rej["no nis here"] == (14.0, "no nis here: 1 rejected in 14.000..14.000 s")
    assert len(out) == 4
    assert summarise_rejections([]) == ([], {})


class _Flooding:
    """A real mode that also reports 40 rejections and one mode switch per (full) block."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.emitted = 0

    def step_block(self, imu: np.ndarray, aids: dict[str, np.ndarray]) -> BlockResult | None:
        res = self.inner.step_block(imu, aids)
        if len(imu) < 400:
            return res
        t = imu["time_s"]
        extra = [(float(t[k]), "measurement_rejected", f"zero velocity: NIS {50.0 + k:.1f} above the gate")
                 for k in range(0, 40 * 10, 10)]
        extra.append((float(t[0]), "mode_switch", "test -> test"))
        self.emitted += 40
        return BlockResult(records=res.records if res else {}, events=[*(res.events if res else []), *extra])

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def test_flood_is_counted_not_written(tmp_path: Path) -> None:
    rec = tmp_path / "rec.mcap"
    build_recording(rec, duration_s=60.0)
    made: list[_Flooding] = []

    def factory(options: ReplayOptions, config: dict[str, Any], initial: Any) -> Any:
        made.append(_Flooding(make_mode(options, config, initial)))
        return made[0]

    out = tmp_path / "out.mcap"
    cfg = tmp_path / "blocks.toml"
    cfg.write_text("[replay]\nblock_s = 10.0\n")         # several blocks in 60 s
    run_replay(rec, out, ReplayOptions(mode="autonomous", quiet=True, gnss_outages=[(20.0, 10.0)],
                                       config_path=cfg), mode_factory=factory)
    from kinsreplay.store import McapReader

    with McapReader(out) as r:
        events = r.read_messages("/replay/events")
        counts = json.loads(r.metadata()["kinsreplay.replay"]["counts"])
    kinds = [e["kind"] for e in events]
    blocks = made[0].emitted // 40
    assert blocks >= 5                                     # 60 s in 10-s blocks
    assert kinds.count("measurement_rejected") == blocks    # one summary per block, not 40 per block
    assert kinds.count("mode_switch") == blocks
    assert kinds.count("outage_start") == 1 and kinds.count("outage_end") == 1
    assert counts["rejected_zero_velocity"] == made[0].emitted == 40 * blocks
    assert counts["events_measurement_rejected"] == blocks
    summaries = [e for e in events if e["kind"] == "measurement_rejected"]
    assert all(e["detail"].startswith("zero velocity: 40 rejected in ") for e in summaries)
    times = [e["time_s"] for e in events]
    assert times == sorted(times)
