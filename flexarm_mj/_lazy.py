"""Lazy public names for the package and its layers (PEP 562).

A layer's ``__init__`` lists, per module, the public names it defines; the module is
imported on first access to one of them. So ``import flexarm_mj.model.params`` (what validating a study
spec or a ``--param`` needs) costs no python-control, scipy.signal or matplotlib import, and
a bad input is refused in a fraction of a second instead of after the numerical stack loads.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, modules: dict[str, tuple[str, ...]], defined: tuple[str, ...] = ()):
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting, for each module of
    ``modules`` (module -> the names it defines), those names, besides the names it
    ``defined`` itself."""
    api = {}
    for module, names in modules.items():
        for name in names:
            if name in api:
                raise ImportError(f"{package}: {name!r} is listed under {api[name]} and {module}")
            api[name] = module
    exported = sorted(api) + list(defined)

    def __getattr__(name: str):
        try:
            module = api[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module), name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__():
        return exported

    return __getattr__, __dir__, exported
