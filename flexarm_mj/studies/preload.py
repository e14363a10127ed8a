"""What a study's Dask worker imports as it starts (``dask worker ADDRESS --preload
flexarm_mj.studies.preload``; the package's own LocalCluster passes it too): the run layer,
the design stack (python-control, slycot, the NCF synthesis), the built-in controllers and
MuJoCo's plant, so that a worker pays these imports once at its start, not inside the
first run of a sweep. Importing this module has no other effect."""

import flexarm_mj.controllers.builtin  # noqa: F401
import flexarm_mj.design.loopshape  # noqa: F401
import flexarm_mj.plants.mujoco  # noqa: F401
import flexarm_mj.simulation.runs  # noqa: F401
