"""The ``flexarm`` command line for the tests: in this process (fast), or as a fresh
interpreter where the process itself is what a test checks (the entry point, imports done
before a refusal, signals, two writers, forked workers, plugins)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys


def flexarm(*args, env: dict | None = None, cwd=None, timeout: float | None = None) -> subprocess.CompletedProcess:
    """``flexarm ARGS`` run by :func:`flexarm_mj.apps.cli.main` in this process, stdout and
    stderr captured, ``env`` set and ``cwd`` entered for the call only. Returns what
    :func:`flexarm_process` returns (exit status, both streams); an unexpected exception
    propagates with its traceback instead of exit status 1. ``timeout`` is accepted for the
    callers' symmetry and not enforced."""
    from flexarm_mj import progress
    from flexarm_mj.apps.cli import main
    from flexarm_mj.environ import temporary_environ

    out, err = io.StringIO(), io.StringIO()
    old_cwd, quiet = os.getcwd(), progress.quiet()
    try:
        with temporary_environ(env or {}), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            if cwd is not None:
                os.chdir(cwd)
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's --help (0) and usage errors (2)
                code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    finally:
        os.chdir(old_cwd)
        progress.set_quiet(quiet)  # --quiet switches the bars off process-wide
    return subprocess.CompletedProcess(["flexarm", *map(str, args)], code, out.getvalue(), err.getvalue())


def flexarm_process(*args, env: dict | None = None, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m flexarm_mj.apps.cli ARGS`` in a fresh interpreter."""
    return subprocess.run([sys.executable, "-m", "flexarm_mj.apps.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **(env or {})}, cwd=cwd)
