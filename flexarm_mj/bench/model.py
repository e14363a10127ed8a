"""Benchmark: forward dynamics, 5 s simulations, frozen-plant construction."""

import math

import numpy as np

from flexarm_mj.bench._common import report, timeit
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.linearize import frozen_plant
from flexarm_mj.model.params import seed_params
from flexarm_mj.model.simulate_open import simulate_open_loop
from flexarm_mj.model.trajectory import ReferenceMotion


def main():
    rows = []
    fd = {}
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        q = np.zeros(arm.nq)
        q[1], q[2:] = -1.0, 0.01
        qd = np.full(arm.nq, 0.1)
        fd[n] = timeit(lambda arm=arm, q=q, qd=qd: arm.forward_dynamics(q, qd, [0.1, 0.0]), number=2000)
        rows.append((f"forward dynamics, {n} mode(s)/link ({2 * arm.nq} states)", fd[n] * 1e6, "µs"))
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        ref = ReferenceMotion(arm.params)
        q0 = np.zeros(arm.nq)
        q0[:2] = ref.joints(0.0)[0]
        t = timeit(lambda arm=arm, ref=ref, q0=q0: simulate_open_loop(arm, ref.feedforward, 5.0, q0, dt_out=0.01,
                                                                      rtol=1e-8, atol=1e-10), repeat=1)
        rows.append((f"5 s simulation, DOP853 rtol 1e-8, {2 * arm.nq} states", t, "s"))
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        ref = ReferenceMotion(arm.params)
        t1 = timeit(lambda arm=arm, ref=ref: frozen_plant(arm, math.radians(-65), "tip", ref), number=50)
        grid = np.linspace(*ref.theta2_range, 200)
        tg = timeit(lambda arm=arm, ref=ref, grid=grid: [frozen_plant(arm, float(t), "tip", ref) for t in grid], repeat=2)
        rows.append((f"frozen plant at one θ2, {2 * arm.nq} states", t1 * 1e6, "µs"))
        rows.append((f"frozen plant over a 200-point grid, {2 * arm.nq} states", tg, "s"))
    report("model (target: forward dynamics < 30 µs at 1 mode/link)", rows,
           [("forward dynamics 2 modes / 1 mode", fd[2] / fd[1]), ("1-mode evaluation / 30 µs target", fd[1] / 30e-6)])


if __name__ == "__main__":
    main()
