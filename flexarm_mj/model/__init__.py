"""The analytic model: arm parameters, clamped-free beam modes, the assumed-modes arm, the
rigid arm, the reference motion and its inverse kinematics, and linearization."""

from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.linearize import OUTPUTS, crossover_frequency, frozen_matrices, frozen_plant
from flexarm_mj.model.params import MAX_MODES, ArmParams, LinkParams, seed_params
from flexarm_mj.model.trajectory import ReferenceMotion, TipLine

__all__ = ["ArmParams", "LinkParams", "seed_params", "MAX_MODES", "AssumedModesArm", "ReferenceMotion", "TipLine",
           "OUTPUTS", "frozen_plant", "frozen_matrices", "crossover_frequency"]
