"""Text of the robustness and linear-versus-nonlinear agreement analyses.

Every number printed is one the analysis measured: the ends of a stable
range and the 1 %/5 % offsets are the brentq roots (or, where no crossing
was found, the end of the search, said as such), and a run is described by
what the simulation did (the factor by which the deviation changed), not by
a word the numbers would have to justify.
"""

from __future__ import annotations

import math

__all__ = ["format_robustness", "format_agreement", "describe_run"]

_WHAT = {
    "d": "hole-circle radius d of the controller's model (factor on the robot's d)",
    "length": "segment lengths of the controller's model (factor on every S_k)",
    "hole_angle": "offset of every hole angle of the controller's model (rad)",
    "tau": "first-order motor lag, not modelled by the controller (time constant, s)",
}


def _loop(dt: float, kp: float, k0: float) -> str:
    where = f"discrete loop, dt = {dt:g} s" if dt else "continuous loop"
    return f"{where}, Kp = {kp:g} 1/s, k0 = {k0:g} 1/s"


def _value(kind: str, v: float) -> str:
    if kind == "hole_angle":
        return f"{v:+.4g} rad ({math.degrees(v):+.1f} deg)"
    if kind == "tau":
        return f"{v:.4g} s"
    return f"{v:.4g}"


# Factors of a run and of its linearization within this ratio of each other are what
# the linearization predicts; beyond it the two agree only on decay or growth.
AGREE_WITHIN = 2.0


def _agreement(run) -> str:
    """Whether the run does what its linearization predicts: direction, then size."""
    if not run.confirms:
        return "UNLIKE the linearization"
    ratio = run.nonlinear_ratio / run.linear_ratio
    if 1.0 / AGREE_WITHIN <= ratio <= AGREE_WITHIN:
        return "as the linearization predicts"
    size = f"{ratio:.2g} times" if ratio > 1 else f"1/{1.0 / ratio:.2g} of"
    what = "stable" if run.stable_in_simulation else "unstable"
    return f"{what} as the linearization says, but its factor is {size} the linearized loop's"


def describe_run(run) -> str:
    """One confirmation run in words: what the deviation did, and what the linear predicted.

    Parameters
    ----------
    run : tdcr_sys.stability.robustness.ConfirmationRun
        The run.
    """
    did = "decayed" if run.stable_in_simulation else "grew"
    agree = _agreement(run)
    peak = f"peak {run.peak_rad:.3g} rad"
    if not run.stable_in_simulation and run.linear_ratio > 100.0 * run.nonlinear_ratio:
        peak = f"the nonlinear deviation stayed within {run.peak_rad:.3g} rad"
    return (
        f"{_value(run.kind, run.value)}: |psi - psi_eq| {did} x{run.nonlinear_ratio:.3g} in "
        f"{run.duration_s:.3g} s (linearized loop x{run.linear_ratio:.3g}; {peak}), {agree}"
    )


def _end(r, side: str) -> str:
    value = r.lower if side == "lower" else r.upper
    is_open = r.lower_open if side == "lower" else r.upper_open
    text = _value(r.kind, value)
    if is_open and value == r.nominal:
        return text
    if is_open:
        return f"{text} (end of the search; no instability found up to there)"
    return text


def format_robustness(study) -> str:
    """The stable range of each model error and the simulations that confirm it.

    Parameters
    ----------
    study : tdcr_sys.stability.robustness.RobustnessStudy
        The result.
    """
    measure = "spectral radius < 1" if study.dt else "largest real part < 0"
    lines = [
        f"robustness to model error ({_loop(study.dt, study.kp, study.k0)}): stable where the "
        f"task and null-space modes have {measure} (the three common modes excluded); ends "
        "by brentq between scan points, confirmed by nonlinear runs from a 0.01 mm tip offset"
        + ("" if study.plant is None else f"; the loop through the plant {study.plant}")
    ]
    for kind, r in study.ranges.items():
        lines.append(f"  {kind}: {_WHAT[kind]}")
        lines.append(f"    stable from {_end(r, 'lower')} to {_end(r, 'upper')}")
        for run in r.runs:
            lines.append(f"    simulated {describe_run(run)}")
    return "\n".join(lines)


def format_agreement(study) -> str:
    """The offsets up to which the linearized loop's response agrees within 1 % and 5 %.

    Parameters
    ----------
    study : tdcr_sys.stability.agreement.AgreementStudy
        The result.
    """
    lines = [
        f"linear versus nonlinear ({_loop(study.dt, study.kp, study.k0)}): the linearized "
        "loop (ct.initial_response) and the nonlinear loop from the same start; "
        "disagreement = max_t |y_nl - y_lin| / max_t |y_lin|; offsets by brentq"
    ]
    what = {
        "tip": ("tip offset along ({}) mm, the direction in which a motor saturates first", "e"),
        "null": (
            "null-space offset along ({}) rad, the slowest null-space mode, tip on target",
            "psi",
        ),
    }
    for kind, r in study.ranges.items():
        head, signal = what[kind]
        direction = ", ".join(f"{v:.3f}" for v in r.direction)
        lines.append(f"  {head.format(direction)}; compared: {signal} over {r.duration_s:.3g} s")
        parts = []
        for lv, offset in r.limits.items():
            if r.open[lv]:
                parts.append(
                    f"within {100 * lv:g} % up to at least {offset:.4g} {r.unit} (scan end)"
                )
            else:
                parts.append(f"within {100 * lv:g} % up to {offset:.4g} {r.unit}")
        lines.append("    " + ", ".join(parts))
    return "\n".join(lines)
