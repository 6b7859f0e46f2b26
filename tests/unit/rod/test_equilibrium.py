"""Global statics: the reaction at the base balances the tendon, gravity and tip loads.

The robot (backbone, discs and tendons) is in equilibrium under the clamp,
the actuators' pull on the tendons at the base disc, its weight and the tip
load.  So the backbone's reaction at the clamp (from the solver), the pull
of the tendons where they leave the base disc (tension along each tendon's
direction there), the weight (integrated here over the solved backbone
with Simpson's rule) and the tip load must sum to zero, forces and moments
about the base.  This holds only if the distributed tendon loads, their
terminations and the joints between segments are all right.

The discretisation conserves the balance to its own order only (the error
falls 16-fold per halved step), so these runs use fine steps: 64 per
segment, 16 per piece of the discrete model.

With Rucker and Webster's joints (the default) the backbone does not take
the kink of the tendons that run on past a segment's end (their direction
changes with the strain jump there), so the robot balances once those
kinks, computed here from the tendon directions on either side, are added.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson

from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, statics

RNG = np.random.default_rng(7)


def _case(k):
    """A random load case: mode, actuation, tip force and moment, gravity."""
    tip_force = RNG.uniform(-0.4, 0.4, 3)
    tip_moment = RNG.uniform(-15.0, 15.0, 3)
    gravity = RNG.normal(size=3) * 9.81 if k % 2 else np.zeros(3)
    if k % 3 == 2:
        return {"displacements": RNG.uniform(-0.3, 0.6, 9)}, tip_force, tip_moment, gravity
    return {"tensions": RNG.uniform(0.0, 4.0, 9)}, tip_force, tip_moment, gravity


def _weight(res, model, gravity):
    """Weight (N) and its moment about the base (N*mm), integrated over the backbone."""
    force, moment = np.zeros(3), np.zeros(3)
    start = 0.0
    for length, mu in zip(model.segment_lengths, model.mass_per_length()):
        s = np.linspace(start, start + length, 201)
        pos = res.sample(s)["positions"]
        f = mu * gravity
        force += f * length
        moment += np.cross(simpson(pos, x=s, axis=0), f)
        start += length
    return force, moment


def _tendon_pull(res, model):
    """Force and moment of the tendons on the robot where they leave the base disc."""
    holes = model.holes()
    if model.tendon_model == "continuous":
        xi = res.sample([0.0])["strains"][0]
        t = xi[:3] + np.cross(xi[3:], holes)
    else:
        t = res.discs_mm[1] + holes @ res.disc_rotations[1].T - holes
    t /= np.linalg.norm(t, axis=1)[:, None]
    pull = -res.tensions_N[:, None] * t  # the actuators pull towards the base
    return pull.sum(axis=0), np.cross(holes, pull).sum(axis=0)


def _kinks(res, model):
    """Force and moment (about the base) of the tendons' kinks where segments join."""
    holes = model.holes()
    seg_of = model.tendon_segments()
    force, moment = np.zeros(3), np.zeros(3)
    for k, s in enumerate(np.cumsum(model.segment_lengths)[:-1]):
        before, after = (res.sample([x]) for x in (s, s + 1e-9))
        on = seg_of > k
        t = []
        for side in (before, after):
            xi, rot = side["strains"][0], side["rotations"][0]
            e = xi[:3] + np.cross(xi[3:], holes[on])
            t.append((e / np.linalg.norm(e, axis=1)[:, None]) @ rot.T)
        kink = res.tensions_N[on][:, None] * (t[1] - t[0])
        points = before["positions"][0] + holes[on] @ before["rotations"][0].T
        force += kink.sum(axis=0)
        moment += np.cross(points, kink).sum(axis=0)
    return force, moment


@pytest.mark.parametrize(
    "tendon_model, joints",
    [("continuous", "consistent"), ("continuous", "rucker-webster"), ("discrete", "consistent")],
)
@pytest.mark.parametrize("k", range(6))
def test_base_reaction_balances_tendon_gravity_and_tip_loads(k, tendon_model, joints):
    model = RodModel(disc_mass=0.3, tendon_model=tendon_model, joints=joints)
    act, tip_force, tip_moment, gravity = _case(k)
    steps = 64 if tendon_model == "continuous" else 160
    res = statics(
        model=model,
        tip_force=tip_force,
        tip_moment=tip_moment,
        gravity=gravity,
        steps_per_segment=steps,
        **act,
    )
    clamp_f, clamp_m = res.base_reaction
    pull_f, pull_m = _tendon_pull(res, model)
    weight_f, weight_m = _weight(res, model, gravity)
    force = clamp_f + pull_f + weight_f + tip_force
    moment = clamp_m + pull_m + weight_m + tip_moment + np.cross(res.tip_mm, tip_force)
    if joints == "rucker-webster" and tendon_model == "continuous":
        kink_f, kink_m = _kinks(res, model)
        force, moment = force - kink_f, moment - kink_m
    scale_f = np.abs(res.tensions_N).sum() + np.abs(weight_f).sum() + np.abs(tip_force).sum()
    scale_m = model.total_length * scale_f + np.abs(tip_moment).sum()
    assert np.max(np.abs(force)) < 1e-9 * scale_f
    assert np.max(np.abs(moment)) < 1e-9 * scale_m


def test_two_segment_robot_with_shared_holes_balances_too():
    robot = Robot(
        segment_lengths=(200.0, 200.0),
        d=10.0,
        disc_radius=12.5,
        hole_angles=[np.radians([90.0, -30.0, 210.0])] * 2,
        shared_holes=True,
    )
    model = RodModel(robot=robot, youngs_modulus=54.0, backbone_radius=0.7, joints="consistent")
    tip_force = np.array([0.1, -0.3, 0.2])
    res = statics(
        tensions=[3.0, 0.5, 0.0, 0.0, 2.0, 1.0],
        model=model,
        tip_force=tip_force,
        gravity=(0.0, -9.81, 0.0),
        steps_per_segment=64,
    )
    clamp_f, clamp_m = res.base_reaction
    pull_f, pull_m = _tendon_pull(res, model)
    weight_f, weight_m = _weight(res, model, np.array([0.0, -9.81, 0.0]))
    assert np.max(np.abs(clamp_f + pull_f + weight_f + tip_force)) < 1e-9
    moment = clamp_m + pull_m + weight_m + np.cross(res.tip_mm, tip_force)
    assert np.max(np.abs(moment)) < 1e-9 * 400 * 7
