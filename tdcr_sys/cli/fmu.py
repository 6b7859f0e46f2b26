"""``tdcr-sys fmu``: build the plant or the controller FMU, or check one against Python.

``fmu check`` (like ``simulate --plant fmu``) runs the native code inside the
FMU: check only FMUs you trust.
"""

from __future__ import annotations

from tdcr_sys.cli.rod_loads import ROD_FLAGS
from tdcr_sys.errors import ParameterError
from tdcr_sys.fmi.build import DEFAULT_OUT, FMU_MODELS, FMU_PLANTS
from tdcr_sys.fmi.check import MAX_FMU_BYTES, MAX_FMU_FILES
from tdcr_sys.fmi.description import FMI_VERSIONS
from tdcr_sys.parameters import IK_OBJECTIVES, SATURATIONS
from tdcr_sys.scenarios import DISTURBANCES, ORIENTATION_SCENARIOS, SCENARIOS, TRAJECTORY_ENDS
from tdcr_sys.validation import (
    finite_float,
    nonneg_float,
    path_text,
    positive_float,
    positive_int,
)

__all__ = ["register", "run", "format_check_report", "format_package_report"]

_WARNING = (
    "Warning: an FMU is a program. 'fmu check' and 'simulate --plant fmu' load the binary "
    "inside it and run its native code with your rights: use only FMUs you trust."
)
_DESCRIPTION = (
    "Build the forward-kinematics plant or the controller (trajectory, controller, IK, tendon "
    "map, motor) as an FMU (FMI 2.0 or 3.0, Model Exchange and Co-Simulation, linux64), or "
    "check an FMU against the Python blocks. " + _WARNING
)
_CHECK_DESCRIPTION = (
    "Validate an FMU with FMPy and simulate it in Model Exchange and Co-Simulation against "
    f"the Python plant or controller blocks. Archives over {MAX_FMU_BYTES // 2**20} MiB "
    f"unpacked or with more than {MAX_FMU_FILES} members are refused before extraction. " + _WARNING
)


def register(subparsers) -> None:
    """Add ``fmu build [--out PATH] [--fmi-version V] [--plant P]`` and ``fmu check PATH``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "fmu",
        help="build or check the FK plant or the controller FMU (FMI 2.0 or 3.0, ME + CS)",
        description=_DESCRIPTION,
    )
    sub = p.add_subparsers(dest="fmu_command", required=True, parser_class=type(p))
    b = sub.add_parser(
        "build",
        help="compile and zip the FMU (needs gcc)",
        description="Compile the plant FMU (the forward-kinematics plant) or, with --model "
        "controller, the controller FMU (trajectory, controller, IK, tendon map, motor, with "
        "the settings below as the start values of its parameters) with gcc, and zip it with "
        "its model description and C sources. Prints the FMU's path.",
    )
    b.add_argument(
        "--out",
        type=path_text,
        default=None,
        help=f"output .fmu (default: {DEFAULT_OUT} or build/tdcr_controller.fmu in the current "
        "folder)",
    )
    b.add_argument("--force", action="store_true", help="overwrite an existing .fmu")
    b.add_argument(
        "--model",
        choices=FMU_MODELS,
        default="plant",
        help="plant (default) or controller: the five controller blocks of Fig. 3, with the "
        "settings below as its parameters' start values",
    )
    b.add_argument(
        "--plant",
        choices=FMU_PLANTS,
        default="cc",
        help="the plant FMU's model: cc (default, the forward-kinematics plant) or cosserat "
        "(the Cosserat rod: tip load inputs, tension outputs, the rod's parameters)",
    )
    _rod_options(b)
    _controller_options(b)
    b.add_argument(
        "--fmi-version",
        choices=FMI_VERSIONS,
        default="2.0",
        help="FMI version of the FMU (default: 2.0)",
    )
    b.set_defaults(func=run)
    c = sub.add_parser(
        "check",
        help="validate with FMPy and simulate in ME and CS (runs the FMU's code)",
        description=_CHECK_DESCRIPTION,
    )
    c.add_argument(
        "path",
        type=path_text,
        help="the .fmu file, or an .ssp package (its .ssd against the SSP 1.0 schema, its "
        "connections and parameters, and every FMU in it)",
    )
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.add_argument(
        "--run",
        choices=("libcosim", "ecos"),
        help="an .ssp only: also run it in this importer and compare the plant's tip step by "
        "step with the Python loop as a fixed-step master runs it",
    )
    c.add_argument(
        "--steps",
        type=positive_int,
        default=1000,
        help="steps of --run (default 1000, at most the package's stop time)",
    )
    c.set_defaults(func=run)
    from tdcr_sys.cli import fmu_ssp

    fmu_ssp.register(sub)


def _rod_options(b) -> None:
    """The rod's settings of ``fmu build --plant cosserat``: its parameters' start values."""
    g = b.add_argument_group("rod settings (--plant cosserat: start values of its parameters)")
    for flag, kind, metavar, what in ROD_FLAGS:
        g.add_argument(flag, type=kind, metavar=metavar, help=what)
    g.add_argument(
        "--gravity",
        type=finite_float,
        nargs=3,
        metavar=("GX", "GY", "GZ"),
        help="gravitational acceleration, base frame, m/s^2 (default none)",
    )


def _build_cosserat(args):
    from tdcr_sys.fmi.build import build_cosserat_fmu
    from tdcr_sys.rod.model import RodModel

    names = [flag[2:].replace("-", "_") for flag, *_ in ROD_FLAGS]
    fields = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    gravity = args.gravity if args.gravity is not None else (0.0, 0.0, 0.0)
    return build_cosserat_fmu(
        args.out, RodModel(**fields), fmi_version=args.fmi_version, gravity=gravity
    )


def _controller_options(b) -> None:
    """The loop settings of ``fmu build --model controller`` (as ``tdcr-sys simulate``)."""
    g = b.add_argument_group("controller settings (--model controller)")
    g.add_argument(
        "--scenario",
        choices=list(SCENARIOS) + list(ORIENTATION_SCENARIOS),
        default="circle",
        help="the path of the controller: the paper's circle or spiral (default circle), or "
        "for --task pointing or pose the circle with its desired tip direction or frame",
    )
    from tdcr_sys.cli.simulate import add_task_options

    add_task_options(g)
    g.add_argument(
        "--disturbance",
        choices=list(DISTURBANCES),
        default="none",
        help="disturbance preset of the motors: none, paper or differential (default none)",
    )
    g.add_argument("--kp", type=nonneg_float, help="proportional gain, 1/s (default 30)")
    g.add_argument("--k0", type=nonneg_float, help="null-space gain, 1/s (default 1)")
    g.add_argument("--psi0", type=finite_float, nargs=6, metavar="A", help="null-space target, rad")
    g.add_argument("--objective", choices=list(IK_OBJECTIVES), help="null-space objective")
    g.add_argument("--damping", type=nonneg_float, help="damped least squares lambda, mm")
    g.add_argument("--omega-max", dest="omega_max", type=positive_float, help="rad/s")
    g.add_argument("--saturation", choices=list(SATURATIONS), help="motor saturation")
    g.add_argument(
        "--trajectory",
        type=path_text,
        metavar="FILE.csv",
        help="a CSV of waypoints t, x, y, z (s, mm) as the path",
    )
    g.add_argument(
        "--trajectory-end",
        dest="trajectory_end",
        choices=TRAJECTORY_ENDS,
        default="error",
        help="after the last waypoint: an error (default) or hold the last point",
    )
    g.add_argument(
        "--waypoint-file",
        dest="waypoint_file",
        action="store_true",
        help="ship the waypoints as resources/waypoints.csv, not as parameters",
    )


def _build_controller(args):
    from tdcr_sys.fmi.build import build_controller_fmu

    trajectory = None
    if args.trajectory:
        from tdcr_sys.scenarios import WaypointTrajectory

        trajectory = WaypointTrajectory.from_csv(args.trajectory, end=args.trajectory_end)
    from tdcr_sys.cli.simulate import task_params

    names = ("kp", "k0", "psi0", "objective", "damping", "omega_max", "saturation")
    params = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    params.update(task_params(args))
    return build_controller_fmu(
        args.out,
        fmi_version=args.fmi_version,
        scenario=args.scenario,
        trajectory=trajectory,
        disturbance=args.disturbance,
        waypoint_file=args.waypoint_file,
        **params,
    )


def format_check_report(report: dict) -> str:
    """The text of a :func:`tdcr_sys.fmi.check.check_fmu` report: verdict, problems, modes.

    Parameters
    ----------
    report : dict
        The report (``path``, ``ok``, ``problems``, ``modes``); errors in
        ``max_error`` are mm or rad.
    """
    lines = [f"{report['path']}: {'OK' if report['ok'] else 'FAILED'}"]
    lines += [f"  validation: {problem}" for problem in report["problems"]]
    if not report["problems"]:
        lines.append("  validation: no problems (fmpy.validation.validate_fmu)")
    for mode, entry in report["modes"].items():
        detail = (
            f"{entry['steps']} steps, max |FMU - Python| = {entry['max_error']:.3g}"
            if "max_error" in entry
            else entry.get("error", "")
        )
        lines.append(f"  {mode}: {'ok' if entry['ok'] else 'FAILED'} ({detail})")
    return "\n".join(lines)


def format_package_report(report: dict) -> str:
    """The text of a :func:`check_package` report: verdict, package, each FMU, the run.

    Parameters
    ----------
    report : dict
        The report.
    """
    lines = [f"{report['path']}: {'OK' if report['ok'] else 'FAILED'} (SSP package)"]
    lines += [f"  package: {problem}" for problem in report["problems"]]
    pkg = report["package"]
    if pkg is not None:
        comps = ", ".join(f"{n} ({s})" for n, s in pkg["components"].items())
        lines.append(
            f"  package: SSP 1.0 schema, {pkg['connections']} connections and "
            f"{sum(pkg['parameters'].values())} parameters checked; components {comps}"
        )
    for name, rep in report["fmus"].items():
        sub = format_check_report(rep).splitlines()
        lines.append(f"  {name}: {sub[0]}")
        lines += [f"  {ln}" for ln in sub[1:]]
    run = report.get("run")
    if run is not None:
        if "max_error" in run:
            detail = (
                f"{run['steps']} steps of {run['dt']:g} s, max |plant tip - Python Jacobi "
                f"loop| = {run['max_error']:.3g} mm"
            )
        else:
            detail = run["error"].splitlines()[0]
        lines.append(f"  run in {run['importer']}: {'ok' if run['ok'] else 'FAILED'} ({detail})")
    return "\n".join(lines)


def run(args) -> int:
    """Build or check; return exit status 0 (check: 1 if the FMU fails it).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``fmu build`` (``out``, ``fmi_version``, ``model``, ``plant``,
        the rod's and the controller's settings) or ``fmu check``
        (``path``, ``json``) arguments.
    """
    if args.fmu_command == "build":
        from tdcr_sys.cli.main import refuse_existing
        from tdcr_sys.fmi.build import build_fmu, fmu_file

        if args.model != "controller" and args.task != "position":
            raise ParameterError(
                f"--task {args.task} is a setting of --model controller; the plant FMU has no task",
                name="--task",
            )
        rod = [flag for flag, *_ in ROD_FLAGS] + ["--gravity"]
        rod_given = [f for f in rod if getattr(args, f[2:].replace("-", "_")) is not None]
        if args.plant != "cosserat" and rod_given:
            raise ParameterError(
                f"{rod_given[0]} is a setting of --plant cosserat; the CC plant has no rod",
                name=rod_given[0],
            )
        if args.model == "controller" and args.plant != "cc":
            raise ParameterError(
                "--plant chooses the plant FMU's model; the controller FMU has none",
                name="--plant",
            )
        refuse_existing([fmu_file(args.out, args.model, args.plant)], args.force)
        if args.model == "controller":
            print(_build_controller(args))
        elif args.plant == "cosserat":
            print(_build_cosserat(args))
        else:
            print(build_fmu(args.out, fmi_version=args.fmi_version))
        return 0
    from tdcr_sys.files import to_json
    from tdcr_sys.fmi.ssp_check import check_package, is_ssp

    if is_ssp(args.path):
        report = check_package(args.path, importer=args.run, steps=args.steps)
        text = format_package_report
    else:
        if args.run is not None:
            raise ParameterError(
                "--run runs an SSP package; for an FMU, fmu check runs both interfaces itself",
                name="--run",
            )
        from tdcr_sys.fmi.check import check_fmu
        from tdcr_sys.fmi.ssp_check import rod_twin

        report, text = check_fmu(args.path, twin=rod_twin), format_check_report
    print(to_json(report) if args.json else text(report))
    return 0 if report["ok"] else 1
