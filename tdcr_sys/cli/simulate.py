"""``tdcr-sys simulate``: run a closed-loop experiment, write results and figures."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from tdcr_sys.errors import ParameterError, ResultsExistError
from tdcr_sys.files import FolderLock
from tdcr_sys.parameters import IK_OBJECTIVES, SATURATIONS
from tdcr_sys.scenarios import DISTURBANCES, SCENARIOS
from tdcr_sys.validation import finite_float, nonneg_float, path_text, positive_float

__all__ = ["register", "run", "format_metrics"]


def register(subparsers) -> None:
    """Add the ``simulate`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "simulate", help="run a closed-loop experiment (the paper's circle or spiral)"
    )
    p.add_argument("--scenario", choices=list(SCENARIOS), default="circle")
    p.add_argument("--disturbance", choices=list(DISTURBANCES), default="none")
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
    p.add_argument("--duration", type=positive_float, help="run length, s")
    p.add_argument("--solver", choices=["fixed", "adaptive"], default="fixed")
    p.add_argument(
        "--trajectory", type=path_text, metavar="FILE.csv", help="waypoints t,x,y,z (s, mm)"
    )
    p.add_argument(
        "--plant",
        choices=["python", "fmu"],
        default="python",
        help="the FK plant in Python, or an FMU (an FMU's native code runs in this process: "
        "use only FMUs you trust)",
    )
    p.add_argument(
        "--fmu",
        type=path_text,
        metavar="PATH",
        default=None,
        help="FMU for --plant fmu (default: build one)",
    )
    p.add_argument(
        "--out",
        type=path_text,
        metavar="DIR",
        help="write result.csv, summary.json and figures (summary.json last: it seals the pair)",
    )
    p.add_argument("--force", action="store_true", help="overwrite results and figures in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--no-companion", action="store_true", help="skip the second run for the other tendon panel"
    )
    p.set_defaults(func=run)


def format_metrics(metrics: dict) -> str:
    """The metrics as aligned ``name  value`` lines (lists to 3 decimals, None as never).

    Parameters
    ----------
    metrics : dict
        Metrics of a run (see :func:`tdcr_sys.simulate.compute_metrics`).
    """
    rows = []
    for key, val in metrics.items():
        if isinstance(val, list):
            val = "[" + ", ".join(f"{v:.3f}" for v in val) + "]"
        elif isinstance(val, float):
            val = f"{val:.6g}"
        elif val is None:
            val = "never"
        rows.append((key, str(val)))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _output_files(args) -> list[str]:
    """The files this run writes into --out (results, and figures unless --no-figures)."""
    names = ["result.csv", "summary.json"]
    if not args.no_figures:
        from tdcr_sys.plotting.simulation import figure_names

        names += figure_names(args.scenario)
    return names


def _check_options(args, out) -> None:
    """Refuse clashing options and existing results before any FMU build or run."""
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
    lock = FolderLock(out, holder="tdcr-sys simulate")
    try:
        with lock:
            yield out
    except BaseException:
        if created and [p.name for p in out.iterdir()] == [lock.path.name]:
            lock.path.unlink()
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
    """The run itself, its printout and its files (the folder is locked)."""
    from tdcr_sys.scenarios import WaypointTrajectory
    from tdcr_sys.simulate import simulate, write_results

    traj = WaypointTrajectory.from_csv(args.trajectory) if args.trajectory else None
    params = {}
    for name in ("kp", "k0", "damping", "objective", "omega_max", "saturation"):
        val = getattr(args, name)
        if val is not None:
            params[name] = val
    if args.psi0 is not None:
        params["psi0"] = args.psi0

    def plant():
        if args.plant != "fmu":
            return None
        from tdcr_sys.fmi.plant import fmu_plant_block

        return fmu_plant_block(args.fmu, dt=args.dt)

    common = dict(
        scenario=args.scenario,
        dt=args.dt,
        duration=args.duration,
        solver=args.solver,
        trajectory=traj,
        psi_s=args.psi_s,
        progress=sys.stderr.isatty(),
        **params,
    )
    result = simulate(disturbance=args.disturbance, plant=plant(), **common)
    print(
        f"{args.scenario} / {args.disturbance} "
        f"({args.solver}, dt = {args.dt} s, plant = {args.plant})"
    )
    print(format_metrics(result.metrics))
    if out is None:
        return 0
    paths = write_results(result, out, force=True)
    print(f"wrote {paths['csv']} and {paths['json']}")
    if not args.no_figures:
        from tdcr_sys.plotting.simulation import write_figures

        companion = None
        if not args.no_companion:
            other = "paper" if args.disturbance == "none" else "none"
            companion = simulate(disturbance=other, plant=plant(), **common)
        files = write_figures(result, out, companion)
        print("figures: " + ", ".join(str(f) for f in files))
    return 0
