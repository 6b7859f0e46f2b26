"""The analyses build each interconnection once: parameters change at call time.

A loop that differs from another only in its parameters (the search's gain,
the disturbance, the compensation) is the same interconnection; only a
new structure (another sample time, the loop cut open, the motor taking
the disturbance as an input) is built.
"""

import control as ct
import pytest

from tdcr_sys.stability.analysis import analyze
from tdcr_sys.stability.disturbance import disturbance_analysis
from tdcr_sys.stability.equilibrium import find_equilibrium

pytestmark = pytest.mark.xdist_group("builds")


@pytest.fixture
def builds(monkeypatch):
    """The names of the interconnected systems built while the test runs."""
    names = []
    real = ct.InterconnectedSystem.__init__

    def counting(self, *args, **kwargs):
        names.append(kwargs.get("name"))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(ct.InterconnectedSystem, "__init__", counting)
    return names


def test_analyze_builds_the_continuous_and_discrete_loops_and_the_cut_once(builds):
    analyze(dt=1e-3)
    # the search, the refinement and the continuous analysis share one loop
    assert sorted(builds) == ["actuated_plant", "tdcr", "tdcr"]


def test_the_disturbance_analysis_builds_each_structure_once(builds):
    eq = find_equilibrium()
    builds.clear()
    disturbance_analysis(eq, dt=1e-3, cases=("circle", "constant"), duration=0.5)
    # the discrete loop (its six runs differ in parameters only) and the loop
    # with the disturbance as an input at 0 and at dt (two compensations each)
    assert sorted(builds) == ["disturbed_loop", "disturbed_loop", "tdcr"]
