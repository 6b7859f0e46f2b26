"""Desired orientations along a path (tdcr_sys.orientation_paths) and the orientation scenarios.

Every angular velocity is checked against central finite differences of the
orientation it belongs to (on SO(3) with scipy's logarithm for rotations,
``d' = w x d`` for directions); the scenarios' targets against the
numerical reachability search of tdcr_sys.workspace.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys.errors import ParameterError
from tdcr_sys.orientation_paths import (
    DEFAULT_POINTING_TARGET,
    OrientedWaypoints,
    PointAt,
    TurningPose,
    read_trajectory_csv,
)
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import (
    ORIENTATION_SCENARIOS,
    SCENARIOS,
    Circle,
    Spiral,
    WaypointTrajectory,
    get_scenario,
)
from tdcr_sys.workspace import pointing_target, reach_direction

H = 1e-6
TIMES = np.linspace(0.05, 29.5, 23)


def check_direction_rate(traj, times, tol=1e-7):
    """d' (central differences) = w x d, |d| = 1 and w . d = 0 at every time."""
    for t in times:
        d = np.array(traj.direction(t))
        w = np.array(traj.angular_velocity(t))
        fd = (np.array(traj.direction(t + H)) - np.array(traj.direction(t - H))) / (2 * H)
        assert abs(np.linalg.norm(d) - 1.0) < 1e-15
        assert np.abs(fd - np.cross(w, d)).max() < tol


def check_rotation_rate(traj, times, tol=1e-7):
    """log(R(t + h) R(t - h)^T) / (2h) = w, in base coordinates."""
    for t in times:
        up, down = np.array(traj.rotation(t + H)), np.array(traj.rotation(t - H))
        fd = Rotation.from_matrix(up @ down.T).as_rotvec() / (2 * H)
        assert np.abs(fd - np.array(traj.angular_velocity(t))).max() < tol
        r = np.array(traj.rotation(t))
        assert np.abs(r @ r.T - np.eye(3)).max() < 1e-14
        assert np.array_equal(r[:, 2], traj.direction(t))


@pytest.mark.parametrize("path", [Circle(), Spiral(), Circle(30.0, 7.0, 120.0)], ids=str)
def test_point_at_points_at_its_target(path):
    traj = PointAt(path, (10.0, -5.0, 260.0))
    for t in TIMES:
        u = np.array(traj.target) - np.array(path.position(t))
        assert np.allclose(traj.direction(t), u / np.linalg.norm(u), atol=1e-15)
        assert traj.position(t) == path.position(t) and traj.velocity(t) == path.velocity(t)
    check_direction_rate(traj, TIMES)
    # no spin about the direction
    assert all(abs(np.dot(traj.angular_velocity(t), traj.direction(t))) < 1e-15 for t in TIMES)


def test_point_at_refuses_a_path_through_its_target():
    traj = PointAt(Circle(), (50.0, 0.0, 90.0))
    with pytest.raises(ParameterError, match="reaches the pointing target"):
        traj.direction(0.0)


def test_turning_pose_is_the_robots_symmetry():
    """Turning every bending plane by a turns the tip frame by Rz(a) R Rz(a)^T."""
    robot = Robot()
    psi = np.array([0.4, 0.3, 2.4, -1.2, 0.9, 2.0])
    r0 = robot.forward(psi)[:3, :3]
    traj = TurningPose(Circle(), r0, 0.37)
    for t in TIMES[:6]:
        turned = psi.copy()
        turned[1::2] += 0.37 * t
        assert np.abs(np.array(traj.rotation(t)) - robot.forward(turned)[:3, :3]).max() < 1e-14
    check_rotation_rate(traj, TIMES)
    check_direction_rate(traj, TIMES)


def test_pose_circle_points_where_the_pointing_circle_does():
    pointing = get_scenario("pointing-circle").trajectory
    pose = get_scenario("pose-circle").trajectory
    for t in TIMES:
        assert np.abs(np.array(pose.direction(t)) - pointing.direction(t)).max() < 1e-15
        assert pose.position(t) == pointing.position(t)
    r0 = np.array(pose.rotation(0.0))
    assert abs(Rotation.from_matrix(r0).as_rotvec()[2]) < 1e-15  # no roll at the start


def test_orientation_scenarios_and_their_targets():
    assert set(ORIENTATION_SCENARIOS) == {"pointing-circle", "pose-circle"}
    assert set(SCENARIOS) == {"circle", "spiral"}  # the paper's list is unchanged
    for name, scen in ORIENTATION_SCENARIOS.items():
        assert get_scenario(name) is scen
        assert scen.pointing_target_mm == DEFAULT_POINTING_TARGET
        assert scen.duration == 30.0 and scen.trajectory.path == Circle()
    assert get_scenario("pointing-circle").trajectory.target == DEFAULT_POINTING_TARGET
    with pytest.raises(ParameterError, match="pointing-circle, pose-circle"):
        get_scenario("square")


def test_the_default_target_is_reachable_along_the_whole_circle():
    """The search keeps the requested target: at 24 points of the circle the tip reaches it
    pointing there (a configuration found and verified by forward kinematics)."""
    robot = Robot()
    times = np.linspace(0.0, 30.0, 24, endpoint=False)
    assert (
        pointing_target(robot, Circle(), DEFAULT_POINTING_TARGET, times) == DEFAULT_POINTING_TARGET
    )
    # the pose circle's frame too, at its start (the rest follows by symmetry)
    pose = get_scenario("pose-circle").trajectory
    psi = reach_direction(robot, pose.position(0.0), pose.direction(0.0))
    assert psi is not None


def test_pointing_target_moves_only_as_far_as_needed():
    """A robot bending at most 2 rad cannot point at (0, 0, 250) from the circle: the search
    moves the target down its vertical to the first that works, within its resolution."""
    robot = Robot(theta_max=2.0)
    times = [0.0]  # the circle is symmetric about the base axis
    c = np.array(DEFAULT_POINTING_TARGET)
    p = np.array(Circle().position(0.0))
    assert reach_direction(robot, p, c - p) is None
    found = np.array(pointing_target(robot, Circle(), c, times, step=10.0, resolution=0.5))
    assert found[:2].tolist() == [0.0, 0.0] and found[2] < c[2]
    assert reach_direction(robot, p, found - p) is not None
    nearer = found + [0.0, 0.0, 0.5]
    assert reach_direction(robot, p, nearer - p) is None


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows))
    return path


def test_csv_with_directions(tmp_path):
    t = np.linspace(0.0, 4.0, 9)
    d = np.c_[np.sin(0.3 * t), 0.2 * np.cos(t), 1.0 + 0 * t]
    rows = np.c_[t, 40 * np.cos(t), 40 * np.sin(t), 90 + 0 * t, d]
    traj = read_trajectory_csv(write_csv(tmp_path / "dirs.csv", "t x y z dx dy dz".split(), rows))
    assert isinstance(traj, OrientedWaypoints) and traj.orientation == "direction"
    assert traj.name == "dirs"
    for i, ti in enumerate(t):
        assert np.allclose(traj.direction(ti), d[i] / np.linalg.norm(d[i]), atol=1e-15)
    check_direction_rate(traj, np.linspace(0.1, 3.9, 17))
    # held before and after, with zero rate
    assert traj.angular_velocity(-1.0) == (0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match="ends at"):
        traj.direction(5.0)
    held = OrientedWaypoints(WaypointTrajectory(t, rows[:, 1:4], end="hold"), directions=d)
    assert np.allclose(held.direction(9.0), d[-1] / np.linalg.norm(d[-1]), atol=1e-15)
    assert held.angular_velocity(9.0) == (0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match="quaternion"):
        traj.rotation(1.0)


def test_csv_with_quaternions(tmp_path):
    t = np.linspace(0.0, 3.0, 7)
    rots = Rotation.from_rotvec(np.c_[0.2 * t, np.sin(t), 0.1 + 0 * t])
    q = rots.as_quat(scalar_first=True)
    rows = np.c_[t, 30 + 0 * t, 10 * t, 100 + 0 * t, 2.0 * q]  # not normalised: fine
    traj = read_trajectory_csv(write_csv(tmp_path / "q.csv", "t x y z qw qx qy qz".split(), rows))
    assert traj.orientation == "rotation"
    for i, ti in enumerate(t):
        assert np.allclose(traj.rotation(ti), rots[i].as_matrix(), atol=1e-12)
    check_rotation_rate(traj, np.linspace(0.1, 2.9, 15), tol=1e-6)
    check_direction_rate(traj, np.linspace(0.1, 2.9, 15), tol=1e-6)
    assert traj.angular_velocity(3.0) == (0.0, 0.0, 0.0)


def test_csv_without_orientation_is_a_plain_waypoint_path(tmp_path):
    rows = [[0, 0, 0, 100], [1, 10, 0, 100]]
    traj = read_trajectory_csv(write_csv(tmp_path / "p.csv", "t x y z".split(), rows))
    assert type(traj) is WaypointTrajectory


@pytest.mark.parametrize(
    "header, rows, match",
    [
        ("t x y z dx dy dz qw qx qy qz", [[0] * 11, [1] * 11], "both direction"),
        ("t x y z dx dy", [[0, 0, 0, 90, 0, 1], [1, 0, 0, 90, 0, 1]], "each of dx, dy, dz"),
        ("t x y z dx dy dz", [[0, 0, 0, 90, 0, 0, 1], [1, 0, 0, 90, "a", 0, 1]], "numbers"),
        ("t x y z dx dy dz", [[0, 0, 0, 90, 0, 0, 0], [1, 0, 0, 90, 0, 0, 1]], "zero direction"),
        ("t x y z dx dy dz", [[0, 0, 0, 90, 0, 0, 1], [1, 0, 0, 90, 1, 0, 0]], "90 deg apart"),
        ("t x y z qw qx qy qz", [[0, 0, 0, 90, 0, 0, 0, 0], [1, 0, 0, 90, 1, 0, 0, 0]], "zero"),
    ],
)
def test_bad_orientation_columns_are_refused(tmp_path, header, rows, match):
    path = write_csv(tmp_path / "bad.csv", header.split(), rows)
    with pytest.raises(ParameterError, match=match):
        read_trajectory_csv(path)


def test_bad_orientation_trajectories_are_refused():
    with pytest.raises(ParameterError, match="position"):
        PointAt(object())
    with pytest.raises(ParameterError, match="rotation matrix"):
        TurningPose(Circle(), np.diag([1.0, 1.0, -1.0]), 0.1)
    with pytest.raises(ParameterError, match="finite"):
        PointAt(Circle(), (0.0, 0.0, math.inf))
    path = WaypointTrajectory([0.0, 1.0], [[0, 0, 90], [1, 0, 90]])
    with pytest.raises(ParameterError, match="either directions or quaternions"):
        OrientedWaypoints(path)
