"""
Quickstart: the paper's circle
==============================

Build the paper's robot, run the closed loop of Fig. 3 on the circle of
eq. 14 and read the metrics.  The full experiment is 30 s long; this
example runs its first 5 s, which hold the whole transient from the
straight start.

The command-line equivalent is::

    tdcr-sys simulate --scenario circle --duration 5
"""

# %%
# The robot
# ---------
# ``Robot()`` is the paper's robot: three 50 mm segments, tendon holes on a
# 4 mm circle, bending limit pi.  Units everywhere: mm, rad, s.
import matplotlib.pyplot as plt
import numpy as np

from tdcr_sys import Robot, simulate

robot = Robot()
print("home tip:", robot.tip([0, 0, 0, 0, 0, 0]), "mm")
print("a bent pose:", robot.tip([0.5, 0.0, 0.3, 1.0, 0.2, 2.0]).round(3), "mm")
lo, hi = robot.tendon_limits()
print("tendon limits of segment 1:", lo[0].round(3), "to", hi[0].round(3), "mm")

# %%
# Run the loop
# ------------
# :func:`tdcr_sys.simulate.simulate` builds the closed loop (the six
# python-control blocks) and steps it at the paper's 1 ms.  Every loop
# parameter is a keyword (``kp``, ``k0``, ``omega_max``, ``saturation``,
# ...); here the paper's defaults.
res = simulate("circle", "none", duration=5.0)

for key in (
    "settling_time_s",
    "max_error_after_settling_mm",
    "max_motor_speed_rad_s",
    "max_tendon_limit_violation_mm",
    "steps",
):
    print(f"{key:32s} {res.metrics[key]}")

# %%
# Signals by name
# ---------------
# The outputs carry the signal names of the blocks: ``outputs["p[0]"]`` is
# one signal, ``outputs["p"]`` the stacked vector (3, N).
err = np.linalg.norm(res.outputs["e"], axis=0)
fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
ax.semilogy(res.time, err, label="|e|")
ax.axhline(1.0, color="grey", lw=0.8, ls="--", label="1 mm")
ax.set_xlabel("time [s]")
ax.set_ylabel("|e| [mm]")
ax.set_title("circle: tip error from the straight start")
ax.legend(loc="upper right")
plt.show()
