"""``tdcr-sys info``: the paper's robot, its home pose, a sample pose and the limits."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``info`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "info", help="print the paper's robot: home pose, a sample pose, limits"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the robot; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (none are used).
    """
    import numpy as np

    from tdcr_sys.robot import Robot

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
