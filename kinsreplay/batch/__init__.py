"""Batch runs: every combination of recordings, modes and seeds, one row of statistics each."""
