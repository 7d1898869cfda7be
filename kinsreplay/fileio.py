"""Atomic output files: written under a temporary name, renamed when complete.

An interrupted run (an exception, Ctrl-C) never leaves a file at the final path that looks
whole: the partial file is removed, and a file that existed at the final path before is kept.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


def partial_path(path: str | os.PathLike[str]) -> Path:
    """The temporary name used while ``path`` is being written (same folder, so rename is atomic)."""
    p = Path(path)
    return p.with_name(f".{p.name}.partial-{os.getpid()}")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write; on normal exit rename it to ``path``, else delete it."""
    final = Path(path)
    if final.parent and not final.parent.exists():
        from kinsreplay.errors import KinsError

        raise KinsError(f"{final}: output folder {final.parent} does not exist")
    tmp = partial_path(final)
    try:
        yield tmp
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    os.replace(tmp, final)
