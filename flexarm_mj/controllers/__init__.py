"""Runtime controllers: the rigid feed-forward, the scheduled observer-based H∞
compensator at a fixed rate, and the factories that build them from a run description."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.protocols": ("Controller", "BaseController"),
    "flexarm_mj.controllers.builtin": ("ControllerContext", "ControllerBank", "arm_design", "controller_bank"),
    "flexarm_mj.controllers.runtime": (
        "DiscreteSchedule", "FeedForward", "FeedbackController", "controller_state_space", "discrete_frozen_radius",
        "zoh"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
