"""The C twin of the rod statics solver (fmu/rod.c) against the Python RodSolver and an exact arc.

The twin runs the Python solver's method step for step, but sums in its
own order where numpy calls BLAS and LAPACK (the matrix products of the
rod equations, the 6x6 and Newton solves): the two differ by round-off
carried through Newton.  A converged solve is only known to the
tolerance (1e-8 in the scaled residual, some 1e-6 mm of the tip), and
its last Newton steps amplify round-off: the forward-difference
Jacobian's steps are 1e-7 of the unknowns, so a 1e-16 difference of a
residual is a 1e-9 difference of a derivative.  The Python solver itself
moves its tip by up to 1.4e-8 mm when its input changes by one part in
1e15 (measured on these cases); the C solver is as near to it as that
(:func:`test_the_twin_is_as_near_as_the_python_solver_is_to_itself`), and
the fixed bounds below are a few times it.  The Newton steps are the same
wherever the Python solver's own are the same under such changes (a long
continuation path can take one step more or less).
"""

from __future__ import annotations

import numpy as np
import pytest

from tdcr_sys.compiled.rod import CompiledRodSolver, CompiledStatics
from tdcr_sys.errors import ConvergenceError, ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.rod import RodModel, RodSolver

TIP_MM = 5e-8
TENSION_N = 5e-8
ZERO = np.zeros(3)


def _same(a, b, tip=TIP_MM, tension=TENSION_N):
    """A Python and a C result of one solve: same tip, frame, tensions and Newton steps."""
    assert isinstance(b, CompiledStatics)
    assert b.iterations == a.iterations
    assert b.converged and a.converged
    assert np.max(np.abs(b.tip_mm - a.tip_mm)) < tip
    assert np.max(np.abs(b.tip_rotation - a.tip_rotation)) < tip
    assert np.max(np.abs(b.tensions_N - a.tensions_N)) < tension
    assert np.array_equal(b.slack, a.slack)
    assert np.max(np.abs(b.path_lengths_mm - a.path_lengths_mm)) < tip
    assert np.allclose(b.displacements_mm, a.displacements_mm, rtol=0, atol=tip)


@pytest.mark.parametrize("stiffness", [np.inf, 2500.0])
def test_cold_solves_of_random_lengths_and_tip_loads_are_the_python_ones(stiffness):
    model = RodModel(tendon_stiffness=stiffness)
    py, c = RodSolver(model), CompiledRodSolver(model)
    rng = np.random.default_rng(11)
    for _ in range(4):
        disp = rng.uniform(-0.5, 1.5, 9)
        kw = {"tip_force": rng.uniform(-0.3, 0.3, 3), "tip_moment": rng.uniform(-3.0, 3.0, 3)}
        py.reset()
        c.reset()
        a = py.solve_displacements(disp, **kw)
        b = c.solve_displacements(disp, **kw)
        _same(a, b)
        assert np.allclose(b.unknowns, a._state.x, rtol=0, atol=1e-7)


def _ramp(n=30):
    """Tendon lengths of a short loop-like ramp and a tip force that steps on half-way."""
    shape = np.array([0.8, -0.2, -0.3, 0.5, 0.0, -0.2, 0.3, -0.1, 0.0])
    force = np.array([0.0, 0.3, 0.0])
    return [(shape * np.sin(0.5 * np.pi * k / n), force * (k >= n // 2)) for k in range(n)]


@pytest.mark.parametrize(
    ("model", "gravity"),
    [
        (RodModel(), ZERO),
        (RodModel(joints="consistent", tendon_stiffness=4000.0), ZERO),
        (RodModel(disc_mass=0.5), np.array([0.0, -9.81, 0.0])),
    ],
    ids=["default", "consistent-elastic", "gravity"],
)
def test_a_warm_started_ramp_is_the_python_one_step_by_step(model, gravity):
    py, c = RodSolver(model), CompiledRodSolver(model)
    for disp, force in _ramp():
        a = py.solve_displacements(disp, tip_force=force, gravity=gravity)
        b = c.solve_displacements(disp, tip_force=force, gravity=gravity)
        _same(a, b)


def test_tension_mode_with_a_tip_moment_is_the_python_one():
    model = RodModel(tendon_stiffness=3000.0)
    py, c = RodSolver(model), CompiledRodSolver(model)
    tau = np.array([2.0, 0.5, 0.0, 0.0, 1.0, 0.5, 0.3, 0.0, 0.8])
    for k in range(1, 6):
        kw = {"tip_force": (0.1, -0.1, 0.02 * k), "tip_moment": (1.0, 0.0, -0.5)}
        _same(py.solve_tensions(tau * k / 5, **kw), c.solve_tensions(tau * k / 5, **kw))


def test_the_twin_is_as_near_as_the_python_solver_is_to_itself():
    """C - Python within a few times Python(input (1 +- 1e-15)) - Python(input), or 1e-9 mm."""
    model = RodModel(tendon_stiffness=3000.0)
    tau = np.array([2.0, 0.5, 0.0, 0.0, 1.0, 0.5, 0.3, 0.0, 0.8])
    solvers = [RodSolver(model) for _ in range(3)]
    c = CompiledRodSolver(model)
    for k in range(1, 5):
        kw = {"tip_force": (0.1, -0.1, 0.02 * k), "tip_moment": (1.0, 0.0, -0.5)}
        py = [
            s.solve_tensions(tau * k / 5 * (1.0 + e), **kw)
            for s, e in zip(solvers, (0, 1e-15, -1e-15))
        ]
        own = max(np.max(np.abs(p.tip_mm - py[0].tip_mm)) for p in py[1:])
        twin = c.solve_tensions(tau * k / 5, **kw)
        assert np.max(np.abs(twin.tip_mm - py[0].tip_mm)) <= max(4.0 * own, 1e-9)
        assert twin.iterations in {p.iterations for p in py}


def test_the_solver_resets_its_history_with_reset_and_a_change_of_gravity():
    model = RodModel()
    py, c = RodSolver(model), CompiledRodSolver(model)
    disp = np.array([0.6, -0.1, -0.2, 0.0, 0.3, 0.0, 0.0, 0.0, 0.2])
    for g in (ZERO, np.array([0.0, 0.0, -9.81]), ZERO):
        _same(py.solve_displacements(disp, gravity=g), c.solve_displacements(disp, gravity=g))
    py.reset()
    c.reset()
    _same(py.solve_displacements(disp * 1.1), c.solve_displacements(disp * 1.1))


def _error(solver, *args, **kw):
    with pytest.raises((ConvergenceError, ParameterError)) as info:
        solver(*args, **kw)
    return info.value


@pytest.mark.parametrize(
    ("call", "args", "kw"),
    [
        ("solve_tensions", ([1.0, -0.5, 0, 0, 0, 0, 0, 0, 0],), {}),
        ("solve_displacements", ([150.0] + [0.0] * 8,), {}),
        ("solve_displacements", ([0.0] * 8,), {}),
        ("solve_displacements", ([0.0] * 9,), {"tip_force": (np.nan, 0.0, 0.0)}),
    ],
    ids=["pushing-tendon", "no-length-left", "wrong-size", "non-finite-load"],
)
def test_bad_input_is_refused_as_by_the_python_solver(call, args, kw):
    a = _error(getattr(RodSolver(), call), *args, **kw)
    b = _error(getattr(CompiledRodSolver(), call), *args, **kw)
    assert type(b) is type(a) is ParameterError
    assert str(b) == str(a)


@pytest.mark.parametrize(
    ("kw", "disp"),
    [
        ({"max_iter": 1}, [1.5, 0.0, 0.0, 0.5, 0.0, 0.0, 0.2, 0.0, 0.0]),
        ({}, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ],
    ids=["one-newton-step", "buckling-force"],
)
def test_non_convergence_is_the_python_error(kw, disp):
    force = {"tip_force": (0.0, 0.0, -40.0)} if not kw else {"tip_force": (0.0, 2.0, 0.0)}
    a = _error(RodSolver(**kw).solve_displacements, disp, **force)
    b = _error(CompiledRodSolver(**kw).solve_displacements, disp, **force)
    assert type(b) is type(a) is ConvergenceError
    # the message carries the residual to 3 digits and the fraction to 4
    assert str(b) == str(a)
    # a continuation that stalls near a snap-through is ill-conditioned: the
    # Newton solves' round-off (the C one eliminates in blocks) moves a few steps
    assert abs(b.iterations - a.iterations) <= 2
    assert b.fraction == a.fraction
    if a.fraction > 0.0:
        # the residual of the last converged point: within the tolerance, its digits noise
        assert max(a.residual, b.residual) <= 1e-8
    else:
        assert b.residual == pytest.approx(a.residual, rel=1e-3)


def test_the_discrete_tendon_model_has_no_twin_yet():
    with pytest.raises(ParameterError, match="continuous tendon model"):
        CompiledRodSolver(RodModel(tendon_model="discrete"))


def test_one_tendon_on_one_segment_bends_it_into_the_exact_arc():
    """Tension T in one tendon at radius d: curvature T d / EI, axial strain -T / EA.

    Without external loads the equilibrium is a constant-strain arc (the
    unloaded start is exact): ``K_se (v - e3) = -T e3``, ``K_bt u = -T r x e3``,
    whose pose is the closed-form arc of length ``L v3`` and curvature
    ``|u| / v3``.  Given as the tension, and as the length that arc gives the
    tendon (then the tension is solved).
    """
    length, d, tau = 60.0, 4.0, 2.0
    gamma = 0.7
    robot = Robot(segment_lengths=[length], d=d, hole_angles=[[gamma, gamma + 2.1, gamma + 4.2]])
    model = RodModel(robot=robot)
    kse, kbt = model.stiffness()
    v3 = 1.0 - tau / kse[2]
    u = tau * d / kbt[0]  # curvature per unit reference length, 1/mm
    theta = u * length
    radius = v3 / u
    towards = np.array([np.cos(gamma), np.sin(gamma), 0.0])  # it bends towards the tendon
    tip = radius * (1.0 - np.cos(theta)) * towards + radius * np.sin(theta) * np.array([0, 0, 1])
    res = CompiledRodSolver(model).solve_tensions([tau, 0.0, 0.0])
    assert np.max(np.abs(res.tip_mm - tip)) < 1e-9
    # the tendon's path on that arc: length L (v3 - d u) at radius d towards the centre
    path = length * (v3 - d * u)
    assert res.path_lengths_mm[0] == pytest.approx(path, rel=0, abs=1e-9)
    # the other two tendons 1 mm longer than the straight robot: slack on this arc
    back = CompiledRodSolver(model).solve_displacements([length - path, -1.0, -1.0])
    assert back.tensions_N[0] == pytest.approx(tau, rel=1e-9)
    assert np.array_equal(back.slack, [False, True, True])
    assert np.max(np.abs(back.tip_mm - tip)) < 1e-9


def _loaded_ramp(solver, steps: int = 40, gravity=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Tips, tensions and Newton steps of a warm-started ramp under a tip load."""
    out = []
    for k in range(steps):
        a = 0.01 * k
        d = np.array([0.5 + a, -0.25 - a / 2, -0.25 - a / 2, 0.2, 0.1 - a, -0.3, 0.0, 0.1, -a])
        r = solver.solve_displacements(d, tip_force=(0.1, 0.5, -0.2), gravity=gravity)
        out.append(np.r_[r.tip_mm, r.tip_rotation.ravel(), r.tensions_N, r.iterations])
    return np.array(out)


@pytest.mark.parametrize("threads", [2, 3])
def test_threads_give_the_serial_solution_bit_for_bit(threads):
    """Each thread integrates whole intervals as the serial loop does: no sum changes
    order, so the solutions (and the Newton steps) are the serial ones exactly."""
    serial = _loaded_ramp(CompiledRodSolver(RodModel()))
    assert np.array_equal(_loaded_ramp(CompiledRodSolver(RodModel(), threads=threads)), serial)
    g = (0.0, 9.81, 0.0)
    assert np.array_equal(
        _loaded_ramp(CompiledRodSolver(RodModel(), threads=threads), 12, g),
        _loaded_ramp(CompiledRodSolver(RodModel()), 12, g),
    )


@pytest.mark.parametrize("threads", [0, 9, 1.5, True])
def test_a_thread_count_out_of_range_is_refused(threads):
    with pytest.raises(ParameterError, match="threads"):
        CompiledRodSolver(RodModel(), threads=threads)
