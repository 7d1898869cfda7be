"""Limits every importer applies before records go to the store."""

from __future__ import annotations

#: the largest time an MCAP log time (uint64 nanoseconds) holds with room to spare, s
MAX_TIME_S = 1.0e10
#: the rejection reason for times beyond it
TOO_LATE = "time beyond 1e10 s (not representable as MCAP nanoseconds)"
#: the first IMU sample's dt is the median of this many first intervals
FIRST_DT_INTERVALS = 100
