"""An adaptive feed-forward: the payload identified on the plant before the move, and the
flexible inverse recomputed for it.

The probe: from the run's start configuration at rest, one period of a sine torque on each
joint, u(t) = a sin(2π t / T) (a = ``PROBE_TORQUE_NM``, T = ``PROBE_PERIOD_S``), open loop,
recorded for ``PROBE_RECORD_S``: zero net impulse, so the rigid arm ends at rest, a few
degrees from where it started. The plant is reset to the start afterwards.

The estimator: output-error (simulation-error) least squares (Ljung, *System
Identification*, 2nd ed., 1999, Sec. 7.3) of the payload mass m in the feed-forward's own
model, the assumed-modes arm: m̂ = argmin_m Σ_k ‖y_k − ŷ_k(m)‖², y = [tip (m), θ1, θ2
(rad)] measured at every control tick of the probe and ŷ(m) the model's response to the
same torque from the same state. The minimiser is found by bounded Brent search
(scipy's ``minimize_scalar``) on [0, PAYLOAD_BOUND_KG], to 0.1 g. When the plant is the
model with another payload, the cost is zero at the true mass and (for this probe)
unimodal on the bound, so the search converges to it (tested); on another plant (MuJoCo)
the estimate is the model's best fit, biased by whatever else differs (measured in the
README's table).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from flexarm_mj.errors import SimulationDiverged

__all__ = ["PROBE_TORQUE_NM", "PROBE_PERIOD_S", "PROBE_RECORD_S", "PAYLOAD_BOUND_KG", "probe_response",
           "estimate_payload", "adapted"]

#: Amplitude of the probe's sine torque on joints 1 and 2, N m.
PROBE_TORQUE_NM = (0.3, 0.1)
#: Period of the probe's sine, s (one period is applied).
PROBE_PERIOD_S = 1.0
#: How long the probe's response is recorded, s.
PROBE_RECORD_S = 1.5
#: The payload estimate is searched on [0, this], kg.
PAYLOAD_BOUND_KG = 1.0


class _ProbeTorque:
    """The probe as a Controller: u(t) = a sin(2π t/T) on [0, T], zero after."""

    def __init__(self, control_dt: float):
        self.control_dt = control_dt
        self._a = np.asarray(PROBE_TORQUE_NM, dtype=float)

    def reset(self) -> None:
        """No state."""

    def metadata(self) -> dict:
        return {"scheme": "probe"}

    def __call__(self, t: float, sensors) -> np.ndarray:
        return self._a * np.sin(2 * np.pi * t / PROBE_PERIOD_S) if t < PROBE_PERIOD_S else np.zeros(2)


def probe_response(plant, q0) -> np.ndarray:
    """The probe on ``plant`` from q0 (rad, modal amplitudes) at rest: outputs [x, y, θ1, θ2]
    (m, m, rad, rad) at every control tick, (K, 4)."""
    from flexarm_mj.simulation.loop import run_loop

    plant.reset(q0)
    res = run_loop(plant, _ProbeTorque(plant.control_dt), PROBE_RECORD_S)
    if not res.stable:
        raise SimulationDiverged(res.diverged_at, f"the payload probe diverged: {res.reason}")
    return res.sensors[:, :4].copy()


def estimate_payload(measured: np.ndarray, model_params, q0, control_dt: float) -> tuple[float, float]:
    """(m̂ kg, RMS output residual at m̂): the output-error estimate of the payload mass in the
    model ``model_params`` (an ArmParams) from the probe's measured outputs (K, 4)."""
    from scipy.optimize import minimize_scalar

    from flexarm_mj.plants.analytic import AnalyticPlant

    def cost(m: float) -> float:
        y = probe_response(AnalyticPlant(replace(model_params, payload_mass=float(m)), control_dt), q0)
        return float(np.mean((y - measured) ** 2))

    best = minimize_scalar(cost, bounds=(0.0, PAYLOAD_BOUND_KG), method="bounded", options={"xatol": 1e-4})
    return float(best.x), float(np.sqrt(best.fun))


def adapted(spec):
    """(the spec with ``feedforward_payload`` = m̂ and ``adapt`` done, the record): the probe
    on the spec's evaluation plant, the estimate in the flexible inverse's model (its modes
    and basis), and what it took (kg, m or rad, s)."""
    from flexarm_mj.controllers.builtin import feedforward_params
    from flexarm_mj.simulation.runs import _start, make_plant, nominal

    t = time.perf_counter()
    q0 = _start(spec, nominal(spec))[1]
    model = feedforward_params(spec.design, spec.feedforward_modes, spec.feedforward_basis)
    measured = probe_response(make_plant(spec), q0)
    m_hat, residual = estimate_payload(measured, model, q0, spec.control_dt)
    record = {"parameter": "payload_mass", "estimate_kg": m_hat, "design_kg": spec.design.params.payload_mass,
              "plant_kg": spec.evaluation_params.payload_mass, "residual_rms": residual,
              "probe": {"torque_Nm": list(PROBE_TORQUE_NM), "period_s": PROBE_PERIOD_S, "record_s": PROBE_RECORD_S},
              "compute_s": time.perf_counter() - t}
    return replace(spec, adapt=None, feedforward_payload=m_hat), record
