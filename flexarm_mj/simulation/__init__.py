"""Closed-loop simulation: the fixed-rate loop shared by every plant, and runs built from
one typed description."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "LoopOptions": "flexarm_mj.simulation.loop", "LoopResult": "flexarm_mj.simulation.loop",
    "run_loop": "flexarm_mj.simulation.loop",
    "RunSpec": "flexarm_mj.simulation.runs", "simulate": "flexarm_mj.simulation.runs",
    "make_plant": "flexarm_mj.simulation.runs", "make_controller": "flexarm_mj.simulation.runs",
    "initial_q": "flexarm_mj.simulation.runs", "with_duration": "flexarm_mj.simulation.runs",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
