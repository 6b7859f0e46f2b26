"""
Linearized stability at a chosen point
======================================

:func:`tdcr_sys.stability.analyze` freezes the target, reaches the
equilibrium by simulating the loop, refines it with
``ct.find_operating_point`` and linearizes the *real* interconnected loop
with ``ct.linearize``.  The eigenvalues fall into three groups: the task
modes at ``-Kp``, three null-space modes (self-motion that moves psi but
not the tip) and three common-mode zeros (uniform length change of one
segment's tendons, invisible in p and psi).

The command-line equivalent is::

    tdcr-sys stability --target 50 0 90
"""

import matplotlib.pyplot as plt
import numpy as np

from tdcr_sys.stability import analyze

an = analyze(target=(50.0, 0.0, 90.0))
print(an.report())

# %%
# The eigenvalues by kind
# -----------------------
fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
colors = {"task": "tab:blue", "null": "tab:orange", "common": "tab:grey"}
for kind, color in colors.items():
    values = [m.eigenvalue for m in an.modes if m.kind == kind]
    ax.plot(np.real(values), np.imag(values), "o", color=color, label=f"{kind} ({len(values)})")
ax.set_xscale("symlog", linthresh=1.0)
ax.legend()
ax.set_xlabel("Re s [1/s] (linear within +-1)")
ax.set_ylabel("Im s [1/s]")
ax.set_title("continuous loop at (50, 0, 90), Kp = 30, k0 = 1")
plt.show()

# %%
# The discrete loop
# -----------------
# At the paper's 1 ms step every eigenvalue maps to ``1 + dt lambda``: the
# task modes to ``1 - Kp dt = 0.97``.
dis = analyze(target=(50.0, 0.0, 90.0), dt=1e-3, equilibrium=an.equilibrium)
print(np.sort_complex(np.array(dis.eigenvalues)).real.round(5))
print("stable:", dis.stable)
