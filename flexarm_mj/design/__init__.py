"""The loop-shaping design applied to the arm (Sec. VII): shaped plants along θ2, the
γ_min and distance curves (Figs. 3-4), design points and the NCF controllers at them."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.design.spec": ("DesignSpec", "paper_spec"),
    "flexarm_mj.design.loopshape": (
        "seed_weight", "robust_weight", "trim_weight", "weight_ss", "output_weight",
        "ArmDesign", "WEIGHTS", "SNAP_DEG"
    ),
    "flexarm_mj.constants": ("PAPER_POINTS_DEG", "PAPER_GAMMA"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
