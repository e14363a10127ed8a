"""One run from one description: plant and controller at the run's period, protocols checked
before work, exact and tabulated gains, designs cached by what they depend on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexarm_mj
from flexarm_mj import (
    DesignSpec,
    ParameterError,
    RunSpec,
    run_loop,
    simulate,
)
from flexarm_mj.controllers import controller_bank

ROOT = Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------- one run description
def test_controller_and_plant_with_different_periods_cannot_run():
    from flexarm_mj.plants import AnalyticPlant

    bank = controller_bank(DesignSpec(), 1e-3)
    plant = AnalyticPlant(flexarm_mj.seed_params(), control_dt=2e-3)
    with pytest.raises(ParameterError, match=r"controller control_dt = 0.001 s differs from the plant's "
                                             r"control_dt = 0.002 s"):
        run_loop(plant, bank.feedback("scheduled"), 1.0)


def test_a_run_builds_plant_and_controller_at_its_own_period():
    res = simulate(RunSpec(control_dt=2e-3, settle=0.0, design=DesignSpec(line=flexarm_mj.TipLine(duration=1.0))))
    assert np.allclose(np.diff(res.t), 2e-3) and res.meta["run"]["control_dt_s"] == 2e-3


def test_protocol_violations_are_refused_before_work():
    from flexarm_mj.plants import AnalyticPlant

    plant = AnalyticPlant(flexarm_mj.seed_params())
    with pytest.raises(ParameterError, match=r"does not implement the Controller protocol \(missing: control_dt"):
        run_loop(plant, lambda t, s: np.zeros(2), 0.1)


@pytest.mark.long
def test_exact_gains_track_the_default_move_to_its_end():
    exact = simulate(RunSpec(plant="model8", controller="scheduled", table=0))
    tab = simulate(RunSpec(plant="model8", controller="scheduled"))
    assert exact.stable and exact.t[-1] == pytest.approx(exact.meta["run"]["settle_s"] + 4.0)
    a, b = exact.metrics()["rms_tip_error_m"], tab.metrics()["rms_tip_error_m"]
    assert a == pytest.approx(b, rel=1e-3)


@pytest.mark.parametrize("design", ["robust", "paper"])
def test_exact_and_tabulated_gains_agree_over_the_whole_domain(design):
    """README: the 401-point table matches the exact law to 1e-3 (relative, 2-norm) for the
    continuously scheduled schemes everywhere between its nodes."""
    spec = DesignSpec() if design == "robust" else flexarm_mj.paper_spec()
    bank = controller_bank(spec)
    for name in ("scheduled", "naive"):
        err = bank.schedule(name).table_error()
        assert max(err.values()) < 1e-3, (name, err)
    d = bank.design
    s = bank.schedule("scheduled")
    outside = d.domain.hi + 0.01  # a measured θ2 beyond the path's end: both paths clamp alike
    for a, b in zip(s(outside), s.exact(outside)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_the_exact_path_keeps_the_last_theta2s_matrices_read_only():
    from flexarm_mj.controllers.runtime import DiscreteSchedule

    bank = controller_bank(DesignSpec())
    s = DiscreteSchedule(bank.scheduler("scheduled"), bank.design.W1_matrices, 1e-3, table=0, W2=bank.design.W2)
    hi = s.domain.hi
    first = s.exact(hi + 0.1)  # clamped to the domain's end: the same θ2 as the next call
    assert s.exact(hi) is first and not any(a.flags.writeable for a in first)
    fresh = DiscreteSchedule(bank.scheduler("scheduled"), bank.design.W1_matrices, 1e-3, table=0, W2=bank.design.W2)
    for a, b in zip(s.exact(s.domain.lo), fresh.exact(s.domain.lo)):  # another θ2: computed, not kept
        np.testing.assert_array_equal(a, b)


def test_designs_are_cached_by_what_they_depend_on():
    a = controller_bank(DesignSpec(), 1e-3, 401)
    assert controller_bank(DesignSpec(), 1e-3, 401) is a
    assert controller_bank(DesignSpec(), 2e-3, 401) is not a
    assert controller_bank(DesignSpec(), 2e-3, 401).design is a.design  # same design, other period
