"""The plant interface shared by every plant of the fixed-rate loop."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["SENSOR_NAMES", "Plant", "SimulationDiverged", "substeps"]

#: What a controller sees, in this order: tip position (m), joint angles (rad), joint
#: rates (rad/s). Nothing else: not the modal coordinates, not the MuJoCo model.
SENSOR_NAMES = ("tip_x", "tip_y", "theta1", "theta2", "theta1_dot", "theta2_dot")


class SimulationDiverged(RuntimeError):
    """The simulation left the physically meaningful range; says when and why."""

    def __init__(self, time: float, reason: str):
        self.time = float(time)
        self.reason = reason
        super().__init__(f"simulation diverged at t = {time:.4f} s: {reason}")


def substeps(control_dt: float, sim_dt: float) -> int:
    """n = control_dt / sim_dt, refusing a non-integer ratio (dm_control's rule)."""
    if not (control_dt > 0 and sim_dt > 0):
        raise ValueError(f"control_dt and sim_dt must be > 0 s, got {control_dt!r}, {sim_dt!r}")
    n = control_dt / sim_dt
    if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
        raise ValueError(f"control_dt = {control_dt!r} s must be an integer multiple of the physics "
                         f"step sim_dt = {sim_dt!r} s (ratio {n:.6g})")
    return int(round(n))


class Plant(ABC):
    """A plant stepped at a fixed control rate with the torque held (zero-order hold).

    Attributes:
        control_dt: control period, s.  time: current time, s.
    """

    control_dt: float
    time: float

    @abstractmethod
    def reset(self, q0: np.ndarray, qd0: np.ndarray | None = None) -> None:
        """Start at rest (or with qd0) at assumed-modes coordinates q0 = [θ1, θ2, η1, η2]."""

    @abstractmethod
    def sensors(self) -> np.ndarray:
        """Readings at the current instant (not one physics step stale), shape (6,), in
        the order of SENSOR_NAMES."""

    @abstractmethod
    def step(self, u: np.ndarray) -> None:
        """Advance one control period with the joint torques u (N m, (2,)) held."""
