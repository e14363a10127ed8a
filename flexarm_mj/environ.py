"""Environment variables set for the length of a block, then restored (a variable that was
unset is removed again): what worker processes inherit, and the test helpers' CLI calls."""

from __future__ import annotations

import contextlib
import os

__all__ = ["temporary_environ"]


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
