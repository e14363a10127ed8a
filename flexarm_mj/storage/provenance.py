"""What made an output: the package version, the command, the environment and the time,
recorded beside every result (a ``provenance`` key or a ``provenance.json`` file)."""

from __future__ import annotations

import platform
import sys
import time

__all__ = ["provenance", "set_command"]

_COMMAND: list[str] | None = None


def set_command(argv: list[str]) -> None:
    """Record the command line that is running (the ``flexarm`` CLI calls this)."""
    global _COMMAND
    _COMMAND = list(argv)


def provenance(**extra) -> dict:
    """{"flexarm_mj": version, "command", "python", "mujoco" (if loaded), "numpy", "created"
    (UTC, ISO 8601)} plus ``extra`` (e.g. the full parameters)."""
    from flexarm_mj import __version__

    mods = {name: getattr(sys.modules[name], "__version__", None) for name in ("numpy", "scipy", "mujoco", "control")
            if name in sys.modules}
    cmd = _COMMAND if _COMMAND is not None else sys.argv
    return {"flexarm_mj": __version__, "command": " ".join(cmd), "python": platform.python_version(),
            **mods, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **extra}
