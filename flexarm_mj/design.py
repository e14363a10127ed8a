"""The loop-shaping design applied to the arm (Sec. VII): shaped plants along θ2, the
γ_min and distance curves (Figs. 3-4), design points and the controllers at them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from .arm import AssumedModesArm
from .linearize import OUTPUTS, frozen_matrices, frozen_plant
from .params import ArmParams, seed_params
from .robust import NCFSynthesis, coprime_distance, gamma_min, ncf_synthesis, shape_plant
from .robust.design_points import DesignPointSelection, select_design_points
from .trajectory import ReferenceMotion, TipLine

__all__ = ["DesignSpec", "seed_weight", "weight_ss", "ArmDesign", "PAPER_POINTS_DEG", "PAPER_GAMMA"]

#: The paper's design points (Sec. VII), deg.
PAPER_POINTS_DEG = (-90.0, -65.0, -36.0)
#: Design points this close (deg) outside the θ2 range snap to its end.
SNAP_DEG = 0.5
#: The paper's γ (Sec. VII).
PAPER_GAMMA = 4.6


def seed_weight() -> control.TransferFunction:
    """W_s = (s + 100000)/(s + 100) of Eq. 41 (one input)."""
    s = control.tf("s")
    return (s + 1e5) / (s + 100)


def weight_ss(name: str = "seed", n_inputs: int = 2) -> control.StateSpace:
    """The precompensator W1 = diag(W_s, ..., W_s) as a StateSpace.

    name: "seed" (Eq. 41) or "none" (identity).
    """
    if name == "none":
        return control.ss(np.zeros((0, 0)), np.zeros((0, n_inputs)), np.zeros((n_inputs, 0)),
                          np.eye(n_inputs))
    if name != "seed":
        raise ValueError(f"weight must be 'seed' or 'none', got {name!r}")
    w = control.ss(seed_weight())
    return control.append(*([w] * n_inputs))


@dataclass(frozen=True)
class DesignSpec:
    """What a design needs.

    Attributes:
        params: the design model's arm (n_modes = 1: the paper's 8-state model).
        outputs: "tip" (the paper's), "joints" or "both" (tip and joint encoders: default,
            see README — with tip only γ_min ≈ 30, far above the paper's 4.6).
        weight: precompensator name for :func:`weight_ss`.
        points_deg: design points θ2, deg.
        gamma: absolute γ (None: factor·γ_min at each point).
        factor: γ/γ_min when gamma is None.
        line: the reference tip line.
    """

    params: ArmParams = field(default_factory=seed_params)
    outputs: str = "both"
    weight: str = "seed"
    points_deg: tuple = PAPER_POINTS_DEG
    gamma: float | None = PAPER_GAMMA
    factor: float = 1.1
    line: TipLine = field(default_factory=TipLine)

    def __post_init__(self):
        if self.outputs not in OUTPUTS:
            raise ValueError(f"DesignSpec.outputs must be one of {OUTPUTS}, got {self.outputs!r}")
        if len(self.points_deg) < 1 or any(np.diff(self.points_deg) <= 0):
            raise ValueError(f"DesignSpec.points_deg must be increasing, got {self.points_deg!r}")


class ArmDesign:
    """Shaped frozen plants of the arm and NCF designs at the design points."""

    def __init__(self, spec: DesignSpec | None = None):
        self.spec = spec or DesignSpec()
        self.arm = AssumedModesArm(self.spec.params)
        self.ref = ReferenceMotion(self.spec.params, self.spec.line)
        self.W1 = weight_ss(self.spec.weight)
        self._w = tuple(np.asarray(m, dtype=float) for m in (self.W1.A, self.W1.B, self.W1.C, self.W1.D))
        lo, hi = self.ref.theta2_range
        pts = np.radians(self.spec.points_deg)
        # The paper's last point, "−36°", is its rounding of the path's end (−36.39°): a
        # point within SNAP_DEG outside the range snaps to the range's end; further is an error.
        snapped = []
        for p in pts:
            if not lo - math.radians(SNAP_DEG) <= p <= hi + math.radians(SNAP_DEG):
                raise ValueError(f"design point {math.degrees(p):.3f} deg is outside the path's "
                                 f"theta2 range [{math.degrees(lo):.3f}, {math.degrees(hi):.3f}] deg")
            snapped.append(float(min(max(p, lo), hi)))
        self.points = tuple(snapped)
        self._syn: dict[float, NCFSynthesis] = {}

    def plant(self, theta2: float) -> control.StateSpace:
        """Unshaped frozen plant P(θ2) (8 states for 1 mode per link)."""
        return frozen_plant(self.arm, theta2, self.spec.outputs, self.ref)

    def shaped(self, theta2: float) -> control.StateSpace:
        """Shaped plant Gs = P(θ2) W1, states [plant; weight] (10 states, seed weight)."""
        return shape_plant(self.plant(theta2), self.W1)

    def shaped_matrices(self, theta2: float):
        """(A, B, C) of :meth:`shaped` as numpy arrays, without building StateSpace objects
        (the scheduler calls this every control tick)."""
        Ap, Bp, Cp = frozen_matrices(self.arm, theta2, self.spec.outputs, self.ref)
        Aw, Bw, Cw, Dw = self._w
        n, nw = Ap.shape[0], Aw.shape[0]
        A = np.zeros((n + nw, n + nw))
        A[:n, :n] = Ap
        A[:n, n:] = Bp @ Cw
        A[n:, n:] = Aw
        return A, np.vstack([Bp @ Dw, Bw]), np.hstack([Cp, np.zeros((Cp.shape[0], nw))])

    def synthesis(self, theta2: float) -> NCFSynthesis:
        """NCF design at θ2 (cached): γ = spec.gamma, or factor·γ_min when that is None or
        not above γ_min (the latter only if spec.gamma is None; otherwise it raises)."""
        if theta2 not in self._syn:
            self._syn[theta2] = ncf_synthesis(self.plant(theta2), W1=self.W1,
                                              gamma=self.spec.gamma, factor=self.spec.factor)
        return self._syn[theta2]

    def designs(self) -> list[NCFSynthesis]:
        return [self.synthesis(p) for p in self.points]

    def gamma_min_curve(self, grid) -> np.ndarray:
        """γ_min of the shaped plant over θ2 (rad) values (Fig. 3)."""
        return np.array([gamma_min(self.shaped(float(t))) for t in grid])

    def distance_curve(self, grid, theta2_ref: float | None = None) -> np.ndarray:
        """‖N(θ2) − N_ref, M(θ2) − M_ref‖∞ of the shaped plants (Fig. 4); ref: first point."""
        ref = self.shaped(self.points[0] if theta2_ref is None else theta2_ref)
        return np.array([coprime_distance(ref, self.shaped(float(t))) for t in grid])

    def select_points(self, grid, delta_n: float = 0.0) -> DesignPointSelection:
        return select_design_points(self.shaped, grid, delta_n=delta_n)

    def theta2_grid(self, n: int = 200) -> np.ndarray:
        lo, hi = self.ref.theta2_range
        return np.linspace(lo, hi, n)
