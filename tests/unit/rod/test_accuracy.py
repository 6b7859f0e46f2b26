"""The default discretisation: the tip against a fine one of the same equations.

docs/model_rod.md states the accuracy of the default RK4 steps (32 per
segment) on loads like the control loop's: the paper's circle in
displacement mode with a 0.5 N tip force, and tension-mode loads with tip
loads and gravity.  A solution with 8 times the steps stands in for the
exact one (the scheme is fourth order: 8 times the steps is 4096 times
closer); the independent solve_bvp comparison is in
tests/system/test_rod_bvp.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.rod_cases import CIRCLE_PSI

from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, statics

# the accuracy docs/model_rod.md states for these loads, of the robot's length
TENSION_LIMIT = 1e-8
CIRCLE_LIMIT = 5e-7


def _err(model, **kw):
    coarse = statics(model=model, **kw).tip_mm
    fine = statics(model=model, steps_per_segment=256, intervals_per_segment=16, **kw).tip_mm
    return np.linalg.norm(coarse - fine) / model.total_length


@pytest.mark.parametrize("psi", CIRCLE_PSI)
def test_default_steps_on_the_circle_with_a_half_newton_tip_force(psi):
    model = RodModel()
    disp = model.straight_lengths() - Robot().tendon_lengths(psi)
    assert _err(model, displacements=disp, tip_force=(0.0, 0.5, 0.0)) < CIRCLE_LIMIT


@pytest.mark.parametrize(
    "kw",
    [
        {"tensions": [3.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0], "tip_force": (0.0, 0.5, 0.0)},
        {
            "tensions": [20.0, 0, 5, 0, 10, 0, 3, 0, 6],
            "tip_force": (0.3, -0.3, 0.2),
            "tip_moment": (10.0, 0.0, -5.0),
        },
        {
            "tensions": [5.0, 0, 0, 0, 5, 0, 0, 0, 5],
            "gravity": (0.0, -9.81, 0.0),
            "tip_moment": (0.0, 20.0, 0.0),
        },
    ],
)
def test_default_steps_with_given_tensions(kw):
    assert _err(RodModel(), **kw) < TENSION_LIMIT


def test_the_scheme_is_fourth_order_in_the_steps():
    model = RodModel()
    kw = {"tensions": [20.0, 0, 5, 0, 10, 0, 3, 0, 6], "tip_force": (0.3, -0.3, 0.2)}
    fine = statics(model=model, steps_per_segment=512, intervals_per_segment=16, **kw).tip_mm
    errs = [
        np.linalg.norm(statics(model=model, steps_per_segment=s, **kw).tip_mm - fine)
        for s in (8, 16, 32)
    ]
    rates = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert min(rates) > 3.7, rates
