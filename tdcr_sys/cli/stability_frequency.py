"""``tdcr-sys stability`` options of the frequency analysis (``--frequency``, ``--cut``).

The loop transfer at the controller output (``v_cmd``), at the motors
(``motor``) and the disturbance response (``disturbance``), with
loop-at-a-time and simultaneous margins; see
:mod:`tdcr_sys.stability.frequency`.  Nothing numeric is imported until an
analysis runs, so ``--help`` stays light.
"""

from __future__ import annotations

__all__ = ["add_arguments", "check", "results", "CUT_NAMES"]

# The cuts of tdcr_sys.stability.frequency.CUTS, written out for --help (a
# test holds them to the constant).
CUT_NAMES = ("v_cmd", "motor", "disturbance")


def add_arguments(p) -> None:
    """Add this analysis's options to the ``stability`` parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    g = p.add_argument_group("frequency analysis")
    g.add_argument(
        "--frequency",
        action="store_true",
        help="loop transfers L, S, T, loop-at-a-time and simultaneous margins (peak of S, "
        "min sigma(I + L), disk and delay margins) and the disturbance response at the "
        "cuts of --cut (default all three); plots with --plot",
    )
    g.add_argument(
        "--cut",
        action="append",
        metavar="CUT",
        help=f"where to cut the loop (repeatable; implies --frequency): {', '.join(CUT_NAMES)}",
    )
    g.add_argument(
        "--frequency-compensation",
        type=float,
        default=0.0,
        metavar="C",
        help="share c of the disturbance the motors cancel in the disturbance cut, in [0, 1] "
        "(0: the loop alone rejects it)",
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
        For a cut not in :data:`CUT_NAMES`, a compensation outside [0, 1], or a
        compensation without the disturbance cut.
    """
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.validation import check_choice, check_number

    cuts = []
    for cut in args.cut or []:
        cut = check_choice("--cut", cut, CUT_NAMES)
        if cut not in cuts:
            cuts.append(cut)
    run = bool(args.frequency or cuts)
    cuts = tuple(cuts) or CUT_NAMES
    comp = check_number("--frequency-compensation", args.frequency_compensation, 0.0, 1.0)
    if comp and not (run and "disturbance" in cuts):
        # An option that would change nothing is refused rather than ignored.
        raise ParameterError(
            "--frequency-compensation acts only on the disturbance cut: give it with "
            "--frequency or --cut disturbance",
            name="--frequency-compensation",
            value=comp,
        )
    return {"run": run, "cuts": cuts, "compensation": comp}


def results(an, opt, args):
    """Yield ``("frequency", analysis)`` when the analysis is asked for.

    Parameters
    ----------
    an : tdcr_sys.stability.StabilityAnalysis
        The analysis at the operating point (its sample time is used).
    opt : dict
        What :func:`check` returned.
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    if not opt["run"]:
        return
    from tdcr_sys.stability.frequency import frequency_analysis

    fa = frequency_analysis(an.equilibrium, opt["cuts"], an.dt, opt["compensation"])
    yield "frequency", fa
