"""The one runner of the loop: every nonlinear run of the package goes through :func:`run`.

A simulation, the equilibrium search, the disturbance, robustness and
agreement runs, the Jacobi co-simulation and the compiled engine all step
a :class:`~tdcr_sys.loop.closed.ClosedLoop` from a state here, into a
:class:`~tdcr_sys.recording.Recording`, chunk by chunk.  Solvers:

* ``"fixed"`` on a discrete loop: the loop's own step at ``t_i = i dt``
  (the paper's 1 ms); on a continuous loop: explicit Euler at ``dt``,
  ``x_i+1 = x_i + dt f(t_i, x_i)`` (which is the discrete loop at ``dt``:
  the plant's discrete step is the same sum);
* ``"adaptive"`` on a continuous loop: scipy's LSODA at :data:`TOLERANCES`,
  the outputs evaluated afterwards on the grid ``t_i = i dt`` (or at given
  times).

Engines: ``"fast"`` (the signal-flow evaluator,
:class:`~tdcr_sys.loop.evaluator.LoopEvaluator`), ``"control"``
(python-control's ``input_output_response``, the reference; fixed solver
on a discrete loop), ``"compiled"`` (the loop's C twin,
:mod:`tdcr_sys.compiled.engine`).  Time is always ``t_i = i dt``, never
accumulated: the loop is sensitive to 1e-14 s changes of t where a
bending angle passes near zero.
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.errors import ParameterError, SolverError
from tdcr_sys.loop.closed import ClosedLoop
from tdcr_sys.loop.evaluator import LoopEvaluator
from tdcr_sys.parameters import ENGINES, SOLVERS
from tdcr_sys.progress import progress_bar
from tdcr_sys.recording import CHUNK_STEPS, RunEnd
from tdcr_sys.validation import check_choice, check_integer

__all__ = ["ENGINES", "SOLVERS", "TOLERANCES", "RunEnd", "run", "chunks"]


# LSODA's tolerances, the one set for every adaptive run.  solve_ivp's
# defaults are far too loose for this loop (RK45: 11.6 mm of tip error);
# rtol 1e-6 / atol 1e-8 leaves 0.002 mm on the circle, 1e-8 / 1e-11 1e-5 mm
# at the same cost (the outputs, evaluated afterwards, dominate), and the
# robustness runs follow deviations of 1e-3 mm and less.
TOLERANCES = {"rtol": 1e-8, "atol": 1e-11}


def chunks(steps: int, dt: float, size: int = CHUNK_STEPS, start: int = 0):
    """``(first index, times)`` of the chunks of the steps ``start`` to ``steps``: ``t_i = i dt``.

    Parameters
    ----------
    steps : int
        Last step index.
    dt : float
        Step, s.
    size : int, optional
        Steps per chunk.
    start : int, optional
        First step index.
    """
    for a in range(start, steps + 1, size):
        yield a, np.arange(a, min(steps + 1, a + size)) * dt


def run(
    loop,
    x0,
    steps: int,
    recorder,
    dt: float | None = None,
    solver: str = "fixed",
    engine: str = "fast",
    params: dict | None = None,
    times=None,
    chunk: int | None = None,
    progress: bool = False,
) -> RunEnd:
    """Run ``loop`` from ``x0`` over the steps 0 to ``steps`` into ``recorder``.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (:func:`tdcr_sys.loop.closed_loop`), or another system of
        its blocks (e.g. a loop cut open, with no inputs).
    x0 : array_like
        Start state (tendon lengths, mm, then any further plant state).
    steps : int
        Last step index (the run records ``steps + 1`` steps).
    recorder : tdcr_sys.recording.Recording
        Takes the chunks; may end the run (:meth:`~tdcr_sys.recording.Recording.stop`).
    dt : float, optional
        Step, s: default the loop's sample time; for a continuous loop the
        Euler step (fixed solver) or the output grid (adaptive solver).
    solver : {"fixed", "adaptive"}, optional
        See the module docstring.
    engine : {"fast", "control", "compiled"}, optional
        See the module docstring.
    params : dict, optional
        Parameter overrides (the loop is not built again).
    times : array_like, optional
        Output times of an adaptive run, s (default ``i dt``).
    chunk : int, optional
        Steps per chunk handed to the recorder (default
        :data:`tdcr_sys.recording.CHUNK_STEPS`).
    progress : bool, optional
        Show a progress bar.

    Returns
    -------
    RunEnd

    Raises
    ------
    NonFiniteError
        Naming block, signal and time of the first non-finite output.
    SolverError
        When LSODA fails.
    """
    steps, dt, chunk = _checked(loop, steps, dt, solver, engine, chunk)
    discrete = bool(loop.dt)
    x0 = np.array(x0, dtype=float)
    if engine == "compiled" and not isinstance(loop, ClosedLoop):
        raise ParameterError(
            f"engine='compiled' runs a loop of tdcr_sys.loop.closed_loop, got {loop!r}",
            name="loop",
        )
    if solver == "adaptive":
        rhs, outputs = _continuous(loop, engine, params)
        chunk = CHUNK_STEPS if chunk is None else chunk
        return _integrate(rhs, outputs, steps, dt, x0, recorder, times, chunk, progress)
    if engine == "compiled":
        if not discrete:
            raise ParameterError(
                "engine='compiled' steps the discrete loop or integrates the continuous one "
                "(solver='adaptive'); Euler steps of a continuous loop need engine='fast'",
                name="engine",
                value=engine,
            )
        from tdcr_sys.compiled.engine import run_compiled

        # (its own chunk unless one is asked for)
        return run_compiled(loop, steps, dt, x0, progress, recorder, params, chunk)
    chunk = CHUNK_STEPS if chunk is None else chunk
    if engine == "control":
        return _run_control(loop, steps, dt, x0, recorder, params, chunk)
    return _run_fixed(loop, steps, dt, x0, recorder, params, chunk, progress, discrete)


def _checked(loop, steps, dt, solver, engine, chunk):
    """``(steps, dt, chunk)`` of a run, once the combination is known to make sense."""
    check_choice("solver", solver, SOLVERS)
    check_choice("engine", engine, ENGINES)
    steps = check_integer("steps", steps, 0)
    chunk = None if chunk is None else check_integer("chunk", chunk, 1)
    discrete = bool(loop.dt)
    if dt is None:
        if not discrete:
            raise ParameterError("a continuous loop's run needs dt (its step or output grid)")
        dt = float(loop.dt)
    elif discrete and dt != loop.dt:
        raise ParameterError(
            f"the loop steps at dt = {loop.dt} s; a run of it cannot step at {dt} s",
            name="dt",
            value=dt,
        )
    if solver == "adaptive" and discrete:
        raise ParameterError(
            "the adaptive solver integrates a continuous loop (dt = 0); this one is discrete",
            name="solver",
            value=solver,
        )
    if engine == "control" and not (discrete and solver == "fixed"):
        raise ParameterError(
            "engine='control' needs solver='fixed' (the adaptive solver runs with "
            "engine='fast' or 'compiled')",
            name="engine",
            value=engine,
        )
    return steps, dt, chunk


def _run_fixed(loop, steps, dt, x0, rec, params, chunk, progress, discrete) -> RunEnd:
    """The fast engine's fixed steps: the loop's own (discrete) or explicit Euler (continuous)."""
    ev = LoopEvaluator(loop, params)
    xk = x0
    bar = progress_bar(steps + 1, progress, "step")
    try:
        for a, times in chunks(steps, dt, chunk):
            y = np.empty((loop.noutputs, times.size))
            x = np.empty((loop.nstates, times.size))
            for j, t in enumerate(times.tolist()):
                x[:, j] = xk
                if discrete:
                    yk, xk = ev.step(t, xk)
                else:
                    yk, fk = ev.step(t, xk)
                    xk = xk + dt * fk
                y[:, j] = yk
            rec.add(a, times, y, x)
            if bar is not None:
                bar.update(times.size)
            last = a + times.size - 1
            if rec.stop(xk):
                return RunEnd(last, xk, last < steps)
    finally:
        if bar is not None:
            bar.close()
    return RunEnd(steps, xk, False)


def _run_control(loop, steps, dt, x0, rec, params, chunk) -> RunEnd:
    """python-control's ``input_output_response`` of the whole run, then handed on in chunks."""
    import control as ct

    if params and isinstance(loop, ClosedLoop):
        params = loop.check_params(params)
    resp = ct.input_output_response(loop, np.arange(steps + 1) * dt, 0, x0, params=params)
    for a, times in chunks(steps, dt, chunk):
        sl = slice(a, a + times.size)
        rec.add(a, times, resp.outputs[:, sl], resp.states[:, sl])
        last = a + times.size - 1
        if last < steps and rec.stop(resp.states[:, last + 1]):
            return RunEnd(last, np.array(resp.states[:, last + 1]), True)
    # python-control gives the states at the sample times only: the run
    # ends with the state of its last step (stepping once more would move
    # a stateful plant, e.g. an FMU, past the run)
    last = np.array(resp.states[:, steps])
    rec.stop(last)
    return RunEnd(steps, last, False)


def _continuous(loop, engine: str, params):
    """``(rhs, outputs)`` of a continuous loop: the Python blocks or their C twin."""
    if engine == "compiled":
        from tdcr_sys.compiled.engine import continuous_loop

        return continuous_loop(loop, params)
    ev = LoopEvaluator(loop, params)

    def outputs(times, x):
        y = np.empty((loop.noutputs, times.size))
        for j, t in enumerate(times.tolist()):
            y[:, j] = ev.output(t, x[:, j])
        return y

    return ev.rhs, outputs


def _integrate(rhs, outputs, steps, dt, x0, rec, times, chunk, progress) -> RunEnd:
    """The continuous loop by LSODA at :data:`TOLERANCES`, its outputs afterwards, into ``rec``."""
    from scipy.integrate import solve_ivp

    grid = np.arange(steps + 1) * dt if times is None else np.asarray(times, dtype=float)
    if grid.size != steps + 1:
        raise ParameterError(
            f"an adaptive run of {steps} steps has {steps + 1} output times, got {grid.size}",
            name="times",
        )
    bar = progress_bar(int(round(grid[-1] * 100)), progress, "cs")
    last = [0]

    def counted(t, x):
        if bar is not None and int(t * 100) > last[0]:
            bar.update(int(t * 100) - last[0])
            last[0] = int(t * 100)
        return rhs(t, x)

    sol = solve_ivp(counted, (grid[0], grid[-1]), x0, method="LSODA", t_eval=grid, **TOLERANCES)
    if bar is not None:
        bar.close()
    if not sol.success:
        raise SolverError(f"adaptive solver failed: {sol.message}")
    for a in range(0, steps + 1, chunk):
        tc = grid[a : a + chunk]
        x = np.ascontiguousarray(sol.y[:, a : a + tc.size])
        rec.add(a, tc, outputs(tc, x), x)
        last = a + tc.size - 1
        if rec.stop(x[:, -1]):
            return RunEnd(last, x[:, -1], last < steps)
    return RunEnd(steps, np.array(sol.y[:, -1]), False)
