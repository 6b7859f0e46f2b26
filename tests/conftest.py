"""Fixtures shared by the unit and system tests, and the slow tier.

Every test under ``tests/system/`` (the paper's experiments, co-simulation,
the command line end to end) and the unit tests of :data:`SLOW_UNIT`
(FMUs, C builds, figures written to files: seconds per test) are marked
``slow``, so ``pytest -m "not slow"`` is the quick tier a developer runs
while working (under a minute on 2 cores).  Tests that share a cached long
run carry the same ``xdist_group`` mark, so that run is made once, on one
worker of pytest-xdist (``--dist loadgroup``).
"""

import os
import subprocess
import sys
from pathlib import Path

# One BLAS thread per process, set before numpy loads (here, in every xdist
# worker, and inherited by the CLI subprocesses): the suite already runs one
# worker per core, and BLAS threads on top of that cost several times the
# CPU on a 2-core machine for the same results.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import pytest  # noqa: E402 (after the BLAS settings)

from tdcr_sys.robot import Robot  # noqa: E402

SYSTEM = Path(__file__).parent / "system"
UNIT = Path(__file__).parent / "unit"
# the unit tests that take seconds each: the FMUs' (they compile C and run
# importers), the compiled engine's builds, figures written to files, the
# path studies, process pools, the direction workspaces (many optimisations),
# the rod's fine discretisations
SLOW_UNIT = (
    UNIT / "fmi",
    UNIT / "compiled" / "test_build.py",
    UNIT / "compiled" / "test_rod.py",
    UNIT / "plotting" / "test_simulation_figures.py",
    UNIT / "plotting" / "test_stability_figures.py",
    UNIT / "plotting" / "test_study_figures.py",
    UNIT / "plotting" / "test_workspace_figures.py",
    UNIT / "test_workspace.py",
    UNIT / "stability" / "test_studies.py",
    UNIT / "study" / "test_report.py",
    UNIT / "study" / "test_pool.py",
    UNIT / "rod" / "test_accuracy.py",
    UNIT / "rod" / "test_equilibrium.py",
    UNIT / "rod" / "test_defaults.py",
    UNIT / "study" / "test_plants.py",
)


def _slow(path: Path) -> bool:
    return SYSTEM in path.parents or any(p == path or p in path.parents for p in SLOW_UNIT)


def pytest_collection_modifyitems(config, items):
    """Mark the slow tier ``slow`` and run it first.

    Its long runs then start at once on both xdist workers and the many
    short unit tests fill the gaps at the end, instead of one worker
    finishing a 20 s run while the other waits.
    """
    slow = []
    for item in items:
        if _slow(Path(str(item.fspath))):
            item.add_marker(pytest.mark.slow)
            slow.append(item)
    first = set(slow)
    items[:] = slow + [item for item in items if item not in first]


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The paper's robot (immutable, so one instance serves every test)."""
    return Robot()


@pytest.fixture
def cli():
    """Run ``tdcr-sys ARGS...`` in this process (``support.cli.run_main``): a CompletedProcess."""
    from support.cli import run_main

    def run(*args, timeout: float | None = None):
        code, out, err = run_main(args)
        return subprocess.CompletedProcess(["tdcr-sys", *args], code, out, err)

    return run


@pytest.fixture
def run_cli():
    """Run ``tdcr-sys ARGS...`` in a subprocess, as a user would; returns the CompletedProcess."""

    def run(*args, timeout: float = 300):
        return subprocess.run(
            [sys.executable, "-m", "tdcr_sys", *args],
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    return run
