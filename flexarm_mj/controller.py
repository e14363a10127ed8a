"""The runtime compensator: scheduled observer-based H∞ controller at a fixed rate.

For a scheme's (A, B, C, F, L) at θ2 on the shaped plant Gs = P W1 (Eq. 38) and the
precompensator W1 = (A_w, B_w, C_w, D_w), the physical controller K = W1 K∞ has state
z = [x̂ (shaped-plant estimate), x_w (the weight's own state)]:

    x̂' = (A + BF + LC) x̂ − L δy,   x_w' = A_w x_w + B_w F x̂,   δu = D_w F x̂ + C_w x_w.

Discretisation: exact zero-order-hold of the frozen controller at the current θ2,
z_{k+1} = Φ z_k + Γ δy_k, δu_k = C_K z_k, with [Φ Γ; 0 I] = expm([A_K B_K; 0 0] h). With
the plant also sampled through a zero-order hold, the frozen sampled-data loop is checked
directly (its spectral radius, :func:`discrete_frozen_radius`) rather than assumed; at
1 kHz the arm's loops keep their continuous decay rate to 0.1 % (README).
Sign convention: the paper's, δu = F x̂ with A + BF and A + LC Hurwitz; δy = measured −
nominal output; δu adds to the feed-forward u_n.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from .linearize import OUTPUTS
from .scheduling import Scheduler
from .trajectory import ReferenceMotion

__all__ = ["controller_state_space", "zoh", "DiscreteSchedule", "FeedForward", "FeedbackController",
           "discrete_frozen_radius"]

_OUT_IDX = {"tip": [0, 1], "joints": [2, 3], "both": [0, 1, 2, 3]}


def zoh(A: np.ndarray, B: np.ndarray, h: float):
    """Exact zero-order-hold discretisation (Φ, Γ) of x' = A x + B u over h seconds."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * h)
    return E[:n, :n], E[:n, n:]


def controller_state_space(A, B, C, F, L, weight, W2=None):
    """(A_K, B_K, C_K) of K = W1 K∞ W2 for the observer-based K∞ given by (A, B, C, F, L).

    weight: (A_w, B_w, C_w, D_w) of W1; W2: static output weight (p, p) or None. Input δy
    (p,), output δu (m,), state z = [x̂ (n), x_w (n_w)]. Positive feedback: δu = K δy.
    """
    Aw, Bw, Cw, Dw = weight
    n, nw = A.shape[0], Aw.shape[0]
    AK = np.zeros((n + nw, n + nw))
    AK[:n, :n] = A + B @ F + L @ C
    AK[n:, :n] = Bw @ F
    AK[n:, n:] = Aw
    LW = L if W2 is None else L @ W2
    BK = np.vstack([-LW, np.zeros((nw, L.shape[1]))])
    CK = np.hstack([Dw @ F, Cw])
    return AK, BK, CK


class DiscreteSchedule:
    """θ2 -> (Φ, Γ, C_K) of the discretised controller, online or from a table.

    Args:
        scheduler: any Scheduler (the paper's law, naive, switching, LTI).
        weight: W1 matrices (A_w, B_w, C_w, D_w).  W2: static output weight or None.
        dt: control period, s.
        table: number of θ2 grid points for a precomputed table with linear
            interpolation (0: evaluate the scheduler and expm every call).
    """

    def __init__(self, scheduler: Scheduler, weight, dt: float, table: int = 401, W2=None):
        self.scheduler = scheduler
        self.weight = weight
        self.W2 = W2
        self.dt = float(dt)
        self.name = scheduler.name
        self.theta_range = scheduler.theta_range
        self._grid = None
        if table:
            lo, hi = self.theta_range
            self._grid = np.linspace(lo, hi, table) if hi > lo else np.array([lo, lo + 1e-9])
            mats = [self.exact(float(t)) for t in self._grid]
            self._tab = [np.array([m[i] for m in mats]) for i in range(3)]

    def exact(self, theta2: float):
        AK, BK, CK = controller_state_space(*self.scheduler.controller(theta2), self.weight, self.W2)
        Phi, Gam = zoh(AK, BK, self.dt)
        return Phi, Gam, CK

    def __call__(self, theta2: float):
        if self._grid is None:
            return self.exact(theta2)
        g = self._grid
        theta2 = min(max(theta2, g[0]), g[-1])
        i = int(min(np.searchsorted(g, theta2, side="right") - 1, g.size - 2))
        w = (theta2 - g[i]) / (g[i + 1] - g[i])
        return tuple((1 - w) * s[i] + w * s[i + 1] for s in self._tab)

    def n_states(self) -> int:
        return self.exact(self.theta_range[0])[0].shape[0]


class FeedForward:
    """u = u_n(t): the rigid inverse-dynamics torque alone (controller ``ff``)."""

    name = "ff"

    _BLOCK = 1024  # ticks of the reference computed at once (vectorised)

    def __init__(self, ref: ReferenceMotion, dt: float):
        self.ref = ref
        self.dt = float(dt)
        self._blocks: dict[int, tuple] = {}

    def nominal(self, k: int):
        """(u_n, y_n = [tip, θ], θ_n) at tick k (t = k·dt), from vectorised blocks."""
        b, i = divmod(k, self._BLOCK)
        blk = self._blocks.get(b)
        if blk is None:
            S = self.ref.sample((b * self._BLOCK + np.arange(self._BLOCK)) * self.dt)
            blk = (S["u"], np.hstack([S["tip"], S["theta"]]), S["theta"])
            self._blocks[b] = blk
        return blk[0][i], blk[1][i], blk[2][i]

    def reset(self):
        """Feed-forward has no state to reset."""

    def __call__(self, k: int, sensors: np.ndarray) -> np.ndarray:
        return self.nominal(k)[0]


class FeedbackController(FeedForward):
    """u = u_n(t) + δu with δu from a scheduled observer-based compensator.

    Args:
        schedule: the DiscreteSchedule of one scheme.
        outputs: which measured outputs δy holds ("tip", "joints", "both"), matching the
            design.
        schedule_on: "measured" (θ2 from the elbow encoder, default) or "nominal" (θ2 of
            the reference at that time).
    """

    def __init__(self, ref: ReferenceMotion, schedule: DiscreteSchedule, outputs: str = "both",
                 schedule_on: str = "measured"):
        super().__init__(ref, schedule.dt)
        if outputs not in OUTPUTS:
            raise ValueError(f"outputs must be one of {OUTPUTS}, got {outputs!r}")
        if schedule_on not in ("measured", "nominal"):
            raise ValueError(f"schedule_on must be 'measured' or 'nominal', got {schedule_on!r}")
        self.schedule = schedule
        self.name = schedule.name
        self.outputs = outputs
        self.schedule_on = schedule_on
        self._idx = _OUT_IDX[outputs]
        self.z = np.zeros(schedule.n_states())
        self.last_theta2 = math.nan

    def reset(self):
        self.z = np.zeros_like(self.z)

    def __call__(self, k: int, sensors: np.ndarray) -> np.ndarray:
        u_n, y_n, th_n = self.nominal(k)
        meas = np.asarray(sensors, dtype=float)[:4]
        dy = meas[self._idx] - y_n[self._idx]
        theta2 = meas[3] if self.schedule_on == "measured" else th_n[1]
        self.last_theta2 = theta2
        Phi, Gam, CK = self.schedule(theta2)
        du = CK @ self.z
        self.z = Phi @ self.z + Gam @ dy
        return u_n + du


def discrete_frozen_radius(plant_matrices, schedule: DiscreteSchedule, theta2: float) -> float:
    """Spectral radius of the frozen sampled-data loop at θ2: the plant (A, B, C) sampled
    by ZOH at the control period, with the discretised controller. < 1 means stable."""
    A, B, C = plant_matrices
    Ad, Bd = zoh(A, B, schedule.dt)
    Phi, Gam, CK = schedule(theta2)
    Acl = np.block([[Ad, Bd @ CK], [Gam @ C, Phi]])
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))



