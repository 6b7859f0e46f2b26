"""The tip orientation of tdcr_sys.orientation against independent references.

The angular Jacobian against central finite differences on SO(3),
``log(R(psi + h e_i) R(psi - h e_i)^T) / (2 h)`` with scipy's logarithm; the
direction Jacobian against finite differences of the direction; the tip
rotation against the product of scipy's elementary rotations
``Rz(phi) Ry(theta) Rz(-phi)``; the small columns near ``theta = 0`` against
a high-precision ``decimal`` evaluation.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys import orientation
from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot

ROBOTS = {
    "paper": Robot(),
    "two_segments": Robot(segment_lengths=(40.0, 70.0), d=3.0, disc_radius=4.0),
    "four_segments": Robot(segment_lengths=(30.0, 45.0, 35.0, 60.0), tendons_per_segment=4),
}
H = 1e-5


def configurations(robot, n=50, seed=7):
    """50 random configurations; the first ones straight, then 1e-9 and 1e-6 rad off straight,
    then single straight segments."""
    rng = np.random.default_rng(seed)
    psi = rng.uniform(-math.pi, math.pi, (n, robot.n_config))
    psi[:, 0::2] = rng.uniform(-3.0, 3.0, (n, robot.n_segments))
    psi[0:4, 0::2] = 0.0
    psi[4:8, 0::2] = 1e-9 * rng.choice([-1.0, 1.0], (4, robot.n_segments))
    psi[8:12, 0::2] = 1e-6 * rng.choice([-1.0, 1.0], (4, robot.n_segments))
    for k in range(robot.n_segments):
        psi[12 + k, 2 * k] = 0.0
    return psi


def reference_rotation(robot, psi):
    """R_0^n as a product of scipy's Rz(phi) Ry(theta) Rz(-phi)."""
    rot = Rotation.identity()
    for k in range(robot.n_segments):
        theta, phi = psi[2 * k], psi[2 * k + 1]
        rot = rot * Rotation.from_euler("ZYZ", [phi, theta, -phi])
    return rot.as_matrix()


@pytest.mark.parametrize("name", list(ROBOTS))
def test_angular_jacobian_equals_finite_differences_on_so3(name):
    robot = ROBOTS[name]
    worst = 0.0
    for psi in configurations(robot):
        jac = orientation.angular_jacobian(robot, psi)
        fd = np.empty_like(jac)
        for i in range(robot.n_config):
            step = np.zeros(robot.n_config)
            step[i] = H
            up = orientation.tip_rotation(robot, psi + step)
            down = orientation.tip_rotation(robot, psi - step)
            fd[:, i] = Rotation.from_matrix(up @ down.T).as_rotvec() / (2.0 * H)
        worst = max(worst, float(np.abs(jac - fd).max()))
    assert worst < 1e-7


@pytest.mark.parametrize("name", list(ROBOTS))
def test_direction_jacobian_equals_finite_differences(name):
    robot = ROBOTS[name]
    for psi in configurations(robot):
        jac = orientation.direction_jacobian(robot, psi)
        d = orientation.tip_direction(robot, psi)
        assert np.abs(d @ jac).max() < 1e-14  # a unit vector stays one
        for i in range(robot.n_config):
            step = np.zeros(robot.n_config)
            step[i] = H
            fd = (
                orientation.tip_direction(robot, psi + step)
                - orientation.tip_direction(robot, psi - step)
            ) / (2.0 * H)
            assert np.abs(jac[:, i] - fd).max() < 1e-7


@pytest.mark.parametrize("name", list(ROBOTS))
def test_tip_rotation_is_the_product_of_the_segment_rotations(name):
    robot = ROBOTS[name]
    for psi in configurations(robot):
        rot = orientation.tip_rotation(robot, psi)
        assert np.abs(rot - reference_rotation(robot, psi)).max() < 1e-13
        assert np.array_equal(rot, robot.forward(psi)[:3, :3])  # one chain, one answer
        assert np.array_equal(orientation.tip_direction(robot, psi), rot[:, 2])
        r, tip, jac, ang = orientation.pose_and_jacobians(robot, psi)
        assert np.array_equal(r, rot) and np.array_equal(tip, robot.tip(psi))
        assert np.array_equal(jac, robot.task_jacobian(psi))
        assert np.array_equal(ang, orientation.angular_jacobian(robot, psi))


def test_straight_pose_exactly():
    robot = ROBOTS["paper"]
    jac = orientation.angular_jacobian(robot, np.zeros(6))
    # turning the plane of a straight segment turns nothing
    assert np.array_equal(jac[:, 1::2], np.zeros((3, 3)))
    # bending segment k at phi = 0 turns the tip about +y
    assert np.array_equal(jac[:, 0::2], np.array([[0.0] * 3, [1.0] * 3, [0.0] * 3]))
    assert np.array_equal(orientation.tip_direction(robot, np.zeros(6)), [0.0, 0.0, 1.0])


def test_small_columns_near_straight_are_exact_to_the_last_digits():
    """The phi column of a nearly straight single segment, (-cos phi sin t, -sin phi sin t,
    1 - cos t), against decimal arithmetic: 1 - cos t written literally would lose every digit."""
    robot = Robot(segment_lengths=(50.0,))
    for t in (1e-12, 1e-9, 1e-6, 1e-3, 0.00999, 0.0101):
        phi = 0.7
        col = orientation.angular_jacobian(robot, [t, phi])[:, 1]
        with localcontext() as ctx:
            ctx.prec = 50
            x = Decimal(t)
            # Taylor series, far beyond double precision for |t| < 0.02
            sin_t = sum((-1) ** k * x ** (2 * k + 1) / math.factorial(2 * k + 1) for k in range(12))
            vc = sum((-1) ** (k + 1) * x ** (2 * k) / math.factorial(2 * k) for k in range(1, 12))
            expected = [
                -Decimal(math.cos(phi)) * sin_t,
                -Decimal(math.sin(phi)) * sin_t,
                vc,
            ]
        for got, want in zip(col, expected):
            assert abs(Decimal(got) - want) <= Decimal(4e-16) * abs(want)


def test_bad_configuration_is_refused():
    robot = ROBOTS["paper"]
    for fn in (
        orientation.tip_rotation,
        orientation.angular_jacobian,
        orientation.direction_jacobian,
        orientation.pose_and_jacobians,
    ):
        with pytest.raises(ParameterError, match="psi"):
            fn(robot, [0.1] * 5)
        with pytest.raises(ParameterError, match="psi"):
            fn(robot, [0.1] * 5 + [math.nan])
