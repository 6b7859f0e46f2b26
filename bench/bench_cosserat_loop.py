"""Benchmark of the loop on the Cosserat-rod plant: the paper's circle, Python path.

One run of ``tdcr_sys.simulate("circle", plant=CosseratPlant(...))`` (fixed
step, 1 ms, the fast evaluator) with a 0.5 N tip force from 10 s, beside the
same run on the CC plant (the baseline, measured in the same process).
Printed: wall and CPU seconds per simulated second of each, their ratio,
the rod solves and the Newton (shooting) iterations per solve under the
warm start.  The target is at most 5 s of wall time per simulated second on
the rod plant on a 2-core machine.

    python bench/bench_cosserat_loop.py [--duration 30] [--force 0 0.5 0] [--time 10]
"""

from __future__ import annotations

import argparse
import time

import tdcr_sys
from tdcr_sys.plants.cosserat import CosseratPlant, step_load
from tdcr_sys.robot import Robot


def timed(**kwargs) -> tuple[float, float, object]:
    """Wall and CPU seconds of one ``simulate`` call, and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    res = tdcr_sys.simulate("circle", **kwargs)
    return time.perf_counter() - w0, time.process_time() - c0, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time, s (30)")
    ap.add_argument("--force", type=float, nargs=3, default=(0.0, 0.5, 0.0), help="tip force, N")
    ap.add_argument("--time", type=float, default=10.0, help="when the force starts, s (10)")
    args = ap.parse_args(argv)
    robot = Robot()
    plant = CosseratPlant(robot, load=step_load(args.force, args.time))
    cc_wall, cc_cpu, _ = timed(duration=args.duration, max_points=2)
    wall, cpu, res = timed(duration=args.duration, plant=plant, max_points=2)
    stats = plant.solver_stats
    per = args.duration
    print(
        f"circle, {args.duration:g} s at 1 ms, tip force {tuple(args.force)} N from {args.time:g} s"
    )
    print(
        f"CC plant (baseline): {cc_wall / per:.4f} s wall, {cc_cpu / per:.4f} s CPU "
        "per simulated second"
    )
    print(
        f"Cosserat plant:      {wall / per:.3f} s wall, {cpu / per:.3f} s CPU per simulated "
        f"second (target <= 5 s wall); rod/CC wall ratio {wall / cc_wall:.1f}"
    )
    print(
        f"rod solves {stats['solves']}, Newton iterations per solve under the warm start "
        f"{stats['iterations'] / max(stats['solves'], 1):.3f}; "
        f"settling time {res.metrics['settling_time_s']} s, largest tip error after it "
        f"{res.metrics['max_error_after_settling_mm']} mm"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
