"""Lazy public names for the package and its layers (PEP 562).

A layer's ``__init__`` maps each public name to the module that defines it; the module is
imported on first access. So ``import flexarm_mj.model.params`` (what validating a study
spec or a ``--param`` needs) costs no python-control, scipy.signal or matplotlib import, and
a bad input is refused in a fraction of a second instead of after the numerical stack loads.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, api: dict[str, str], defined: tuple[str, ...] = ()):
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting ``api`` (name -> module)
    besides the names it ``defined`` itself."""
    names = sorted(api) + list(defined)

    def __getattr__(name: str):
        try:
            module = api[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module), name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__():
        return names

    return __getattr__, __dir__, names
