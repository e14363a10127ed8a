"""What a design needs (:class:`DesignSpec`), apart from the design itself: a run, a study
or a command line describes its design without loading the control stack."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from flexarm_mj.constants import LINEARIZATIONS, OUTPUTS, PAPER_GAMMA, PAPER_POINTS_DEG, WEIGHT_NAMES
from flexarm_mj.errors import ParameterError, require_choice, require_number
from flexarm_mj.model.params import ArmParams, seed_params
from flexarm_mj.model.trajectory import TipLine

__all__ = ["DesignSpec", "paper_spec", "OUTPUT_SCALE_RANGE"]

#: Allowed output unit scales of W2 (DesignSpec.tip_scale / joint_scale).
OUTPUT_SCALE_RANGE = (1e-6, 1e6)


@dataclass(frozen=True)
class DesignSpec:
    """What a design needs.

    Attributes:
        params: the design model's arm (n_modes = 1: the paper's 8-state model).
        outputs: "tip" (the paper's), "joints" or "both" (tip and joint encoders: default,
            see README — with tip only γ_min ≈ 30, far above the paper's 4.6).
        The defaults are this project's robust design; :func:`paper_spec` is the paper's.
        weight: loop shape (:data:`~flexarm_mj.constants.WEIGHT_NAMES`): "seed" (the
            paper's W_s, Eq. 41), "robust" (this project's,
            :func:`~flexarm_mj.design.loopshape.robust_weight`, with output weights), "trim"
            (:func:`~flexarm_mj.design.loopshape.trim_weight`) or "none".
        points_deg: design points θ2, deg.
        gamma: absolute γ (None: factor·γ_min at each point); the paper's 4.6 with the
            seed weight.
        factor: γ/γ_min when gamma is None.
        line: the reference tip line.
        tip_scale: W2's factor on the tip outputs, 1/m: 1 measures the tip in metres (the
            default), 1000 in millimetres. joint_scale: on the joint outputs, 1/rad (1: rad).
            Part of W2 (:func:`~flexarm_mj.design.loopshape.output_weight`), so of γ_min,
            the margins and the controllers.
        linearization: "rest" (the frozen plants at rest at each θ2: the paper's family)
            or "motion" (linearised along the flexible nominal motion of the design model,
            the stable inverse of :mod:`flexarm_mj.model.inversion`, at the time the tip
            passes each θ2: Eq. 3 with its velocity, acceleration and deflection terms).
    """

    params: ArmParams = field(default_factory=seed_params)
    outputs: str = "both"
    weight: str = "robust"
    points_deg: tuple = PAPER_POINTS_DEG
    gamma: float | None = None
    factor: float = 1.1
    line: TipLine = field(default_factory=TipLine)
    linearization: str = "rest"
    tip_scale: float = 1.0
    joint_scale: float = 1.0

    def __post_init__(self):
        for name in ("tip_scale", "joint_scale"):
            object.__setattr__(self, name, require_number(f"DesignSpec.{name}", getattr(self, name), *OUTPUT_SCALE_RANGE,
                                                          unit="(W2 per unit of output)"))
        require_choice("DesignSpec.linearization", self.linearization, LINEARIZATIONS)
        try:  # a tuple of floats, so that equal specs hash alike (designs are cached by spec)
            object.__setattr__(self, "points_deg", tuple(float(p) for p in self.points_deg))
        except (TypeError, ValueError):
            raise ParameterError(f"DesignSpec.points_deg must be a sequence of angles in deg, "
                                 f"got {self.points_deg!r}") from None
        if not isinstance(self.params, ArmParams):
            raise ParameterError(f"DesignSpec.params must be an ArmParams, got {type(self.params).__name__}")
        if self.gamma is not None and not _finite_above_one(self.gamma):
            raise ParameterError(f"DesignSpec.gamma must be a finite number > 1 (it bounds γ_min >= 1) or None, "
                                 f"got {self.gamma!r}")
        if not _finite_above_one(self.factor):
            raise ParameterError(f"DesignSpec.factor (γ/γ_min) must be a finite number > 1, got {self.factor!r}")
        require_choice("DesignSpec.outputs", self.outputs, OUTPUTS)
        require_choice("DesignSpec.weight", self.weight, WEIGHT_NAMES)
        if len(self.points_deg) < 1 or any(np.diff(self.points_deg) <= 0):
            raise ParameterError(f"DesignSpec.points_deg must be increasing, got {self.points_deg!r}")


    @classmethod
    def for_weight(cls, weight: str = "robust", gamma: float | None = None, **fields) -> "DesignSpec":
        """A design with this loop shape: the paper's γ = 4.6 with the paper's weight
        ("seed") unless ``gamma`` is given, else ``gamma`` (None: factor·γ_min)."""
        if gamma is None and weight == "seed":
            gamma = PAPER_GAMMA
        return cls(weight=weight, gamma=gamma, **fields)


def _finite_above_one(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 1


def paper_spec(**changes) -> DesignSpec:
    """The paper's design: W_s of Eq. 41 on each input, γ = 4.6, the three design points
    (outputs tip + joints by default; see README for why)."""
    return replace(DesignSpec(weight="seed", gamma=PAPER_GAMMA), **changes)


