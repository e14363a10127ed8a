"""Benchmark: the control tick on MuJoCo against the physics alone, side by side in one run.

    flexarm bench tick [--readme] [--json]

A 5 s closed loop at 1 kHz on the N = 10 chain (50 000 physics steps) with the trivial (zero)
controller, the feed-forward alone and the scheduled controller (gain table), each against
the raw loop on the same model: ``d.ctrl[:] = u; mj_step(m, d, nstep=10)`` replaying the
run's own torques (the physics costs more when the arm moves, so each controller is measured
against its own motion). Best of 3 each. Then the scheduled run's per-tick split: physics (the
raw replay), controller (the same controller replaying the run's sensor readings outside
the loop) and the loop's own share (the rest).
"""

import time

import mujoco
import numpy as np

from flexarm_mj.bench._common import Zero, report
from flexarm_mj.simulation.loop import run_loop
from flexarm_mj.simulation.runs import RunSpec, make_controller, make_plant

SECONDS, REPEAT = 5.0, 3
Q0 = np.array([0.0, -1.2, 0.0, 0.0])


def _plant():
    p = make_plant(RunSpec(plant="mujoco"))
    p.reset(Q0)
    return p


def loop_time(controller_name):
    """(best wall s of the 5 s loop, its LoopResult)."""
    best, res = np.inf, None
    for _ in range(REPEAT):
        plant = _plant()
        ctrl = Zero(plant.control_dt) if controller_name is None else make_controller(
            RunSpec(plant="mujoco", controller=controller_name))
        t0 = time.perf_counter()
        res = run_loop(plant, ctrl, SECONDS - plant.control_dt)
        best = min(best, time.perf_counter() - t0)
    return best, res


def raw_time(torques):
    """Best wall s of the raw MuJoCo loop replaying ``torques`` (T, 2)."""
    best = np.inf
    for _ in range(REPEAT):
        plant = _plant()
        m, d = plant.model, plant.data
        n = plant.n_sub
        t0 = time.perf_counter()
        for u in torques:
            d.ctrl[:] = u
            mujoco.mj_step(m, d, nstep=n)
        best = min(best, time.perf_counter() - t0)
    return best


def controller_time(name, sensors, t):
    """Best wall s of the controller alone over the run's sensor readings."""
    best = np.inf
    for _ in range(REPEAT):
        ctrl = make_controller(RunSpec(plant="mujoco", controller=name))
        ctrl.reset()
        t0 = time.perf_counter()
        for tk, s in zip(t, sensors):
            ctrl(float(tk), s)
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    rows, ratios = [], []
    results = {}
    for label, name in (("trivial (zero) controller", None), ("feed-forward only", "ff"),
                        ("scheduled controller", "scheduled")):
        wall, res = loop_time(name)
        raw = raw_time(res.torque)
        results[label] = (wall, raw, res)
        rows += [(f"5 s loop, N = 10, {label}", wall, "s"), ("raw mj_step replay of its torques", raw, "s")]
        ratios.append((f"{label} ÷ raw", wall / raw))
    wall, raw, res = results["scheduled controller"]
    ticks = res.t.size
    ctrl = controller_time("scheduled", res.sensors, res.t)
    rows += [("per tick: physics (raw replay)", raw / ticks * 1e6, "µs"),
             ("per tick: scheduled controller", ctrl / ticks * 1e6, "µs"),
             ("per tick: loop, plant wrapper and logging", (wall - raw - ctrl) / ticks * 1e6, "µs")]
    report("the control tick on MuJoCo (5 s at 1 kHz, N = 10)", rows, ratios)


if __name__ == "__main__":
    main()
