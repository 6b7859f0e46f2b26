"""Wall time of 30 000 CoSimulation steps of the plant FMU through FMPy.

Beside it, in the same process, the same 30 000 steps of the pure Python
reference plant (``q <- q + dt q_dot``; ``psi = config_from_tendons(q)``,
``p = tip(psi)``), and the ratio.  Three ways through FMPy are timed:

* ``fmpy FMU2Slave``: the convenience calls ``setReal`` / ``doStep`` /
  ``getReal`` with Python lists, as a script would write them;
* ``FmuPlant.step``: :class:`tdcr_sys.fmi.FmuPlant`, which keeps its ctypes
  buffers between steps (what a closed loop would use);
* ``FmuPlant.step, no outputs``: set input and step only.

Each figure is the best of ``--repeat`` runs.  Run as
``python bench/bench_fmu.py [--steps N] [--repeat R] [--fmu PATH]``; without
``--fmu`` it builds the FMU into a temporary folder first (needs gcc).  It
prints figures only.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from tdcr_sys import Robot, simulate
from tdcr_sys import fmi as tfmi

DT = 1e-3


def python_plant(robot: Robot, q0: np.ndarray, q_dots: np.ndarray) -> np.ndarray:
    """The reference plant; returns the last outputs [p, psi, q].

    Parameters
    ----------
    robot : Robot
    q0 : ndarray, shape (9,)
        Initial tendon lengths, mm.
    q_dots : ndarray, shape (N, 9)
        Held tendon rates, mm/s.
    """
    q = q0.copy()
    y = None
    for u in q_dots:
        q = q + DT * u
        y = tfmi.reference_outputs(robot, q)
    return y


def fmpy_slave(path: Path, q_dots: np.ndarray) -> np.ndarray:
    """FMPy's ``FMU2Slave`` convenience API, one set/step/get per step."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(path))
    unzip = fmpy.extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [vr[n] for n in tfmi.INPUT_NAMES]
    outs = [vr[n] for n in tfmi.OUTPUT_NAMES]
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="bench",
    )
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    y = None
    rows = q_dots.tolist()
    for k, u in enumerate(rows):
        s.setReal(ins, u)
        s.doStep(k * DT, DT)
        y = s.getReal(outs)
    s.terminate()
    s.freeInstance()
    return np.array(y)


def plant_steps(path: Path, q_dots: np.ndarray, outputs: bool) -> np.ndarray:
    """:class:`FmuPlant` stepping (with or without reading the outputs each step)."""
    with tfmi.FmuPlant(path, dt=DT) as plant:
        if outputs:
            for u in q_dots:
                y = plant.step(u)
        else:
            s = plant._slave  # set + step only: the FMU's own cost plus ctypes
            for k, u in enumerate(q_dots):
                plant._in_np[:] = u
                s.fmi2SetReal(s.component, plant._in_vr, 9, plant._in_val)
                s.fmi2DoStep(s.component, k * DT, DT, 1)
            y = plant.outputs()
    return y


def best_of(repeat: int, fn, *args) -> tuple[float, object]:
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="steps (default 30000)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure, best kept")
    parser.add_argument("--fmu", type=Path, default=None, help="existing .fmu (default: build)")
    args = parser.parse_args()

    robot = Robot()
    rng = np.random.default_rng(1)
    # bounded random walk of the tendons around the straight pose
    q_dots = rng.uniform(-5.0, 5.0, (args.steps, 9))
    q0 = robot.tendon_lengths(np.zeros(6))

    with tempfile.TemporaryDirectory() as tmp:
        path = args.fmu or tfmi.build_fmu(Path(tmp) / "tdcr_plant.fmu", robot=robot)
        t_py, y_py = best_of(args.repeat, python_plant, robot, q0, q_dots)
        t_slave, y_slave = best_of(args.repeat, fmpy_slave, path, q_dots)
        t_plant, y_plant = best_of(args.repeat, plant_steps, path, q_dots, True)
        t_bare, _ = best_of(args.repeat, plant_steps, path, q_dots, False)
        # the closed loop, all-Python vs co-simulated (the FMU in place of the plant)
        loop_py = simulate("circle", "none")
        loop_fmu = simulate("circle", "none", plant=tfmi.fmu_plant_block(path, dt=DT))

    n = args.steps
    print(f"python {platform.python_version()}, {platform.machine()}, {n} steps of dt = {DT} s")
    print(f"{'run':32s} {'wall [s]':>9s} {'us/step':>9s} {'vs Python':>10s}")
    for name, t in (
        ("Python reference plant", t_py),
        ("FMU: fmpy FMU2Slave", t_slave),
        ("FMU: FmuPlant.step", t_plant),
        ("FMU: FmuPlant.step, no outputs", t_bare),
    ):
        print(f"{name:32s} {t:9.3f} {1e6 * t / n:9.2f} {t / t_py:9.2f}x")
    diff = max(np.max(np.abs(y_slave - y_py)), np.max(np.abs(y_plant - y_py)))
    print(f"final outputs, max |FMU - Python| = {diff:.2e} (mm / rad)")
    t_lp, t_lf = loop_py.metrics["wall_time_s"], loop_fmu.metrics["wall_time_s"]
    gap = np.abs(loop_py.outputs["p"] - loop_fmu.outputs["p"]).max()
    print(f"30 s circle closed loop, all-Python plant   {t_lp:7.3f} s  1.00x")
    print(f"30 s circle closed loop, FMU co-simulation  {t_lf:7.3f} s  {t_lf / t_lp:.2f}x")
    print(f"co-simulated vs all-Python tip, max |diff| = {gap:.2e} mm")


if __name__ == "__main__":
    main()
