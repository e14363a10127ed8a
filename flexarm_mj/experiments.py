"""One closed-loop run by name: a plant, a controller variant, the reference motion.

Controller names: ``ff`` (feed-forward only), ``lti-90``, ``lti-65``, ``lti-36`` (one
design point each), ``naive`` (linear interpolation of F and L), ``switching`` (nearest
design point) and ``scheduled`` (the paper's law). Plant names: ``model8`` (1 mode per
link), ``model12`` (2 modes per link), ``mujoco`` (hinge chains).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .controller import DiscreteSchedule, FeedbackController, FeedForward
from .design import ArmDesign, DesignSpec
from .loop import LoopOptions, LoopResult, run_loop
from .params import ArmParams
from .plants.analytic import AnalyticPlant
from .plants.mjcf import TORQUE_LIMITS
from .scheduling import DesignPoint, LTIScheduler, NaiveScheduler, PaperScheduler, Scheduler, SwitchingScheduler

__all__ = ["PLANTS", "CONTROLLERS", "RunSpec", "ControllerBank", "make_plant", "simulate"]

PLANTS = ("model8", "model12", "mujoco")
CONTROLLERS = ("ff", "lti-90", "lti-65", "lti-36", "naive", "switching", "scheduled")
#: Time the run continues after the move ends, s.
DEFAULT_SETTLE_S = 1.0


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run.

    Attributes:
        plant: one of PLANTS.  controller: one of CONTROLLERS.
        design: the design (model, outputs, weight, points, γ).
        plant_params: the evaluation plant's arm (None: the design model's, with the
            plant's number of modes); lets a study perturb the plant, not the design.
        control_dt: s.  settle: s after the move.  schedule_on: "measured" | "nominal".
        table: gain-table size (0: exact online evaluation every tick).
        segments: MuJoCo segments per link.  options: sampled-data effects; by default
            the actuator limits of the MJCF model (TORQUE_LIMITS) on every plant alike.
    """

    plant: str = "model8"
    controller: str = "scheduled"
    design: DesignSpec = field(default_factory=DesignSpec)
    plant_params: ArmParams | None = None
    control_dt: float = 1e-3
    settle: float = DEFAULT_SETTLE_S
    schedule_on: str = "measured"
    table: int = 401
    segments: int = 10
    options: LoopOptions = field(default_factory=lambda: LoopOptions(torque_limit=TORQUE_LIMITS))

    def __post_init__(self):
        if self.plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS}, got {self.plant!r}")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.controller!r}")
        if not (isinstance(self.control_dt, (int, float)) and 1e-5 <= self.control_dt <= 0.05):
            raise ValueError(f"control_dt must be in [1e-5, 0.05] s, got {self.control_dt!r}")
        if not (isinstance(self.settle, (int, float)) and self.settle >= 0):
            raise ValueError(f"settle must be >= 0 s, got {self.settle!r}")

    @property
    def t_final(self) -> float:
        return self.design.line.duration + self.settle


class ControllerBank:
    """Every controller variant of one design, built once and shared between runs."""

    def __init__(self, design: ArmDesign, control_dt: float = 1e-3, table: int = 401):
        self.design = design
        self.control_dt = control_dt
        self.table = table
        self.points = [DesignPoint.from_synthesis(p, design.synthesis(p)) for p in design.points]
        self._sched: dict[str, DiscreteSchedule] = {}

    def scheduler(self, name: str) -> Scheduler:
        fam = self.design.shaped_matrices
        if name == "scheduled":
            return PaperScheduler(self.points, fam)
        if name == "naive":
            return NaiveScheduler(self.points, fam)
        if name == "switching":
            return SwitchingScheduler(self.points, fam)
        if name.startswith("lti-"):
            target = -float(name[4:])
            k = int(np.argmin([abs(math.degrees(p.theta) - target) for p in self.points]))
            return LTIScheduler(self.points, fam, k)
        raise ValueError(f"unknown controller {name!r}; allowed: {CONTROLLERS}")

    def schedule(self, name: str) -> DiscreteSchedule:
        if name not in self._sched:
            self._sched[name] = DiscreteSchedule(self.scheduler(name), self.design.W1_matrices, self.control_dt,
                                                 table=self.table, W2=self.design.W2)
        return self._sched[name]

    def controller(self, name: str, schedule_on: str = "measured"):
        if name == "ff":
            return FeedForward(self.design.ref, self.control_dt)
        return FeedbackController(self.design.ref, self.schedule(name), self.design.spec.outputs,
                                  schedule_on)


def make_plant(spec: RunSpec):
    """The evaluation plant of a run, at rest at the reference's start."""
    base = spec.plant_params or spec.design.params
    if spec.plant == "model8":
        plant = AnalyticPlant(replace(base, n_modes=1), spec.control_dt)
    elif spec.plant == "model12":
        plant = AnalyticPlant(replace(base, n_modes=2), spec.control_dt)
    else:
        from .plants.mujoco import MujocoPlant

        plant = MujocoPlant(base, segments=spec.segments, control_dt=spec.control_dt)
    return plant


def initial_q(plant, design: ArmDesign) -> np.ndarray:
    th0 = design.ref.joints(0.0)[0]
    n = getattr(getattr(plant, "arm", None), "nq", 4)
    q0 = np.zeros(n)
    q0[:2] = th0
    return q0


def simulate(spec: RunSpec, bank: ControllerBank | None = None) -> LoopResult:
    """Run one (plant, controller) pair; returns the LoopResult with metrics in .metrics().

    ``bank`` shares the designed controllers between runs of the same design.
    """
    if bank is None:
        bank = ControllerBank(ArmDesign(spec.design), spec.control_dt, spec.table)
    plant = make_plant(spec)
    plant.reset(initial_q(plant, bank.design))
    ctrl = bank.controller(spec.controller, spec.schedule_on)
    res = run_loop(plant, ctrl, spec.t_final, options=spec.options)
    res.meta.update({"plant": spec.plant, "controller": spec.controller})
    return res



