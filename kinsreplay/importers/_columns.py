"""Reading blocks of delimited numeric text into float64 columns (pyarrow), with rejections.

Shared by the CSV telemetry and the i2Nav/KF-GINS text importers.  A block of whole lines is
parsed with pyarrow's CSV reader, single-threaded (the fast path: every wanted column as
float64).  Rows with the wrong number of fields are skipped and reported.  When a block holds
a value that is not a number, it is parsed again as text and converted column by column
(``pandas.to_numeric``), so only the bad lines are rejected.  Blank lines are ignored.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from kinsreplay.errors import InputError
from kinsreplay.importers._limits import FIRST_DT_INTERVALS, MAX_TIME_S, TOO_LATE
from kinsreplay.importers.report import SourceReport


@dataclass
class ColumnBlock:
    """Parsed rows of one block: float64 columns and the 1-based line number of each row."""

    columns: dict[str, np.ndarray]
    lines: np.ndarray

    def __len__(self) -> int:
        return int(self.lines.size)

    def take(self, keep: np.ndarray) -> ColumnBlock:
        """The rows where ``keep`` (bool mask) is true."""
        return ColumnBlock({k: v[keep] for k, v in self.columns.items()}, self.lines[keep])


def parse_block(data: bytes, first_line: int, names: list[str], wanted: list[str],
                report: SourceReport, delimiter: str = ",", whitespace: bool = False) -> ColumnBlock:
    """Parse ``data`` (whole lines whose fields are ``names``) into the ``wanted`` columns.

    Lines with the wrong number of fields and lines with a non-numeric value in a wanted
    column are rejected in ``report``; blank lines are counted as ignored.  With
    ``whitespace=True`` runs of blanks and tabs separate the fields (KF-GINS text files).
    """
    if whitespace:
        data = normalise_whitespace(data)
        delimiter = " "
    elif b"\r" in data:
        data = data.replace(b"\r", b"")  # CRLF endings; pyarrow would also split lines at a lone CR
    n_lines = data.count(b"\n") + (0 if data.endswith(b"\n") else 1)
    bad_rows: list[int] = []

    def on_invalid(row: pacsv.InvalidRow) -> str:
        bad_rows.append(row.number if row.number is not None else -1)
        return "skip"

    read = pacsv.ReadOptions(column_names=names, use_threads=False, block_size=max(len(data) + 1, 1 << 20))
    parse = pacsv.ParseOptions(delimiter=delimiter, quote_char=False, ignore_empty_lines=False,
                               invalid_row_handler=on_invalid)
    try:
        table = pacsv.read_csv(pa.py_buffer(data), read_options=read, parse_options=parse,
                               convert_options=pacsv.ConvertOptions(
                                   include_columns=wanted, column_types=dict.fromkeys(wanted, pa.float64())))
        columns = {c: float_column(table.column(c)) for c in wanted}
        bad_text: dict[str, np.ndarray] = {}
    except pa.ArrowInvalid:
        bad_rows.clear()
        text = data.decode("utf-8", "replace").encode()
        try:
            table = pacsv.read_csv(pa.py_buffer(text), read_options=read, parse_options=parse,
                                   convert_options=pacsv.ConvertOptions(
                                       include_columns=wanted,
                                       column_types=dict.fromkeys(wanted, pa.string()),
                                       strings_can_be_null=True))
        except pa.ArrowInvalid as exc:
            last = first_line + n_lines - 1
            raise InputError(f"{report.source}: lines {first_line}-{last}: cannot parse ({exc})") from None
        columns, bad_text = _coerce(table, wanted)
    lines = _row_lines(first_line, n_lines, bad_rows, table.num_rows)
    if bad_rows:
        report.reject(f"wrong number of fields (expected {len(names)})",
                      np.asarray(bad_rows, dtype=np.int64) + first_line - 1)
    block = ColumnBlock(columns, lines)
    keep = np.ones(len(block), dtype=bool)
    for col, mask in bad_text.items():
        now = mask & keep
        report.reject(f"not a number in column {col}", block.lines[now])
        keep &= ~mask
    if wanted:
        blank = np.logical_and.reduce([np.isnan(columns[c]) for c in wanted]) & keep
        report.ignored += int(blank.sum())
        keep &= ~blank
    return block.take(keep) if not keep.all() else block


def float_column(col: pa.ChunkedArray) -> np.ndarray:
    """A float64 pyarrow column as a numpy array, nulls as NaN.

    Read straight from the Arrow buffers (pyarrow's own ``to_numpy`` of a column with nulls
    goes through pandas, a slow import the command line does not otherwise need).
    """
    arr = col.chunk(0) if col.num_chunks == 1 else col.combine_chunks()
    n = len(arr)
    if n == 0:
        return np.empty(0, dtype=np.float64)
    validity, data = arr.buffers()[:2]
    values = np.frombuffer(data, dtype=np.float64, count=arr.offset + n)[arr.offset:]
    if arr.null_count:
        bits = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), bitorder="little")
        values = np.where(bits[arr.offset: arr.offset + n].astype(bool), values, np.nan)
    return values


def normalise_whitespace(data: bytes) -> bytes:
    """Turn runs of blanks/tabs into one space and strip them at line ends."""
    import re

    data = re.sub(rb"[ \t]+", b" ", data.replace(b"\r", b""))
    return re.sub(rb"(?m)^ | $", b"", data)


def _coerce(table: pa.Table, wanted: list[str]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Text columns to float64; per column, the rows whose non-empty text is not a number."""
    import pandas as pd

    columns: dict[str, np.ndarray] = {}
    bad: dict[str, np.ndarray] = {}
    for c in wanted:
        text = table.column(c).to_pandas()
        stripped = text.str.strip()
        values = pd.to_numeric(stripped, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
        present = stripped.notna().to_numpy() & (stripped.fillna("") != "").to_numpy()
        wrong = present & np.isnan(values) & ~stripped.str.lower().isin(["nan", "-nan", "+nan"]).to_numpy()
        columns[c] = values
        if wrong.any():
            bad[c] = wrong
    return columns, bad


def _row_lines(first_line: int, n_lines: int, bad_rows: list[int], n_rows: int) -> np.ndarray:
    """1-based file line number of each parsed row (invalid rows were skipped by pyarrow)."""
    lines = np.arange(first_line, first_line + n_lines, dtype=np.int64)
    if bad_rows and all(0 < r <= n_lines for r in bad_rows):
        lines = np.delete(lines, np.asarray(bad_rows, dtype=np.int64) - 1)
    if lines.size != n_rows:  # quoted newlines or unknown row numbers: best effort
        lines = np.full(n_rows, first_line, dtype=np.int64)
    return lines


def reject_rows(block: ColumnBlock, bad: np.ndarray, reason: str, report: SourceReport) -> ColumnBlock:
    """Reject the rows of ``block`` where ``bad`` is true and return the others."""
    if bad.any():
        report.reject(reason, block.lines[bad])
        return block.take(~bad)
    return block




def stream_rows(blocks: Iterable[tuple[int, bytes]], names: list[str], wanted: list[str],
                report: SourceReport, validate: Callable[[ColumnBlock], ColumnBlock],
                time_column: str = "time_s", whitespace: bool = False,
                ) -> Iterator[tuple[ColumnBlock, np.ndarray]]:
    """Parse, validate and time-order blocks of lines; yield ``(rows, dt)`` per block.

    ``validate`` rejects rows by content; then rows whose time is not after every earlier
    kept row are rejected.  ``dt`` is each row's interval to the previous kept row; the first
    row gets the median of the first :data:`FIRST_DT_INTERVALS` intervals (the first rows are
    held until that many are known, so the result does not depend on the block size).
    Strict reports raise after each block.
    """
    last_time = -np.inf
    head: list[ColumnBlock] | None = []
    for first_line, data in blocks:
        block = parse_block(data, first_line, names, wanted, report, whitespace=whitespace)
        block = validate(block)
        block = reject_rows(block, block.columns[time_column] > MAX_TIME_S, TOO_LATE, report)
        t = block.columns[time_column]
        order_ok = t > np.maximum.accumulate(np.concatenate(([last_time], t[:-1])))
        block = reject_rows(block, ~order_ok, "time not after the previous sample", report)
        report.check()
        if len(block) == 0:
            continue
        dt = np.diff(block.columns[time_column], prepend=last_time)
        last_time = float(block.columns[time_column][-1])
        if head is not None:
            head.append(block)
            if sum(len(b) for b in head) <= FIRST_DT_INTERVALS:
                continue
            block, dt = _first_rows(head, time_column)
            head = None
        yield block, dt
    if head:
        yield _first_rows(head, time_column)


def _first_rows(head: list[ColumnBlock], time_column: str) -> tuple[ColumnBlock, np.ndarray]:
    """Join the held first blocks; the first dt is the median of the first intervals."""
    cols = {k: np.concatenate([b.columns[k] for b in head]) for k in head[0].columns}
    block = ColumnBlock(cols, np.concatenate([b.lines for b in head]))
    t = cols[time_column]
    dt = np.diff(t, prepend=np.nan)
    dt[0] = float(np.median(dt[1: FIRST_DT_INTERVALS + 1])) if t.size > 1 else np.nan
    return block, dt
