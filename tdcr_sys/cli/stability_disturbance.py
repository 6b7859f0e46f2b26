"""``tdcr-sys stability --disturbance``: what the actuation disturbance does at the operating point.

Linear gains from the disturbance to the tip error and the tendons at the
paper's frequencies, the common-mode integrator, and fixed-target runs
from the equilibrium beside the linear model (drift, drift rate, time
until a tendon reaches its length limit); see
:mod:`tdcr_sys.stability.disturbance`.
"""

from __future__ import annotations

__all__ = ["add_arguments", "check", "results", "CASES", "PRESETS", "RUN_DT"]

# Spelled out here so that --help needs no python-control import; a test
# holds them to tdcr_sys.stability.disturbance.CASES.
CASES = ("circle", "spiral", "constant")
# Spread of the disturbance over a segment's tendons (docs/model.md presets).
PRESETS = {"paper": None, "differential": (1.0, 0.0, 0.0)}
# Step of the runs when the analysed loop is continuous: the paper's 1 ms.
RUN_DT = 1e-3
_MAX_COMP = 10


def add_arguments(p) -> None:
    """Add this analysis's options to the ``stability`` parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    g = p.add_argument_group("disturbance analysis")
    g.add_argument(
        "--disturbance",
        action="store_true",
        help="also analyse the actuation disturbance: linear gains to e and q at 2 pi/30 and "
        "1 rad/s, the common-mode integrator, and runs from the equilibrium (drift, time until "
        "a tendon reaches its limit) beside the linear model",
    )
    g.add_argument(
        "--dist-compensation",
        type=float,
        nargs="+",
        metavar="C",
        default=[0.0, 0.5],
        help=f"compensation values c, each in [0, 1], 1 to {_MAX_COMP} of them (0 0.5): "
        "the motors add c delta, so (1 - c) delta reaches the tendons",
    )
    g.add_argument(
        "--dist-preset",
        choices=tuple(PRESETS),
        default="paper",
        help="spread over a segment's tendons: paper (1, 1, 1: only the common mode) or "
        "differential (1, 0, 0: also bends the robot); amplitude k mm/s on segment k",
    )
    g.add_argument(
        "--dist-cases",
        nargs="+",
        choices=CASES,
        default=list(CASES),
        help="runs: circle (2 pi/30 rad/s, one period), spiral (1 rad/s, one period), "
        "constant (delta held at its amplitude, 30 s) (default: all three)",
    )
    g.add_argument(
        "--dist-dt",
        type=float,
        help=f"step of the runs and of the discrete model, s, in [1e-05, 1] (default --dt, or "
        f"{RUN_DT:g} s for the continuous loop); at most 1e+06 steps in all",
    )
    g.add_argument(
        "--dist-duration",
        type=float,
        help="longest run, s (> 0; default one period, 30 s for constant)",
    )
    g.add_argument(
        "--dist-scenario",
        choices=("circle", "spiral"),
        help="also run that experiment of the paper from the straight pose with the "
        "disturbance at each c (30 s or 50 s of loop time per c)",
    )


def check(args) -> dict:
    """Check this analysis's option values; return what :func:`results` needs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``stability`` arguments.

    Raises
    ------
    ParameterError
        Naming the option and its allowed range, before anything runs.
    """
    if not getattr(args, "disturbance", False):
        return {}
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.stability.disturbance import analysis_steps
    from tdcr_sys.stability.limits import check_dt
    from tdcr_sys.validation import check_number

    comps = list(args.dist_compensation)
    if not 1 <= len(comps) <= _MAX_COMP:
        raise ParameterError(
            f"--dist-compensation takes 1 to {_MAX_COMP} values, got {len(comps)}",
            name="--dist-compensation",
            value=comps,
            allowed=f"1 to {_MAX_COMP} values in [0, 1]",
        )
    comps = [check_number("--dist-compensation", c, 0.0, 1.0) for c in comps]
    if args.dist_dt is not None:
        dt = check_dt(args.dist_dt, "--dist-dt", continuous=False)
    else:
        dt = check_dt(args.dt, "--dt") or RUN_DT
    duration = args.dist_duration
    if duration is not None:
        duration = check_number("--dist-duration", duration, dt, 1e6 * dt, unit="s")
    cases = tuple(dict.fromkeys(args.dist_cases))
    analysis_steps(dt, cases, len(comps), duration, args.dist_scenario, name="--dist-dt")
    return {
        "dt": dt,
        "compensations": comps,
        "cases": cases,
        "weights": PRESETS[args.dist_preset],
        "duration": duration,
        "scenario": args.dist_scenario,
    }


def results(an, opt, args):
    """Yield ``("disturbance", analysis)`` when the analysis is asked for.

    Parameters
    ----------
    an : tdcr_sys.stability.StabilityAnalysis
        The analysis at the operating point.
    opt : dict
        What :func:`check` returned.
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    if not opt:
        return
    from tdcr_sys.stability.disturbance import disturbance_analysis

    yield "disturbance", disturbance_analysis(an.equilibrium, **opt)
