"""Results that are never lost, mixed or duplicated: the SQLite store of a results folder,
its ownership and lock, and atomic writes of the files derived from it."""

from flexarm_mj.storage.atomic import atomic_path, atomic_write_bytes, atomic_write_text
from flexarm_mj.storage.store import (
    INTENTS,
    ResultStore,
    canonical_json,
    jsonable,
    load,
    read_histories,
    read_meta,
    read_owner,
    run_key,
    spec_diff,
)

__all__ = ["ResultStore", "INTENTS", "run_key", "canonical_json", "jsonable", "spec_diff", "read_owner", "read_meta",
           "read_histories", "load", "atomic_path",
           "atomic_write_bytes", "atomic_write_text"]
