"""Benchmark of the Cosserat-rod statics as a control loop calls it: warm-started solves.

The tendon lengths are the paper's circle (``tdcr_sys.simulate("circle")``,
1 ms steps, from ``--start`` on); each is solved in displacement mode
(``displacement = L_straight - q``) by one ``RodSolver`` that keeps its
last solutions, without and with a 0.5 N tip force (base frame y).  The
baseline, measured in the same run, is a cold solve (``statics``) of a
sample of the same points.  Printed: median, mean and 90th percentile wall
time per solve, the process CPU time per solve, mean Newton steps per
solve, and the ratios to the baseline; the target is a mean of at most
5 ms per warm solve.

    python bench/bench_rod.py [--steps 2000] [--start 5] [--lengths q|cc]

``--lengths cc`` uses the constant-curvature lengths of the configurations
(``Robot.tendon_lengths(psi)``) instead of the loop's ``q``, which carries
the common-mode drift of the saturated start (invisible to the
constant-curvature model, slack tendons on the rod).  BLAS threads are
limited to one (set before numpy loads): on a shared machine more threads
only cost time for these small matrices.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import tdcr_sys  # noqa: E402
from tdcr_sys.robot import Robot  # noqa: E402
from tdcr_sys.rod import RodModel, RodSolver, statics  # noqa: E402

FORCE = (0.0, 0.5, 0.0)  # N, base frame


def circle_lengths(start: float, steps: int, which: str) -> np.ndarray:
    """Tendon lengths (steps, 9) of the paper's circle at 1 ms from ``start`` s, mm."""
    res = tdcr_sys.simulate("circle", duration=round(start + steps * 1e-3 + 1e-3, 3))
    i0 = int(round(start / 1e-3))
    if which == "q":
        q = np.array([res.outputs[f"q[{i}]"] for i in range(9)]).T
        return q[i0 : i0 + steps]
    psi = np.array([res.outputs[f"psi[{i}]"] for i in range(6)]).T
    robot = Robot()
    return np.array([robot.tendon_lengths(p) for p in psi[i0 : i0 + steps]])


def warm_run(model, disp, force, **solver_kw) -> dict:
    """Time every warm solve of the sequence after the first (which starts cold)."""
    solver = RodSolver(model, **solver_kw)
    solver.solve_displacements(disp[0], tip_force=force)
    wall, cpu, its = [], [], []
    for d in disp[1:]:
        w0, c0 = time.perf_counter(), time.process_time()
        res = solver.solve_displacements(d, tip_force=force)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        its.append(res.iterations)
    return {"wall": np.array(wall), "cpu": np.array(cpu), "iterations": np.array(its)}


def cold_run(model, disp, force, count, **solver_kw) -> np.ndarray:
    """Wall time of cold solves of ``count`` points spread over the sequence."""
    out = []
    for d in disp[:: max(1, len(disp) // count)][:count]:
        w0 = time.perf_counter()
        statics(displacements=d, model=model, tip_force=force, **solver_kw)
        out.append(time.perf_counter() - w0)
    return np.array(out)


def numpy_call_us() -> float:
    """Time of one small numpy addition, us: how fast this machine is right now."""
    a = np.ones(64)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        a + a
    return (time.perf_counter() - t0) / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="1 ms steps solved (2000)")
    ap.add_argument("--start", type=float, default=5.0, help="first time of the circle, s (5)")
    ap.add_argument("--lengths", choices=("q", "cc"), default="q", help="the loop's q, or CC")
    ap.add_argument("--cold", type=int, default=20, help="cold solves of the baseline (20)")
    ap.add_argument("--steps-per-segment", type=int, default=None)
    ap.add_argument("--intervals-per-segment", type=int, default=None)
    args = ap.parse_args(argv)
    kw = {
        "steps_per_segment": args.steps_per_segment,
        "intervals_per_segment": args.intervals_per_segment,
    }
    model = RodModel()
    q = circle_lengths(args.start, args.steps, args.lengths)
    disp = model.straight_lengths() - q
    print(f"numpy call (machine speed now): {numpy_call_us():.2f} us")
    print(
        f"circle from {args.start:g} s, {args.steps} steps of 1 ms, lengths: {args.lengths}; "
        f"largest tendon change per step {np.max(np.abs(np.diff(q, axis=0))):.4f} mm"
    )
    for name, force in (("no tip load", (0.0, 0.0, 0.0)), ("0.5 N tip force", FORCE)):
        cold = cold_run(model, disp, force, args.cold, **kw)
        r = warm_run(model, disp, force, **kw)
        wall, cpu = r["wall"] * 1e3, r["cpu"] * 1e3
        base = np.median(cold) * 1e3
        print(
            f"{name}: warm solve median {np.median(wall):.2f} ms, mean {np.mean(wall):.2f} ms, "
            f"90 % {np.percentile(wall, 90):.2f} ms wall ({np.mean(cpu):.2f} ms CPU mean); "
            f"{np.mean(r['iterations']):.3f} Newton steps per solve (max {r['iterations'].max()}); "
            f"cold solve (baseline) median {base:.1f} ms: warm/cold = "
            f"{np.median(wall) / base:.3f}"
        )
    print(f"numpy call (machine speed after): {numpy_call_us():.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
