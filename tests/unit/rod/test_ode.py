"""The rod equations of tdcr_sys.rod.ode against an independent writing of them.

* the strain ODE against ``tests/support/rod_reference.py`` (Rucker and
  Webster's matrices assembled tendon by tendon, as the public reference
  code does), on random states, tensions and gravity;
* the wrench of rod plus tendons is conserved along the ODE: in the base
  frame its force changes only by the weight, its moment only by the
  weight's moment and the lever of the force (checked with a central
  difference of the wrench along the ODE's direction);
* the SE(3) exponential against ``scipy.linalg.expm``;
* the integrator: exact for constant strain, fourth order otherwise.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from support.rod_reference import reference_for

from tdcr_sys.rod import RodModel, ode

RNG = np.random.default_rng(20261224)


def _tables(model):
    kse, kbt = model.stiffness()
    return ode.Tables(model.holes(), kse, kbt)


def _reference(model):
    return reference_for(model)


def _states(n):
    v = np.array([0.0, 0.0, 1.0]) + RNG.normal(scale=2e-4, size=(n, 3))
    u = RNG.normal(scale=0.03, size=(n, 3))
    return v, u


@pytest.mark.parametrize("segment", [0, 1, 2])
def test_strain_ode_matches_an_independent_rucker_webster(segment):
    model = RodModel(disc_mass=0.4)
    tab, ref = _tables(model), _reference(model)
    v, u = _states(7)
    tau = RNG.uniform(0.0, 20.0, size=model.n_tendons)
    grav = np.array([1.0, -4.0, -9.0])
    mask = (model.tendon_segments() >= segment).astype(float)
    y = np.concatenate([v, u, np.tile(grav, (7, 1)), np.zeros((7, 9))], axis=1)
    mine = ode.tendon_rhs(
        tab,
        y,
        np.tile(tau * mask, (7, 1)),
        np.full((7, 1), model.mass_per_length()[segment]),
        np.tile(mask, (7, 1)),
    )
    # the reference works in the base frame with R = I, so R^T g = g
    state = np.concatenate([np.zeros((7, 3)), np.tile(np.eye(3).ravel(), (7, 1)), v, u], axis=1)
    theirs = ref.ode(state.T, tau, segment, grav).T
    scale = np.max(np.abs(theirs[:, 12:]), axis=0)
    assert np.max(np.abs(mine[:, :6] - theirs[:, 12:]) / scale) < 1e-12
    # path length rates |v + u x r| of the tendons present, 0 for the others
    lengths = np.linalg.norm(v[:, None, :] + np.cross(u[:, None, :], model.holes()), axis=2)
    assert np.allclose(mine[:, 9:], lengths * mask, rtol=1e-14, atol=0)
    # gravity seen from the body: gamma' = -u x gamma
    assert np.allclose(mine[:, 6:9], -np.cross(u, grav), rtol=1e-14, atol=1e-15)


def test_free_rod_ode_is_the_tendon_ode_without_tendons():
    model = RodModel()
    tab, ref = _tables(model), _reference(model)
    v, u = _states(5)
    grav = np.array([0.0, 3.0, -9.81])
    y = np.concatenate([v, u, np.tile(grav, (5, 1))], axis=1)
    mine = ode.free_rhs(tab, y, None, np.full((5, 1), 2e-6), None)
    ref.mu[:] = 2e-6
    state = np.concatenate([np.zeros((5, 3)), np.tile(np.eye(3).ravel(), (5, 1)), v, u], axis=1)
    theirs = ref.ode(state.T, np.zeros(model.n_tendons), 0, grav).T
    assert np.allclose(mine[:, :6], theirs[:, 12:], rtol=1e-12, atol=1e-18)


def test_the_wrench_of_rod_plus_tendons_changes_only_by_the_weight():
    """d/ds (R W) = -f  and  d/ds (R W_m) = -p' x (R W_f): in the body frame
    ``W_f' + u x W_f = -mu gamma`` and ``W_m' + u x W_m + v x W_f = 0``."""
    model = RodModel()
    tab = _tables(model)
    v, u = _states(6)
    tau = np.tile(RNG.uniform(0.0, 30.0, size=model.n_tendons), (6, 1))
    grav = RNG.normal(size=(6, 3)) * 9.81
    mu = np.full((6, 1), 5e-6)
    y = np.concatenate([v, u, grav, np.zeros((6, 9))], axis=1)
    dy = ode.tendon_rhs(tab, y, tau, mu, np.ones((6, 9)))
    h = 1e-4
    xi = y[:, :6]
    dw = (
        ode.tendon_wrench(tab, xi + h * dy[:, :6], tau)
        - ode.tendon_wrench(tab, xi - h * dy[:, :6], tau)
    ) / (2 * h)
    w = ode.tendon_wrench(tab, xi, tau)
    force = dw[:, :3] + np.cross(u, w[:, :3]) + mu * grav
    moment = dw[:, 3:] + np.cross(u, w[:, 3:]) + np.cross(v, w[:, :3])
    assert np.max(np.abs(force)) < 1e-6 * np.max(np.abs(w[:, :3]))
    assert np.max(np.abs(moment)) < 1e-6 * np.max(np.abs(w[:, 3:]))


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-4, 0.09, 0.11, 1.0, 3.0])
def test_se3_exponential_matches_expm(angle):
    axis = RNG.normal(size=3)
    axis /= np.linalg.norm(axis)
    omega = np.concatenate([RNG.normal(size=3) * 4.0, angle * axis])[None]
    rot, pos = ode.se3_exp(omega)
    mat = np.zeros((4, 4))
    mat[:3, :3] = ode.hat(omega[:, 3:])[0]
    mat[:3, 3] = omega[0, :3]
    ref = expm(mat)
    assert np.max(np.abs(rot[0] - ref[:3, :3])) < 4e-15
    assert np.max(np.abs(pos[0] - ref[:3, 3])) < 4e-14


def test_bracket_is_the_matrix_commutator():
    a, b = RNG.normal(size=(2, 1, 6))

    def mat(t):
        m = np.zeros((4, 4))
        m[:3, :3] = ode.hat(t[:, 3:])[0]
        m[:3, 3] = t[0, :3]
        return m

    ref = mat(a) @ mat(b) - mat(b) @ mat(a)
    br = ode.bracket(a, b)[0]
    assert np.allclose(br[:3], ref[:3, 3], atol=1e-14)
    assert np.allclose(ode.hat(br[None, 3:])[0], ref[:3, :3], atol=1e-14)


def _free_run(steps, length=50.0):
    model = RodModel()
    tab = _tables(model)
    y0 = np.array([[0.0, 0.0, 1.0, 0.02, -0.01, 0.004, 0.0, 0.0, -9.81]])
    out = ode.integrate(
        ode.free_rhs, tab, y0, None, np.array([[3e-5]]), None, np.array([[length / steps]]), steps
    )
    return out


def test_integration_is_exact_for_constant_strain():
    model = RodModel()
    tab = _tables(model)
    xi = np.array([0.0, 0.0, 0.999, 0.02, -0.01, 0.0])
    # a rod without load and curvature (0.02, -0.01, 0) keeps its strain
    y0 = xi[None].copy()
    y0 = np.concatenate([y0, np.zeros((1, 3))], axis=1)
    y0[0, 2] = 1.0
    out = ode.integrate(ode.free_rhs, tab, y0, None, np.zeros((1, 1)), None, np.array([[12.5]]), 4)
    mat = np.zeros((4, 4))
    mat[:3, :3] = ode.hat(y0[:, 3:6])[0]
    mat[:3, 3] = y0[0, :3]
    ref = expm(50.0 * mat)
    assert np.max(np.abs(out["rot"][0] - ref[:3, :3])) < 1e-14
    assert np.max(np.abs(out["pos"][0] - ref[:3, 3])) < 1e-12


def test_integration_is_fourth_order():
    fine = _free_run(512)
    errs = []
    for steps in (4, 8, 16):
        out = _free_run(steps)
        errs.append(np.linalg.norm(out["pos"][0] - fine["pos"][0]))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > 3.7), rates
