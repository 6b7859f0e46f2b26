"""The default backbone against the reasons docs/model_rod.md gives for it ("Defaults").

At three configurations of the paper's circle, at fixed tendon lengths
(displacement mode), with and without a 0.5 N tip force along the base y
axis: how far the load moves the tip, the largest tension, how far the
unloaded tip is from the constant-curvature tip, for the default 0.5 mm
backbone and for 0.3 mm and 0.75 mm.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.rod_cases import CIRCLE_PSI

from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, statics


def _measure(radius):
    model = RodModel(backbone_radius=radius)
    robot = Robot()
    moved, tension, off_cc = [], [], []
    for psi in CIRCLE_PSI:
        disp = model.straight_lengths() - robot.tendon_lengths(psi)
        free = statics(displacements=disp, model=model)
        loaded = statics(displacements=disp, model=model, tip_force=(0.0, 0.5, 0.0))
        assert free.converged and loaded.converged
        assert np.all(free.tensions_N >= 0.0) and np.all(loaded.tensions_N >= 0.0)
        moved.append(np.linalg.norm(loaded.tip_mm - free.tip_mm))
        tension.append(max(free.tensions_N.max(), loaded.tensions_N.max()))
        off_cc.append(np.linalg.norm(free.tip_mm - robot.tip(psi)))
    return np.array(moved), np.array(tension), np.array(off_cc)


def test_default_backbone_takes_half_a_newton():
    assert RodModel().backbone_radius == 0.5
    moved, tension, off_cc = _measure(0.5)
    assert moved.max() < 60.0
    assert tension.max() < 50.0
    assert off_cc.max() < 7.0


@pytest.mark.parametrize("radius", [0.3, 0.75])
def test_thinner_gives_way_thicker_pulls_hard_and_leaves_cc(radius):
    moved, tension, off_cc = _measure(radius)
    if radius < 0.5:
        assert moved.min() > 100.0
    else:
        assert moved.max() < 15.0
        assert 150.0 < tension.max() < 250.0
        assert off_cc.max() < 13.0
