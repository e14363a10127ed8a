"""Environment variables set for the length of a block, then restored (a variable that was
unset is removed again): what worker processes inherit, and the test helpers' CLI calls."""

from __future__ import annotations

import contextlib
import os

__all__ = ["temporary_environ", "preserved_environ"]


@contextlib.contextmanager
def temporary_environ(values: dict[str, str]):
    """Set ``values`` in ``os.environ`` inside the block; afterwards every variable named has
    its previous value again, or is unset if it was."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def preserved_environ():
    """Whatever the block sets, changes or removes in ``os.environ``, afterwards it is as it
    was: for library calls that set variables for their own child processes and leave them
    in this one (Dask's nanny does)."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        for k in set(os.environ) - set(saved):
            del os.environ[k]
        for k, v in saved.items():
            if os.environ.get(k) != v:
                os.environ[k] = v
