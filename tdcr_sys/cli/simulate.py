"""``tdcr-sys simulate``: run a closed-loop experiment, write results and figures."""

from __future__ import annotations

import sys
from pathlib import Path

from tdcr_sys.errors import ParameterError, ResultsExistError
from tdcr_sys.parameters import IK_OBJECTIVES, SATURATIONS
from tdcr_sys.scenarios import DISTURBANCES, SCENARIOS
from tdcr_sys.validation import finite_float, nonneg_float, positive_float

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
    p.add_argument("--trajectory", metavar="FILE.csv", help="waypoints t,x,y,z (s, mm)")
    p.add_argument("--plant", choices=["python", "fmu"], default="python")
    p.add_argument(
        "--fmu", metavar="PATH", default=None, help="FMU for --plant fmu (default: build one)"
    )
    p.add_argument("--out", metavar="DIR", help="write result.csv, summary.json and figures")
    p.add_argument("--force", action="store_true", help="overwrite results in --out")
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


def _check_options(args, out) -> None:
    """Refuse clashing options before any FMU build or run."""
    if (
        out is not None
        and not args.force
        and ((out / "result.csv").exists() or (out / "summary.json").exists())
    ):
        raise ResultsExistError(
            f"output folder {str(out)!r} already holds results; use --force to overwrite"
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


def run(args) -> int:
    """Simulate, print the metrics, and write the files asked for; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``simulate`` arguments.
    """
    from tdcr_sys.scenarios import WaypointTrajectory
    from tdcr_sys.simulate import simulate, write_results

    out = Path(args.out) if args.out else None
    _check_options(args, out)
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
    paths = write_results(result, out, force=args.force)
    print(f"wrote {paths['csv']} and {paths['json']}")
    if not args.no_figures:
        companion = None
        if not args.no_companion:
            other = "paper" if args.disturbance == "none" else "none"
            companion = simulate(disturbance=other, plant=plant(), **common)
        from tdcr_sys.plotting.simulation import write_figures

        files = write_figures(result, out, companion)
        print("figures: " + ", ".join(str(f) for f in files))
    return 0
