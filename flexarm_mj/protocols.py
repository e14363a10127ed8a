"""What the fixed-rate loop needs of a controller and of a plant, and nothing more.

:func:`~flexarm_mj.run_loop` depends on these two protocols alone; every built-in
controller and plant implements them, and so can yours (see the README's "Use it from
Python"). Both are ``typing.Protocol`` classes checked at run time: an object with the
right attributes qualifies, subclassing is optional (:class:`BaseController` supplies
``reset`` and ``metadata`` defaults).

The sensors, in the order of :data:`SENSOR_NAMES` with the units of :data:`SENSOR_UNITS`:
tip position x, y (m, base frame), joint angles θ1, θ2 (rad; θ2 from link 1's tip
tangent), joint rates (rad/s). A controller sees nothing else: not the modal coordinates,
not the MuJoCo model.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

__all__ = ["SENSOR_NAMES", "SENSOR_UNITS", "Controller", "Plant", "BaseController"]

#: What a controller sees each tick, in this order.
SENSOR_NAMES = ("tip_x", "tip_y", "theta1", "theta2", "theta1_dot", "theta2_dot")
#: The unit of each entry of SENSOR_NAMES.
SENSOR_UNITS = ("m", "m", "rad", "rad", "rad/s", "rad/s")


@runtime_checkable
class Controller(Protocol):
    """A discrete-time controller called once per control period.

    Attributes:
        control_dt: its sampling period, s; a run refuses a plant with another period.

    Each tick at time t = k·control_dt (s) the loop calls ``controller(t, sensors)`` with
    the six readings (shape (6,), SENSOR_NAMES order, after noise and delay) and applies
    the returned torques (shape (2,), N m, joints 1 and 2) through a zero-order hold until
    the next tick, after saturation at the actuator limits. ``reset()`` is called once
    before the first tick; ``metadata()`` after the last, and its dict is stored in the
    run's ``meta`` (e.g. design, gains, anything worth logging).
    """

    control_dt: float

    def reset(self) -> None:
        """Return to the initial state (called before the first tick)."""

    def __call__(self, t: float, sensors):
        """Torques (2,) N m for time t (s) and sensor readings (6,)."""

    def metadata(self) -> dict:
        """JSON-serialisable facts about this controller, for the run's record."""


@runtime_checkable
class Plant(Protocol):
    """A plant stepped at a fixed control rate with the torque held (zero-order hold).

    Attributes:
        name: e.g. "model8", "mujoco".  control_dt: control period, s.
        time: simulated time since reset, s.
        q: the plant's generalized coordinates now (shape (nq,), plant-specific: assumed
           modes [θ1, θ2, η1.., η2..] or MuJoCo's qpos), logged every tick.
        q_view: optional; a read-only array that always holds the current q (a live view
           into the simulator's state). The loop logs from it when present instead of
           reading ``q``, which saves a copy a tick where ``q`` is a property that copies.
    """

    name: str
    control_dt: float
    time: float
    q: object  # (nq,) array: an attribute or a property

    def reset(self, q0, qd0=None) -> None:
        """Start at q0 = [θ1, θ2, η1 (n), η2 (n)] (rad; modal amplitudes, missing ones 0)
        with rates qd0 (same layout, default rest)."""

    def sensors(self):
        """Readings at the current instant (not one physics step stale), shape (6,), in
        the order of SENSOR_NAMES."""

    def step(self, u) -> None:
        """Advance one control period with the joint torques u (N m, (2,)) held; raise
        SimulationDiverged (with the time and why) when the state leaves its valid range."""


class BaseController(ABC):
    """Convenience base for a :class:`Controller`: stores ``control_dt`` (s) and supplies
    a no-op ``reset`` and a ``metadata`` naming the class. Subclasses implement
    ``__call__`` (an abstract method: a subclass without it cannot be instantiated)."""

    def __init__(self, control_dt: float):
        from flexarm_mj.errors import ParameterError

        if not (isinstance(control_dt, (int, float)) and control_dt > 0):
            raise ParameterError(f"control_dt must be > 0 s, got {control_dt!r}")
        self.control_dt = float(control_dt)

    def reset(self) -> None:  # noqa: B027 - the default is to have no state; not abstract on purpose
        """No state to reset (override when the controller has state)."""

    def metadata(self) -> dict:
        """The class name."""
        return {"class": type(self).__name__}

    @abstractmethod
    def __call__(self, t: float, sensors):
        """Torques (2,) N m for time t (s) and sensor readings (6,)."""
