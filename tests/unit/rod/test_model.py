"""RodModel: validation, material, geometry, masses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, RodSolver


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"youngs_modulus": 0.0}, "youngs_modulus"),
        ({"youngs_modulus": -54.0}, "youngs_modulus"),
        ({"youngs_modulus": math.nan}, "youngs_modulus"),
        ({"youngs_modulus": "54"}, "youngs_modulus"),
        ({"backbone_radius": 0.0}, "backbone_radius"),
        ({"backbone_radius": -0.5}, "backbone_radius"),
        ({"backbone_radius": 4.0}, "backbone_radius"),  # not thinner than the hole circle
        ({"poisson": 0.6}, "poisson"),
        ({"poisson": -1.0}, "poisson"),
        ({"discs_per_segment": 0}, "discs_per_segment"),
        ({"discs_per_segment": 2.5}, "discs_per_segment"),
        ({"backbone_density": -1.0}, "backbone_density"),
        ({"disc_mass": -0.1}, "disc_mass"),
        ({"tendon_stiffness": 0.0}, "tendon_stiffness"),
        ({"tendon_stiffness": -3.0}, "tendon_stiffness"),
        ({"tendon_model": "lumped"}, "tendon_model"),
        ({"robot": "paper"}, "robot"),
    ],
)
def test_bad_parameters_are_parameter_errors_naming_them(kwargs, name):
    with pytest.raises(ParameterError) as err:
        RodModel(**kwargs)
    assert err.value.name == name
    assert "\n" not in str(err.value)


def test_stiffness_follows_the_solid_round_rod():
    m = RodModel(youngs_modulus=60.0, poisson=0.25, backbone_radius=0.6)
    kse, kbt = m.stiffness()
    e, g = 60e3, 60e3 / 2.5
    area, inertia = math.pi * 0.36, math.pi * 0.6**4 / 4
    assert np.allclose(kse, [g * area, g * area, e * area], rtol=1e-15)
    assert np.allclose(kbt, [e * inertia, e * inertia, 2 * g * inertia], rtol=1e-15)
    assert m.shear_modulus == pytest.approx(g, rel=1e-15)


def test_geometry_of_the_papers_robot():
    m = RodModel()
    assert np.array_equal(m.straight_lengths(), [50.0] * 3 + [100.0] * 3 + [150.0] * 3)
    assert np.array_equal(m.tendon_segments(), [0, 0, 0, 1, 1, 1, 2, 2, 2])
    gamma = Robot().gamma.ravel()
    holes = m.holes()
    assert np.allclose(holes[:, 0], 4.0 * np.cos(gamma)) and np.allclose(holes[:, 2], 0.0)
    s = m.disc_arc_lengths()
    assert len(s) == 31 and s[0] == 0.0 and s[-1] == 150.0
    assert np.allclose(np.diff(s), 5.0)


def test_mass_per_length_spreads_the_discs_over_their_segment():
    m = RodModel(
        robot=Robot(segment_lengths=(40.0, 80.0)),
        backbone_density=6000.0,
        disc_mass=0.5,
        discs_per_segment=8,
        backbone_radius=0.5,
    )
    rod = 6000.0 * 1e-9 * math.pi * 0.25
    assert np.allclose(m.mass_per_length(), [rod + 8 * 0.5e-3 / 40.0, rod + 8 * 0.5e-3 / 80.0])


def test_as_dict_is_json_and_names_the_robot():
    m = RodModel(tendon_stiffness=1234.0)
    d = json.loads(json.dumps(m.as_dict()))
    assert d["robot"] == Robot().as_dict()
    assert d["tendon_stiffness_N"] == 1234.0
    assert RodModel().as_dict()["tendon_stiffness_N"] is None


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"steps_per_segment": 12, "intervals_per_segment": 8}, "steps_per_segment"),
        ({"intervals_per_segment": 0}, "intervals_per_segment"),
        ({"steps_per_segment": 0}, "steps_per_segment"),
        ({"intervals_per_segment": 0}, "intervals_per_segment"),
        ({"tol": -1.0}, "tol"),
        ({"max_iter": 0}, "max_iter"),
    ],
)
def test_bad_solver_options_are_parameter_errors(kwargs, name):
    with pytest.raises(ParameterError) as err:
        RodSolver(**kwargs)
    assert err.value.name == name


def test_intervals_follow_the_steps_when_not_given():
    assert RodSolver().intervals_per_segment == 8
    assert RodSolver(steps_per_segment=20).intervals_per_segment == 5
    assert RodSolver(steps_per_segment=7).intervals_per_segment == 7


def test_the_discrete_model_needs_whole_steps_per_piece():
    with pytest.raises(ParameterError, match="discs per segment"):
        RodSolver(RodModel(tendon_model="discrete"), steps_per_segment=15)
    assert RodSolver(RodModel(tendon_model="discrete")).steps_per_segment == 20
