"""The analytic assumed-modes arm as a fixed-rate plant (8 states at 1 mode per link:
the paper's design model; 12 at 2: its evaluation model)."""

from __future__ import annotations

import numpy as np

from flexarm_mj.model import kernels
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.params import ArmParams
from flexarm_mj.plants.base import Plant, SimulationDiverged, substeps

__all__ = ["AnalyticPlant", "make_analytic_plant"]

#: Tip deflection beyond which the small-deflection model is meaningless, m.
MAX_DEFLECTION_M = 0.5
#: Joint rate beyond which a run is taken to have diverged, rad/s.
MAX_RATE = 200.0


class AnalyticPlant(Plant):
    """Fixed-step RK4 integration of Eq. 1 with ``n_substeps`` steps per control period.

    RK4 is stable for ω·dt < 2.8; at 1 kHz with 2 modes per link the fastest mode
    (~53 rad/s) has ω·dt ≈ 0.05, where RK4's amplitude error per period is ~1e-9.
    """

    def __init__(self, params: ArmParams, control_dt: float = 1e-3, sim_dt: float | None = None):
        self.arm = AssumedModesArm(params)
        self.control_dt = float(control_dt)
        self.n_sub = substeps(self.control_dt, sim_dt or self.control_dt)
        self.h = self.control_dt / self.n_sub
        self.name = f"model{2 * self.arm.nq}"
        self.reset(np.zeros(self.arm.nq))

    def reset(self, q0, qd0=None):
        """Start at q0 = [θ1, θ2, η1 (n), η2 (n)] (rad, modal amplitudes) and rates qd0;
        q0 may hold any number of modes per link: missing ones are 0, extra ones dropped."""
        self.q = self._layout(q0)
        self.qd = np.zeros(self.arm.nq) if qd0 is None else self._layout(qd0)
        self.time = 0.0

    def _layout(self, v) -> np.ndarray:
        v = np.asarray(v, dtype=float).ravel()
        n, m = self.arm.n, max((v.size - 2) // 2, 0)
        out = np.zeros(self.arm.nq)
        out[:2] = v[:2]
        k = min(n, m)
        out[2:2 + k] = v[2:2 + k]
        out[2 + n:2 + n + k] = v[2 + m:2 + m + k]
        return out

    def sensors(self):
        return kernels.sensor_vector(self.q, self.qd, *self.arm.tip_constants)

    def step(self, u):
        q, qd = self.arm.rk4(self.q, self.qd, u, self.h, self.n_sub)
        self.time += self.control_dt
        code, value = kernels.state_check(q, qd, *self.arm.tip_constants[:3], MAX_DEFLECTION_M, MAX_RATE)
        if code:
            raise SimulationDiverged(self.time, _REASONS[code].format(value=value))
        self.q, self.qd = q, qd


#: What each code of kernels.state_check means.
_REASONS = {1: "non-finite state",
            2: "link 1 tip deflection {value:.3g} m exceeds " + f"{MAX_DEFLECTION_M} m (small-deflection model)",
            3: "link 2 tip deflection {value:.3g} m exceeds " + f"{MAX_DEFLECTION_M} m (small-deflection model)",
            4: "joint 1 rate {value:.3g} rad/s exceeds " + f"{MAX_RATE} rad/s",
            5: "joint 2 rate {value:.3g} rad/s exceeds " + f"{MAX_RATE} rad/s"}


def make_analytic_plant(run, params: ArmParams) -> AnalyticPlant:
    """Registry factory of ``modelN``: the assumed-modes arm with the run's number of modes
    per link, stepped at the run's control period."""
    from dataclasses import replace

    return AnalyticPlant(replace(params, n_modes=run.plant.n_modes), run.control_dt)
