"""The C∞ speed profile ("gevrey"): a transition with every derivative zero at both ends,
and what it does for the flexible inverse's end-of-move torque pulse."""

import numpy as np
import pytest

from flexarm_mj.model.trajectory import TipLine


def test_the_transition_goes_from_rest_to_rest_with_continuous_derivatives():
    line = TipLine(speed_profile="gevrey")
    T = line.duration
    t = np.linspace(-0.2, T + 0.2, 40001)
    s, sd, sdd = line.profile(t)
    h = t[1] - t[0]
    assert s[0] == 0.0 and s[-1] == 1.0 and sd.min() >= 0.0
    assert sd.max() == pytest.approx(2.0 / T, rel=1e-6)  # φ'(½) = ¼ · 8
    np.testing.assert_allclose(np.gradient(s, h), sd, atol=1e-7)  # the closed forms are each other's derivatives
    np.testing.assert_allclose(np.gradient(sd, h), sdd, atol=1e-6)
    jerk = np.gradient(sdd, h)
    near_ends = (np.abs(t) < 0.02) | (np.abs(t - T) < 0.02)
    assert np.abs(jerk[near_ends]).max() < 1e-6 < np.abs(jerk).max()  # the bell's jerk jumps there; this one's is flat
    smooth = TipLine().profile(t)[2]
    assert np.abs(np.gradient(smooth, h)[near_ends]).max() > 0.1


@pytest.mark.long
@pytest.mark.parametrize("modes", [1, 2, 3, 4])
def test_the_flexible_inverse_of_the_cinf_move_needs_no_end_pulse(modes):
    """Issue target: the flexible feed-forward's peak torque within 1.5× the rigid arm's for
    1-4 modes per link (measured 0.67-0.72×; with the default bell 0.68× for one mode and
    10-88× for two to four)."""
    from flexarm_mj.model.inversion import flexible_nominal
    from flexarm_mj.model.params import seed_params
    from flexarm_mj.model.trajectory import reference_motion

    line = TipLine(speed_profile="gevrey")
    rigid = np.abs(reference_motion(seed_params(), line).sample(np.linspace(0, line.duration, 4001))["u"]).max()
    flexible = np.abs(flexible_nominal(seed_params(modes), line, 1e-3).u_grid).max()
    assert flexible <= 1.5 * rigid
