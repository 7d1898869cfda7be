"""Streaming a text file in blocks of whole lines, hashing it on the way.

The importers never hold a whole input in memory: a file is read in blocks of about
``block_bytes`` cut after the last newline, each block handed on with the 1-based number of
its first line.  Gzip-compressed files (``.gz``) are decompressed on the fly.  The SHA-256 of
the (decompressed) text is kept for the output's metadata.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

from kinsreplay.errors import InputError

DEFAULT_BLOCK_BYTES = 8 << 20


def open_input(path: str | os.PathLike[str]):  # noqa: ANN201 - a binary file object
    """Open ``path`` for binary reading (gzip-compressed files are decompressed on the fly);
    InputError naming it if it cannot be opened."""
    p = Path(path)
    try:
        f = p.open("rb")
        if f.read(2) == b"\x1f\x8b":
            import gzip

            f.close()
            return gzip.open(p, "rb")
        f.seek(0)
        return f
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, not a file") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot open ({exc.strerror})") from None


def file_sha256(path: str | os.PathLike[str], bufsize: int = 1 << 20) -> str:
    """SHA-256 hex digest of a whole file (read in pieces)."""
    h = hashlib.sha256()
    with open_input(path) as f:
        while chunk := f.read(bufsize):
            h.update(chunk)
    return h.hexdigest()


class LineBlocks:
    """Iterate over a text file as ``(first_line_number, bytes)`` blocks of whole lines.

    ``skip_lines`` leading lines (a header) are read into :attr:`header_lines` and not yielded.
    After the iteration, :attr:`sha256` is the digest of the whole file and :attr:`lines` the
    number of lines (a last line without a newline counts).
    """

    def __init__(self, path: str | os.PathLike[str], block_bytes: int = DEFAULT_BLOCK_BYTES,
                 skip_lines: int = 0) -> None:
        self.path = Path(path)
        self.block_bytes = int(block_bytes)
        self.skip_lines = skip_lines
        self.header_lines: list[bytes] = []
        self.sha256 = ""
        self.size = 0
        self.lines = 0
        self._file = open_input(self.path)
        self._hash = hashlib.sha256()
        self._pending = b""
        for _ in range(skip_lines):
            line = self._guard(self._file.readline)
            self._hash.update(line)
            self.size += len(line)
            if not line:
                break
            self.lines += 1
            self.header_lines.append(line)

    def __iter__(self) -> Iterator[tuple[int, bytes]]:
        f = self._file
        try:
            pending = b""
            while True:
                chunk = self._guard(f.read, self.block_bytes)
                if chunk:
                    self._hash.update(chunk)
                    self.size += len(chunk)
                    cut = chunk.rfind(b"\n")
                    if cut < 0:
                        pending += chunk
                        continue
                    block = pending + chunk[: cut + 1]
                    pending = chunk[cut + 1:]
                else:
                    block, pending = pending, b""
                    if not block:
                        break
                first = self.lines + 1
                self.lines += block.count(b"\n") + (0 if block.endswith(b"\n") else 1)
                yield first, block
                if not chunk:
                    break
        finally:
            f.close()
            self.sha256 = self._hash.hexdigest()

    def _guard(self, read, *args):  # noqa: ANN001, ANN202
        """A read, with a damaged (e.g. truncated gzip) file reported as InputError."""
        import zlib

        try:
            return read(*args)
        except (OSError, EOFError, zlib.error) as exc:
            self._file.close()
            raise InputError(f"{self.path}: cannot read after byte {self.size} ({exc})") from None

    def close(self) -> None:
        """Close the file (iteration closes it too)."""
        self._file.close()
