"""The loop-shaping design applied to the arm (Sec. VII): shaped plants along θ2, the
γ_min and distance curves (Figs. 3-4), design points and the NCF controllers at them."""

from flexarm_mj.constants import PAPER_GAMMA, PAPER_POINTS_DEG
from flexarm_mj.design.loopshape import (
    SNAP_DEG,
    WEIGHTS,
    ArmDesign,
    DesignSpec,
    output_weight,
    paper_spec,
    robust_weight,
    seed_weight,
    trim_weight,
    weight_ss,
)

__all__ = ["DesignSpec", "paper_spec", "seed_weight", "robust_weight", "trim_weight", "weight_ss", "output_weight",
           "ArmDesign", "PAPER_POINTS_DEG", "PAPER_GAMMA", "WEIGHTS", "SNAP_DEG"]
