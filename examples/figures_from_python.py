"""
The paper's figures from Python
===============================

``SimulationResult.plot()`` draws the 2x2 figure of the paper's Fig. 4/5:
(a) 3-D tracking, (b) position error, (c) tendon lengths, and (d) the
disturbance and what it changes in the tendon lengths.  Panel (d) needs two
runs, one without and one with the disturbance: pass the other as
``companion``.  The functions
behind it (:mod:`tdcr_sys.plotting.simulation`) draw single panels into
your own axes.

``tdcr-sys simulate --out DIR`` writes the same figure as PNG files.  Here
the first 5 s of the circle, to keep the example short.
"""

import matplotlib.pyplot as plt

from tdcr_sys import simulate
from tdcr_sys.plotting.simulation import plot_error

clean = simulate("circle", "none", duration=5.0)
disturbed = simulate("circle", "paper", duration=5.0)

fig = clean.plot(companion=disturbed)
plt.show()

# %%
# One panel in your own axes
# --------------------------
# The uncompensated ``differential`` disturbance bends the robot; the loop
# rejects it, with a visible residual error.
differential = simulate("circle", "differential", duration=5.0)
fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
plot_error(ax, differential)
ax.set_title("circle, differential disturbance (not compensated)")
plt.show()
print("max |e| after 5 s:", round(differential.metrics["max_error_after_5s_mm"], 3), "mm")
