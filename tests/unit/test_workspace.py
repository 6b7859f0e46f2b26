"""Reachable tip directions (tdcr_sys.workspace): every reported configuration is verified by
the forward kinematics, and the unreachable cases are ones known from geometry."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tdcr_sys import orientation
from tdcr_sys.errors import ParameterError, UnreachableError
from tdcr_sys.robot import Robot
from tdcr_sys.workspace import direction_workspace, reach_direction

ROBOT = Robot()
POINT = (50.0, 0.0, 90.0)


@pytest.fixture(scope="module")
def coarse():
    c = np.array([0.0, 0.0, 250.0])
    return direction_workspace(ROBOT, POINT, step_deg=30.0, marks=[("target", c - POINT)])


def test_reached_directions_are_verified_by_forward_kinematics(coarse):
    assert coarse.reachable.shape == (6, 12)
    assert coarse.reachable.sum() > 30
    for i, j in zip(*np.nonzero(coarse.reachable)):
        psi = coarse.configurations[i, j]
        pol, az = np.radians(coarse.polar_deg[i]), np.radians(coarse.azimuth_deg[j])
        d = [math.sin(pol) * math.cos(az), math.sin(pol) * math.sin(az), math.cos(pol)]
        assert np.abs(ROBOT.tip(psi) - POINT).max() < 1e-6
        assert np.abs(orientation.tip_direction(ROBOT, psi) - d).max() < 1e-6
        assert np.all(psi[0::2] >= 0.0) and np.all(psi[0::2] <= ROBOT.theta_max)
    assert np.isnan(coarse.configurations[~coarse.reachable]).all()


def test_the_straight_tip_has_one_direction_only():
    """At full reach the robot is straight: +z is its only direction, no grid cell is reached."""
    ws = direction_workspace(ROBOT, (0.0, 0.0, 150.0), step_deg=45.0, starts=2)
    assert not ws.reachable.any() and ws.fraction == 0.0
    assert reach_direction(ROBOT, (0.0, 0.0, 150.0), (0.0, 0.0, 1.0)) is not None
    assert reach_direction(ROBOT, (0.0, 0.0, 150.0), (0.1, 0.0, 1.0), starts=3) is None


def test_a_bending_limit_shrinks_the_directions():
    """Bending at most 0.5 rad per segment, the tip direction is within 1.5 rad of +z."""
    robot = Robot(theta_max=0.5)
    point = robot.tip([0.3, 0.2, 0.3, 0.2, 0.3, 0.2])
    ws = direction_workspace(robot, point, step_deg=30.0, starts=3)
    assert ws.reachable.any()
    assert not ws.reachable[ws.polar_deg > math.degrees(1.5)].any()


def test_result_protocol(coarse, tmp_path):
    doc = coarse.to_dict()
    json.dumps(doc)
    assert doc["reachable_fraction"] == pytest.approx(coarse.fraction)
    assert 0.0 < coarse.fraction <= 1.0
    assert "of 72 grid directions" in coarse.report()
    assert list(coarse.figures()) == ["direction_workspace"]
    files = coarse.save(tmp_path, formats="png,svg", dpi=60)
    assert sorted(f.name for f in files) == ["direction_workspace.png", "direction_workspace.svg"]


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: direction_workspace(ROBOT, (0.0, 0.0, 151.0)), UnreachableError, "beyond"),
        (lambda: direction_workspace(ROBOT, POINT, step_deg=7.0), ParameterError, "divide 180"),
        (lambda: direction_workspace(ROBOT, POINT, step_deg=0.0), ParameterError, "step_deg"),
        (lambda: reach_direction(ROBOT, POINT, (0.0, 0.0, 0.0)), ParameterError, "not be zero"),
        (lambda: reach_direction(ROBOT, (0.0, math.nan, 1.0), (0, 0, 1)), ParameterError, "finite"),
    ],
)
def test_bad_input_is_refused(call, error, match):
    with pytest.raises(error, match=match):
        call()
