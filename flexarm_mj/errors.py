"""The package's exceptions: one hierarchy under :class:`FlexarmError`.

The ``flexarm`` command line turns every :class:`FlexarmError` into exit status 2 and one
line; anything else is a bug and keeps its traceback. Each class also derives from the
built-in exception a Python user would catch for the same situation (``ValueError`` for
bad input, ``ArithmeticError`` for a numerical failure, ``RuntimeError`` for a run that
cannot go on), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = ["FlexarmError", "ParameterError", "NumericalError", "SimulationDiverged", "ProtocolError", "RenderError",
           "StoreError", "ClusterError", "require_int", "require_number", "require_names", "require_choice", "in_range",
           "range_text"]


class FlexarmError(Exception):
    """Base class of every error this package raises on purpose."""


class ParameterError(FlexarmError, ValueError):
    """A value given to the package is outside what it accepts; the message names the
    parameter and the allowed range or choices. Raised before any work starts."""


class NumericalError(FlexarmError, ArithmeticError):
    """A computation has no (unique, well-conditioned) answer for the data given: a
    Riccati equation without a stabilizing solution, a singular Sylvester equation."""


class SimulationDiverged(FlexarmError, RuntimeError):
    """The simulation left the physically meaningful range; says when and why.

    Attributes:
        time: simulated time of the divergence, s.  reason: what was exceeded.
    """

    def __init__(self, time: float, reason: str):
        self.time = float(time)
        self.reason = reason
        super().__init__(f"simulation diverged at t = {time:.4f} s: {reason}")


class ProtocolError(FlexarmError, TypeError):
    """A controller or plant broke its protocol during a run (a torque that is not two
    numbers, say): a bug in that component, recorded as an error, never as a divergence.
    The message says which component, what it returned and when."""


class RenderError(FlexarmError, RuntimeError):
    """No OpenGL context could be made for offscreen rendering, or a video could not be
    written."""


class StoreError(FlexarmError, RuntimeError):
    """A results folder cannot be used as asked: another process writes it, it belongs to
    another study, its spec changed, or the disk refused a write. The message says which,
    and what to do; nothing in the folder was lost."""


class ClusterError(FlexarmError, ConnectionError):
    """A Dask scheduler could not be reached, or a cluster could not be started."""


def require_int(name: str, value, lo: int, hi: float = float("inf")) -> int:
    """``value`` when it is an integer (not a bool) in [lo, hi]; else ParameterError naming
    ``name`` and the range."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        rng = f"[{lo}, {hi}]" if hi != float("inf") else f">= {lo}"
        raise ParameterError(f"{name} must be an integer {'in ' if hi != float('inf') else ''}{rng}, got {value!r}")
    return value


def require_names(name: str, value, allowed=None, *, distinct: bool = False, empty: bool = True) -> tuple:
    """``value`` as a tuple when it is a list or tuple of strings (each in ``allowed`` when
    given; distinct with ``distinct``; non-empty unless ``empty``); else ParameterError."""
    ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value) and (empty or len(value) > 0)
    ok = ok and (allowed is None or all(v in allowed for v in value)) and (not distinct or len(set(value)) == len(value))
    if not ok:
        what = f"{'non-empty ' if not empty else ''}list of {'distinct ' if distinct else ''}names"
        raise ParameterError(f"{name} must be a {what}" + (f" from {tuple(allowed)}" if allowed is not None else "")
                             + f", got {value!r}")
    return tuple(value)


def in_range(value, low: float, high: float, low_open: bool = False, high_open: bool = False) -> bool:
    """Whether ``value`` is a finite number (not a bool) in the interval from low to high
    (each end open or closed)."""
    import math

    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        return False
    return (value > low if low_open else value >= low) and (value < high if high_open else value <= high)


def range_text(low: float, high: float, low_open: bool = False, high_open: bool = False) -> str:
    """The interval as text: ``[0, inf)``, ``(0, 1)``, ``[1e-06, 1e+06]``."""
    return f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open or high == float('inf') else ']'}"


def require_number(name: str, value, lo: float = float("-inf"), hi: float = float("inf"), *, lo_open: bool = False,
                   unit: str = "") -> float:
    """``value`` as a float when it is a finite number (not a bool) in [lo, hi] ((lo, hi]
    with ``lo_open``); else ParameterError naming ``name``, the range and ``unit``."""
    if not in_range(value, lo, hi, lo_open):
        raise ParameterError(f"{name} must be a number in {range_text(lo, hi, lo_open)}{' ' + unit if unit else ''}, "
                             f"got {value!r}")
    return float(value)


def require_choice(name: str, value, allowed):
    """``value`` when it is one of ``allowed``; else ParameterError naming ``name`` and the choices."""
    if value not in allowed:
        raise ParameterError(f"{name} must be one of {tuple(allowed)}, got {value!r}")
    return value
