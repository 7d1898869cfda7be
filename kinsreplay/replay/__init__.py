"""The replay engine: input blocks through a navigation mode to MCAP, Rerun and statistics.

* :mod:`kinsreplay.replay.options` — options, simulated GNSS outages, channel requirements;
* :mod:`kinsreplay.replay.thinning` — ``--output-rate`` / ``--rate`` thinning of solutions;
* :mod:`kinsreplay.replay.engine` — :func:`run_replay`.
"""
