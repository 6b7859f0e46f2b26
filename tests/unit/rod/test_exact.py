"""The rod against closed-form beam theory: tendon-pulled and moment-loaded arcs.

Without gravity or tip load, one tendon of tension F bends its segment(s)
into a circular arc of curvature ``F d / (E I)`` with axial strain
``-F / (E A)`` (the tendon runs parallel to the backbone, so the rod
carries the moment ``F d`` and the force ``F`` everywhere); a pure tip
moment ``M`` about an axis of the base frame bends the rod into an arc of
curvature ``M / (E I)``, and one about the backbone twists it by
``M S / (G J)``.  Every expected value is written out here from those
formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, statics

TWO_PI = 2.0 * math.pi


def _robot(lengths, d, gamma0):
    n = len(lengths)
    holes = [[gamma0 + k * 0.3 + j * TWO_PI / 3 for j in range(3)] for k in range(n)]
    return Robot(segment_lengths=lengths, d=d, disc_radius=1.25 * d, hole_angles=holes)


def _stiff(model):
    e = model.youngs_modulus * 1e3
    g = e / (2 * (1 + model.poisson))
    r = model.backbone_radius
    return e * math.pi * r**4 / 4, e * math.pi * r * r, g * math.pi * r**4 / 2


def _rot(axis, angle):
    """Rotation about a unit axis by an angle (Rodrigues, written out)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _arc(direction, kappa, length, stretch):
    """End position and rotation of an arc bending towards ``direction`` (unit, in x-y)."""
    theta = kappa * length
    radius = stretch / kappa
    pos = radius * ((1 - math.cos(theta)) * direction + math.sin(theta) * np.array([0, 0, 1.0]))
    axis = np.cross([0, 0, 1.0], direction)
    return pos, _rot(axis, theta)


@pytest.mark.parametrize(
    "lengths, d, gamma0, tendon, tension, e_gpa, radius",
    [
        ((50.0,), 4.0, 0.0, 0, 2.0, 54.0, 0.5),
        ((50.0,), 4.0, 0.4, 1, 7.5, 54.0, 0.5),
        ((80.0,), 6.0, -1.0, 2, 0.3, 30.0, 0.35),
        ((200.0,), 10.0, math.pi / 2, 0, 3.0, 54.0, 0.7),
        ((50.0, 50.0, 50.0), 4.0, 0.2, 4, 5.0, 54.0, 0.5),  # segment 2's: bends 1 and 2
        ((40.0, 60.0), 5.0, 1.1, 0, 4.0, 70.0, 0.6),  # segment 1's: segment 2 straight
    ],
)
def test_one_tendon_gives_an_arc_of_curvature_F_d_over_EI(
    lengths, d, gamma0, tendon, tension, e_gpa, radius
):
    model = RodModel(robot=_robot(lengths, d, gamma0), youngs_modulus=e_gpa, backbone_radius=radius)
    tau = np.zeros(model.n_tendons)
    tau[tendon] = tension
    res = statics(tensions=tau, model=model)
    ei, ea, _ = _stiff(model)
    kappa = tension * d / ei
    stretch = 1.0 - tension / ea
    gamma = model.robot.gamma.ravel()[tendon]
    direction = np.array([math.cos(gamma), math.sin(gamma), 0.0])
    bent = sum(lengths[: tendon // 3 + 1])
    pos, rot = _arc(direction, kappa, bent, stretch)
    rest = sum(lengths) - bent
    tip = pos + rot @ np.array([0.0, 0.0, rest])
    total = sum(lengths)
    assert np.max(np.abs(res.tip_mm - tip)) < 1e-11 * total
    assert np.max(np.abs(res.tip_rotation - rot)) < 1e-11
    # the strains along the bent part are the arc's, exactly
    bb = res.sample(np.linspace(0.0, bent, 23))
    u = kappa * np.cross([0, 0, 1.0], direction)
    assert np.max(np.abs(bb["strains"][:, 3:] - u)) < 1e-12 * kappa + 1e-15
    assert np.max(np.abs(bb["strains"][:, :3] - [0, 0, stretch])) < 1e-14
    # every backbone sample of the bent part lies on the arc's circle
    centre = (stretch / kappa) * direction
    dist = np.linalg.norm(bb["positions"] - centre, axis=1)
    assert np.max(np.abs(dist - stretch / kappa)) < 1e-11 * total
    # and the axial force is the tension (tendon parallel to the backbone)
    axial = np.einsum("si,si->s", bb["force"], bb["rotations"][:, :, 2])
    assert np.max(np.abs(axial + tension)) < 1e-10 * tension


@pytest.mark.parametrize(
    "lengths, axis, moment",
    [
        ((50.0, 50.0, 50.0), (1.0, 0.0, 0.0), 40.0),
        ((50.0, 50.0, 50.0), (0.0, 1.0, 0.0), -25.0),
        ((120.0,), (math.cos(0.7), math.sin(0.7), 0.0), 10.0),
        ((200.0, 200.0), (0.0, -1.0, 0.0), 60.0),
    ],
)
def test_a_pure_tip_moment_gives_an_arc_of_curvature_M_over_EI(lengths, axis, moment):
    model = RodModel(robot=_robot(lengths, 4.0, 0.0))
    axis = np.array(axis)
    res = statics(tensions=np.zeros(model.n_tendons), model=model, tip_moment=moment * axis)
    ei, _, _ = _stiff(model)
    kappa = abs(moment) / ei
    # bending about +axis by a positive moment turns e3 towards axis x e3
    direction = np.cross(np.sign(moment) * axis, [0, 0, 1.0])
    total = sum(lengths)
    pos, rot = _arc(direction / np.linalg.norm(direction), kappa, total, 1.0)
    assert np.max(np.abs(res.tip_mm - pos)) < 1e-9 * total
    assert np.max(np.abs(res.tip_rotation - rot)) < 1e-9
    bb = res.sample(np.linspace(0.0, total, 31))
    local = np.einsum("sji,j->si", bb["rotations"], moment * axis) / ei
    assert np.max(np.abs(bb["strains"][:, 3:5] - local[:, :2])) < 1e-8 * kappa


def test_a_moment_about_the_backbone_twists_it_by_M_S_over_GJ():
    model = RodModel()
    res = statics(tensions=np.zeros(9), model=model, tip_moment=(0.0, 0.0, 3.0))
    _, _, gj = _stiff(model)
    twist = 3.0 * model.total_length / gj
    assert np.max(np.abs(res.tip_mm - [0, 0, model.total_length])) < 1e-9
    assert np.max(np.abs(res.tip_rotation - _rot(np.array([0, 0, 1.0]), twist))) < 1e-10
