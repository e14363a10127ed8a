"""Closed-loop simulation: the fixed-rate loop shared by every plant, and runs built from
one typed description."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.simulation.loop": ("LoopOptions", "LoopResult", "run_loop"),
    "flexarm_mj.simulation.runs": (
        "RunSpec", "simulate", "make_plant", "make_controller", "initial_q", "with_duration"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
