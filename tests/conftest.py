"""Fixtures shared by the unit and system tests; the slow tier is tests/system/.

Every test under ``tests/system/`` (the paper's experiments, co-simulation,
the command line end to end) is marked ``slow``, so ``pytest -m "not slow"``
runs the fast tier (tests/unit/) alone.  The experiments share their long
runs through a cache, one per scenario, so each scenario's tests run on one
worker of pytest-xdist.
"""

import subprocess
import sys
from pathlib import Path

import pytest

from tdcr_sys.robot import Robot

SYSTEM = Path(__file__).parent / "system"


def pytest_collection_modifyitems(config, items):
    """Mark the system tier ``slow``; keep the experiments' shared runs on one worker."""
    for item in items:
        path = Path(str(item.fspath))
        if SYSTEM in path.parents:
            item.add_marker(pytest.mark.slow)
        if path.name == "test_experiments.py":
            # the cached runs are per scenario: a group each
            scenario = "spiral" if "spiral" in item.name else "circle"
            item.add_marker(pytest.mark.xdist_group(f"experiments-{scenario}"))


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The paper's robot (immutable, so one instance serves every test)."""
    return Robot()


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
