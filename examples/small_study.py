"""
A small design-space study
==========================

A study is a base run, parameters to sweep (cartesian product) and to
sample (Monte Carlo with a seed), and the metrics to collect.  It is
usually a TOML file (see ``examples/kp_speed_grid.toml``) run with::

    tdcr-sys study run examples/kp_speed_grid.toml --out out/kp_speed_grid
    tdcr-sys study report out/kp_speed_grid

Here the same thing from Python, with 4 short cases: the gain ``kp``
against the motor speed limit ``omega_max`` on the first 2 s of the circle.
A study folder resumes: running it again skips the finished cases.
"""

import tempfile
from pathlib import Path

from tdcr_sys.study import load_results, parse_study, report, run_study

study = parse_study(
    {
        "name": "kp_speed_small",
        "description": "settling over Kp x omega_max, first 2 s of the circle",
        "metrics": ["settling_time_s", "saturation_fraction", "max_motor_speed_rad_s"],
        "base": {"scenario": "circle", "disturbance": "paper", "duration": 2.0},
        "sweep": {"kp": [10.0, 30.0], "omega_max": [0.5, 1.0]},
    }
)
out = Path(tempfile.mkdtemp()) / "kp_speed_small"
run = run_study(study, out, workers=1)
print(f"{run.cases} cases: {run.ok} ok, {run.failed} failed, backend {run.backend}")

# %%
# The results table
# -----------------
# One row per case in ``results.parquet`` / ``results.csv``.
for row in sorted(load_results(out), key=lambda r: (r["kp"], r["omega_max"])):
    print(
        f"kp = {row['kp']:5.1f} 1/s  omega_max = {row['omega_max']:4.2f} rad/s  "
        f"settling = {row['settling_time_s']:.3f} s  "
        f"saturated {100 * row['saturation_fraction']:.0f} % of the steps"
    )

# %%
# The report
# ----------
# :func:`tdcr_sys.study.report` writes ``report.md`` and the PNG figures
# (here a heat map over the two swept parameters) into the folder.
rep = report(out, x="kp", y="omega_max")
print(sorted(p.name for p in out.iterdir()))

# The report's figures, drawn again from its numbers (``rep.figures()``).
heatmap = rep.figures()["heatmap_settling_time_s__kp__omega_max"]
