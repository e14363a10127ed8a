"""H∞ loop shaping by normalized coprime factors (the seed's Eqs. 5-17, 19), the norms and
metrics that compare plants (Eqs. 20, 25; gap and ν-gap), and design-point selection.

Sign convention (stated in every function that touches a controller): the paper's.
The central controller is δu = F x̂, x̂' = A x̂ + B δu + L(C x̂ − δy) with A + BF and
A + LC Hurwitz; as a transfer matrix from δy to δu it is a *positive*-feedback controller
(u = K y), like MATLAB's ncfsyn and Skogestad & Postlethwaite's formulas. Functions that
measure margins take ``sign=+1`` (positive feedback, this package) or ``sign=-1``
(negative feedback u = −K y, MATLAB's ncfmargin).
"""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.robust.ncf": (
        "NCFSynthesis", "RiccatiError", "gamma_min", "left_ncf", "right_ncf", "normalized_coprime_factors",
        "ncf_synthesis", "shape_plant"
    ),
    "flexarm_mj.robust.norms": (
        "closed_loop_four_block", "coprime_distance", "epsilon_max_hankel", "gap_metric", "hankel_norm", "hinf_norm",
        "ncf_margin", "nu_gap"
    ),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
