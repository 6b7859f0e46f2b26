"""``tdcr-sys scenarios``: the scenario and disturbance presets and their parameters."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``scenarios`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "scenarios",
        help="list the scenarios and disturbances",
        description="List the paper's experiments (--scenario of simulate, fmu build and "
        "study files: circle, spiral) with their duration, the paper's settling time and "
        "trajectory, the orientation tasks' scenarios (--scenario of simulate with --task "
        "pointing or pose: pointing-circle, pose-circle) with the target the tip points at, "
        "and the disturbance presets (--disturbance: none, paper, differential) with their "
        "amplitude, weights and compensation.",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the presets; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (none are used).
    """
    from tdcr_sys.scenarios import DISTURBANCES, ORIENTATION_SCENARIOS, SCENARIOS

    print("scenarios:")
    for s in SCENARIOS.values():
        print(f"  {s.name:<8} duration {s.duration:g} s, paper settling {s.settle_by} s")
        print(f"           {s.description}")
        print(f"           trajectory {s.trajectory}")
    tasks = {"direction": "--task pointing", "rotation": "--task pointing or pose"}
    print("orientation scenarios (not in the paper):")
    for s in ORIENTATION_SCENARIOS.values():
        target = ", ".join(f"{x:g}" for x in s.pointing_target_mm)
        print(f"  {s.name:<15} duration {s.duration:g} s, {tasks[s.trajectory.orientation]}")
        print(f"                  {s.description}")
        print(f"                  pointing target ({target}) mm (pointing_target_mm)")
        print(f"                  trajectory {type(s.trajectory).__name__} on {s.trajectory.path}")
    print("disturbances:")
    for name, d in DISTURBANCES.items():
        amp = "segment number k (mm/s)" if d["dist_amplitude"] == "segment" else "0"
        print(
            f"  {name:<13} amplitude {amp}, weights {d['dist_weights']}, "
            f"compensation {d['compensation']}"
        )
    return 0
