"""The compiled Jacobi run (fmu/engine.c's tdcr_engine_run_jacobi) against the Python one.

``simulate_jacobi(..., engine="compiled")`` must give the numbers of
``simulate_jacobi(...)``, whose Python blocks, :class:`~tdcr_sys.cosim.JacobiPlantBlock`
and :class:`~tdcr_sys.cosim.ClockTrajectory` are the reference: on each master's clock,
from straight and from a bent start with the paper disturbance, the states bit for bit
and every output bit for bit, but ``q_dot_cmd`` while the measured pose is straight.
There the IK falls back to the pseudo-inverse, whose C SVD (fmu/blocks.c,
``pinv_apply_svd``) is the same result to round-off, not the same operations; the
motors saturate on those steps, so the rates and the states stay equal.  The errors
(a non-finite value later in a run, what the engine refuses) are the Python engine's.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from tdcr_sys.compiled import engine
from tdcr_sys.cosim import CLOCKS, JacobiPlantBlock, simulate_jacobi
from tdcr_sys.errors import NonFiniteError, ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import FunctionTrajectory
from tdcr_sys.simulate import simulate

BENT = (0.35, 0.6, 0.25, -1.2, 0.4, 2.5)  # rad: every segment bent, phi all different
STARTS = {
    "straight": dict(),
    "bent-paper": dict(disturbance="paper", psi_s=BENT),
}
DURATION = 1.0  # s: 1000 steps, ~0.25 s of Python each


@functools.cache
def python_run(clock, start):
    """The reference: the Python engine's Jacobi run (made once per case)."""
    return simulate_jacobi("circle", clock=clock, duration=DURATION, **STARTS[start])


def compiled_run(clock, start):
    return simulate_jacobi(
        "circle", clock=clock, duration=DURATION, engine="compiled", **STARTS[start]
    )


def assert_same_jacobi_run(py, comp):
    assert comp.params["engine"] == "compiled" and py.params["engine"] == "fast"
    assert list(comp.outputs.keys()) == list(py.outputs.keys())
    np.testing.assert_array_equal(comp.time, py.time)
    np.testing.assert_array_equal(comp.states, py.states)
    straight = np.all(py.outputs["psi"] == 0.0, axis=0)  # the measured pose
    for key in py.outputs:
        got, ref = comp.outputs[key], py.outputs[key]
        if key.startswith("q_dot_cmd["):
            np.testing.assert_array_equal(got[~straight], ref[~straight], err_msg=key)
            np.testing.assert_allclose(got[straight], ref[straight], rtol=0, atol=1e-12)
        else:
            np.testing.assert_array_equal(got, ref, err_msg=key)
    for key, val in py.metrics.items():
        if key != "wall_time_s":
            assert comp.metrics[key] == val, key


@pytest.mark.parametrize("start", list(STARTS))
@pytest.mark.parametrize("clock", CLOCKS)
def test_compiled_jacobi_run_equals_the_python_one(clock, start):
    py = python_run(clock, start)
    assert_same_jacobi_run(py, compiled_run(clock, start))
    straight = np.all(py.outputs["psi"] == 0.0, axis=0)
    # from straight the master's initial exchange and its one-step delay both
    # show the start pose: steps 0 and 1; a bent start never shows it
    assert np.flatnonzero(straight).tolist() == ([0, 1] if start == "straight" else [])


def test_the_measured_state_carries_across_chunks(monkeypatch):
    # chunks of 97 steps: every chunk call starts from the previous one's
    # true and measured states (and the reach check reads the clock in chunks)
    monkeypatch.setattr(engine, "CHUNK_STEPS", 97)
    py = python_run("libcosim", "bent-paper")
    assert_same_jacobi_run(py, compiled_run("libcosim", "bent-paper"))


def test_the_clock_and_the_delay_are_what_the_c_run_reads():
    """The master's times, step sizes and delay change the C run, as they change the Python one."""
    exact = compiled_run("exact", "bent-paper")
    for clock in ("libcosim", "ecos"):
        got = compiled_run(clock, "bent-paper")
        assert np.any(got.outputs["p_d"] != exact.outputs["p_d"]), clock  # the path's times
    libcosim = compiled_run("libcosim", "bent-paper")
    assert np.any(libcosim.states != exact.states)  # its step sizes are not all dt
    # the controller sees the plant one step late: its p is the state before the last step
    plain = simulate("circle", "paper", duration=DURATION, psi_s=BENT, engine="compiled")
    np.testing.assert_array_equal(exact.outputs["q"][:, 1:], exact.states[:, :-1])
    np.testing.assert_array_equal(exact.outputs["q"][:, 0], exact.states[:, 0])
    assert np.any(exact.outputs["p"] != plain.outputs["p"])


def test_a_non_finite_value_later_in_a_run_is_the_python_engines_error():
    # motors without a speed or length limit and a huge gain: the tendons run
    # away until the plant's configuration overflows (the measured one a step later)
    got = []
    for eng in ("fast", "compiled"):
        with pytest.raises(NonFiniteError) as info:
            simulate_jacobi(
                "circle",
                clock="ecos",
                engine=eng,
                omega_max=1e300,
                hold=False,
                kp=1e3,
                duration=0.2,
            )
        e = info.value
        got.append((str(e), e.block, e.signal, e.time))
    assert got[0] == got[1]
    assert got[0][1] == "plant" and 0.0 < got[0][3] < 0.2


def test_what_the_compiled_jacobi_run_does_not_run_is_refused():
    path = FunctionTrajectory(lambda t: (40.0, 0.0, 120.0 + t))
    with pytest.raises(ParameterError, match=r"ClockTrajectory around a FunctionTrajectory"):
        simulate_jacobi(trajectory=path, clock="libcosim", duration=0.01, engine="compiled")
    # a plant of another robot than the loop's
    other = JacobiPlantBlock(Robot(d=3.5), 1e-3)
    with pytest.raises(ParameterError, match=r"Jacobi plant of the loop's own robot"):
        simulate("circle", duration=0.01, plant=other, engine="compiled")
    # any other replacement plant, as before
    from tdcr_sys.blocks import plant_block

    with pytest.raises(ParameterError, match=r"replacement plant.*engine='fast'"):
        simulate("circle", duration=0.01, plant=plant_block(Robot(), 1e-3), engine="compiled")
