"""Load cases the rod tests share."""

# configurations of the paper's circle in its loop (psi = [theta_1, phi_1, ...],
# at 15, 20 and 25 s of tdcr_sys.simulate("circle"), rounded)
CIRCLE_PSI = [
    [0.894, 1.034, 2.140, -2.688, 0.008, 1.292],
    [0.659, 0.825, 2.093, -2.195, 0.073, -1.262],
    [0.848, 1.150, 2.129, -1.453, 0.019, -0.256],
]

# what tdcr-sys statics --json and StaticsResult.to_dict promise at least
RESULT_KEYS = (
    "tip_mm",
    "tip_rotation",
    "discs_mm",
    "tensions_N",
    "displacements_mm",
    "converged",
    "iterations",
    "residual",
)
