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

import numpy as np

from tdcr_sys.stability import analyze

an = analyze(target=(50.0, 0.0, 90.0))
print(an.report())

# %%
# The eigenvalues by kind
# -----------------------
# Each kind of mode has its own marker; a map whose eigenvalues are all
# real has no imaginary axis, and a zoom shows the slow modes.
eigenvalues = an.figures()["stability_point"]

# %%
# The discrete loop
# -----------------
# At the paper's 1 ms step every eigenvalue maps to ``1 + dt lambda``: the
# task modes to ``1 - Kp dt = 0.97``.
dis = analyze(target=(50.0, 0.0, 90.0), dt=1e-3, equilibrium=an.equilibrium)
print(np.sort_complex(np.array(dis.eigenvalues)).real.round(5))
print("stable:", dis.stable)
discrete = dis.figures()["stability_point"]
