"""The solver: complementarity, warm starts, discretisation choices, failures.

Independent checks: the tendon path lengths against chord sums of the
tendon's sampled path (``p + R r_i``), the slack of every tendon against
its commanded length, a tension-mode solution fed back as displacements,
and the same loads solved cold (``statics``) and warm (``RodSolver``).
"""

from __future__ import annotations

import numpy as np
import pytest

from tdcr_sys.errors import ConvergenceError, ParameterError
from tdcr_sys.rod import RodModel, RodSolver, statics

RNG = np.random.default_rng(3)


def _path_lengths(res, model, points=4001):
    """Tendon paths from sampled poses: sum of chords of ``p + R r_i`` up to its last disc."""
    holes = model.holes()
    ends = np.cumsum(model.segment_lengths)[model.tendon_segments()]
    out = []
    for i, end in enumerate(ends):
        bb = res.sample(np.linspace(0.0, end, points))
        path = bb["positions"] + bb["rotations"] @ holes[i]
        out.append(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return np.array(out)


def test_path_lengths_are_the_length_of_the_tendon_paths():
    model = RodModel()
    res = statics(
        tensions=[4.0, 0.5, 0.0, 0.0, 2.0, 1.0, 0.3, 0.0, 1.5],
        model=model,
        tip_force=(0.1, -0.2, 0.0),
        gravity=(0.0, 0.0, -9.81),
    )
    assert np.allclose(res.path_lengths_mm, _path_lengths(res, model), rtol=0, atol=2e-5)


@pytest.mark.parametrize("stiffness", [np.inf, 2500.0])
def test_displacements_give_complementary_tensions_and_slack(stiffness):
    model = RodModel(tendon_stiffness=stiffness)
    solver = RodSolver(model)
    rng = np.random.default_rng(5)
    for _ in range(6):
        disp = rng.uniform(-0.5, 1.0, 9)
        solver.reset()
        res = solver.solve_displacements(disp, tip_force=rng.uniform(-0.3, 0.3, 3))
        free = model.straight_lengths() - disp
        gap = free * (1.0 + res.tensions_N / stiffness) - res.path_lengths_mm
        assert np.all(res.tensions_N >= 0.0)
        assert np.all(gap >= -1e-7)
        # a tendon is taut at its (stretched) commanded length or slack with no tension
        assert np.all(np.minimum(res.tensions_N, gap / 1e-3) < 1e-6)
        assert np.array_equal(res.slack, res.tensions_N == 0.0)
        assert np.all(gap[res.slack] > -1e-9) and np.all(np.abs(gap[~res.slack]) < 1e-7)
        assert np.allclose(res.displacements_mm, disp, rtol=0, atol=1e-12)


def test_tension_solution_fed_back_as_displacements_gives_it_back():
    model = RodModel(tendon_stiffness=5000.0)
    kw = {"tip_force": (0.2, 0.1, -0.1), "tip_moment": (3.0, 0.0, 1.0)}
    tau = np.array([6.0, 0.0, 2.0, 1.0, 3.0, 0.0, 0.0, 2.5, 0.7])
    first = statics(tensions=tau, model=model, **kw)
    back = statics(displacements=first.displacements_mm, model=model, **kw)
    taut = tau > 0
    assert np.allclose(back.tensions_N[taut], tau[taut], rtol=1e-6)
    # a slack tendon's command equals its path: it may carry nothing, as given
    assert np.all(back.tensions_N[~taut] < 1e-6)
    assert np.max(np.abs(back.tip_mm - first.tip_mm)) < 1e-6


@pytest.mark.parametrize("intervals", [1, 2, 8])
def test_the_shooting_intervals_do_not_change_the_solution(intervals):
    kw = {
        "tensions": [3.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        "tip_force": (0.0, 0.5, 0.0),
        "gravity": (0.0, -9.81, 0.0),
    }
    ref = statics(**kw)
    res = statics(intervals_per_segment=intervals, **kw)
    assert np.max(np.abs(res.tip_mm - ref.tip_mm)) < 1e-8 * ref.model.total_length


def test_warm_started_solves_equal_cold_ones():
    model = RodModel()
    solver = RodSolver(model)
    base = np.array([0.6, -0.2, -0.2, 0.3, 0.0, -0.1, 0.2, 0.0, 0.0])
    for k in range(8):
        disp = base * (1.0 + 0.05 * k)
        force = (0.0, 0.5 if k >= 4 else 0.0, 0.0)  # a tip-force step half way
        warm = solver.solve_displacements(disp, tip_force=force)
        cold = statics(displacements=disp, model=model, tip_force=force)
        assert warm.converged and warm.residual <= solver.tol
        assert np.max(np.abs(warm.tip_mm - cold.tip_mm)) < 1e-7
        assert np.max(np.abs(warm.tensions_N - cold.tensions_N)) < 1e-5


def test_warm_start_along_a_smooth_path_takes_one_newton_step():
    model = RodModel()
    solver = RodSolver(model)
    steps = []
    for k in range(12):
        a = 0.002 * k  # a control loop moves a tendon by at most 0.005 mm per 1 ms step
        disp = np.array([0.5 + a, -0.25 - a / 2, -0.25 - a / 2, 0.2, 0.1 - a, -0.3, 0.0, 0.1, -0.1])
        steps.append(solver.solve_displacements(disp, tip_force=(0.0, 0.5, 0.0)).iterations)
    assert max(steps[4:]) == 1, steps


def test_continuation_reaches_loads_a_direct_newton_cannot():
    """From the unloaded robot, a full Newton solve of a large tip load fails; the
    load continuation of ``statics`` reaches it (and a tighter Newton budget
    still succeeds through it)."""
    from tdcr_sys.rod import continuation
    from tdcr_sys.rod.shooting import Loads, System

    model = RodModel()
    force = np.array([0.0, 3.0, -1.0])
    tau = np.array([8.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 2.0])
    system = System(model, 16, 4, "tension", False)
    loads = Loads(tau, None, force, np.zeros(3), np.zeros(3))
    x0 = continuation.unloaded_start(system, loads)
    direct, _ = continuation.newton(system, x0, loads, 1e-8, 30, fresh=True)
    assert not direct.converged
    res = statics(tensions=tau, model=model, tip_force=force)
    assert res.converged
    # the same equilibrium as a slow ramp of the load in small fixed steps
    solver = RodSolver(model)
    for lam in np.linspace(0.05, 1.0, 20):
        ramp = solver.solve_tensions(tau, tip_force=lam * force)
    assert np.max(np.abs(ramp.tip_mm - res.tip_mm)) < 1e-7


def test_no_convergence_is_a_convergence_error_with_the_residual():
    with pytest.raises(ConvergenceError) as err:
        statics(tensions=[1.0] * 9, tip_force=(0.0, 0.2, 0.0), tol=1e-17)
    assert err.value.residual is not None and err.value.residual > 1e-17
    assert err.value.iterations is not None and "residual" in str(err.value)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"tensions": [-1.0] + [0.0] * 8}, "tensions"),
        ({"tensions": [1.0] * 8}, "tensions"),
        ({"tensions": [np.nan] + [0.0] * 8}, "tensions"),
        ({"tensions": ["1"] * 9}, "tensions"),
        ({"displacements": [60.0] + [0.0] * 8}, "displacements"),
        ({"tensions": [0.0] * 9, "tip_force": (0.0, np.inf, 0.0)}, "tip_force"),
        ({"tensions": [0.0] * 9, "gravity": (0.0, 9.81)}, "gravity"),
        ({}, "tensions"),
        ({"tensions": [0.0] * 9, "displacements": [0.0] * 9}, "tensions"),
        (
            {"tensions": [0.0] * 9, "steps_per_segment": 10, "intervals_per_segment": 4},
            "steps_per_segment",
        ),
        ({"tensions": [0.0] * 9, "tol": 0.0}, "tol"),
    ],
)
def test_bad_input_is_a_parameter_error_naming_it(kwargs, name):
    with pytest.raises(ParameterError) as err:
        statics(**kwargs)
    assert err.value.name == name
    assert "\n" not in str(err.value)


def test_warm_start_from_the_straight_robot_converges_and_equals_cold():
    """A loop's first steps: every tendon just taut and slack at once at the start."""
    model = RodModel()
    solver = RodSolver(model)
    assert np.all(solver.solve_displacements(np.zeros(9)).tensions_N == 0.0)
    step = 0.005 * np.array([1.0, -1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, 1.0])
    for k in (1, 2, 3):
        warm = solver.solve_displacements(k * step)
        cold = statics(displacements=k * step, model=model)
        assert warm.converged
        assert np.max(np.abs(warm.tip_mm - cold.tip_mm)) < 1e-9
        assert np.allclose(warm.tensions_N, cold.tensions_N, rtol=1e-6, atol=1e-9)


def test_a_singular_jacobian_refresh_ends_newton_at_its_last_point(monkeypatch):
    """A chord step that needs a fresh Jacobian where a forward-difference
    column is singular stops the iterations at the last point, with that
    point's evaluation and residual (it raised AttributeError on None)."""
    from tdcr_sys.rod import continuation
    from tdcr_sys.rod.shooting import Loads, System

    model = RodModel()
    tau = np.array([8.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 2.0])
    system = System(model, 16, 4, "tension", False)
    unloaded = Loads(tau, None, np.zeros(3), np.zeros(3), np.zeros(3))
    x0 = continuation.unloaded_start(system, unloaded)
    stale = system.jacobian(system.evaluate(x0, unloaded, full=True))
    real = system.evaluate

    def no_full_evaluation(x, loads, full=False):
        if full:
            raise np.linalg.LinAlgError("singular matrix")
        return real(x, loads, full=full)

    monkeypatch.setattr(system, "evaluate", no_full_evaluation)
    loaded = Loads(tau, None, np.array([0.0, 3.0, -1.0]), np.zeros(3), np.zeros(3))
    state, _ = continuation.newton(system, x0, loaded, 1e-8, 30, jac=stale, fresh=False)
    assert not state.converged
    monkeypatch.setattr(system, "evaluate", real)
    r = system.residual(system.evaluate(state.x, loaded), loaded)
    assert state.residual == float(np.max(np.abs(r)))
