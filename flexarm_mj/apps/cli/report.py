"""``flexarm report``."""

from __future__ import annotations

import json

from flexarm_mj.apps.cli.options import (
    UsageError,
    add_json,
)


def run(args):
    from flexarm_mj.storage import read_owner
    from flexarm_mj.storage.store import folder_lock

    owner = read_owner(args.folder)
    if owner is None:
        raise UsageError(f"{args.folder} holds no results store (results.sqlite)")
    if owner["kind"] == "study":
        from flexarm_mj.studies.results import regenerate
    elif owner["kind"] == "claims":
        from flexarm_mj.studies.claims import regenerate
    else:
        from flexarm_mj.apps.reproduce import regenerate
    with folder_lock(args.folder):  # it rewrites the folder's files: no writer may be at work
        rows = regenerate(args.folder)
    if args.json:
        print(json.dumps({"folder": str(args.folder), "owner": owner["kind"], "runs": len(rows)}))
    else:
        print(f"regenerated the derived files of {args.folder} ({owner['kind']}, {len(rows)} runs) from its store")


def add_parser(sub) -> None:
    """Add the ``report`` subcommand to ``sub``."""
    sp = sub.add_parser("report", help="rewrite a results folder's tables, report and figures from its store alone")
    sp.add_argument("folder", help="a folder written by flexarm sweep or flexarm reproduce")
    add_json(sp)
    sp.set_defaults(func=run)
