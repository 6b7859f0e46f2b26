"""``tdcr-sys simulate``: run a closed-loop experiment, write results and figures."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from tdcr_sys.cli import rod_loads
from tdcr_sys.errors import ParameterError, ResultsExistError
from tdcr_sys.files import FolderLock, remove_staged
from tdcr_sys.parameters import ENGINES, IK_OBJECTIVES, SATURATIONS, SOLVERS, TASK_PARAMS, TASKS
from tdcr_sys.plotting.style import DPI, FORMATS, MAX_DPI, MIN_DPI
from tdcr_sys.recording import RESULT_FORMATS
from tdcr_sys.run_report import format_metrics, format_run
from tdcr_sys.scenarios import DISTURBANCES, ORIENTATION_SCENARIOS, SCENARIOS, TRAJECTORY_ENDS
from tdcr_sys.validation import (
    finite_float,
    nonneg_float,
    path_text,
    positive_float,
    positive_int,
)

__all__ = ["register", "run", "format_metrics"]

# the scenarios' own lengths, for --help
_LENGTHS = ", ".join(f"{s.duration:g} s for the {s.name}" for s in SCENARIOS.values())

# The loop options of the orientation tasks: (flag, parameter, help)
TASK_OPTIONS = (
    (
        "--ko",
        "ko",
        f"orientation gain Ko, 1/s (default {TASK_PARAMS['controller']['ko']:g}; --task "
        "pointing or pose)",
    ),
    (
        "--orientation-weight",
        "orientation_weight",
        "length weighting the orientation rows of the task Jacobian, mm/rad (default: the "
        "robot's total length; --task pointing or pose)",
    ),
    (
        "--adaptive-damping",
        "adaptive_damping",
        "largest damping of the orientation tasks' IK near singularities, mm (default "
        f"{TASK_PARAMS['ik']['adaptive_damping']:g}; 0: none; --task pointing or pose)",
    ),
)


def _figure_formats(text: str) -> tuple:
    """argparse type: a comma list of figure formats (of ``FORMATS``), repeats dropped."""
    items = [w.strip().lower() for w in text.split(",")]
    bad = [w for w in items if w not in FORMATS]
    if bad or not items:
        raise argparse.ArgumentTypeError(
            f"unknown figure format(s) {bad}; allowed: a comma list of {', '.join(FORMATS)}"
        )
    return tuple(dict.fromkeys(items))


def _dpi(text: str) -> int:
    """argparse type: the raster resolution, an integer in [MIN_DPI, MAX_DPI]."""
    v = positive_int(text)
    if not MIN_DPI <= v <= MAX_DPI:
        raise argparse.ArgumentTypeError(f"must be in [{MIN_DPI}, {MAX_DPI}] dpi, got {text!r}")
    return v


def register(subparsers) -> None:
    """Add the ``simulate`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "simulate",
        help="run a closed-loop experiment (the paper's circle or spiral)",
        description="Run the closed loop of Fig. 3 (the six blocks) on one of the paper's "
        "experiments or a CSV path, print its metrics and those of its companion run (the "
        "other disturbance setting), and with --out write result.csv, summary.json and the "
        "figures. Exit status 0 = done, 2 = bad input.",
    )
    _add_loop_options(p)
    _add_source_options(p)
    _add_output_options(p)
    p.set_defaults(func=run)


def _add_loop_options(p) -> None:
    """The options of the run itself: experiment, disturbance, gains, motors, time."""
    p.add_argument(
        "--scenario",
        choices=list(SCENARIOS) + list(ORIENTATION_SCENARIOS),
        default="circle",
        help=f"the paper's experiment: circle (eq. 14) or spiral (eq. 17), {_LENGTHS}; or "
        "the circle with a desired tip direction (pointing-circle) or frame (pose-circle), "
        "for --task pointing or pose; with --trajectory it still sets the disturbance "
        "frequency (default circle)",
    )
    add_task_options(p)
    p.add_argument(
        "--disturbance",
        choices=list(DISTURBANCES),
        default="none",
        help="actuation disturbance preset: none, paper (k mm/s on segment k, compensated) or "
        "differential (on one tendon per segment, not compensated) (default none)",
    )
    p.add_argument("--kp", type=nonneg_float, help="proportional gain, 1/s (default 30)")
    p.add_argument("--k0", type=nonneg_float, help="null-space gain, 1/s (default 1)")
    p.add_argument(
        "--psi0",
        type=finite_float,
        nargs=6,
        metavar="A",
        help="null-space target configuration, rad",
    )
    p.add_argument(
        "--psi-s",
        dest="psi_s",
        type=finite_float,
        nargs=6,
        metavar="A",
        help="start configuration theta_1 phi_1 ... phi_3, rad (default: straight, as the paper)",
    )
    p.add_argument("--objective", choices=list(IK_OBJECTIVES), help="null-space objective")
    p.add_argument("--damping", type=nonneg_float, help="damped least squares lambda, mm")
    p.add_argument(
        "--omega-max",
        dest="omega_max",
        type=positive_float,
        help="motor speed limit, rad/s (default 0.5)",
    )
    p.add_argument(
        "--saturation",
        choices=list(SATURATIONS),
        help="motor saturation: clip each motor (paper, default) or scale all by one factor",
    )
    p.add_argument("--dt", type=positive_float, default=1e-3, help="step, s (default 0.001)")
    p.add_argument(
        "--duration",
        type=positive_float,
        help=f"run length, s, a whole multiple of --dt (default: the scenario's, {_LENGTHS}, "
        "or the --trajectory path's last time)",
    )
    p.add_argument(
        "--solver",
        choices=SOLVERS,
        default="fixed",
        help="fixed: the discrete loop at --dt, the paper's (default); adaptive: the "
        "continuous loop integrated by LSODA, outputs on the --dt grid",
    )


def add_task_options(p) -> None:
    """The task's options: ``--task``, ``--ko``, ``--orientation-weight``, ``--adaptive-damping``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser (``simulate``, ``stability``).
    """
    p.add_argument(
        "--task",
        choices=TASKS,
        default="position",
        help="what the loop controls: the tip position (the paper's, default), position and "
        "tip direction (pointing) or position and tip frame (pose); the orientation tasks "
        "need a trajectory with a desired orientation (--scenario pointing-circle or "
        "pose-circle, or --trajectory with direction or quaternion columns)",
    )
    p.add_argument("--ko", type=nonneg_float, help=TASK_OPTIONS[0][2])
    p.add_argument(
        "--orientation-weight",
        dest="orientation_weight",
        type=positive_float,
        help=TASK_OPTIONS[1][2],
    )
    p.add_argument(
        "--adaptive-damping",
        dest="adaptive_damping",
        type=nonneg_float,
        help=TASK_OPTIONS[2][2],
    )


def task_params(args) -> dict:
    """The task and its parameters given on the command line (none for the position task).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with :func:`add_task_options`' options.

    Raises
    ------
    ParameterError
        For an orientation task's option with ``--task position``.
    """
    given = {name: getattr(args, name) for _, name, _ in TASK_OPTIONS}
    given = {k: v for k, v in given.items() if v is not None}
    if args.task == "position":
        if given:
            flag = next(f for f, name, _ in TASK_OPTIONS if name in given)
            raise ParameterError(
                f"{flag} applies to the orientation tasks (--task pointing or pose), not to "
                "--task position",
                name=flag,
            )
        return {}
    return {"task": args.task, **given}


def _add_source_options(p) -> None:
    """The options of what runs the loop: engine, trajectory file, plant."""
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default="fast",
        help="what evaluates the loop: the Python blocks in signal-flow order "
        "(fast, default), python-control's input_output_response (control, the slow "
        "reference; --solver fixed only) or the same loop in C (compiled, built on first "
        "use; the Python plant or the Cosserat rod and built-in trajectories only; both "
        "solvers)",
    )
    p.add_argument(
        "--trajectory",
        type=path_text,
        metavar="FILE.csv",
        help="waypoints t,x,y,z (s, mm), for --task pointing also a direction dx,dy,dz, for "
        "--task pointing or pose a quaternion qw,qx,qy,qz (scalar first); the run is named "
        "after the file's stem",
    )
    p.add_argument(
        "--trajectory-end",
        dest="trajectory_end",
        choices=list(TRAJECTORY_ENDS),
        default="error",
        help="a run longer than the --trajectory path: refuse it before it starts "
        "(error, default) or hold the path's last point (hold)",
    )
    p.add_argument(
        "--plant",
        choices=["python", "fmu", "cosserat"],
        default="python",
        help="the FK plant in Python (default), an FMU of it (an FMU's native code runs in "
        "this process: use only FMUs you trust), or the robot as a Cosserat rod that bends "
        "under load (the controller still inverts the CC model)",
    )
    rod_loads.add_load_options(p, timed=True)
    rod_loads.add_threads_option(p)
    p.add_argument(
        "--fmu",
        type=path_text,
        metavar="PATH",
        default=None,
        help="FMU for --plant fmu (default: build one)",
    )


def _add_output_options(p) -> None:
    """The options of what is written and how (results, figures, companion)."""
    p.add_argument(
        "--out",
        type=path_text,
        metavar="DIR",
        help="write result.csv (or .parquet), summary.json and figures; the result file "
        "is streamed to disk while the run goes on, summary.json written last seals it",
    )
    p.add_argument(
        "--results-format",
        dest="results_format",
        choices=list(RESULT_FORMATS),
        default=None,
        help="format of the result file in --out (default csv)",
    )
    p.add_argument(
        "--record-every",
        dest="record_every",
        type=positive_int,
        metavar="N",
        default=None,
        help="write every N-th step (0, N, 2N, ...) to the result file (default 1: every "
        "step); the metrics are still computed from every step",
    )
    p.add_argument("--force", action="store_true", help="overwrite results and figures in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--figure-format",
        dest="figure_format",
        type=_figure_formats,
        metavar="FMT[,FMT]",
        default=None,
        help=f"figure file formats, a comma list of {', '.join(FORMATS)} (default png)",
    )
    p.add_argument(
        "--dpi",
        type=_dpi,
        metavar="N",
        default=None,
        help=f"resolution of PNG figures, dots per inch, {MIN_DPI} to {MAX_DPI} (default {DPI})",
    )
    p.add_argument(
        "--no-companion",
        action="store_true",
        help="skip the second run with the other disturbance setting (panel d, and its "
        "metrics in the printout and summary.json); it runs on a second core when there is one",
    )


def _run_name(args) -> str:
    """The run's name before it runs: the CSV's stem or the scenario (see trajectory_name)."""
    if args.trajectory:
        from tdcr_sys.validation import check_run_name

        return check_run_name(Path(args.trajectory).stem or "custom")
    return args.scenario


def _output_files(args) -> list[str]:
    """The files this run writes into --out (results, and figures unless --no-figures)."""
    from tdcr_sys.simulate import result_file_names

    names = result_file_names()
    if not args.no_figures:
        from tdcr_sys.plotting.simulation import figure_names

        names += figure_names(_run_name(args), args.figure_format or ("png",))
    return names


def _check_options(args, out) -> None:
    """Refuse clashing options and existing results before any FMU build or run."""
    unused = [
        flag
        for flag, val, needs in (
            ("--results-format", args.results_format, out is not None),
            ("--record-every", args.record_every, out is not None),
            ("--figure-format", args.figure_format, out is not None and not args.no_figures),
            ("--dpi", args.dpi, out is not None and not args.no_figures),
        )
        if val is not None and not needs
    ]
    if unused:
        raise ParameterError(
            f"{unused[0]} is only used when files are written (--out DIR"
            + (", without --no-figures)" if unused[0] in ("--figure-format", "--dpi") else ")"),
            name=unused[0],
        )
    if out is not None and not args.force:
        existing = [n for n in _output_files(args) if (out / n).exists()]
        if existing:
            raise ResultsExistError(
                f"output folder {str(out)!r} already holds results ({', '.join(existing)}); "
                "use --force to overwrite"
            )
    if args.fmu is not None and args.plant != "fmu":
        raise ParameterError(
            "--fmu PATH is only used with --plant fmu (the plant is 'python')", name="--fmu"
        )
    if args.engine == "control" and args.solver != "fixed":
        raise ParameterError(
            "--engine control needs --solver fixed (python-control steps the discrete loop; "
            "the adaptive solver runs with --engine fast or compiled)",
            name="--engine",
        )
    if args.engine == "compiled" and args.plant == "fmu":
        raise ParameterError(
            "--engine compiled runs the C twins of the Python plant and of the Cosserat rod; "
            "--plant fmu needs --engine fast or control",
            name="--engine",
        )
    rod = rod_loads.given(args)
    if rod and args.plant != "cosserat":
        raise ParameterError(
            f"{rod[0]} is an option of --plant cosserat (the plant is {args.plant!r})",
            name=rod[0],
        )
    if args.plant == "fmu" and args.task != "position":
        raise ParameterError(
            f"--plant fmu has no tip rotation output, which --task {args.task} feeds back; "
            "use --plant python (or --task position)",
            name="--plant",
        )
    task_params(args)
    if args.plant == "fmu" and args.solver != "fixed":
        raise ParameterError(
            "--plant fmu needs --solver fixed (the FMU is stepped at --dt; "
            "the adaptive solver integrates the continuous-time loop)",
            name="--plant",
        )


@contextlib.contextmanager
def _output_folder(out):
    """The --out folder, created and locked for this run (none without --out).

    Made before the run, so that an unwritable place fails at once and a
    second run into the same folder is refused while this one works; a folder
    this run created is removed again if the run fails before writing.
    """
    if out is None:
        yield None
        return
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    held = False
    try:
        with FolderLock(out, holder="tdcr-sys simulate"):
            held = True
            yield out
    except BaseException:
        # only the holder removes the folder (the lock's file goes with the lock): a run
        # refused as busy must not remove the folder of the run that holds it
        if held:
            remove_staged(out)
        if created and held and not any(out.iterdir()):
            out.rmdir()
        raise


def run(args) -> int:
    """Simulate, print the metrics, and write the files asked for; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``simulate`` arguments.
    """
    out = Path(args.out) if args.out else None
    with _output_folder(out):
        _check_options(args, out)
        return _simulate(args, out)


def _simulate(args, out) -> int:
    """The run itself, its companion, printout and files (the folder is locked)."""
    from tdcr_sys.companion import CompanionRun
    from tdcr_sys.orientation_paths import read_trajectory_csv
    from tdcr_sys.recording import ResultStream
    from tdcr_sys.simulate import KEEP_POINTS, simulate, write_results

    traj = None
    if args.trajectory:
        traj = read_trajectory_csv(args.trajectory, end=args.trajectory_end)
    params = task_params(args)
    for name in ("kp", "k0", "damping", "objective", "omega_max", "saturation"):
        val = getattr(args, name)
        if val is not None:
            params[name] = val
    if args.psi0 is not None:
        params["psi0"] = args.psi0
    plant_spec = _plant_spec(args)
    common = dict(
        scenario=args.scenario,
        dt=args.dt,
        duration=args.duration,
        solver=args.solver,
        engine=args.engine,
        trajectory=traj,
        psi_s=args.psi_s,
        **params,
    )
    other = "paper" if args.disturbance == "none" else "none"
    job, stream = None, None
    try:
        if not args.no_companion:
            job = CompanionRun(dict(common, disturbance=other), plant_spec)
        if out is not None:
            fmt = args.results_format or "csv"
            stream = ResultStream(out / f"result.{fmt}", fmt, args.record_every or 1)
        result = simulate(
            disturbance=args.disturbance,
            plant=_plant(plant_spec),
            progress=sys.stderr.isatty(),
            stream=stream,
            max_points=KEEP_POINTS,
            **common,
        )
        _print_run(result, args)
        companion = job.result() if job is not None else None
        # the figures of the run compare it with its companion (panels b and d)
        result.companion = companion
        if companion is not None:
            print()
            _print_run(companion, args, "companion: ")
        if out is None:
            return 0
        paths = write_results(result, out, force=True, companion=companion, stream=stream)
        print(f"wrote {paths['results']} and {paths['json']}")
        if not args.no_figures:
            _figures(result, out, args)
    finally:
        if job is not None:
            job.stop()
        if stream is not None:
            stream.discard()  # nothing happens once the file is in place
    return 0


def _plant_spec(args) -> dict | None:
    """The plant's spec (``tdcr_sys.plants.plant_spec``): both runs build it from this."""
    if args.plant == "fmu":
        return {"kind": "fmu", "path": args.fmu, "dt": args.dt}
    if args.plant == "cosserat":
        return rod_loads.load_spec(args)
    return None


def _plant(plant_spec):
    from tdcr_sys.companion import plant_of_spec

    return plant_of_spec(plant_spec)


def _print_run(result, args, prefix: str = "") -> None:
    print(format_run(result, plant=args.plant, prefix=prefix))


def _figures(result, out, args) -> None:
    files = result.save(out, args.figure_format or ("png",), args.dpi)
    print("figures: " + ", ".join(str(f) for f in files))
