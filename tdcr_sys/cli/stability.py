"""``tdcr-sys stability``: linearized stability at an operating point, and the studies.

Exit status 0 = analysed, 1 = no clean equilibrium, 2 = bad input (one
line on stderr, through :mod:`tdcr_sys.cli.main`).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import IK_OBJECTIVES, TASK_PARAMS, TASKS
from tdcr_sys.validation import check_integer, check_number

__all__ = ["register", "run", "STUDIES", "STUDY_DT", "FIGURE_PREFIXES"]

STUDIES = ("gains", "path", "saturation")
# How the names of the figures of --plot begin (the point, the studies and every analysis).
FIGURE_PREFIXES = ("stability_", "frequency_", "robustness_", "agreement.", "plant_")
# Sample time of the gain and saturation studies when the analysed loop is
# continuous: the paper's 1 ms step.
STUDY_DT = 1e-3

# The ranges of tdcr_sys.stability.limits, written out for --help: the
# parser is built without importing the analysis (and python-control); a
# test holds these texts to the constants.
_ANGLES = "angles within +-6.283 rad (2 pi)"
_KP = "in (0, 1e+06]"
_K0 = "in [0, 1000]"
_DT = "in [1e-05, 1]"
_SEARCH_STEPS = "1e+06"
_SIM_STEPS = "1e+06"
_SWEEP = "3 to 1000"
_PATH = "1 to 1000"

# Analyses beyond the eigenvalues, one module each, with three functions:
# add_arguments(parser), light (no python-control import, so --help stays
# fast); check(args) -> opt, every range checked before anything runs; and
# results(an, opt, args), which yields (name, result) like _studies: each
# result a tdcr_sys.protocol.Result, printed by its report(), written by its
# save(folder, formats, dpi) (--figure-format and --dpi, checked here once).
EXTENSIONS = (
    "tdcr_sys.cli.stability_frequency",
    "tdcr_sys.cli.stability_disturbance",
    "tdcr_sys.cli.stability_robustness",
    "tdcr_sys.cli.stability_plants",
)


def _extensions():
    return [importlib.import_module(name) for name in EXTENSIONS]


def register(subparsers) -> None:
    """Add the ``stability`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "stability",
        help="linearized stability of the closed loop at an operating point",
        description=(
            "Linearize the interconnected closed loop (ct.linearize) at an equilibrium "
            "reached by simulation (fixed target) and print eigenvalues with their meaning, "
            "ranks, margins and a verdict. Exit status 0 = analysed, 1 = no clean "
            "equilibrium, 2 = bad input (every value is checked against its range "
            "before anything runs)."
        ),
    )
    # Numbers are parsed as plain floats and checked in run(), so a bad value
    # is reported with the option's name and its allowed range.
    p.add_argument(
        "--kp",
        type=float,
        default=30.0,
        help=f"proportional gain Kp, 1/s, {_KP} (30)",
    )
    p.add_argument(
        "--k0",
        type=float,
        default=1.0,
        help=f"null-space gain k0, 1/s, {_K0} (1)",
    )
    p.add_argument(
        "--psi0",
        type=float,
        nargs=6,
        metavar=("T1", "F1", "T2", "F2", "T3", "F3"),
        help=f"null-space target configuration, rad, {_ANGLES} (default straight); the "
        "target defaults to FK(psi0)",
    )
    p.add_argument(
        "--target",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="fixed tip target, mm, within the reach (150 mm from the base for the paper's "
        "robot; default FK(psi0), else the circle's start 50 0 90)",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=0.0,
        help=f"0 = continuous loop (default), else the discrete loop's sample time, s, "
        f"{_DT}; the gain and saturation studies of the "
        f"continuous loop use {STUDY_DT:g} s",
    )
    p.add_argument(
        "--start",
        type=float,
        nargs=6,
        metavar=("T1", "F1", "T2", "F2", "T3", "F3"),
        help=f"start configuration of the equilibrium search, rad, {_ANGLES} (default straight)",
    )
    p.add_argument(
        "--objective",
        choices=IK_OBJECTIVES,
        default="paper",
        help="null-space objective (paper: psi0 - psi; min-bending: bending angles only)",
    )
    p.add_argument(
        "--damping", type=float, default=0.0, help="damped least squares lambda, mm (>= 0; 0)"
    )
    _add_task_options(p)
    p.add_argument(
        "--t-max",
        type=float,
        default=200.0,
        help="longest loop time simulated while searching the equilibrium, s (> 0; 200); "
        f"at most {_SEARCH_STEPS} Euler steps of min(0.01, 0.2 / max(min(Kp, "
        "50), k0)) s, i.e. up to 6667 s at the default gains",
    )
    _add_study_options(p)
    for ext in _extensions():
        ext.add_arguments(p)
    _add_figure_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _add_task_options(p) -> None:
    """Add ``--task`` and the orientation tasks' options.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    p.add_argument(
        "--task",
        choices=TASKS,
        default="position",
        help="what the loop controls: the tip position (the paper's, default), position and "
        "tip direction (pointing: modes -Kp x3, -Ko x2, one null-space mode, 0 x3) or the "
        "whole tip frame (pose: -Kp x3, -Ko x3, 0 x3); the desired orientation points at "
        "--pointing-target",
    )
    p.add_argument(
        "--ko",
        type=float,
        help=f"orientation gain Ko, 1/s, {_KP} ({TASK_PARAMS['controller']['ko']:g}; --task "
        "pointing or pose)",
    )
    p.add_argument(
        "--orientation-weight",
        dest="orientation_weight",
        type=float,
        help="length weighting the orientation rows of the task Jacobian, mm/rad (> 0; "
        "default the robot's length)",
    )
    p.add_argument(
        "--adaptive-damping",
        dest="adaptive_damping",
        type=float,
        help="largest adaptive damping of the orientation tasks' IK, mm (>= 0; "
        f"{TASK_PARAMS['ik']['adaptive_damping']:g})",
    )
    p.add_argument(
        "--pointing-target",
        dest="pointing_target",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="the point the tip points at from --target, mm (default 0 0 250, as the "
        "pointing-circle; the pose: the frame pointing there without roll)",
    )


def _task_options(args) -> dict:
    """The task and its parameters from the options, checked (ParameterError names the option)."""
    from tdcr_sys.stability import limits

    given = {
        flag: getattr(args, name)
        for flag, name in (
            ("--ko", "ko"),
            ("--orientation-weight", "orientation_weight"),
            ("--adaptive-damping", "adaptive_damping"),
            ("--pointing-target", "pointing_target"),
        )
        if getattr(args, name) is not None
    }
    if args.task == "position":
        if given:
            raise ParameterError(
                f"{next(iter(given))} applies to the orientation tasks (--task pointing or "
                "pose), not to --task position",
                name=next(iter(given)),
            )
        return {}
    out = {}
    if "--ko" in given:
        out["ko"] = limits.check_kp(given["--ko"], "--ko")
    if "--orientation-weight" in given:
        out["orientation_weight"] = check_number(
            "--orientation-weight", given["--orientation-weight"], 0.0, lo_open=True
        )
    if "--adaptive-damping" in given:
        out["adaptive_damping"] = check_number(
            "--adaptive-damping", given["--adaptive-damping"], 0.0
        )
    unsupported = [
        flag
        for flag, on in (
            ("--study", bool(args.study)),
            ("--disturbance", bool(getattr(args, "disturbance", False))),
            ("--robustness", bool(getattr(args, "robustness", None))),
            ("--linearity", bool(getattr(args, "linearity", None))),
        )
        if on
    ]
    if unsupported:
        raise ParameterError(
            f"{unsupported[0]} analyses the position task's loop; with --task {args.task} "
            "the point analysis and --frequency run",
            name=unsupported[0],
        )
    if args.plot is not None:
        # the eigenvalue maps draw the position task's mode classes only
        raise ParameterError(
            f"--plot draws no orientation modes yet: with --task {args.task} use the printed "
            "report or --json",
            name="--plot",
        )
    return out


def _add_figure_options(p) -> None:
    """Add ``--plot DIR`` and the format and resolution of its figures.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    from tdcr_sys.plotting.style import DPI, FORMATS, MAX_DPI, MIN_DPI
    from tdcr_sys.validation import path_text

    p.add_argument(
        "--plot",
        metavar="DIR",
        type=path_text,
        help="write the figures into DIR: stability_point and one per study",
    )
    p.add_argument(
        "--force", action="store_true", help="overwrite figures already in the --plot folder"
    )
    p.add_argument(
        "--figure-format",
        default="png",
        metavar="FMT[,FMT]",
        help=f"figure formats of --plot, comma-separated: {', '.join(FORMATS)} (png; pdf and "
        "svg are vector files)",
    )
    p.add_argument(
        "--dpi",
        type=int,
        help=f"resolution of PNG figures, dots per inch, {MIN_DPI} to {MAX_DPI} ({DPI})",
    )


def _add_study_options(p) -> None:
    """Add the options of the studies (which, and their point counts).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    p.add_argument(
        "--study",
        action="append",
        choices=STUDIES + ("all",),
        help="also run a study (repeatable): gains (Kp/k0 sweep of the discrete loop, "
        "boundary, nonlinear check), path (circle and spiral), saturation (at most "
        f"{_SIM_STEPS} simulated steps: 8 runs of 1.5 s and one of 8 s, so "
        "--dt >= 2e-05 s)",
    )
    p.add_argument(
        "--sweep-points",
        type=int,
        default=41,
        help=f"points per gain sweep, {_SWEEP} (41)",
    )
    p.add_argument(
        "--path-points",
        type=int,
        default=12,
        help=f"points per path, {_PATH} (12)",
    )


def _checked(args) -> dict:
    """The option values after their checks (ParameterError names the option).

    Every range is checked here, before the analysis or a study starts.
    """
    from tdcr_sys.robot import Robot
    from tdcr_sys.stability import limits
    from tdcr_sys.stability.equilibrium import check_search_time, check_target
    from tdcr_sys.stability.saturation import saturation_steps

    for name in ("psi0", "start"):
        val = getattr(args, name)
        if val is not None:
            limits.check_config(val, f"--{name}", len(val))
    if args.target is not None:
        check_target(Robot(), "--target", args.target)
    kp = limits.check_kp(args.kp, "--kp")
    k0 = limits.check_k0(args.k0, "--k0")
    dt = limits.check_dt(args.dt, "--dt")
    task_params = _task_options(args)
    from tdcr_sys.plotting.style import check_dpi, check_formats

    plot_dir = None
    figures = {
        "formats": check_formats(args.figure_format, "--figure-format"),
        "dpi": check_dpi(args.dpi, "--dpi"),
    }
    if args.plot is not None:
        plot_dir = Path(args.plot)
        if plot_dir.exists() and not plot_dir.is_dir():
            raise ParameterError(f"--plot {args.plot!r} exists and is not a folder", name="--plot")
        _refuse_old_figures(plot_dir, figures["formats"], args.force)
    studies = set(args.study or [])
    if "all" in studies:
        studies = set(STUDIES)
    damping = check_number("--damping", args.damping, 0.0)
    params = {"objective": args.objective, **task_params}
    if damping:
        params["damping"] = damping
    if "saturation" in studies:
        saturation_steps(dt if dt > 0 else STUDY_DT, name="--dt")
    extensions = {ext.__name__: ext.check(args) for ext in _extensions()}
    return {
        "extensions": extensions,
        "kp": kp,
        "k0": k0,
        "dt": dt,
        # the search's Euler step follows the faster of Kp and an orientation task's Ko
        "t_max": check_search_time(
            args.t_max, _search_gain(kp, args.task, task_params), k0, "--t-max"
        ),
        "sweep_n": check_integer(
            "--sweep-points", args.sweep_points, limits.SWEEP_POINTS_MIN, limits.SWEEP_POINTS_MAX
        ),
        "path_n": check_integer("--path-points", args.path_points, 1, limits.PATH_POINTS_MAX),
        "studies": studies,
        "params": params,
        "plot_dir": plot_dir,
        "figures": figures,
    }


def _refuse_old_figures(plot_dir: Path, formats, force: bool) -> None:
    """Refuse, before anything runs, a --plot folder holding figures this command writes.

    The names of the figures are known only once the analyses have run; the
    ones of every analysis start with :data:`FIGURE_PREFIXES` (a test holds
    them to what the command writes).
    """
    from tdcr_sys.cli.main import refuse_existing

    if not plot_dir.is_dir():
        return
    suffixes = tuple(f".{fmt}" for fmt in formats)
    ours = sorted(
        p
        for p in plot_dir.iterdir()
        if p.name.startswith(FIGURE_PREFIXES) and p.name.endswith(suffixes)
    )
    refuse_existing(ours, force, f"--plot {str(plot_dir)!r}")


def _search_gain(kp: float, task: str, task_params: dict) -> float:
    """The gain that sets the equilibrium search's Euler step (1/s)."""
    if task == "position":
        return kp
    return max(kp, task_params.get("ko", TASK_PARAMS["controller"]["ko"]))


def _task_args(args) -> dict:
    """``task`` and ``pointing_target`` of :func:`tdcr_sys.stability.analyze` (none: position)."""
    if args.task == "position":
        return {}
    return {"task": args.task, "pointing_target": args.pointing_target}


def _no_equilibrium(exc, as_json: bool) -> int:
    """Print that there is no clean equilibrium; return exit status 1."""
    from tdcr_sys.files import to_json
    from tdcr_sys.stability.report import no_equilibrium_verdict, wrap

    if as_json:
        data = {
            "equilibrium_found": False,
            "stable": False,
            "eigenvalues": [],
            "operating_point": exc.diagnostics,
            "verdict": no_equilibrium_verdict(exc),
        }
        print(to_json(data, indent=2))
    else:
        print(wrap("verdict:", no_equilibrium_verdict(exc)))
    return 1


def _studies(an, opt, args):
    """Run the studies asked for, in the order gains, path, saturation, then the extensions.

    Yields (name, result) per study as soon as it has run; each result is a
    :class:`tdcr_sys.protocol.Result`.
    """
    from tdcr_sys.stability import PathStudies, gain_study, path_study, saturation_study

    dt = opt["dt"]
    study_dt = dt if dt > 0 else STUDY_DT
    if "gains" in opt["studies"]:
        yield "gains", gain_study(an.equilibrium, study_dt, n=opt["sweep_n"])
    if "path" in opt["studies"]:
        kw = dict(t_max=opt["t_max"], **opt["params"])
        paths = [
            path_study(sc, opt["path_n"], opt["kp"], opt["k0"], dt, args.psi0, **kw)
            for sc in ("circle", "spiral")
        ]
        yield "path", PathStudies(paths)
    if "saturation" in opt["studies"]:
        yield "saturation", saturation_study(an.equilibrium, study_dt)
    for ext in _extensions():
        yield from ext.results(an, opt["extensions"][ext.__name__], args)


def _json(result):
    """A study's JSON: its ``to_dict()``; the path study's stays a list, one entry per path."""
    from tdcr_sys.stability import PathStudies

    data = result.to_dict()
    return data["paths"] if isinstance(result, PathStudies) else data


def run(args) -> int:
    """Analyse, run the studies asked for, print text or JSON; return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    from tdcr_sys.errors import NoEquilibriumError
    from tdcr_sys.files import to_json
    from tdcr_sys.stability import analyze

    opt = _checked(args)
    try:
        an = analyze(
            target=args.target,
            psi0=args.psi0,
            kp=opt["kp"],
            k0=opt["k0"],
            dt=opt["dt"],
            psi_start=args.start,
            t_max=opt["t_max"],
            **_task_args(args),
            **opt["params"],
        )
    except NoEquilibriumError as exc:
        return _no_equilibrium(exc, args.json)
    out = an.to_dict()
    texts = [an.report()]
    plots = []
    plot_dir = opt["plot_dir"]
    formats, dpi = opt["figures"]["formats"], opt["figures"]["dpi"]
    if plot_dir is not None:
        plots += an.save(plot_dir, formats, dpi)
    results = {}
    for name, result in _studies(an, opt, args):
        results[name] = _json(result)
        texts.append(result.report())
        if plot_dir is not None:
            plots += result.save(plot_dir, formats, dpi)
    if results:
        out["studies"] = results
    if plots:
        out["plots"] = [str(p) for p in plots]
        texts.append("plots: " + ", ".join(str(p) for p in plots))
    print(to_json(out, indent=2) if args.json else "\n\n".join(texts))
    return 0
