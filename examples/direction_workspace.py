"""
Which way can the tip point?
============================

The orientation tasks ask the tip for a direction as well as a position.
:func:`tdcr_sys.workspace.direction_workspace` maps the directions the
robot can take with its tip at a point: each cell of a grid over the
sphere of directions (polar angle from the base's +z axis, azimuth from
+x) is tried with a bounded least-squares solve on the forward kinematics,
and every configuration found is one whose tip is there, pointing so.

At the start of the paper's circle, (50, 0, 90) mm, the robot can point
almost anywhere, including at the pointing circle's target (0, 0, 250) mm.
Near full reach it cannot: at (30, 0, 140) mm the tip must stay close to
the straight robot's direction.
"""

import numpy as np

from tdcr_sys import Robot
from tdcr_sys.workspace import direction_workspace

robot = Robot()
start = np.array([50.0, 0.0, 90.0])
target = np.array([0.0, 0.0, 250.0])
circle = direction_workspace(
    robot, start, step_deg=15.0, marks=[("towards (0, 0, 250) mm", target - start)]
)
print(circle.report())
fig = circle.figures()["direction_workspace"]

# %%
# Near full reach
# ---------------
high = direction_workspace(robot, (30.0, 0.0, 140.0), step_deg=15.0, starts=2)
print(high.report())
fig_high = high.figures()["direction_workspace"]
