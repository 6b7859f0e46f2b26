"""The one runner: its solvers, engines, recorder interface and refusals."""

import numpy as np
import pytest

from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import closed_loop
from tdcr_sys.loop.runner import TOLERANCES, run
from tdcr_sys.recording import Recording, Trace

PSI = [0.3, 0.2, 0.25, 1.0, 0.2, 2.0]


def test_euler_steps_of_the_continuous_loop_are_the_discrete_loop_bit_for_bit():
    dt = 2e-3
    cont, disc = closed_loop(dt=0, disturbance="paper"), closed_loop(dt=dt, disturbance="paper")
    a, b = Trace(), Trace()
    end_a = run(cont, cont.initial_state(PSI), 300, a, dt=dt)
    end_b = run(disc, disc.initial_state(PSI), 300, b)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert np.array_equal(end_a.state, end_b.state)
    assert np.array_equal(a.time, np.arange(301) * dt)


class _StopAfter(Recording):
    def __init__(self, chunks):
        self.chunks, self.seen = chunks, []

    def add(self, start, times, y, x):
        self.seen.append((start, times.size))

    def stop(self, state):
        return len(self.seen) >= self.chunks


@pytest.mark.parametrize("engine", ["fast", "compiled", "control"])
def test_a_recorder_ends_the_run_after_a_chunk(engine):
    loop = closed_loop(dt=1e-3)
    rec = _StopAfter(2)
    end = run(loop, loop.initial_state(PSI), 1000, rec, engine=engine, chunk=100)
    assert rec.seen == [(0, 100), (100, 100)]
    assert end.steps == 199 and end.stopped
    # the state after step 199 is the one the uninterrupted run starts step 200 from
    whole = Trace()
    run(loop, loop.initial_state(PSI), 200, whole, engine="fast")
    assert np.array_equal(end.state, whole.x[:, 200])


def test_the_adaptive_solver_has_one_set_of_tolerances_and_given_times():
    loop = closed_loop(dt=0)
    times = np.linspace(0.0, 0.2, 5)
    trace = Trace()
    run(loop, loop.initial_state(PSI), 4, trace, dt=0.05, solver="adaptive", times=times)
    assert np.array_equal(trace.time, times)
    assert TOLERANCES == {"rtol": 1e-8, "atol": 1e-11}


@pytest.mark.parametrize(
    "dt, kwargs, needle",
    [
        (1e-3, {"solver": "adaptive"}, "integrates a continuous loop"),
        (0.0, {"engine": "control", "dt": 1e-3}, "engine='control' needs solver='fixed'"),
        (0.0, {"engine": "compiled", "dt": 1e-3}, "Euler steps of a continuous loop"),
        (1e-3, {"dt": 2e-3}, "cannot step at"),
        (0.0, {}, "needs dt"),
        (1e-3, {"engine": "numba"}, "engine"),
    ],
)
def test_what_the_runner_refuses(dt, kwargs, needle):
    loop = closed_loop(dt=dt)
    with pytest.raises(ParameterError, match=needle):
        run(loop, loop.initial_state(), 10, Trace(), **kwargs)


def test_the_trace_keeps_every_kth_step_across_chunks():
    loop = closed_loop(dt=1e-3)
    every, full = Trace(every=7), Trace()
    run(loop, loop.initial_state(PSI), 250, every, chunk=13)
    run(loop, loop.initial_state(PSI), 250, full)
    assert np.array_equal(every.x, full.x[:, ::7]) and np.array_equal(every.y, full.y[:, ::7])
