"""Benchmark of the loop on the Cosserat-rod plant: the paper's circle, Python and compiled.

Runs of ``tdcr_sys.simulate("circle", plant=CosseratPlant(...))`` (fixed
step, 1 ms) with a 0.5 N tip force from 10 s: on the Python path (the fast
evaluator, tdcr_sys.rod.RodSolver) and on the compiled one (the loop and the
C rod solver in C, ``engine="compiled"``; also with the rod solver on
``--threads`` threads, whose tips must equal the serial ones), beside the same run on the CC
plant (the baseline), all measured in the same process.  Printed: wall and
CPU seconds per simulated second of each, the compiled path's speedup over
the Python one, the rod solves and Newton (shooting) iterations per step
under the warm start, and the largest distance of the two paths' tips over
the run (every step kept).  The targets on a 2-core machine: at most 5 s of
wall time per simulated second on the Python path, 0.2 s on the compiled
one.

    python bench/bench_cosserat_loop.py [--duration 30] [--force 0 0.5 0] [--time 10]
        [--skip-python] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import tdcr_sys
from tdcr_sys.plants.cosserat import CosseratPlant, step_load
from tdcr_sys.robot import Robot


def timed(**kwargs) -> tuple[float, float, object]:
    """Wall and CPU seconds of one ``simulate`` call, and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    res = tdcr_sys.simulate("circle", **kwargs)
    return time.perf_counter() - w0, time.process_time() - c0, res


def rod_run(args, engine: str, threads: int = 1):
    """``(wall, cpu, result, solver stats)`` of the rod plant's run on ``engine``."""
    plant = CosseratPlant(Robot(), load=step_load(args.force, args.time), threads=threads)
    wall, cpu, res = timed(duration=args.duration, plant=plant, engine=engine)
    return wall, cpu, res, plant.solver_stats


def report(name: str, per: float, wall: float, cpu: float, stats: dict, target: float) -> None:
    """One path's line: s per simulated second and Newton iterations per step."""
    print(
        f"{name}: {wall / per:.3f} s wall, {cpu / per:.3f} s CPU per simulated second "
        f"(target <= {target:g} s wall); rod solves {stats['solves']}, Newton iterations "
        f"per step {stats['iterations'] / max(stats['solves'], 1):.3f}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time, s (30)")
    ap.add_argument("--force", type=float, nargs=3, default=(0.0, 0.5, 0.0), help="tip force, N")
    ap.add_argument("--time", type=float, default=10.0, help="when the force starts, s (10)")
    ap.add_argument("--skip-python", action="store_true", help="time the compiled path only")
    ap.add_argument(
        "--threads",
        type=int,
        default=2,
        help="also the compiled path with the rod solver on this many threads (2; 1: not)",
    )
    args = ap.parse_args(argv)
    per = args.duration
    # the compiled library is built (or found) before anything is timed
    tdcr_sys.simulate("circle", duration=0.002, plant={"kind": "cosserat"}, engine="compiled")
    cc_wall, cc_cpu, _ = timed(duration=args.duration, max_points=2)
    print(
        f"circle, {args.duration:g} s at 1 ms, tip force {tuple(args.force)} N from {args.time:g} s"
    )
    print(
        f"CC plant (baseline): {cc_wall / per:.4f} s wall, {cc_cpu / per:.4f} s CPU "
        "per simulated second"
    )
    c_wall, c_cpu, c_res, c_stats = rod_run(args, "compiled")
    report("Cosserat, compiled", per, c_wall, c_cpu, c_stats, 0.2)
    if args.threads > 1:
        t_wall, t_cpu, t_res, t_stats = rod_run(args, "compiled", args.threads)
        report(f"Cosserat, compiled, {args.threads} threads", per, t_wall, t_cpu, t_stats, 0.2)
        same = np.array_equal(t_res.outputs["p"], c_res.outputs["p"])
        print(
            f"{args.threads} threads over 1: {c_wall / t_wall:.2f}x wall; the tips "
            + ("equal bit for bit" if same else "DIFFER")
        )
    if args.skip_python:
        return 0
    wall, cpu, res, stats = rod_run(args, "fast")
    report("Cosserat, Python  ", per, wall, cpu, stats, 5.0)
    gap = np.linalg.norm(c_res.outputs["p"] - res.outputs["p"], axis=0)
    k = int(np.argmax(gap))
    print(
        f"compiled speedup over Python: {wall / c_wall:.1f}x wall, {cpu / c_cpu:.1f}x CPU; "
        f"largest tip difference {gap[k]:.3g} mm at t = {res.time[k]:g} s; "
        f"settling time {res.metrics['settling_time_s']} s (compiled "
        f"{c_res.metrics['settling_time_s']} s), largest tip error after it "
        f"{res.metrics['max_error_after_settling_mm']} mm"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
