"""Atomic file writes: a reader sees the old file or the new one, never a part of either.

Each write goes to a temporary file in the same folder, is flushed to disk, and replaces
the target with ``os.replace`` (atomic on POSIX and Windows). A failed write (a full disk,
a file-size limit) leaves the previous file as it was and raises a StoreError naming the
file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from flexarm_mj.errors import StoreError

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_path"]

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` to write (by any library); on success it
    replaces ``path`` atomically, on failure it is removed and ``path`` is untouched."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # what open() would have given the file, not mkstemp's 0600
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        _unlink(tmp)
        raise StoreError(f"could not write {path} ({exc.strerror or exc}); the previous file is intact"
                         + (" (is the disk full?)" if exc.errno in (28, 27) else "")) from None
    except BaseException:
        _unlink(tmp)
        raise


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return Path(path)


def atomic_write_text(path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _unlink(p) -> None:
    with contextlib.suppress(OSError):
        os.unlink(p)
