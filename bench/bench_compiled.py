"""The compiled engine against the Python one: one run, one study, a Monte Carlo.

Prints, all measured in this run:

* the 30 s circle (30 001 steps at 1 ms) with ``engine="fast"`` (the
  Python blocks in signal-flow order) and ``engine="compiled"`` (the same
  loop in C, one call per chunk of 4096 steps), end to end through
  :func:`tdcr_sys.simulate.simulate` (loop construction, checks, metrics),
  and the floor: the same C steps in one call without recording or checks.
  Targets: compiled >= 50x fast, and within 2x of the floor;
* the 25-case ``examples/kp_speed_grid.toml`` study end to end (2 local
  workers, fresh folders) with each engine.  Target >= 10x;
* a Monte Carlo of the 10 s circle (random gain, speed limit, disturbance
  amplitude and phase, start pose) with the compiled engine on 2 workers:
  ``--mc-cases`` cases (default 10 000; a smaller number is extrapolated
  linearly to 10 000).  Target < 10 min for 10 000.

Figures only; nothing is asserted.

    python bench/bench_compiled.py [--mc-cases 10000] [--skip-study] [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

from tdcr_sys.compiled.engine import engine_library, floor_seconds
from tdcr_sys.loop import closed_loop, initial_state
from tdcr_sys.simulate import simulate
from tdcr_sys.study import Study, load_results, load_study, run_study

ROOT = Path(__file__).resolve().parents[1]
MC_TARGET_CASES = 10_000


def best_of(repeat: int, fn) -> float:
    """Fastest wall time of ``repeat`` calls of ``fn()``, s."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def circle(repeat: int) -> None:
    """The 30 s circle: fast vs compiled vs the C floor."""
    engine_library()  # built (or found in the cache) before anything is timed
    simulate("circle", engine="compiled", duration=1.0)
    t_fast = best_of(1, lambda: simulate("circle", engine="fast"))
    t_comp = best_of(repeat, lambda: simulate("circle", engine="compiled"))
    sys = closed_loop("circle", dt=1e-3)
    t_floor = floor_seconds(sys, 30_000, 1e-3, initial_state(sys), repeat=repeat)
    steps = 30_001
    print("30 s circle, 30 001 steps at 1 ms, end to end (simulate):")
    for what, sec in (
        ("fast (Python blocks)", t_fast),
        ("compiled (C, chunks)", t_comp),
        ("C floor (no rec./checks)", t_floor),
    ):
        print(f"  {what:<26}{sec * 1e3:9.1f} ms  {sec / steps * 1e6:7.2f} us/step")
    print(f"  compiled vs fast: {t_fast / t_comp:.0f}x faster (target >= 50x)")
    print(f"  compiled vs floor: {t_comp / t_floor:.2f}x the floor (target <= 2x; issue: 34 ms)")


def study_run(study: Study, root: Path, tag: str, workers: int, engine: str):
    """(wall s, mean elapsed_s per case) of one fresh run of ``study``."""
    out = root / tag
    start = time.perf_counter()
    res = run_study(study, out, workers=workers, engine=engine)
    wall = time.perf_counter() - start
    if res.failed:
        print(f"  note: {res.failed} of {res.cases} cases failed ({tag})")
    per_case = statistics.fmean(r["elapsed_s"] for r in load_results(out))
    return wall, per_case


def grid(root: Path) -> None:
    """The 25-case kp_speed_grid study, 2 workers, fast vs compiled."""
    study = load_study(ROOT / "examples" / "kp_speed_grid.toml")
    n = len(study.cases())
    # warm-up of the worker start and imports is part of an end-to-end run: not removed
    t_fast, c_fast = study_run(study, root, "grid-fast", 2, "fast")
    t_comp, c_comp = study_run(study, root, "grid-compiled", 2, "compiled")
    print(f"\n{n}-case examples/kp_speed_grid.toml (10 s circle), 2 workers, end to end:")
    print(f"  fast      {t_fast:7.2f} s   {c_fast * 1e3:8.1f} ms per case (inside the worker)")
    print(f"  compiled  {t_comp:7.2f} s   {c_comp * 1e3:8.1f} ms per case (inside the worker)")
    print(f"  compiled vs fast: {t_fast / t_comp:.1f}x faster end to end (target >= 10x)")


def monte_carlo_study(count: int) -> Study:
    """The 10 s circle with random gains, speed limit, disturbance and start pose."""
    return Study(
        name="compiled_montecarlo",
        base={
            "scenario": "circle",
            "disturbance": "paper",
            "dt": 1e-3,
            "duration": 10.0,
        },
        sample={
            "count": count,
            "seed": 16,
            "kp": {"distribution": "uniform", "low": 5.0, "high": 60.0},
            "omega_max": {"distribution": "uniform", "low": 0.3, "high": 1.0},
            "dist_amplitude": {"distribution": "uniform", "low": 0.0, "high": 6.0},
            "dist_phase": {"distribution": "uniform", "low": 0.0, "high": 2 * math.pi},
            "psi_s[0]": {"distribution": "uniform", "low": 0.0, "high": 0.3},
        },
        metrics=["settling_time_s", "max_error_after_5s_mm", "saturation_fraction"],
    )


def monte_carlo(root: Path, count: int) -> None:
    """The Monte Carlo with the compiled engine on 2 workers; extrapolated to 10 000."""
    study = monte_carlo_study(count)
    wall, per_case = study_run(study, root, "mc", 2, "compiled")
    full = wall * MC_TARGET_CASES / count
    print(f"\nMonte Carlo, {count} cases of the 10 s circle, compiled, 2 workers:")
    print(f"  wall {wall:8.1f} s   {per_case * 1e3:7.1f} ms per case (inside the worker)")
    if count != MC_TARGET_CASES:
        print(f"  extrapolated to {MC_TARGET_CASES}: {full / 60:.1f} min (target < 10 min)")
    else:
        print(f"  {MC_TARGET_CASES} cases: {full / 60:.1f} min (target < 10 min)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="compiled runs timed (fastest counts)")
    ap.add_argument(
        "--mc-cases",
        type=int,
        default=MC_TARGET_CASES,
        help=f"Monte Carlo cases (default {MC_TARGET_CASES}; fewer: extrapolated)",
    )
    ap.add_argument("--skip-study", action="store_true", help="skip the 25-case grid")
    ap.add_argument("--skip-mc", action="store_true", help="skip the Monte Carlo")
    args = ap.parse_args()
    circle(args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        if not args.skip_study:
            grid(root)
        if not args.skip_mc:
            monte_carlo(root, args.mc_cases)


if __name__ == "__main__":
    main()
