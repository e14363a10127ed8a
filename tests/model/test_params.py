import math

import pytest

from flexarm_mj.model.params import ArmParams, LinkParams, seed_params


def test_seed_params_link_data_from_paper():
    p = seed_params()
    for link in p.links:
        assert (link.length, link.EI, link.rho, link.area) == (1.0, 1.4, 0.15, 6e-5)
    assert p.n_modes == 1 and seed_params(2).n_modes == 2


@pytest.mark.parametrize("field,value", [("length", 0.0), ("EI", -1.0), ("rho", math.nan), ("area", 0)])
def test_link_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        LinkParams(**{field: value})


@pytest.mark.parametrize("field,value", [("hub1_inertia", -0.1), ("elbow_mass", -1.0),
                                         ("payload_mass", math.inf), ("damping_ratio", 1.5)])
def test_arm_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        ArmParams(**{field: value})


@pytest.mark.parametrize("n", [0, 9, 1.5, True])
def test_mode_count_range(n):
    with pytest.raises(ValueError, match=r"n_modes.*1\.\.8"):
        ArmParams(n_modes=n)


def test_roundtrip_dict_and_unknown_field():
    p = seed_params(2, payload_mass=0.3)
    assert ArmParams.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="unknown"):
        ArmParams.from_dict({"payload": 1.0})


def test_frozen():
    p = seed_params()
    with pytest.raises(AttributeError):
        p.n_modes = 2
