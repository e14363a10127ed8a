"""Runtime controllers: the rigid feed-forward, the scheduled observer-based H∞
compensator at a fixed rate, and the factories that build them from a run description."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "Controller": "flexarm_mj.protocols", "BaseController": "flexarm_mj.protocols",
    "ControllerContext": "flexarm_mj.controllers.builtin", "ControllerBank": "flexarm_mj.controllers.builtin",
    "arm_design": "flexarm_mj.controllers.builtin", "controller_bank": "flexarm_mj.controllers.builtin",
    "DiscreteSchedule": "flexarm_mj.controllers.runtime", "FeedForward": "flexarm_mj.controllers.runtime",
    "FeedbackController": "flexarm_mj.controllers.runtime",
    "controller_state_space": "flexarm_mj.controllers.runtime",
    "discrete_frozen_radius": "flexarm_mj.controllers.runtime", "zoh": "flexarm_mj.controllers.runtime",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
