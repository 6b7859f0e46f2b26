"""The companion run in a child process: the same numbers as in this process, errors, stop."""

import numpy as np
import pytest

from tdcr_sys.companion import CompanionRun, cores
from tdcr_sys.errors import ParameterError


def test_parallel_companion_equals_the_serial_run():
    kwargs = {"scenario": "spiral", "disturbance": "paper", "duration": 0.4, "kp": 20.0}
    par = CompanionRun(kwargs, parallel=True)
    assert par.proc is not None and par.proc.is_alive()
    serial = CompanionRun(kwargs, parallel=False).result()
    got = par.result()
    assert par.proc is None  # collected and joined
    assert np.array_equal(got.time, serial.time)
    assert list(got.outputs) == list(serial.outputs)
    for key in serial.outputs:
        assert np.array_equal(got.outputs[key], serial.outputs[key])
    assert np.array_equal(got.states, serial.states)
    drop = ("wall_time_s",)
    assert {k: v for k, v in got.metrics.items() if k not in drop} == {
        k: v for k, v in serial.metrics.items() if k not in drop
    }
    assert got.params == serial.params and got.name == serial.name == "spiral"
    # rebuilt here: the loop of the companion's own disturbance
    assert got.system.params["compensation"] == serial.system.params["compensation"]
    assert got.system.robot.as_dict() == serial.system.robot.as_dict()


def test_an_error_of_the_child_is_raised_here_as_itself():
    job = CompanionRun({"scenario": "circle", "duration": 0.01, "kp": -1.0}, parallel=True)
    with pytest.raises(ParameterError, match="kp"):
        job.result()


def test_stop_ends_a_running_child():
    job = CompanionRun({"scenario": "circle", "duration": 600.0}, parallel=True)
    proc = job.proc
    job.stop()
    assert not proc.is_alive() and job.proc is None
    job.stop()  # again: nothing to do


def test_cores_counts_this_process_cores():
    assert cores() >= 1


class _Unwind(BaseException):
    """What the command line's SIGTERM handler raises (like ``cli.main.Terminated``)."""


def test_a_sigterm_at_once_ends_the_child_not_a_copy_of_the_caller():
    """stop() right after the fork, while the caller's SIGTERM handler unwinds.

    The forked child has that handler until it resets its own: a SIGTERM in
    that window used to unwind the child back into the caller's code (a CLI
    test then returned 143 from a copy of the test runner).
    """
    import os
    import signal

    def unwind(signum, frame):
        raise _Unwind

    me = os.getpid()
    previous = signal.signal(signal.SIGTERM, unwind)
    try:
        for _ in range(30):
            try:
                job = CompanionRun({"scenario": "circle", "duration": 600.0}, parallel=True)
                proc = job.proc
                job.stop()
            except _Unwind:
                if os.getpid() != me:
                    os._exit(77)  # the child ran the caller's code: a defect
                raise
            if os.getpid() != me:
                os._exit(77)
            assert proc.exitcode == -signal.SIGTERM, proc.exitcode
    finally:
        signal.signal(signal.SIGTERM, previous)
