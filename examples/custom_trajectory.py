"""
Custom trajectories: a callable and a CSV file
==============================================

Any path can replace the paper's circle and spiral: a Python callable
``t -> (x, y, z)`` (mm), an object with ``position(t)`` and
``velocity(t)``, waypoints from a CSV file with the header ``t,x,y,z``
(s, mm; interpolated by a C2 cubic spline), or a fixed point.  Every
point is checked for reachability before the run.

From the command line, a CSV file is run with::

    tdcr-sys simulate --trajectory path.csv --out out/mine
"""

# %%
# A callable
# ----------
# A figure eight in a horizontal plane; the velocity feed-forward is a
# central difference of the callable (pass ``derivative=`` to
# :class:`~tdcr_sys.scenarios.FunctionTrajectory` to give it exactly).
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from tdcr_sys import simulate
from tdcr_sys.errors import UnreachableError
from tdcr_sys.scenarios import WaypointTrajectory


def figure_eight(t):
    w = 2 * math.pi / 12.0
    return (40 * math.sin(w * t), 25 * math.sin(2 * w * t), 100.0)


eight = simulate(trajectory=figure_eight, duration=4.0)
print("figure eight: settled at", eight.metrics["settling_time_s"], "s")

# %%
# Waypoints from a CSV file
# -------------------------
# Times must increase strictly; other columns are ignored.
folder = Path(tempfile.mkdtemp())
csv = folder / "path.csv"
t = np.linspace(0.0, 6.0, 13)
rows = ["t,x,y,z"] + [
    f"{ti:.3f},{30 * np.cos(ti):.4f},{30 * np.sin(ti):.4f},{110 - 2 * ti:.4f}" for ti in t
]
csv.write_text("\n".join(rows) + "\n")

waypoints = WaypointTrajectory.from_csv(csv)
helix = simulate(trajectory=waypoints, duration=4.0)
print("waypoints: settled at", helix.metrics["settling_time_s"], "s")

# %%
# Unreachable paths are refused before the run
# ---------------------------------------------
# The robot is 150 mm long; a point 200 mm away cannot be reached.
try:
    simulate(trajectory=lambda t: (0.0, 0.0, 200.0), duration=1.0)
except UnreachableError as exc:
    print("refused:", exc)

# %%
# Both runs in 3-D
# ----------------
fig = plt.figure(figsize=(7, 3.5), layout="constrained")
for i, (title, run) in enumerate((("figure eight", eight), ("CSV waypoints", helix))):
    ax = fig.add_subplot(1, 2, i + 1, projection="3d")
    p, pd = run.outputs["p"], run.outputs["p_d"]
    ax.plot(*pd, color="grey", lw=1, ls="--", label="desired")
    ax.plot(*p, lw=1.2, label="tip")
    ax.set_title(title)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
ax.legend(loc="upper left")
plt.show()
