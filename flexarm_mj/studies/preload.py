"""What a study's Dask worker imports as it starts (``dask worker ADDRESS --preload
flexarm_mj.studies.preload``; the package's own LocalCluster passes it too, and imports it
once in the forkserver its workers are forked from): the run layer, the design stack
(python-control, slycot, the NCF synthesis), the built-in controllers and MuJoCo's plant,
so that a worker pays these imports once at its start, not inside the first run of a
sweep. Dask then calls :func:`dask_setup` in each worker."""

import flexarm_mj.controllers.builtin  # noqa: F401
import flexarm_mj.design.loopshape  # noqa: F401
import flexarm_mj.plants.mujoco  # noqa: F401
import flexarm_mj.simulation.runs  # noqa: F401
from flexarm_mj.constants import worker_blas_threads


def dask_setup(worker) -> None:
    """Pin the worker's BLAS/OpenMP pools to :func:`~flexarm_mj.constants.worker_blas_threads`
    (1 unless FLEXARM_BLAS_THREADS says otherwise): a forked worker's BLAS was loaded by
    its server, before this worker's environment could set its thread count."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(worker_blas_threads())
