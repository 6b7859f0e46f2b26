"""The rod against the constant-curvature model: the tip bound of docs/model_rod.md.

Tendon lengths from the constant-curvature map (``Robot.tendon_lengths``)
and no external load: the rod's tip lies within

    B = sum_k ( S_k eps_k + D_k b_k )

of the constant-curvature tip, with ``eps_k`` the axial strain of segment
k (the tensions of the tendons running through it over ``E A``), ``D_k``
the arc length from segment k's start to the tip, and the bending error
``b_k = c_k (A_k / d + sum_{m<k} b_m)``, ``A_k = sum_{m<=k} S_m eps_m`` plus
the largest stretch ``l T / (E_t A_t)`` of a tendon of segment k,
``c_k = 1 / cos(Delta_k / 2)`` for the largest gap ``Delta_k`` between the
hole angles of segment k (2 for three holes 120 degrees apart).  The bound
is written out here from the document; the constant-curvature tip comes
from the kinematics of ``Robot``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, RodSolver

RNG = np.random.default_rng(11)


def _bound(model: RodModel, tensions, lengths) -> float:
    robot = model.robot
    kse, _ = model.stiffness()
    ea = kse[2]
    seg_of = model.tendon_segments()
    s = model.segment_lengths
    n = model.n_segments
    eps = np.array([tensions[seg_of >= k].sum() / ea for k in range(n)])
    stretch = lengths * tensions / model.tendon_stiffness
    total, b = 0.0, []
    for k in range(n):
        holes = np.sort(np.mod(robot.gamma[k], 2 * math.pi))
        gaps = np.diff(np.append(holes, holes[0] + 2 * math.pi))
        c = 1.0 / math.cos(0.5 * np.max(gaps))
        a = (s[: k + 1] * eps[: k + 1]).sum() + np.max(stretch[seg_of == k])
        b.append(c * (a / robot.d + sum(b)))
        total += s[k] * eps[k] + s[k:].sum() * b[k]
    return total


def _configs(robot, count):
    out = []
    for _ in range(count):
        theta = RNG.uniform(0.0, 2.2, robot.n_segments)
        phi = RNG.uniform(-math.pi, math.pi, robot.n_segments)
        out.append(np.ravel(np.column_stack([theta, phi])))
    return out


@pytest.mark.parametrize(
    "model",
    [
        RodModel(),
        RodModel(backbone_radius=0.3, youngs_modulus=40.0),
        RodModel(tendon_stiffness=3000.0),
        RodModel(robot=Robot(segment_lengths=(60.0, 40.0), d=3.0, tendons_per_segment=4)),
    ],
    ids=["default", "thin", "stretchy-tendons", "two-segments-four-tendons"],
)
def test_rod_tip_is_within_the_stated_bound_of_the_cc_tip(model):
    robot = model.robot
    solver = RodSolver(model)
    worst = 0.0
    for psi in _configs(robot, 8):
        q = robot.tendon_lengths(psi)
        solver.reset()
        res = solver.solve_displacements(model.straight_lengths() - q)
        gap = np.linalg.norm(res.tip_mm - robot.tip(psi))
        bound = _bound(model, res.tensions_N, q)
        assert gap <= bound, (psi, gap, bound)
        worst = max(worst, gap / bound)
    # a bound, not a coincidence: the rod does move away from the CC tip
    assert worst > 0.01


def test_without_tension_the_rod_is_the_cc_robot():
    """Lengths that need no tension (the straight robot) give the straight rod exactly."""
    model = RodModel()
    res = RodSolver(model).solve_displacements(np.zeros(9))
    assert np.all(res.tensions_N == 0.0)
    assert np.max(np.abs(res.tip_mm - [0.0, 0.0, 150.0])) < 1e-12
