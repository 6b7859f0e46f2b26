"""Command-line interface ``tdcr-sys``.

Every sub-command validates its input; a bad value ends the program with
exit status 2 and one line on stderr (no traceback).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tdcr_sys.robot import Robot
from tdcr_sys.validation import finite_float, nonneg_float, positive_float


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_info(args) -> int:
    robot = Robot()
    lo, hi = robot.tendon_limits()
    np.set_printoptions(precision=3, suppress=True)
    print("robot:", robot.as_dict())
    print("home tip [mm]:", robot.tip(robot.home()))
    sample = np.array([0.6, 0.3, 0.8, 2.0, 0.4, -1.0])
    print("sample psi [rad]:", sample, "-> tip [mm]:", robot.tip(sample))
    print("tendon limits [mm]:")
    for k in range(robot.n_segments):
        m = robot.tendons_per_segment
        print(f"  segment {k + 1}: [{lo[k * m]:.3f}, {hi[k * m]:.3f}]")
    return 0


def _format_metrics(metrics: dict) -> str:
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


def _cmd_simulate(args) -> int:
    from tdcr_sys.scenarios import WaypointTrajectory
    from tdcr_sys.simulate import simulate, write_results

    out = Path(args.out) if args.out else None
    if (
        out is not None
        and not args.force
        and ((out / "result.csv").exists() or (out / "summary.json").exists())
    ):
        raise CliError(
            f"output folder {str(out)!r} already holds results; use --force to overwrite"
        )
    # refuse before any FMU build or run: these options would be ignored or clash
    if args.fmu is not None and args.plant != "fmu":
        raise CliError("--fmu PATH is only used with --plant fmu (the plant is 'python')")
    if args.plant == "fmu" and args.solver != "fixed":
        raise CliError(
            "--plant fmu needs --solver fixed (the FMU is stepped at --dt; "
            "the adaptive solver integrates the continuous-time loop)"
        )
    traj = WaypointTrajectory.from_csv(args.trajectory) if args.trajectory else None
    params = {}
    for name in ("kp", "k0", "damping", "objective", "omega_max", "saturation"):
        val = getattr(args, name)
        if val is not None:
            params[name] = val
    if args.psi0 is not None:
        params["psi0"] = args.psi0
    plant = None
    if args.plant == "fmu":
        from tdcr_sys import fmu

        plant = fmu.fmu_plant_block(args.fmu, dt=args.dt)
    common = dict(
        scenario=args.scenario,
        dt=args.dt,
        duration=args.duration,
        solver=args.solver,
        trajectory=traj,
        psi_s=args.psi_s,
        plant=plant,
        progress=sys.stderr.isatty(),
        **params,
    )
    result = simulate(disturbance=args.disturbance, **common)
    print(
        f"{args.scenario} / {args.disturbance} "
        f"({args.solver}, dt = {args.dt} s, plant = {args.plant})"
    )
    print(_format_metrics(result.metrics))
    if out is not None:
        paths = write_results(result, out, force=args.force)
        print(f"wrote {paths['csv']} and {paths['json']}")
        if not args.no_figures:
            from tdcr_sys.plots import write_figures

            companion = None
            if not args.no_companion:
                other = "paper" if args.disturbance == "none" else "none"
                if args.plant == "fmu":
                    common["plant"] = fmu.fmu_plant_block(args.fmu, dt=args.dt)
                companion = simulate(disturbance=other, **common)
            files = write_figures(result, out, companion)
            print("figures: " + ", ".join(str(f) for f in files))
    return 0


def _cmd_scenarios(args) -> int:
    from tdcr_sys.scenarios import DISTURBANCES, SCENARIOS

    print("scenarios:")
    for s in SCENARIOS.values():
        print(f"  {s.name:<8} duration {s.duration:g} s, paper settling {s.settle_by} s")
        print(f"           {s.description}")
        print(f"           trajectory {s.trajectory}")
    print("disturbances:")
    for name, d in DISTURBANCES.items():
        amp = "segment number k (mm/s)" if d["dist_amplitude"] == "segment" else "0"
        print(
            f"  {name:<13} amplitude {amp}, weights {d['dist_weights']}, "
            f"compensation {d['compensation']}"
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``tdcr-sys`` argument parser with all sub-commands."""
    parser = _Parser(prog="tdcr-sys", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("info", help="print the paper's robot: home pose, a sample pose, limits")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("simulate", help="run a closed-loop experiment (SPEC section 8)")
    p.add_argument("--scenario", choices=["circle", "spiral"], default="circle")
    p.add_argument("--disturbance", choices=["none", "paper", "differential"], default="none")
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
        help="start configuration theta_1 phi_1 ... phi_3, rad (default: straight, SPEC 8)",
    )
    p.add_argument("--objective", choices=["paper", "min-bending"], help="null-space objective")
    p.add_argument("--damping", type=nonneg_float, help="damped least squares lambda, mm")
    p.add_argument(
        "--omega-max",
        dest="omega_max",
        type=positive_float,
        help="motor speed limit, rad/s (default 0.5)",
    )
    p.add_argument(
        "--saturation",
        choices=["clip", "scale"],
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
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("scenarios", help="list the scenarios and disturbances")
    p.set_defaults(func=_cmd_scenarios)
    _add_optional_commands(sub)
    return parser


def _add_optional_commands(sub) -> None:
    """Sub-commands that live beside their own module."""
    import importlib

    for name in ("fmu", "stability", "diagram", "study"):
        try:
            mod = importlib.import_module(f"tdcr_sys.{name}")
        except ImportError:  # pragma: no cover - module not present yet
            continue
        if hasattr(mod, "add_cli"):
            mod.add_cli(sub)


def main(argv=None) -> int:
    """Entry point of ``tdcr-sys``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # output piped into e.g. `head`, which closed early: not an error of ours
        # (caught before OSError, of which it is one)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (CliError, ValueError, OSError, RuntimeError) as exc:
        # OSError: also an --out below a file, or a folder without write permission
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"tdcr-sys: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tdcr-sys: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
