"""Runtime controllers: the rigid feed-forward, the scheduled observer-based H∞
compensator at a fixed rate, and the factories that build them from a run description."""

from flexarm_mj.controllers.builtin import ControllerBank, ControllerContext, arm_design, controller_bank
from flexarm_mj.controllers.runtime import (
    DiscreteSchedule,
    FeedbackController,
    FeedForward,
    controller_state_space,
    discrete_frozen_radius,
    zoh,
)
from flexarm_mj.protocols import BaseController, Controller

__all__ = ["Controller", "BaseController", "ControllerContext", "ControllerBank", "arm_design", "controller_bank",
           "DiscreteSchedule", "FeedForward", "FeedbackController", "controller_state_space", "discrete_frozen_radius",
           "zoh"]
