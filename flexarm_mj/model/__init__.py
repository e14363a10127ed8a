"""The analytic model: arm parameters, clamped-free beam modes, the assumed-modes arm, the
rigid arm, the reference motion and its inverse kinematics, and linearization."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "ArmParams": "flexarm_mj.model.params", "LinkParams": "flexarm_mj.model.params",
    "seed_params": "flexarm_mj.model.params", "MAX_MODES": "flexarm_mj.model.params",
    "AssumedModesArm": "flexarm_mj.model.arm",
    "ReferenceMotion": "flexarm_mj.model.trajectory", "TipLine": "flexarm_mj.model.trajectory",
    "OUTPUTS": "flexarm_mj.model.linearize", "frozen_plant": "flexarm_mj.model.linearize",
    "frozen_matrices": "flexarm_mj.model.linearize", "crossover_frequency": "flexarm_mj.model.linearize",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
