"""Scheduling observer-based compensators between design points: the paper's law
(Theorems 1-2, corollary), its rivals, the scheduling domain and frozen-point certificates."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "SchedulingDomain": "flexarm_mj.scheduling.domain",
    "SchedulingError": "flexarm_mj.scheduling.laws", "lyapunov_similarity": "flexarm_mj.scheduling.laws",
    "theorem1_interpolation": "flexarm_mj.scheduling.laws", "DesignPoint": "flexarm_mj.scheduling.laws",
    "Scheduler": "flexarm_mj.scheduling.laws", "PaperScheduler": "flexarm_mj.scheduling.laws",
    "NaiveScheduler": "flexarm_mj.scheduling.laws", "SwitchingScheduler": "flexarm_mj.scheduling.laws",
    "LTIScheduler": "flexarm_mj.scheduling.laws", "Transforms": "flexarm_mj.scheduling.laws",
    "frozen_closed_loop": "flexarm_mj.scheduling.laws", "spectral_abscissa": "flexarm_mj.scheduling.laws",
    "FrozenReport": "flexarm_mj.scheduling.laws", "frozen_stability_report": "flexarm_mj.scheduling.laws",
    "spd_sqrt": "flexarm_mj.robust.linalg",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
