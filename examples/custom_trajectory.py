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
# A figure eight in a horizontal plane, one whole period (12 s); the
# velocity feed-forward is a central difference of the callable (pass
# ``derivative=`` to :class:`~tdcr_sys.scenarios.FunctionTrajectory` to give
# it exactly).
import math
import tempfile
from pathlib import Path

import numpy as np

from tdcr_sys import simulate
from tdcr_sys.errors import UnreachableError
from tdcr_sys.scenarios import WaypointTrajectory

PERIOD = 12.0


def figure_eight(t):
    w = 2 * math.pi / PERIOD
    return (40 * math.sin(w * t), 25 * math.sin(2 * w * t), 100.0)


eight = simulate(trajectory=figure_eight, duration=PERIOD)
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
helix = simulate(trajectory=waypoints, duration=6.0, engine="compiled")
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
# Each result draws its own figures (:meth:`~tdcr_sys.simulate.SimulationResult.figures`);
# a run is named after its trajectory: ``custom`` for a callable, the file's
# stem (``path``) for a CSV file.
eight_path = eight.figures()["custom_a_tracking"]
helix_path = helix.figures()["path_a_tracking"]
