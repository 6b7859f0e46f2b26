"""Shooting against a second method: 20 random loads, tdcr_sys.rod against solve_bvp.

``tests/support/rod_reference.py`` writes the rod's equations again, tendon
by tendon (Rucker and Webster's matrices, the state ``[p, R, v, u]``), and
solves them as one boundary value problem with scipy's collocation solver
(``solve_bvp``, loads ramped up in four steps from the straight rod).  The
tips must agree to 1e-6 of the robot's length.  Loads: tensions 0-2.5 N
per tendon (the tip moves up to about 100 mm off the axis), tip forces up
to 0.2 N and moments up to 6 N*mm in random directions, gravity in a
random direction on every other case; both joints of the continuous model.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.rod_reference import reference_for, solve_continued

from tdcr_sys.rod import RodModel, statics

RNG = np.random.default_rng(20261225)
CASES = []
for _k in range(20):
    _tau = RNG.uniform(0.0, 2.5, 9)
    _tau[RNG.random(9) < 0.3] = 0.0
    _f = RNG.normal(size=3)
    _m = RNG.normal(size=3)
    _g = RNG.normal(size=3)
    CASES.append(
        (
            _tau,
            _f / np.linalg.norm(_f) * RNG.uniform(0.0, 0.2),
            _m / np.linalg.norm(_m) * RNG.uniform(0.0, 6.0),
            _g / np.linalg.norm(_g) * 9.81 if _k % 2 else np.zeros(3),
            "rucker-webster" if _k % 4 < 2 else "consistent",
        )
    )


@pytest.mark.parametrize("tau, force, moment, gravity, joints", CASES)
def test_shooting_agrees_with_solve_bvp(tau, force, moment, gravity, joints):
    model = RodModel(disc_mass=0.2, joints=joints)
    res = statics(tensions=tau, model=model, tip_force=force, tip_moment=moment, gravity=gravity)
    rod = reference_for(model)
    joint = "reference" if joints == "rucker-webster" else "consistent"
    tip, rot, _ = solve_continued(
        rod, tau, force, moment, gravity, joint=joint, ramps=(0.5, 1.0), tol=1e-8
    )
    assert np.linalg.norm(res.tip_mm - tip) < 1e-6 * model.total_length
    assert np.max(np.abs(res.tip_rotation - rot)) < 1e-6
