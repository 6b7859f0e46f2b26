"""Throughput of design-space studies: local workers and the Dask path.

Runs one 16-case grid (Kp x omega_max on the circle with the paper's
disturbance, 2 s runs by default) into fresh folders:

* serially in this process (``workers=1``),
* with 2 local worker processes (:mod:`tdcr_sys.study.pool`, the default path),
* on a ``dask.distributed.LocalCluster`` of 2 single-threaded worker
  processes, as ``study run --scheduler ADDRESS`` does.

Prints cases per minute for each, and the Dask path's overhead per case
against the local pool (wall-time difference / cases), plus each path's
overhead over the pure compute time of its cases (``elapsed_s``).  The
cluster's start-up is reported apart: with ``--scheduler`` the cluster
already runs.  A 2-case warm-up precedes each measured run, so imports in
fresh workers are not counted per case.  Figures only; nothing is asserted.

    python bench/bench_study.py [--duration 2.0] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from tdcr_sys.study import Base, Study, load_results, run_study


def grid(duration: float, kps=(5.0, 10.0, 30.0, 100.0)) -> Study:
    """The benchmark grid: len(kps) x 4 cases of ``duration`` s."""
    return Study(
        name="bench",
        base=Base(scenario="circle", disturbance="paper", dt=1e-3, duration=duration),
        sweep={"kp": list(kps), "omega_max": [0.25, 0.5, 0.75, 1.0]},
        metrics=["settling_time_s", "saturation_fraction"],
    )


def measure(study: Study, root: Path, tag: str, repeat: int, **kw) -> tuple[float, float]:
    """Run ``study`` into fresh folders ``repeat`` times.

    Returns
    -------
    (float, float)
        Median wall time of a whole run, s; median over runs of the mean
        compute time of a case (its ``elapsed_s``), s.
    """
    walls, computes = [], []
    for i in range(repeat):
        out = root / f"{tag}-{i}"
        start = time.perf_counter()
        res = run_study(study, out, **kw)
        walls.append(time.perf_counter() - start)
        assert res.executed == res.cases and res.failed == 0
        computes.append(statistics.fmean(r["elapsed_s"] for r in load_results(out)))
    return statistics.median(walls), statistics.median(computes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time per case, s")
    ap.add_argument("--repeat", type=int, default=3, help="runs per path (median reported)")
    args = ap.parse_args()
    study = grid(args.duration)
    warm = grid(args.duration, kps=(20.0,))  # 4 other cases, for the warm-up
    n = len(study.cases())
    print(f"{n}-case grid, {args.duration:g} s circle per case ({args.duration * 1000:.0f} steps)")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        run_study(warm, root / "warm-serial", workers=1)
        rows.append(
            ("serial (1 worker)", 1, *measure(study, root, "serial", args.repeat, workers=1))
        )
        run_study(warm, root / "warm-pool", workers=2)
        rows.append(
            ("local processes (2)", 2, *measure(study, root, "pool", args.repeat, workers=2))
        )
        try:
            from dask.distributed import LocalCluster
        except ImportError:
            LocalCluster = None
            print("dask.distributed is not installed: Dask path skipped")
        if LocalCluster is not None:
            t0 = time.perf_counter()
            with LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster:
                startup = time.perf_counter() - t0
                addr = cluster.scheduler_address
                run_study(warm, root / "warm-dask", scheduler=addr)
                rows.append(
                    (
                        "dask LocalCluster (2)",
                        2,
                        *measure(study, root, "dask", args.repeat, scheduler=addr),
                    )
                )
            print(f"LocalCluster start-up (not per case): {startup:.2f} s")
    print()
    print(
        f"{'path':<24}{'wall s':>8}{'cases/min':>11}{'compute s/case':>16}{'overhead s/case':>17}"
    )
    for name, workers, wall, compute in rows:
        overhead = wall * workers / n - compute
        print(f"{name:<24}{wall:8.2f}{60.0 * n / wall:11.1f}{compute:16.3f}{overhead:17.3f}")
    by = {r[0]: r for r in rows}
    if "dask LocalCluster (2)" in by:
        # The difference of the overheads is robust to the machine's load
        # (it changes the compute time of both paths); the raw wall-time
        # difference is printed too.
        dask, pool = by["dask LocalCluster (2)"], by["local processes (2)"]
        over = (dask[2] * 2 / n - dask[3]) - (pool[2] * 2 / n - pool[3])
        wall = (dask[2] - pool[2]) / n
        print(
            f"\nDask path vs local processes (2 workers each): {1000 * over:+.1f} ms of overhead "
            f"per case (raw wall-time difference {1000 * wall:+.1f} ms per case)"
        )
    print("overhead s/case = wall * workers / cases - mean compute time of a case")


if __name__ == "__main__":
    main()
