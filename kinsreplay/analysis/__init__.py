"""Errors of a navigation solution against a reference, their statistics, CSV export.

* :mod:`kinsreplay.analysis.errors` — the reference interpolated to solution epochs and the
  solution-minus-reference errors (position in NED at the reference position), streaming.
* :mod:`kinsreplay.analysis.stats` — the stats JSON of DESIGN.md, accumulated incrementally
  (bounded memory), including the per-outage figures and the recovery-time rule.
* :mod:`kinsreplay.analysis.table` — the readable (rich) tables of those statistics.
* :mod:`kinsreplay.analysis.export` — the comparison CSV of DESIGN.md.
"""
