"""Long closed-loop runs shared by the system tests, each made once per pytest worker.

A test that uses a shared run carries its ``xdist_group`` mark (``shares``),
so every user of one run lands on the same worker (``--dist loadgroup``)
and the run is made once in the whole suite. The results are shared
objects: tests read them and never change them.
"""

import functools

import pytest

from tdcr_sys.simulate import simulate

DT = 1e-3


def run(scenario, disturbance="none", solver="fixed", **kw):
    """The closed-loop run at DT (keyword order and defaults do not change which run).

    Parameters
    ----------
    scenario, disturbance, solver : str
        As for :func:`tdcr_sys.simulate.simulate`.
    **kw
        Further :func:`~tdcr_sys.simulate.simulate` arguments (hashable values).
    """
    return _run(scenario, disturbance, solver, tuple(sorted(kw.items())))


@functools.cache
def _run(scenario, disturbance, solver, kw):
    return simulate(scenario, disturbance, dt=DT, solver=solver, **dict(kw))


def shares(scenario, disturbance="none", solver="fixed"):
    """Mark of a test that uses the default-length run ``run(scenario, disturbance, solver)``."""
    return pytest.mark.xdist_group(f"{scenario}-{disturbance}-{solver}")


def sharing(*values, **run):
    """A parameter set (``pytest.param(*values)``) of a test that uses the shared ``run``."""
    return pytest.param(*values, marks=shares(**run))
