"""The files the package opens: the TOML files users give (arm parameters, study specs),
and the files of a results folder, which are never followed through a symbolic link and
never opened unless they are regular files (a FIFO would hang, a link would write
elsewhere). Every way such a file can be wrong becomes one error naming the file."""

from __future__ import annotations

import errno
import os
import stat
import tomllib
from pathlib import Path

from flexarm_mj.errors import ParameterError, StoreError

__all__ = ["read_toml", "regular_or_absent", "open_regular"]

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _refuse(path, what: str):
    return StoreError(f"{path} is {what}, not a regular file: a results folder's files are never followed or opened "
                      "otherwise; remove it or choose another --out")


def regular_or_absent(path) -> bool:
    """True when ``path`` is a regular file, False when nothing is there; StoreError when it
    is a symbolic link (to anything) or another kind of file."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    if stat.S_ISLNK(st.st_mode):
        raise _refuse(path, "a symbolic link")
    if not stat.S_ISREG(st.st_mode):
        raise _refuse(path, _kind(st.st_mode))
    return True


def open_regular(path, flags: int, mode: int = 0o644) -> int:
    """``os.open(path, flags)`` that never follows a symbolic link, never blocks on a FIFO
    and returns a descriptor of a regular file only (else StoreError naming the file)."""
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _refuse(path, "a symbolic link") from None
        if exc.errno == errno.EISDIR:
            raise _refuse(path, "a directory") from None
        if exc.errno == errno.ENXIO:  # a FIFO or socket with no peer
            raise _refuse(path, "a FIFO or socket") from None
        raise StoreError(f"could not open {path} ({exc.strerror})") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise _refuse(path, _kind(st.st_mode))
    return fd


def read_toml(path, what: str) -> dict:
    """The TOML table in ``path``; ``what`` names the file in errors ("study spec", ...)."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{what} {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ParameterError(f"{what} {str(p)!r} is a directory, not a TOML file") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{what} {str(p)!r} is not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {str(p)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"{what} {str(p)!r} nests tables or arrays too deeply to read") from None
