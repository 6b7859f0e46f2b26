"""Fixtures shared by the unit and system tests."""

import subprocess
import sys

import pytest

from tdcr_sys.robot import Robot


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
