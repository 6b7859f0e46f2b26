"""
The paper's figures from Python
===============================

Every result draws its figures with :meth:`~tdcr_sys.simulate.SimulationResult.figures`
(``{file stem: Figure}``) and writes them with ``save(folder, formats, dpi)``.
A run's figures are the 2x2 figure of the paper's Fig. 4/5 -- (a) 3-D
tracking, (b) position error, (c) tendon lengths, (d) the disturbance and
what it changes in the tendon lengths -- and each panel on its own.  Panels
(b) and (d) compare two runs, one without and one with the disturbance: set
the other as the run's ``companion``.  The functions behind them
(:mod:`tdcr_sys.plotting.simulation`) draw single panels into your own
axes.

``tdcr-sys simulate --out DIR`` writes the same figures as PNG files.  Here
the first 5 s of the circle, to keep the example short.
"""

import matplotlib.pyplot as plt

from tdcr_sys import simulate
from tdcr_sys.plotting.simulation import draw_error

clean = simulate("circle", "none", duration=5.0)
clean.companion = simulate("circle", "paper", duration=5.0)

fig = clean.figures()["circle_figure"]

# %%
# One panel in your own axes
# --------------------------
# The uncompensated ``differential`` disturbance bends the robot; the loop
# rejects it, with a residual error of a fraction of a millimetre that the
# log axis (below) shows beside the 60 mm of the start.
differential = simulate("circle", "differential", duration=5.0)
fig, (ax, log_ax) = plt.subplots(2, 1, sharex=True, figsize=(6, 4.2), layout="constrained")
draw_error(ax, differential.traces(), log_ax=log_ax)
fig.suptitle("circle, differential disturbance (not compensated)")
plt.show()
print("max |e| after 5 s:", round(differential.metrics["max_error_after_5s_mm"], 3), "mm")
