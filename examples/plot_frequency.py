"""
Loop transfers and margins at the motors
========================================

:func:`tdcr_sys.stability.frequency.loop_transfer` breaks the loop's own
interconnect at a cut and linearizes it: ``L``, ``S = (I + L)^-1`` and
``T`` come back as python-control ``StateSpace`` objects.  At the
controller output ``v_cmd`` the kinematics cancel (``L = Kp/s I``, phase
margin 90 deg); at the motors (the plant input ``q_dot``, 9x9) they do
not, and the simultaneous margins (``||S||inf``, disk margins, one delay in
all nine motors) show how much the motors may be off together.

The operating point is the target ``FK(psi0)`` with the search started at
``psi0`` itself, so it is found at once.  The command-line equivalent
(at the circle's start) is::

    tdcr-sys stability --frequency --cut motor --plot out/freq
"""

from tdcr_sys.plotting.frequency import nyquist_figure, sigma_figure
from tdcr_sys.stability import find_equilibrium
from tdcr_sys.stability.frequency import cut_margins, loop_transfer
from tdcr_sys.stability.frequency_report import format_cut

psi0 = [0.6, 0.3, 0.8, 2.0, 0.4, -1.0]
eq = find_equilibrium(psi0=psi0, psi_start=psi0)

vcmd = cut_margins(loop_transfer(eq, "v_cmd"))
motor = cut_margins(loop_transfer(eq, "motor"))
print(format_cut(vcmd))
print(format_cut(motor))

# %%
# Singular values of L, S and T at the two cuts
# ---------------------------------------------
# At ``v_cmd`` all three singular values of L lie on ``Kp/omega``; at the
# motors they spread, and S peaks above 1.  The figures draw the numbers
# the margins hold (``cm.curves``, computed once).
at_vcmd = sigma_figure(vcmd)
at_motors = sigma_figure(motor)

# %%
# The motor channels one at a time
# --------------------------------
# Each channel broken with the others closed, against the disk of the
# simultaneous margin ``min sigma(I + L)`` around -1.
channels = nyquist_figure(motor)
