"""Writing files so that an interruption never leaves a half-written one: the project's one
atomic writer (results, figures, models, the Pareto-front cache, the experiment store)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

TMP_MARK = ".tmp"  # a temporary's name is ".<name>.<random>.tmp<suffix>" (see stale_temporaries)


@contextmanager
def atomic_path(path: str | Path, *, fsync: bool = True) -> Iterator[str]:
    """A temporary file name beside ``path`` that replaces ``path`` (``os.replace``, atomic on
    POSIX) only when the block ends without error; on an error or an interruption it is
    removed. The name ends in ``path``'s own suffix, so writers that choose a format by the
    extension (matplotlib, pyarrow) work. ``fsync``: flush the file to disk before the move,
    so that a crash right after leaves the old file or the new one, never an empty one. The
    file gets mode 0644 (readable by the other users of a shared results folder or cache)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP_MARK + path.suffix)
    os.close(fd)
    try:
        yield tmp
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` with :func:`atomic_path`."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def stale_temporaries(folder: str | Path) -> list[Path]:
    """Temporaries that :func:`atomic_path` left in ``folder`` when its process was killed
    (a SIGKILL skips the clean-up); safe to delete when no writer is running."""
    return sorted(p for p in Path(folder).glob(f".*{TMP_MARK}*") if p.is_file())
