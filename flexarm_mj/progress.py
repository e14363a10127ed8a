"""Progress of long stages: one tqdm bar per stage, with the stage's own description, on
stderr; ``set_quiet(True)`` (the command line's ``--quiet``) turns every bar off.

A bar appears only once its stage has run for half a second (``FLEXARM_PROGRESS_DELAY``
seconds when set), so short stages stay silent and every stage longer than that is visible.
"""

from __future__ import annotations

__all__ = ["progress", "counter", "set_quiet", "quiet"]

_QUIET = False


def set_quiet(value: bool = True) -> None:
    """Turn every progress bar of the package off (True) or on (False)."""
    global _QUIET
    _QUIET = bool(value)


def quiet() -> bool:
    """Whether progress bars are off."""
    return _QUIET


def _bar(**kw):
    import os

    from tqdm import tqdm

    delay = float(os.environ.get("FLEXARM_PROGRESS_DELAY", "0.5"))
    return tqdm(leave=False, delay=delay, mininterval=0.5, **kw)


def counter(desc: str, unit: str = "it", total: int | None = None, initial: int = 0, disable: bool = False):
    """A tqdm bar updated by hand (``update``, ``set_postfix``, ``close``), for stages that
    count steps as they go (an SDP bisection, runs finishing in other processes); disabled
    when quiet (or ``disable``)."""
    return _bar(desc=desc, unit=unit, total=total, initial=initial, disable=_QUIET or disable)


def progress(iterable, desc: str, total: int | None = None, unit: str = "it"):
    """``iterable`` wrapped in a tqdm bar named ``desc`` (or returned as is when quiet)."""
    if _QUIET:
        return iterable
    return _bar(iterable=iterable, desc=desc, total=total, unit=unit)
