"""Scheduling observer-based compensators between design points: the paper's law
(Theorems 1-2, corollary), its rivals, the scheduling domain and frozen-point certificates."""

from flexarm_mj.robust.linalg import spd_sqrt
from flexarm_mj.scheduling.domain import SchedulingDomain
from flexarm_mj.scheduling.laws import (
    DesignPoint,
    FrozenReport,
    LTIScheduler,
    NaiveScheduler,
    PaperScheduler,
    Scheduler,
    SchedulingError,
    SwitchingScheduler,
    Transforms,
    frozen_closed_loop,
    frozen_stability_report,
    lyapunov_similarity,
    spectral_abscissa,
    theorem1_interpolation,
)

__all__ = ["SchedulingDomain", "SchedulingError", "spd_sqrt", "lyapunov_similarity", "theorem1_interpolation",
           "DesignPoint", "Scheduler", "PaperScheduler", "NaiveScheduler", "SwitchingScheduler", "LTIScheduler",
           "Transforms", "frozen_closed_loop", "spectral_abscissa", "FrozenReport", "frozen_stability_report"]
