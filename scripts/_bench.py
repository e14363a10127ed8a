"""Shared helpers of the benchmark scripts: timing and printing side by side."""

from __future__ import annotations

import json
import sys
import time


def timeit(fn, repeat: int = 5, number: int = 1) -> float:
    """Best-of-``repeat`` wall time of ``number`` calls of fn, per call, s."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def report(title: str, rows: list[tuple[str, float, str]], ratios: list[tuple[str, float]] = ()):
    """Print rows (name, value, unit) and ratios, or JSON with --json."""
    if "--json" in sys.argv:
        print(json.dumps({"title": title, "rows": {n: {"value": v, "unit": u} for n, v, u in rows},
                          "ratios": dict(ratios)}, indent=1))
        return
    print(f"== {title}")
    w = max(len(n) for n, _, _ in rows)
    for n, v, u in rows:
        print(f"  {n:<{w}}  {v:12.4g} {u}")
    for n, v in ratios:
        print(f"  ratio {n}: {v:.3g}")
