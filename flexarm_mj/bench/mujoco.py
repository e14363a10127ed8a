"""Benchmark: MuJoCo physics real-time factor, loop overhead, controller cost."""

import time

import mujoco
import numpy as np

from flexarm_mj.bench._common import Zero, report
from flexarm_mj.controllers import controller_bank
from flexarm_mj.design import DesignSpec
from flexarm_mj.model.params import seed_params
from flexarm_mj.plants.mujoco import MujocoPlant
from flexarm_mj.simulation.loop import run_loop
from flexarm_mj.simulation.runs import RunSpec, simulate


def physics_rtf(segments, seconds=5.0, repeat=3):
    """Best of ``repeat`` real-time factors of plain mj_step over ``seconds``."""
    best = 0.0
    for _ in range(repeat):
        plant = MujocoPlant(seed_params(), segments)
        plant.reset(np.array([0.0, -1.2, 0.0, 0.0]))
        m, d = plant.model, plant.data
        n = int(seconds / m.opt.timestep)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=n)
        best = max(best, seconds / (time.perf_counter() - t0))
    return best


def loop_rtf(segments, seconds=5.0, repeat=3):
    """Best of ``repeat`` real-time factors of the 1 kHz loop with a trivial controller."""
    best = 0.0
    for _ in range(repeat):
        plant = MujocoPlant(seed_params(), segments)
        plant.reset(np.array([0.0, -1.2, 0.0, 0.0]))
        t0 = time.perf_counter()
        run_loop(plant, Zero(plant.control_dt), seconds)
        best = max(best, seconds / (time.perf_counter() - t0))
    return best


def main():
    rows, ratios = [], []
    for N in (10, 20):
        p = physics_rtf(N)
        lo = loop_rtf(N)
        rows += [(f"physics only, N = {N}: real-time factor", p, "x"),
                 (f"1 kHz loop, trivial controller, N = {N}: real-time factor", lo, "x")]
        ratios.append((f"loop overhead over physics, N = {N} (target < 1.30)", p / lo))
    bank = controller_bank(DesignSpec())
    for plant in ("model8", "model12", "mujoco"):
        for ctrl in ("ff", "scheduled"):
            t0 = time.perf_counter()
            r = simulate(RunSpec(plant=plant, controller=ctrl))
            wall = time.perf_counter() - t0
            rows.append((f"{plant} / {ctrl}: wall time of the run ({r.t[-1]:.2f} s simulated)", wall, "s"))
    # Controller cost per tick against the MuJoCo physics per tick (N = 10).
    ctrl = bank.feedback("scheduled")
    ctrl.reset()
    s = np.array([1.0, -1.0, 0.0, -1.5, 0.0, 0.0])
    t0 = time.perf_counter()
    for k in range(2000):
        ctrl(k * 1e-3, s)
    t_ctrl = (time.perf_counter() - t0) / 2000
    t_phys = 1e-3 / physics_rtf(10)
    rows += [("scheduled controller per 1 kHz tick", t_ctrl * 1e6, "µs"),
             ("MuJoCo physics per 1 kHz tick, N = 10", t_phys * 1e6, "µs")]
    ratios.append(("controller / physics per tick (target < 0.5)", t_ctrl / t_phys))
    report("MuJoCo plant and closed loop", rows, ratios)


if __name__ == "__main__":
    main()
