"""An adaptive feed-forward: the payload (and the links' stiffness) identified on the plant
before the move, and the flexible inverse recomputed for them.

The probe: from the run's start configuration at rest, one period of a sine torque on each
joint, u(t) = a sin(2π t / T) (a = ``PROBE_TORQUE_NM``, T = ``PROBE_PERIOD_S``), open loop,
recorded for ``PROBE_RECORD_S``: zero net impulse, so the rigid arm ends at rest, a few
degrees from where it started. The plant is reset to the start afterwards.

The estimator: output-error (simulation-error) least squares (Ljung, *System
Identification*, 2nd ed., 1999, Sec. 7.3) in the feed-forward's own model, the
assumed-modes arm: θ̂ = argmin_θ Σ_k ‖y_k − ŷ_k(θ)‖², y = [tip (m), θ1, θ2 (rad)] measured
at every control tick of the probe and ŷ(θ) the model's response to the same torque from
the same state (the hinge chain's, :mod:`flexarm_mj.model.chain`, when the inverse is refined
on one: ``RunSpec.feedforward_chain``), θ the payload mass (``adapt="payload"``), with one
factor on both links' EI (``"payload+EI"``), with factors on the two hub inertias
(``"payload+EI+hubs"``), and with a factor on each link's EI instead of one for both
(``"payload+links+hubs"``, the default: one factor cannot fit links stiffer and softer than
the model at once, the mismatch study's worst case with it). The
minimiser is found by scipy's trust-region reflective least squares (a Gauss-Newton method
with bounds) from the model's own values.
When the plant is the model with other values, the cost is zero at the true ones and the
fit converges to them (tested); on another plant (MuJoCo) the estimate is the model's best
fit, biased by whatever else differs; identifying EI too removes most of the payload's bias
under a stiffness error (README's table).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from flexarm_mj.errors import SimulationDiverged
from flexarm_mj.protocols import BaseController

__all__ = ["PROBE_TORQUE_NM", "PROBE_PERIOD_S", "PROBE_RECORD_S", "PAYLOAD_BOUND_KG", "probe_response",
           "estimate", "identified_arm", "unknown_names", "adapted"]

#: Amplitude of the probe's sine torque on joints 1 and 2, N m.
PROBE_TORQUE_NM = (0.3, 0.1)
#: Period of the probe's sine, s (one period is applied).
PROBE_PERIOD_S = 1.0
#: How long the probe's response is recorded, s.
PROBE_RECORD_S = 1.5
#: The payload estimate is searched on [0, this], kg.
PAYLOAD_BOUND_KG = 1.0


class _ProbeTorque(BaseController):
    """The probe as a Controller: u(t) = a sin(2π t/T) on [0, T], zero after."""

    _a = np.asarray(PROBE_TORQUE_NM, dtype=float)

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


@dataclass(frozen=True)
class _Unknown:
    """A group of identified values: their names, bounds, start (from the model's arm),
    scales, and the arm overrides they give."""

    names: tuple
    bounds: tuple
    start: Callable
    scale: tuple
    overrides: Callable


#: What each part of an adaptation's name identifies: the payload mass (kg), one factor on
#: both links' EI, a factor on each link's EI, factors on the two hub inertias.
_UNKNOWNS = {
    "payload": _Unknown(("payload",), ((0.0, PAYLOAD_BOUND_KG),), lambda p: [p.payload_mass], (0.1,),
                        lambda p, v: {"payload_mass": v[0]}),
    "EI": _Unknown(("EI",), ((0.3, 3.0),), lambda p: [1.0], (1.0,),
                   lambda p, v: {"link1.EI": v[0] * p.link1.EI, "link2.EI": v[0] * p.link2.EI}),
    "links": _Unknown(("EI1", "EI2"), ((0.3, 3.0), (0.3, 3.0)), lambda p: [1.0, 1.0], (1.0, 1.0),
                      lambda p, v: {"link1.EI": v[0] * p.link1.EI, "link2.EI": v[1] * p.link2.EI}),
    "hubs": _Unknown(("hub1", "hub2"), ((0.3, 3.0), (0.3, 3.0)), lambda p: [1.0, 1.0], (1.0, 1.0),
                     lambda p, v: {"hub1_inertia": v[0] * p.hub1_inertia, "hub2_inertia": v[1] * p.hub2_inertia}),
}


def _parts(adapt: str) -> list[_Unknown]:
    return [_UNKNOWNS[n] for n in adapt.split("+")]


def identified_arm(adapt: str, model_params, values) -> dict:
    """The arm overrides (name -> value) for the identified ``values`` of an adaptation, in
    the order of :func:`unknown_names`."""
    out, i = {}, 0
    for u in _parts(adapt):
        out.update(u.overrides(model_params, [float(v) for v in values[i:i + len(u.names)]]))
        i += len(u.names)
    return out


def unknown_names(adapt: str) -> list[str]:
    """The names of an adaptation's identified values: payload (kg), EI, hub1, hub2 (factors
    on the model's)."""
    return [n for u in _parts(adapt) for n in u.names]


def _chain_probe(arm, segments: int, q0, control_dt: float, ticks: int) -> np.ndarray:
    """The probe on the hinge chain of ``arm`` from the joints of q0 at rest, straight:
    the outputs (ticks, 4) at the control ticks, as :func:`probe_response` records them."""
    from flexarm_mj.model.chain import HingeChain

    chain = HingeChain(arm, segments)
    probe = _ProbeTorque(control_dt)
    u = np.array([probe(k * control_dt, None) for k in range(ticks - 1)])
    return chain.sensors(chain.simulate(chain.rest(np.asarray(q0)[:2]), u, control_dt))[:, :4]


def estimate(adapt: str, measured: np.ndarray, model_params, q0, control_dt: float,
             chain: int = 0) -> tuple[np.ndarray, float]:
    """(estimates, RMS output residual): the output-error least-squares fit of the unknowns of
    ``adapt`` (:data:`~flexarm_mj.constants.ADAPTATIONS`: the payload mass, kg; with a factor
    on both links' EI or one on each; with factors on the hub inertias) in the model ``model_params`` to the
    probe's measured outputs (K, 4), by scipy's trust-region reflective least squares within
    the unknowns' bounds, from the model's own values; with ``chain`` > 0 the model is the
    hinge chain of that many segments per link instead of the assumed-modes arm."""
    from scipy.optimize import least_squares

    from flexarm_mj.plants.analytic import AnalyticPlant

    parts = _parts(adapt)
    lo, hi = zip(*(b for u in parts for b in u.bounds))
    x0 = [v for u in parts for v in u.start(model_params)]

    def residual(x):
        arm = model_params.with_overrides(identified_arm(adapt, model_params, x))
        if chain:
            return (_chain_probe(arm, chain, q0, control_dt, measured.shape[0]) - measured).ravel()
        return (probe_response(AnalyticPlant(arm, control_dt), q0) - measured).ravel()

    fit = least_squares(residual, x0, bounds=(lo, hi), x_scale=[v for u in parts for v in u.scale],
                        diff_step=1e-3, xtol=1e-10)
    return fit.x, float(np.sqrt(np.mean(fit.fun**2)))


def adapted(spec):
    """(the spec with ``feedforward_arm`` identified and ``adapt`` done, the record): the probe
    on the spec's evaluation plant, the estimate in the flexible inverse's model (its modes
    and basis, or its hinge chain), and what it took (kg, a factor on EI, m or rad, s). The
    probe runs open loop, so the estimate does not depend on the run's controller: runs that
    differ only in it share one identification in a process (its record, ``compute_s``
    included, is the first run's)."""
    arm, record = _identification(replace(spec, controller="ff", ilc_trials=0))
    return replace(spec, adapt=None, feedforward_arm=tuple(arm.items())), dict(record)


@functools.lru_cache(maxsize=64)
def _identification(spec) -> tuple[dict, dict]:
    """(the identified arm overrides, the record) of :func:`adapted`, once per plant and
    model (cached)."""
    from flexarm_mj.controllers.builtin import feedforward_params
    from flexarm_mj.simulation.runs import make_plant, start_state

    t = time.perf_counter()
    q0 = start_state(spec)[1]
    model = feedforward_params(spec.design, spec.feedforward_modes, spec.feedforward_basis)
    measured = probe_response(make_plant(spec), q0)
    values, residual = estimate(spec.adapt, measured, model, q0, spec.control_dt, spec.feedforward_chain)
    arm = identified_arm(spec.adapt, model, values)
    truth = spec.evaluation_params
    record = {"identified": dict(zip(unknown_names(spec.adapt), map(float, values))), "feedforward_arm": arm,
              "plant": {"payload_mass": truth.payload_mass, "link1.EI": truth.link1.EI, "link2.EI": truth.link2.EI,
                        "hub1_inertia": truth.hub1_inertia, "hub2_inertia": truth.hub2_inertia},
              "residual_rms": residual, "compute_s": time.perf_counter() - t,
              "probe": {"torque_Nm": list(PROBE_TORQUE_NM), "period_s": PROBE_PERIOD_S, "record_s": PROBE_RECORD_S}}
    return arm, record
