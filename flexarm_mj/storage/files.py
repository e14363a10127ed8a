"""Reading the TOML files users give (arm parameters, study specs): every way a file can be
wrong becomes one ParameterError naming the file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from flexarm_mj.errors import ParameterError

__all__ = ["read_toml"]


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
