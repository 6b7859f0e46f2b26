"""Shared by the FMI 2 and FMI 3 tests: poses, held input sequences and the Python reference plant.

Not a test module (no ``test_`` prefix); the FMU tests import it.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys import Robot
from tdcr_sys import fmu as tfmu

N_STEPS = 40
DT = 1e-3


def random_psi(rng, zero_segments=()) -> np.ndarray:
    """A random configuration (rad) with the given segments exactly straight."""
    psi = np.empty(6)
    psi[0::2] = rng.uniform(0.0, 1.2, 3)
    psi[1::2] = rng.uniform(-math.pi, math.pi, 3)
    for k in zero_segments:
        psi[2 * k] = 0.0
    return psi


def configurations() -> list[np.ndarray]:
    """Random poses plus the straight one and poses with single straight segments."""
    rng = np.random.default_rng(20240611)
    return [
        np.zeros(6),
        random_psi(rng),
        random_psi(rng, zero_segments=(1,)),
        random_psi(rng, zero_segments=(0, 2)),
        random_psi(rng),
    ]


def input_sequence(rng, n=N_STEPS) -> np.ndarray:
    """Piecewise-constant tendon rates (mm/s), with a few quiet and common-mode steps."""
    u = rng.uniform(-5.0, 5.0, (n, 9))
    u[:3] = 0.0  # the start pose is held for a while (theta stays exactly 0 if it was)
    u[3:6] = np.repeat(rng.uniform(-5.0, 5.0, (3, 3)), 3, axis=1)  # uniform per segment
    return u


def step_times(n=N_STEPS, dt=DT) -> np.ndarray:
    """Communication points t_k = k dt (never accumulated), s."""
    return np.array([k * dt for k in range(n + 1)])


# The Python reference plant: q[k+1] = q[k] + h_k q_dot[k] with the input held
# over the step; outputs [p, psi, q].  One function, so that another plant can
# replace it.
def reference_plant(robot: Robot, psi_s, q_dots, times) -> np.ndarray:
    """Outputs [p, psi, q] at every communication point, from psi_s (rad)."""
    q = robot.tendon_lengths(psi_s)
    out = [tfmu.reference_outputs(robot, q)]
    for k, u in enumerate(q_dots):
        q = q + (times[k + 1] - times[k]) * u
        out.append(tfmu.reference_outputs(robot, q))
    return np.array(out)


def held_signal(q_dots, times) -> np.ndarray:
    """FMPy input table holding q_dots[k] on [t_k, t_k+1): a duplicate time per switch."""
    rows = [(times[0], *q_dots[0])]
    for k in range(1, len(q_dots)):
        rows.append((times[k], *q_dots[k - 1]))
        rows.append((times[k], *q_dots[k]))
    rows.append((times[-1], *q_dots[-1]))
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in tfmu.INPUT_NAMES])


def fmpy_outputs(result) -> np.ndarray:
    """FMPy result columns in the order [p, psi, q]."""
    return np.array([result[n] for n in tfmu.OUTPUT_NAMES]).T


def check_failed_instantiation(fmu_path, tmp_path, monkeypatch, message: str) -> None:
    """An FmuPlant with an empty instance name fails quoting ``message`` and leaves no files."""
    import tempfile

    import pytest

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where fmpy.extract unzips
    with pytest.raises(ValueError, match=message):
        tfmu.FmuPlant(fmu_path, instance_name="")
    assert list(scratch.iterdir()) == []
