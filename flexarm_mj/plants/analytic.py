"""The analytic assumed-modes arm as a fixed-rate plant (8 states at 1 mode per link:
the paper's design model; 12 at 2: its evaluation model)."""

from __future__ import annotations

import numpy as np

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
        self._tipdef = max(abs(self.arm.modes[0].tip).max(), 1.0)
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
        return np.concatenate([self.arm.tip_position(self.q), self.q[:2], self.qd[:2]])

    def step(self, u):
        q, qd = self.arm.rk4(self.q, self.qd, u, self.h, self.n_sub)
        self.time += self.control_dt
        self._check(q, qd)
        self.q, self.qd = q, qd

    def _check(self, q, qd):
        arm = self.arm
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise SimulationDiverged(self.time, "non-finite state")
        for i, sl in ((1, arm.i_eta1), (2, arm.i_eta2)):
            defl = abs(float(q[sl] @ arm.modes[i - 1].tip))
            if defl > MAX_DEFLECTION_M:
                raise SimulationDiverged(self.time, f"link {i} tip deflection {defl:.3g} m exceeds "
                                                    f"{MAX_DEFLECTION_M} m (small-deflection model)")
        r = np.max(np.abs(qd[:2]))
        if r > MAX_RATE:
            j = int(np.argmax(np.abs(qd[:2]))) + 1
            raise SimulationDiverged(self.time, f"joint {j} rate {r:.3g} rad/s exceeds {MAX_RATE} rad/s")


def make_analytic_plant(run, params: ArmParams) -> AnalyticPlant:
    """Registry factory of ``modelN``: the assumed-modes arm with the run's number of modes
    per link, stepped at the run's control period."""
    from dataclasses import replace

    return AnalyticPlant(replace(params, n_modes=run.plant.n_modes), run.control_dt)
