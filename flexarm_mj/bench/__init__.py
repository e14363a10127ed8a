"""Benchmarks: each module measures one speed figure against its reference, side by side in
one run, and prints numbers and ratios (``flexarm bench NAME``, or ``python -m
flexarm_mj.bench.NAME``; ``--json``; ``--readme`` writes its README block in a source
checkout). ``limits`` measures every figure of the README's limits table."""

#: The benchmarks, by the name ``flexarm bench`` takes.
BENCHMARKS = ("limits", "tick", "model", "design", "scheduling", "mujoco", "render", "store", "cli", "reproduce", "sweep",
              "certify")
