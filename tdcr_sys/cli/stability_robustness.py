"""``tdcr-sys stability`` options of the robustness and linear-versus-nonlinear analyses.

``--robustness [LIST]``: the stable range of each model error in the
controller (``d``, ``length``, ``hole_angle``) and of an unmodelled motor
lag (``tau``), on the linearization, confirmed by nonlinear runs
(:mod:`tdcr_sys.stability.robustness`).  ``--linearity [LIST]``: the tip
and null-space offsets up to which the linearized loop's response agrees
with the nonlinear loop's within 1 % and 5 %
(:mod:`tdcr_sys.stability.agreement`).  Both run on the analysed loop
(continuous, or discrete at ``--dt``).
"""

from __future__ import annotations

__all__ = ["add_arguments", "check", "results", "MODEL_ERRORS", "OFFSET_KINDS"]

# The names of tdcr_sys.stability.robustness.MODEL_ERRORS and
# tdcr_sys.stability.agreement.OFFSET_KINDS, written out so that --help
# does not import the analysis (a test holds them equal).
MODEL_ERRORS = ("d", "length", "hole_angle", "tau")
OFFSET_KINDS = ("tip", "null")


def add_arguments(p) -> None:
    """Add ``--robustness`` and ``--linearity`` to the ``stability`` parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    p.add_argument(
        "--robustness",
        nargs="?",
        const="all",
        metavar="LIST",
        help="stable range of model errors in the controller, comma-separated from "
        f"{', '.join(MODEL_ERRORS)} or all (the default): d = factor on the hole radius, "
        "length = factor on the segment lengths, hole_angle = offset of every hole "
        "angle (rad), tau = an unmodelled first-order motor lag (s); found on the "
        "linearization by bisection and confirmed by simulation inside and outside each "
        "end (seconds to a minute of CPU time, longest at --dt 0.001)",
    )
    p.add_argument(
        "--linearity",
        nargs="?",
        const="all",
        metavar="LIST",
        help="linearized versus nonlinear response, comma-separated from "
        f"{', '.join(OFFSET_KINDS)} or all (the default): the tip offset (mm) and the "
        "null-space offset (rad) up to which they agree within 1 %% and 5 %%, found by "
        "bisection (seconds to a minute of CPU time, longest at --dt 0.001)",
    )


def _names(option: str, value, allowed) -> tuple | None:
    """The names of a comma-separated option value, each checked (None if not given)."""
    from tdcr_sys.validation import check_choice

    if value is None:
        return None
    names = [v.strip() for v in str(value).split(",")]
    if names == ["all"]:
        return tuple(allowed)
    for name in names:
        check_choice(option, name, allowed)
    return tuple(dict.fromkeys(names))


def check(args) -> dict:
    """Check ``--robustness`` and ``--linearity``; return the analyses asked for.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``stability`` arguments.

    Returns
    -------
    dict
        ``robustness`` and ``linearity``: tuples of names, or None.

    Raises
    ------
    ParameterError
        For a name that is not allowed, naming the option and the names.
    """
    return {
        "robustness": _names("--robustness", args.robustness, MODEL_ERRORS + ("all",)),
        "linearity": _names("--linearity", args.linearity, OFFSET_KINDS + ("all",)),
    }


def results(an, opt, args):
    """Yield ``(name, result)`` for each analysis asked for.

    Parameters
    ----------
    an : tdcr_sys.stability.StabilityAnalysis
        The analysis at the operating point.
    opt : dict
        What :func:`check` returned.
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    if opt.get("robustness"):
        from tdcr_sys.stability.robustness import robustness_study

        kinds = [k for k in opt["robustness"] if k != "all"] or list(MODEL_ERRORS)
        yield "robustness", robustness_study(an.equilibrium, an.dt, kinds)
    if opt.get("linearity"):
        from tdcr_sys.stability.agreement import agreement_study

        kinds = [k for k in opt["linearity"] if k != "all"] or list(OFFSET_KINDS)
        yield "linearity", agreement_study(an.equilibrium, an.dt, kinds)
