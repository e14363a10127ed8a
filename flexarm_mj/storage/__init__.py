"""Results that are never lost, mixed or duplicated: the SQLite store of a results folder,
its ownership and lock, and atomic writes of the files derived from it."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.storage.store": (
        "ResultStore", "INTENTS", "run_key", "canonical_json", "jsonable", "spec_diff", "read_owner", "read_histories", "load"
    ),
    "flexarm_mj.storage.atomic": ("atomic_path", "atomic_write_bytes", "atomic_write_text"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
