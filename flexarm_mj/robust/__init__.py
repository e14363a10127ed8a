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

#: public name -> module that defines it
_API = {
    "NCFSynthesis": "flexarm_mj.robust.ncf", "RiccatiError": "flexarm_mj.robust.ncf",
    "gamma_min": "flexarm_mj.robust.ncf", "left_ncf": "flexarm_mj.robust.ncf", "right_ncf": "flexarm_mj.robust.ncf",
    "normalized_coprime_factors": "flexarm_mj.robust.ncf", "ncf_synthesis": "flexarm_mj.robust.ncf",
    "shape_plant": "flexarm_mj.robust.ncf",
    "closed_loop_four_block": "flexarm_mj.robust.norms", "coprime_distance": "flexarm_mj.robust.norms",
    "epsilon_max_hankel": "flexarm_mj.robust.norms", "gap_metric": "flexarm_mj.robust.norms",
    "hankel_norm": "flexarm_mj.robust.norms", "hinf_norm": "flexarm_mj.robust.norms",
    "ncf_margin": "flexarm_mj.robust.norms", "nu_gap": "flexarm_mj.robust.norms",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
