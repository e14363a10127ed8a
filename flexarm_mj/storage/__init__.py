"""Results that are never lost, mixed or duplicated: the SQLite store of a results folder,
its ownership and lock, and atomic writes of the files derived from it."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "ResultStore": "flexarm_mj.storage.store", "INTENTS": "flexarm_mj.storage.store",
    "run_key": "flexarm_mj.storage.store", "canonical_json": "flexarm_mj.storage.store",
    "jsonable": "flexarm_mj.storage.store", "spec_diff": "flexarm_mj.storage.store",
    "read_owner": "flexarm_mj.storage.store", "read_meta": "flexarm_mj.storage.store",
    "read_histories": "flexarm_mj.storage.store", "load": "flexarm_mj.storage.store",
    "atomic_path": "flexarm_mj.storage.atomic", "atomic_write_bytes": "flexarm_mj.storage.atomic",
    "atomic_write_text": "flexarm_mj.storage.atomic",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
