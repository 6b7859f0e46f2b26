"""The rotation maths of tdcr_sys.so3 against scipy's Rotation (an independent implementation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tdcr_sys import so3
from tdcr_sys.errors import ParameterError


@pytest.fixture
def rng():
    return np.random.default_rng(20270101)


def same_rotation_vector(a, b, tol):
    """Equal rotation vectors; at a half turn v and -v are the same rotation."""
    if abs(np.linalg.norm(b) - math.pi) < 1e-6:
        return min(np.abs(a - b).max(), np.abs(a + b).max()) <= tol
    return np.abs(a - b).max() <= tol


def test_log_equals_scipy_over_the_whole_range(rng):
    rots = Rotation.random(2000, random_state=1)
    axes = rng.normal(size=(600, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [
            10.0 ** -rng.uniform(0, 15, 200),  # near the identity
            math.pi - 10.0 ** -rng.uniform(0, 15, 200),  # near a half turn
            rng.uniform(2.0 * math.pi / 3 - 1e-3, 2.0 * math.pi / 3 + 1e-3, 200),  # the switch
        ]
    )
    vectors = np.concatenate([rots.as_rotvec(), axes * angles[:, None]])
    for v in vectors:
        mat = Rotation.from_rotvec(v).as_matrix()
        assert same_rotation_vector(so3.rotation_log(mat), v, 2e-9), v


def test_log_of_the_identity_and_exact_half_turns():
    assert np.array_equal(so3.rotation_log(np.eye(3)), np.zeros(3))
    for axis in np.eye(3):
        half = 2.0 * np.outer(axis, axis) - np.eye(3)  # rotation by pi about axis
        v = so3.rotation_log(half)
        assert same_rotation_vector(v, math.pi * axis, 1e-15)


def test_orientation_error_turns_the_frame_onto_the_target(rng):
    """R' = hat(w) R with w = Ko e_o shrinks the angle of R_d R^T exponentially."""
    for _ in range(20):
        rot = Rotation.random(random_state=int(rng.integers(1 << 30)))
        target = Rotation.from_rotvec(rng.normal(size=3) * 0.8) * rot
        e = so3.orientation_error(rot.as_matrix(), target.as_matrix())
        assert np.allclose(
            Rotation.from_rotvec(e).as_matrix() @ rot.as_matrix(), target.as_matrix()
        )
        # one small step of w = e: the angle falls by |e| dt
        dt = 1e-6
        moved = Rotation.from_rotvec(e * dt) * rot
        angle = np.linalg.norm(so3.orientation_error(moved.as_matrix(), target.as_matrix()))
        assert angle == pytest.approx(np.linalg.norm(e) * (1.0 - dt), rel=1e-6)


def test_pointing_error_and_direction_angle(rng):
    for _ in range(50):
        a, b = rng.normal(size=(2, 3))
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        e = so3.pointing_error(a, b)
        angle = so3.direction_angle(a, b)
        assert angle == pytest.approx(math.acos(np.clip(a @ b, -1, 1)), abs=1e-12)
        assert np.linalg.norm(e) == pytest.approx(math.sin(angle), abs=1e-12)
        # d' = w x d with w = e turns d towards b
        assert (np.cross(e, a) @ b) >= 0.0
    tiny = np.array([1e-9, 0.0, 1.0]) / math.hypot(1e-9, 1.0)
    assert so3.direction_angle([0, 0, 1], tiny) == pytest.approx(1e-9, rel=1e-12)


def test_swing_rotation_is_the_shortest_tilt_onto_the_direction(rng):
    for _ in range(50):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        if d[2] < -0.99:
            continue
        r = so3.swing_rotation(d)
        # (1 + d_z) divides: round-off grows as the direction nears straight down
        assert np.abs(r @ r.T - np.eye(3)).max() < 1e-15 / (1.0 + d[2]) and np.linalg.det(r) > 0
        assert np.allclose(r[:, 2], d, atol=1e-15)
        v = Rotation.from_matrix(r).as_rotvec()
        # about e_z x d, by the angle between e_z and d: no roll
        assert abs(v[2]) < 1e-12
        assert np.linalg.norm(v) == pytest.approx(math.acos(d[2]), abs=1e-9)
    with pytest.raises(ParameterError, match="straight down"):
        so3.swing_rotation([0.0, 0.0, -1.0])


def test_quaternion_scalar_first():
    # a quarter turn about z: w = cos(pi/4), z = sin(pi/4)
    r = so3.rotation_from_quaternion([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    assert np.allclose(r, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(so3.rotation_from_quaternion([2.0, 0, 0, 0]), np.eye(3))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: so3.rotation_log(np.diag([1.0, 1.0, -1.0])), "rotation matrix"),
        (lambda: so3.rotation_log(2.0 * np.eye(3)), "rotation matrix"),
        (lambda: so3.rotation_log(np.eye(2)), "rot"),
        (lambda: so3.pointing_error([1.0, 1.0, 0.0], [0, 0, 1]), "unit vector"),
        (lambda: so3.direction_angle([0, 0, 1], [0, 0, np.nan]), "finite"),
        (lambda: so3.rotation_from_quaternion([0.0, 0, 0, 0]), "not be zero"),
    ],
)
def test_bad_input_is_refused(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
