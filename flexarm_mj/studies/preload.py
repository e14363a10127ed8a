"""What a study's Dask worker imports as it starts (``dask worker ADDRESS --preload
flexarm_mj.studies.preload``; the package's own LocalCluster passes it too, and imports it
once in the forkserver its workers are forked from): the run layer, the design stack
(python-control, slycot, the NCF synthesis), the built-in controllers and MuJoCo's plant,
so that a worker pays these imports once at its start, not inside the first run of a
sweep; it also loads the compiled kernels (:func:`load_compiled_kernels`). Dask then calls
:func:`dask_setup` in each worker."""

import flexarm_mj.controllers.builtin  # noqa: F401
import flexarm_mj.design.loopshape  # noqa: F401
import flexarm_mj.plants.mujoco  # noqa: F401
import flexarm_mj.simulation.runs  # noqa: F401
from flexarm_mj.constants import worker_blas_threads
from flexarm_mj.processes import LOCAL_WORKER_ENV


def load_compiled_kernels() -> None:
    """Call each compiled kernel a run calls from Python once, on the smallest arguments of
    the types a run passes, so that numba loads its cached machine code (and starts its JIT, about
    0.3 s) here: in the forkserver once, instead of in the first run of every worker forked
    from it. Also leaves the seed arm's rigid reference in its cache."""
    import numpy as np

    from flexarm_mj.controllers.runtime import _table_tick
    from flexarm_mj.model.arm import AssumedModesArm
    from flexarm_mj.model.chain import HingeChain
    from flexarm_mj.model.inversion import _nominal_rows
    from flexarm_mj.model.params import seed_params
    from flexarm_mj.model.trajectory import TipLine, reference_motion
    from flexarm_mj.plants.analytic import AnalyticPlant
    from flexarm_mj.scheduling._kernel import interpolate, law_core

    TipLine().tip(np.zeros(1))
    plant = AnalyticPlant(seed_params())
    plant.step(np.zeros(2))
    plant.sensors()
    arm = AssumedModesArm(seed_params())
    rows = np.zeros((1, arm.nq))
    arm.inverse_dynamics_batch(rows, rows, rows)  # the stable inversion's (a flexible feed-forward)
    arm.force_jacobians_batch(rows, rows, rows)
    arm.frozen_state_matrices(rows[0])  # a design's frozen plants
    arm.tip_jacobian(rows[0])
    arm.mass_matrix(rows[0])
    law_core(*(np.zeros(shape) for shape in ((2, 2), (2, 1), (1, 2), (2, 2), (1, 2), (2, 2), (2, 1))))  # the paper's law
    interpolate(0.5, *(np.zeros((2, 2)) for _ in range(8)))  # and its interpolants
    ref = reference_motion(seed_params(), TipLine())
    ref.sample(np.zeros(1))
    ref.configuration_at_theta2(ref.theta2_range[0])
    _table_tick(np.zeros((2, 2, 3)), np.zeros((1, 2, 3)), np.array([0.0, 1.0]), 0.5, np.zeros(1), np.zeros(6),
                np.zeros(6), 4)

    def frozen(a):  # a FlexibleNominal's arrays are read-only
        a.setflags(write=False)
        return a

    _nominal_rows(np.zeros(1), frozen(np.array([0.0, 1.0])), *(frozen(np.zeros((2, k))) for k in (4, 2, 2)),
                  np.zeros((1, 2)), 0.0, 1e-3, np.zeros((1, 10)))
    chain = HingeChain(seed_params(), 2)  # the chain inverse's and the adaptation's model
    chain.sensors(chain.simulate(chain.rest((0.0, 0.0)), np.zeros((1, 2)), 1e-3))


load_compiled_kernels()


def dask_setup(worker) -> None:
    """Pin the worker's BLAS/OpenMP pools to :func:`~flexarm_mj.constants.worker_blas_threads`
    (1 unless FLEXARM_BLAS_THREADS says otherwise): a forked worker's BLAS was loaded by
    its server, before this worker's environment could set its thread count. A worker of
    the package's own LocalCluster also leaves SIGINT to the study's process (a terminal
    sends it to the whole group; the study turns it into one line and closes the cluster);
    a worker started by ``dask worker`` keeps its own Ctrl-C."""
    import os
    import signal

    from threadpoolctl import threadpool_limits

    threadpool_limits(worker_blas_threads())
    if os.environ.get(LOCAL_WORKER_ENV) == "1":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
