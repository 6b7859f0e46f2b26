"""
Every figure the package draws
==============================

One result of every kind, made cheaply (short runs, coarse sweeps, the
compiled engine for the simulations), and all of its figures: what
``tdcr-sys simulate --out``, ``tdcr-sys stability --plot`` and
``tdcr-sys study report`` write.  Every result answers the same protocol
(:class:`tdcr_sys.protocol.Result`): ``figures()`` returns
``{file stem: Figure}``, ``save(folder, formats, dpi)`` writes them.  The
test suite runs the same figure check over each kind (no overlapping or
cut text, no legend over the data, no axis offset, at most 7.2 in wide,
text of 6 pt or more).
"""

# %%
# A simulation and its companion
# ------------------------------
# The 30 s circle without disturbance, with the run under the paper's
# disturbance as its companion (panels b and d compare the two).
import tempfile
from pathlib import Path

from tdcr_sys import simulate
from tdcr_sys import stability as sta
from tdcr_sys import study as st

run = simulate("circle", "none", engine="compiled")
run.companion = simulate("circle", "paper", engine="compiled")
simulation_figures = run.figures()

# %%
# The stability analysis and its studies
# --------------------------------------
# The operating point at the circle's start, continuous and at 1 ms; the
# gain study with its nonlinear check of the boundary, the eigenvalues
# along both paths, where the motors saturate.
point = sta.analyze()
discrete = sta.analyze(dt=1e-3, equilibrium=point.equilibrium)
eq = point.equilibrium
gains = sta.gain_study(eq, 1e-3, n=9)
paths = sta.PathStudies([sta.path_study(sc, 3) for sc in ("circle", "spiral")])
saturation = sta.saturation_study(eq, 1e-3, factors=(0.5, 1.0, 2.0, 4.0, 8.0), duration=0.5)
stability_figures = {
    "stability_point (continuous)": point.figures()["stability_point"],
    "stability_point (1 ms)": discrete.figures()["stability_point"],
    **gains.figures(),
    **gains.confirmation.figures(),
    **paths.figures(),
    **saturation.figures(),
}

# %%
# Frequency, disturbance, robustness and agreement
# ------------------------------------------------
frequency_figures = sta.frequency_analysis(eq, dt=1e-3).figures()
disturbance_figures = sta.disturbance_analysis(
    eq, 1e-3, cases=("circle", "constant"), duration=4.0
).figures()
robustness_figures = sta.robustness_study(eq, 0.0, kinds=("hole_angle", "tau")).figures()
agreement_figures = sta.agreement_study(eq, 0.0).figures()

# %%
# A study report
# --------------
# A 3 x 3 grid of gains and motor speed limits on a 2 s circle: metrics
# against each parameter, heat maps over both.
grid = st.Study(
    name="kp_speed_grid",
    base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=2.0),
    sweep={"kp": [2.0, 10.0, 100.0], "omega_max": [0.15, 0.5, 1.0]},
    metrics=["settling_time_s", "saturation_fraction", "min_tendon_margin_mm"],
)
folder = Path(tempfile.mkdtemp()) / "kp_speed_grid"
st.run_study(grid, folder, workers=1, engine="compiled")
report_figures = st.report(folder, dpi=50).figures()
print(
    sum(
        len(f)
        for f in (
            simulation_figures,
            stability_figures,
            frequency_figures,
            disturbance_figures,
            robustness_figures,
            agreement_figures,
            report_figures,
        )
    ),
    "figures",
)
