"""Peak memory of `tdcr-sys simulate` against the run's duration (prints figures).

Each run is its own subprocess (`python -m tdcr_sys simulate ... --out DIR`),
and its peak resident set size is the child's `ru_maxrss` from `os.wait4`
(on Linux the largest of the child and the descendants it waited for, e.g.
the companion run's process).  A baseline (`python -c "import
tdcr_sys.simulate"`) is measured in the same way in the same session, so the
growth with the duration reads off directly: with the result file streamed
to disk and a bounded in-memory copy it should be flat.

    python bench/bench_memory.py                      # 30 s, 300 s, 3600 s circle
    python bench/bench_memory.py --durations 30 300   # shorter
    python bench/bench_memory.py --companion          # with the companion run (2 cores)
    python bench/bench_memory.py --api --durations 30 # and simulate()'s bytes per step

Without --companion the runs pass --no-companion (one core, half the
computing time); the figures are written in every run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_rss(cmd: list[str]) -> tuple[float, float, int]:
    """Run ``cmd``; return (peak RSS in MB, wall time in s, exit status)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    err = proc.stderr.read().decode(errors="replace").strip()
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        print(f"  (exit status {proc.returncode}: {err.splitlines()[-1] if err else ''})")
    # ru_maxrss is in KiB on Linux
    return usage.ru_maxrss / 1024.0, wall, proc.returncode


def api_bytes_per_step(durations=(10.0, 20.0)) -> float:
    """Bytes per step that ``simulate()`` holds at its peak (tracemalloc; slope of two runs).

    Both runs are many step chunks long, so the fixed chunk buffers cancel.
    """
    import tracemalloc

    from tdcr_sys.simulate import simulate

    simulate("circle", duration=0.01)  # imports and first-call caches outside the measure
    peaks = []
    for duration in durations:
        tracemalloc.start()
        res = simulate("circle", duration=duration)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        del res
    return (peaks[1] - peaks[0]) / ((durations[1] - durations[0]) / 1e-3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[30.0, 300.0, 3600.0])
    parser.add_argument("--companion", action="store_true", help="keep the companion run")
    parser.add_argument("--format", choices=["csv", "parquet"], default="csv")
    parser.add_argument("--record-every", type=int, default=1)
    parser.add_argument("--api", action="store_true", help="also simulate()'s bytes per step")
    args = parser.parse_args()
    py = sys.executable
    base, wall, _ = peak_rss([py, "-c", "import tdcr_sys.simulate"])
    print(f"baseline  import tdcr_sys.simulate       peak RSS {base:7.1f} MB  ({wall:.1f} s)")
    with tempfile.TemporaryDirectory() as tmp:
        for duration in args.durations:
            out = Path(tmp) / f"run{duration:g}"
            cmd = [py, "-m", "tdcr_sys", "simulate", "--scenario", "circle"]
            cmd += ["--duration", f"{duration:g}", "--out", str(out)]
            cmd += ["--results-format", args.format, "--record-every", str(args.record_every)]
            if not args.companion:
                cmd.append("--no-companion")
            rss, wall, code = peak_rss(cmd)
            size = sum(p.stat().st_size for p in out.glob("result.*")) if out.exists() else 0
            steps = round(duration / 1e-3)
            print(
                f"circle {duration:6g} s ({steps:>9,} steps)  peak RSS {rss:7.1f} MB "
                f"(+{rss - base:6.1f} over baseline)  wall {wall:7.1f} s  "
                f"result file {size / 1e6:8.1f} MB  exit {code}",
                flush=True,
            )
            for p in out.glob("result.*"):
                p.unlink()  # a 1-hour CSV is 2.8 GB: do not keep it until the end
    if args.api:
        # last: a child's ru_maxrss includes this process's memory before the child's exec
        per_step = api_bytes_per_step()
        print(f"simulate() in Python, every step kept: {per_step:7.0f} B per step (tracemalloc)")


if __name__ == "__main__":
    main()
