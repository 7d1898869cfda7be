"""Rerun output of a replay: :class:`kinsreplay.viz.rerun_writer.RerunWriter`."""
