"""The analytic model: arm parameters, clamped-free beam modes, the assumed-modes arm, the
rigid arm, the reference motion and its inverse kinematics, and linearization."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.model.params": ("ArmParams", "LinkParams", "seed_params", "MAX_MODES"),
    "flexarm_mj.model.arm": ("AssumedModesArm",),
    "flexarm_mj.model.trajectory": ("ReferenceMotion", "TipLine", "reference_motion"),
    "flexarm_mj.model.linearize": ("OUTPUTS", "frozen_plant", "frozen_matrices", "crossover_frequency"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
