"""Atomic file writes: a reader sees the old file or the new one, never a part of either.

Each write goes to a temporary file in the same folder, is flushed to disk, and replaces
the target with ``os.replace`` (atomic on POSIX and Windows). A failed write (a full disk,
a file-size limit) leaves the previous file as it was and raises a StoreError naming the
file. A write killed before its rename leaves its temporary file behind
(``.NAME.XXXXXXXX.tmp.SUFFIX``); :func:`remove_temporaries` clears them when a writer next
opens the folder.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile
from pathlib import Path

from flexarm_mj.errors import StoreError

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_path", "remove_temporaries"]

#: The name of a temporary file of :func:`atomic_path` (mkstemp's eight random characters).
TEMPORARY_NAME = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}\.tmp(\.[^./]+)?$")

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` to write (by any library); on success it
    replaces ``path`` atomically (a symbolic link at ``path`` is replaced, never written
    through), on failure it is removed and ``path`` is untouched. A missing folder is
    created first."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)  # a folder appears with its first file, never before
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    except OSError as exc:
        raise StoreError(f"could not write {path} ({exc.strerror or exc})") from None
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


def remove_temporaries(folder) -> list[str]:
    """Remove the temporary files that killed atomic writes left in ``folder`` (regular
    files named as :func:`atomic_path` names them; links and everything else are left
    alone); returns their names. Only a writer that holds the folder's lock calls this."""
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in os.scandir(folder):
            if TEMPORARY_NAME.match(entry.name) and stat.S_ISREG(entry.stat(follow_symlinks=False).st_mode):
                _unlink(entry.path)
                removed.append(entry.name)
    return removed
