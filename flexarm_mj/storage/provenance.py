"""What made an output: the package version, the command, the environment and the time,
recorded beside every result (a ``provenance`` key or a ``provenance.json`` file)."""

from __future__ import annotations

import platform
import sys
import time

__all__ = ["arithmetic", "provenance", "set_command"]

_COMMAND: list[str] | None = None


def set_command(argv: list[str]) -> None:
    """Record the command line that is running (the ``flexarm`` CLI calls this)."""
    global _COMMAND
    _COMMAND = list(argv)


def arithmetic() -> dict:
    """What sets the last bits of a floating-point result on this machine: the processor
    (``platform.machine()`` and the CPU that numba compiles the kernels for), the BLAS
    kernels chosen for it (OpenBLAS picks them at run time; MKL would name itself here), and
    the versions of the libraries that do the arithmetic, whose wheels carry their BLAS.

    Two runs whose dicts are equal do the same arithmetic, bit for bit. Where they differ,
    the results that rounding decides differ too (README, "How much rounding decides"): the
    flexible feed-forward's, and the paper design's diverging runs on MuJoCo."""
    from importlib.metadata import version

    import llvmlite.binding
    import numpy  # noqa: F401 - loads NumPy's BLAS
    from threadpoolctl import threadpool_info

    versions = {name: version(name) for name in ("numpy", "scipy", "slycot", "control", "clarabel", "numba", "mujoco")}
    # The kernels of the BLAS builds this package computes with (NumPy's, SciPy's, slycot's:
    # each chooses the same kernel for the same CPU), not of every build loaded so far: a
    # solver another library brings (cvxpy's SCS ships OpenBLAS 0.3.15, which names a CPU
    # differently) would make the answer depend on what the process imported before.
    builds = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    ours = [i for i in builds if _ours(i.get("filepath", ""))] or builds
    blas = sorted({f"{i.get('internal_api')} {i.get('architecture')}" for i in ours})
    return {"machine": platform.machine(), "cpu": llvmlite.binding.get_host_cpu_name(), "blas": blas,
            "python": platform.python_version(), **versions}


#: Where the BLAS builds of the libraries this package computes with live (wheels: NAME.libs/
#: beside the package, or inside it).
_BLAS_OWNERS = ("numpy", "scipy", "slycot")


def _ours(filepath: str) -> bool:
    parts = filepath.replace("\\", "/").split("/")
    return any(p in _BLAS_OWNERS or p.removesuffix(".libs") in _BLAS_OWNERS for p in parts[:-1])


def provenance(**extra) -> dict:
    """{"flexarm_mj": version, "command", "python", "mujoco" (if loaded), "numpy", "created"
    (UTC, ISO 8601), "arithmetic" (:func:`arithmetic`)} plus ``extra`` (e.g. the full
    parameters)."""
    from flexarm_mj import __version__

    mods = {name: getattr(sys.modules[name], "__version__", None) for name in ("numpy", "scipy", "mujoco", "control")
            if name in sys.modules}
    cmd = _COMMAND if _COMMAND is not None else sys.argv
    return {"flexarm_mj": __version__, "command": " ".join(cmd), "python": platform.python_version(),
            **mods, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "arithmetic": arithmetic(), **extra}
