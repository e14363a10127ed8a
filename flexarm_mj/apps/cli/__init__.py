"""The ``flexarm`` command line: thin subcommands over the library, one module each.

Every subcommand takes ``--json`` for machine-readable output where it prints numbers.
Bad input (any :class:`~flexarm_mj.errors.FlexarmError`) exits with status 2 and one line
saying what was wrong and what is allowed; Ctrl-C exits with status 130 and one line;
anything else is a bug and keeps its traceback.

Building the parser imports only the registry and the constants, so ``flexarm --help``
does not load scipy, python-control or MuJoCo. A subcommand is a module of this package
with ``add_parser(sub)`` and ``run(args)`` (:data:`SUBCOMMANDS` lists them in order); what
they share is :mod:`flexarm_mj.apps.cli.options`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import Parser, UsageError
from flexarm_mj.errors import FlexarmError

__all__ = ["main", "build_parser", "UsageError", "SUBCOMMANDS"]

#: The subcommands, in the order ``flexarm --help`` lists them: each a module of this package.
SUBCOMMANDS = ("modes", "plant", "design", "simulate", "reproduce", "render", "sweep", "claims", "report", "certify",
               "bench")


def build_parser() -> argparse.ArgumentParser:
    """The ``flexarm`` parser. Imports the registry and the constants only."""
    p = Parser(prog="flexarm", description="Gain-scheduled H∞ control of a two-link flexible arm "
                                           "(analytic design model, MuJoCo evaluation plant).")
    p.add_argument("--version", action="version", version=f"flexarm_mj {__version__}")
    p.add_argument("--plugin", action="append", metavar="MODULE", default=None,
                   help="import MODULE first, to register your controllers and plants (repeatable; also "
                        "FLEXARM_PLUGINS=mod1,mod2 and the 'flexarm_mj.plugins' entry-point group)")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=Parser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return p


def _plugin_args(argv) -> list[str]:
    """The --plugin MODULE values, read before the parser is built: a plugin registers
    the names the parser then accepts."""
    out = []
    for i, a in enumerate(argv):
        if a == "--plugin" and i + 1 < len(argv):
            out.append(argv[i + 1])
        elif a.startswith("--plugin="):
            out.append(a.split("=", 1)[1])
    return out


def main(argv=None) -> int:
    """Run ``flexarm`` with argv (default sys.argv[1:]); returns the exit status."""
    from flexarm_mj.progress import set_quiet
    from flexarm_mj.registry import load_plugins
    from flexarm_mj.storage.provenance import set_command

    argv = sys.argv[1:] if argv is None else list(argv)
    set_command(["flexarm", *argv])
    try:
        load_plugins(_plugin_args(argv))
        args = build_parser().parse_args(argv)
        if getattr(args, "quiet", False):
            set_quiet(True)
        args.func(args)
    except FlexarmError as exc:  # bad input or a named failure: one line
        print(f"flexarm: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the store commits each run in its own transaction: nothing finished is lost
        print("flexarm: interrupted; every run that had finished is in the store (the same command with "
              "--resume continues)", file=sys.stderr)
        return 130
    return 0


def _entry() -> None:
    sys.exit(main())
