"""Closed-loop simulation: the fixed-rate loop shared by every plant, and runs built from
one typed description."""

from flexarm_mj.simulation.loop import LoopOptions, LoopResult, run_loop
from flexarm_mj.simulation.runs import RunSpec, initial_q, make_controller, make_plant, simulate, with_duration

__all__ = ["LoopOptions", "LoopResult", "run_loop", "RunSpec", "simulate", "make_plant", "make_controller",
           "initial_q", "with_duration"]
