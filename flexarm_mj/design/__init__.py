"""The loop-shaping design applied to the arm (Sec. VII): shaped plants along θ2, the
γ_min and distance curves (Figs. 3-4), design points and the NCF controllers at them."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "DesignSpec": "flexarm_mj.design.loopshape", "paper_spec": "flexarm_mj.design.loopshape",
    "seed_weight": "flexarm_mj.design.loopshape", "robust_weight": "flexarm_mj.design.loopshape",
    "trim_weight": "flexarm_mj.design.loopshape", "weight_ss": "flexarm_mj.design.loopshape",
    "output_weight": "flexarm_mj.design.loopshape", "ArmDesign": "flexarm_mj.design.loopshape",
    "WEIGHTS": "flexarm_mj.design.loopshape", "SNAP_DEG": "flexarm_mj.design.loopshape",
    "PAPER_POINTS_DEG": "flexarm_mj.constants", "PAPER_GAMMA": "flexarm_mj.constants",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
