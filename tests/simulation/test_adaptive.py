"""The adaptive feed-forward: the payload estimator where the true payload is known, and the
run description that carries the estimate."""

from dataclasses import replace

import numpy as np
import pytest

from flexarm_mj.errors import ParameterError
from flexarm_mj.model.params import seed_params
from flexarm_mj.plants.analytic import AnalyticPlant
from flexarm_mj.simulation.adaptive import estimate, probe_response
from flexarm_mj.simulation.runs import RunSpec, nominal, simulate


@pytest.mark.parametrize("true_kg", [0.03, 0.1, 0.25])
def test_the_estimator_recovers_a_known_payload_on_the_model(true_kg):
    """The plant is the model with another payload: the output-error estimate is the true
    mass (to the search's 0.1 g), with a residual at the integrator's round-off."""
    model = seed_params()
    q0 = np.zeros(4)
    q0[:2] = (0.3, -1.2)
    measured = probe_response(AnalyticPlant(replace(model, payload_mass=true_kg)), q0)
    (m_hat,), residual = estimate("payload", measured, model, q0, 1e-3)
    assert m_hat == pytest.approx(true_kg, abs=2e-4)
    assert residual < 1e-5


def test_the_estimator_recovers_a_known_payload_and_stiffness_on_the_model():
    """The plant is the model with another payload and 1.25 x its EI on both links: the
    two-parameter fit returns both."""
    model = seed_params()
    q0 = np.zeros(4)
    q0[:2] = (0.3, -1.2)
    plant = model.with_overrides({"payload_mass": 0.17, "link1.EI": 1.25 * 1.4, "link2.EI": 1.25 * 1.4})
    (m_hat, k_hat), residual = estimate("payload+EI", probe_response(AnalyticPlant(plant), q0), model, q0, 1e-3)
    assert m_hat == pytest.approx(0.17, abs=2e-4) and k_hat == pytest.approx(1.25, abs=1e-3)


def test_the_probe_cost_is_unimodal_in_the_payload():
    """What a local search from the model's payload relies on: on a grid over the bound, the
    output error falls to the true mass and rises after it."""
    model = seed_params()
    q0 = np.zeros(4)
    q0[:2] = (0.3, -1.2)
    measured = probe_response(AnalyticPlant(replace(model, payload_mass=0.15)), q0)
    grid = np.linspace(0.0, 1.0, 21)
    cost = [np.mean((probe_response(AnalyticPlant(replace(model, payload_mass=m)), q0) - measured) ** 2) for m in grid]
    i = int(np.argmin(cost))
    assert grid[i] == pytest.approx(0.15, abs=0.05)
    assert all(np.diff(cost[: i + 1]) < 0) and all(np.diff(cost[i:]) > 0)


def test_adapt_and_the_feedforward_payload_are_checked_where_they_enter():
    with pytest.raises(ParameterError, match="feedforward='flexible'"):
        RunSpec(adapt="payload")
    with pytest.raises(ParameterError, match="RunSpec.adapt"):
        RunSpec(feedforward="flexible", adapt="stiffness")
    with pytest.raises(ParameterError, match=r"RunSpec.feedforward_arm: ArmParams.payload_mass"):
        RunSpec(feedforward="flexible", feedforward_arm=(("payload_mass", -0.1),))
    with pytest.raises(ParameterError, match=r"RunSpec.feedforward_arm: unknown arm parameter 'bogus'"):
        RunSpec(feedforward="flexible", feedforward_arm=(("bogus", 1.0),))
    with pytest.raises(ParameterError, match=r"RunSpec.feedforward_arm must be \(name, value\) pairs"):
        RunSpec(feedforward="flexible", feedforward_arm=(0.2,))
    assert "adapt" not in RunSpec().to_dict() and "feedforward_arm" not in RunSpec().to_dict()


def test_the_feedforward_payload_is_the_inverses_model():
    """A heavier payload in the inverse's model asks more elbow torque; the run starts from the
    same configuration."""
    light = nominal(RunSpec(feedforward="flexible"))
    heavy = nominal(RunSpec(feedforward="flexible", feedforward_arm=(("payload_mass", 0.2),)))
    assert np.abs(heavy.u_grid[:, 1]).max() > 1.3 * np.abs(light.u_grid[:, 1]).max()
    assert heavy.params.payload_mass == 0.2


def test_an_adapted_run_on_the_model_with_another_payload_tracks_as_if_it_knew_it():
    """The design model as the plant, with twice the payload: the adapted feed-forward alone
    tracks to the inverse's own accuracy (below 0.1 mm), where the unadapted one is hundreds
    of times worse; the record keeps the estimate and the requested run."""
    base = RunSpec(plant="model8", controller="ff", feedforward="flexible", feedforward_chain=0, adapt=None, settle=0.5)
    base = replace(base, plant_params=base.design.params.with_overrides({"payload_mass": 0.2}))
    plain = simulate(base).metrics()["rms_tip_error_m"]
    res = simulate(replace(base, adapt="payload"))
    assert res.meta["adapt"]["identified"]["payload"] == pytest.approx(0.2, abs=2e-4)
    assert res.meta["run"]["adapt"] == "payload"
    assert res.metrics()["rms_tip_error_m"] < 1e-4 < 1e-2 * plain


def test_the_estimator_recovers_known_hub_inertias_with_the_payload_and_stiffness():
    """The plant is the model with another payload, EI and hub inertias: the four-value fit
    returns them (hub factors to 1 %)."""
    model = seed_params()
    q0 = np.zeros(4)
    q0[:2] = (0.3, -1.2)
    plant = model.with_overrides({"payload_mass": 0.07, "link1.EI": 0.85 * 1.4, "link2.EI": 0.85 * 1.4,
                                  "hub1_inertia": 1.25 * model.hub1_inertia, "hub2_inertia": 0.8 * model.hub2_inertia})
    values, _ = estimate("payload+EI+hubs", probe_response(AnalyticPlant(plant), q0), model, q0, 1e-3)
    np.testing.assert_allclose(values, [0.07, 0.85, 1.25, 0.8], rtol=1e-2)
