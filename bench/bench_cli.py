"""Start-up time of the ``tdcr-sys`` command line, beside a bare Python start.

Each command runs as a fresh process (as a user types it) several times; the
script prints min / median / max wall time and the median's ratio to
``python -c pass`` measured in the same run, and whether the command loaded
python-control, SciPy or matplotlib.  Target: ``--help``, ``CMD --help`` and
``scenarios`` under 0.5 s.  Figures only; nothing is asserted.

    python bench/bench_cli.py [--runs N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = [
    ["--help"],
    ["scenarios"],
    ["info", "--help"],
    ["simulate", "--help"],
    ["stability", "--help"],
    ["fmu", "--help"],
    ["fmu", "build", "--help"],
    ["diagram", "--help"],
    ["study", "--help"],
    ["study", "run", "--help"],
]
HEAVY = ("control", "scipy", "matplotlib")

# Runs the command in-process after a normal start, then reports heavy imports.
PROBE = (
    "import sys\n"
    "from tdcr_sys.cli.main import main\n"
    "try:\n"
    "    main(sys.argv[1:])\n"
    "except SystemExit:\n"
    "    pass\n"
    f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})), file=sys.stderr)\n"
)


def wall_times(argv: list[str], runs: int) -> list[float]:
    """Wall time of ``argv`` as a new process, s, ``runs`` times."""
    out = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        out.append(time.perf_counter() - start)
    return out


def heavy_imports(args: list[str]) -> str:
    """Which of control/scipy/matplotlib the command imported."""
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, check=False
    )
    return proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "?"


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="runs per command (7)")
    runs = parser.parse_args().runs
    base = wall_times([sys.executable, "-c", "pass"], runs)
    base_med = statistics.median(base)
    print(f"{'command':<34} {'min':>7} {'median':>7} {'max':>7} {'x pass':>7}  heavy imports")
    print(f"{'python -c pass':<34} {min(base):7.3f} {base_med:7.3f} {max(base):7.3f} {1.0:7.2f}  -")
    for args in COMMANDS:
        times = wall_times([sys.executable, "-m", "tdcr_sys", *args], runs)
        med = statistics.median(times)
        label = "tdcr-sys " + " ".join(args)
        print(
            f"{label:<34} {min(times):7.3f} {med:7.3f} {max(times):7.3f} "
            f"{med / base_med:7.2f}  {heavy_imports(args)}"
        )


if __name__ == "__main__":
    main()
