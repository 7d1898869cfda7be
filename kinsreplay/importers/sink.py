"""Where imported records go: a new recording, or an existing one through a new file.

``--into existing.mcap`` copies the existing recording's channels and metadata into a new file
(written under a temporary name and renamed over the old one when complete, by
:class:`kinsreplay.store.McapWriter`), then the new channels are added.  A channel that is
already there is refused unless ``replace`` is given, in which case the old one is dropped.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from kinsreplay.errors import KinsError

if TYPE_CHECKING:
    from kinsreplay.store import McapWriter


@contextlib.contextmanager
def open_recording(output: str | os.PathLike[str] | None, into: str | os.PathLike[str] | None,
                   topics: Iterable[str], replace: bool = False,
                   drop_metadata: Iterable[str] = ()) -> Iterator[McapWriter]:
    """A writer for ``output`` (new file) or ``into`` (existing recording, extended in place).

    With both, the existing recording ``into`` plus the new channels go to ``output``.
    ``topics`` are the channels the caller will write; a clash with an existing channel is a
    KinsError unless ``replace``.  Metadata records of the existing file are kept, except
    those of earlier imports of the channels now written and those named in ``drop_metadata``
    (records the caller writes anew, e.g. ``reference``).
    """
    from kinsreplay.store import McapReader, McapWriter

    new_topics = list(dict.fromkeys(topics))
    if output is None and into is None:
        raise KinsError("give an output file (-o OUT.mcap) or an existing recording (--into FILE.mcap)")
    target = Path(output if output is not None else into)  # type: ignore[arg-type]
    if into is None:
        with McapWriter(target) as w:
            yield w
        return
    with McapReader(into) as reader:
        existing = reader.topics()
        clash = sorted(set(existing) & set(new_topics))
        if clash and not replace:
            raise KinsError(f"{into}: already has channel(s) {', '.join(clash)}; "
                            "use --replace to overwrite them")
        dropped = set(drop_metadata)
        metadata = {name: values for name, values in reader.metadata().items()
                    if not _superseded(name, new_topics) and name not in dropped}
        with McapWriter(target, metadata=metadata) as w:
            w.copy_channels(reader, sorted(t for t in existing if t not in new_topics))
            yield w


def _superseded(name: str, new_topics: list[str]) -> bool:
    """An earlier import's metadata record whose channels are all being replaced now."""
    if not name.startswith("import "):
        return False
    return set(name[len("import "):].split(",")) <= set(new_topics)


def import_metadata(fmt: str, sources: list[str], options: dict[str, str], report_meta: dict[str, str],
                    topics: Iterable[str]) -> tuple[str, dict[str, str]]:
    """The metadata record of one import: ``("import " + topics, {...})``.

    Holds the tool version, the format, the input file names (not paths: the output must not
    depend on where the inputs were), the options and the counts.  No wall-clock time, so the
    same input gives the same file.
    """
    from kinsreplay import __version__

    values = {"tool": f"kins-replay {__version__}", "format": fmt,
              "inputs": ",".join(Path(s).name for s in sources)}
    values.update({f"option.{k}": str(v) for k, v in sorted(options.items())})
    values.update({f"report.{k}": v for k, v in report_meta.items() if k != "format"})
    return "import " + ",".join(sorted(topics)), values
