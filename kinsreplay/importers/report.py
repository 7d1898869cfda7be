"""Import accounting: what was read, what was imported, what was rejected and why.

Every importer counts the lines (text formats) or messages (binary formats) it reads, the
records it writes per channel, and every rejected line or message under a short reason, with
the first few line numbers (or message indices) of each reason so a user can look at them.
With ``strict=True`` the first rejection raises :class:`kinsreplay.errors.InputError` naming the
file, the line and the reason instead.  Nothing is dropped silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kinsreplay.errors import InputError

if TYPE_CHECKING:
    from collections.abc import Iterable

    import numpy as np

#: how many line numbers are kept per rejection reason
FIRST_LINES_KEPT = 5


@dataclass
class RejectTally:
    """Count of one rejection reason and the first line numbers (1-based) where it happened."""

    count: int = 0
    first_lines: list[int] = field(default_factory=list)


@dataclass
class SourceReport:
    """Counts for one input file (or one stream inside it).

    ``unit`` is ``"lines"`` for text formats and ``"messages"`` for binary ones; line numbers
    are 1-based, message numbers 1-based in file order.
    """

    source: str
    unit: str = "lines"
    strict: bool = False
    read: int = 0
    ignored: int = 0
    imported: dict[str, int] = field(default_factory=dict)
    rejected: dict[str, RejectTally] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    _earliest: tuple[int, str] | None = field(default=None, repr=False)

    def check(self) -> None:
        """Under ``strict``, raise InputError for the earliest rejection recorded so far."""
        if self.strict and self._earliest is not None:
            word = "line" if self.unit == "lines" else "message"
            line, reason = self._earliest
            raise InputError(f"{self.source}: {word} {line}: {reason} (rejected under --strict)")

    def reject(self, reason: str, lines: int | Iterable[int] | np.ndarray) -> None:
        """Record rejected lines (one number or many) under ``reason``.

        When the report is strict, :meth:`check` (called by the importers after each block)
        raises for the earliest rejected line.
        """
        import numpy as np

        arr = np.atleast_1d(np.asarray(lines, dtype=np.int64))
        if arr.size == 0:
            return
        first = int(arr.min())
        if self._earliest is None or first < self._earliest[0]:
            self._earliest = (first, reason)
        tally = self.rejected.setdefault(reason, RejectTally())
        tally.count += int(arr.size)
        room = FIRST_LINES_KEPT - len(tally.first_lines)
        if room > 0:
            tally.first_lines.extend(int(x) for x in arr[:room])

    def add_imported(self, topic: str, n: int) -> None:
        """Count ``n`` records written to channel ``topic``."""
        self.imported[topic] = self.imported.get(topic, 0) + int(n)

    @property
    def rejected_total(self) -> int:
        """All rejected lines or messages, over every reason."""
        return sum(t.count for t in self.rejected.values())

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "source": self.source,
            "unit": self.unit,
            "read": self.read,
            "ignored": self.ignored,
            "imported": dict(sorted(self.imported.items())),
            "rejected": {
                reason: {"count": t.count, "first": list(t.first_lines)}
                for reason, t in sorted(self.rejected.items())
            },
            **({"notes": dict(self.notes)} if self.notes else {}),
        }

    def summary_lines(self) -> list[str]:
        """Human-readable summary, one fact per line."""
        imported = ", ".join(f"{n} to {topic}" for topic, n in sorted(self.imported.items())) or "nothing"
        out = [f"{self.source}: {self.read} {self.unit} read; imported {imported}; "
               f"{self.rejected_total} rejected" + (f"; {self.ignored} ignored" if self.ignored else "")]
        word = "lines" if self.unit == "lines" else "messages"
        for reason, t in sorted(self.rejected.items()):
            first = ", ".join(str(x) for x in t.first_lines)
            more = ", ..." if t.count > len(t.first_lines) else ""
            out.append(f"  rejected {t.count}: {reason} ({word} {first}{more})")
        for key, value in sorted(self.notes.items()):
            out.append(f"  {key}: {value}")
        return out


@dataclass
class ImportReport:
    """The whole import: one :class:`SourceReport` per input file, in the order read."""

    format: str
    sources: list[SourceReport] = field(default_factory=list)

    def source(self, name: str, unit: str = "lines", strict: bool = False) -> SourceReport:
        """Start the report of one more input."""
        rep = SourceReport(source=name, unit=unit, strict=strict)
        self.sources.append(rep)
        return rep

    def imported(self) -> dict[str, int]:
        """Records written per channel, over all inputs."""
        out: dict[str, int] = {}
        for s in self.sources:
            for topic, n in s.imported.items():
                out[topic] = out.get(topic, 0) + n
        return dict(sorted(out.items()))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {"format": self.format, "imported": self.imported(),
                "sources": [s.to_dict() for s in self.sources]}

    def summary(self) -> str:
        """Human-readable summary of every input."""
        return "\n".join(line for s in self.sources for line in s.summary_lines())

    def metadata(self) -> dict[str, str]:
        """The counts as MCAP metadata values (strings)."""
        import json

        out = {"format": self.format}
        for i, s in enumerate(self.sources):
            d = s.to_dict()
            d["source"] = Path(s.source).name  # not the path: the output must not depend on it
            out[f"source{i}"] = json.dumps(d, sort_keys=True)
        return out
