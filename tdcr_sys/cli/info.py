"""``tdcr-sys info``: the paper's robot, its home pose, a sample pose and the limits."""

from __future__ import annotations

__all__ = ["register", "run", "format_info"]

_DESCRIPTION = (
    "Print the paper's robot (tdcr_sys.Robot()): its segments, tendon holes and bending "
    "limit, the tip at the straight home pose and at a sample pose, and the tendon length "
    "limits of each segment (eq. 16). Units: mm, rad."
)
# the sample pose printed (the one of the guides' bent examples, --psi0 0.6 0.3 0.8 2 0.4 -1)
SAMPLE_PSI = (0.6, 0.3, 0.8, 2.0, 0.4, -1.0)


def register(subparsers) -> None:
    """Add the ``info`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "info",
        help="print the paper's robot: home pose, a sample pose, limits",
        description=_DESCRIPTION,
    )
    p.set_defaults(func=run)


def _vec(values, digits: int = 6) -> str:
    """``(a, b, c)`` with ``digits`` significant digits (a round-off 0 printed as 0)."""
    return "(" + ", ".join(f"{0.0 if abs(v) < 1e-12 else v:.{digits}g}" for v in values) + ")"


def format_info(robot, title: str = "robot") -> str:
    """The text of ``tdcr-sys info`` for ``robot``: parameters, two poses, the limits.

    Parameters
    ----------
    robot : tdcr_sys.robot.Robot
        The robot (the CLI prints the paper's).
    title : str, optional
        The first line.
    """
    import math

    r = robot.as_dict()
    m = r["tendons_per_segment"]
    lo, hi = robot.tendon_limits()
    lines = [
        title,
        f"  segment lengths   {', '.join(f'{s:g}' for s in r['segment_lengths'])} mm",
        f"  tendons           {m} per segment, in holes d = {r['d']:g} mm from the axis "
        f"(discs of radius {r['disc_radius']:g} mm)",
    ]
    for k, angles in enumerate(r["hole_angles"]):
        label = "  hole angles       " if k == 0 else " " * 20
        rad = ", ".join(f"{a:.4g}" for a in angles)
        deg = ", ".join(f"{math.degrees(a):.4g}" for a in angles)
        lines.append(f"{label}segment {k + 1}: {rad} rad ({deg} deg)")
    lines += [
        f"  bending limit     theta_max = {r['theta_max']:.5g} rad "
        f"({math.degrees(r['theta_max']):.4g} deg)",
        f"home tip (straight) {_vec(robot.tip(robot.home()))} mm",
        f"sample pose         psi = {_vec(SAMPLE_PSI)} rad -> tip {_vec(robot.tip(SAMPLE_PSI))} mm",
        "tendon length limits (eq. 16)",
    ]
    for k in range(robot.n_segments):
        lines.append(f"  segment {k + 1}         [{lo[k * m]:.3f}, {hi[k * m]:.3f}] mm")
    return "\n".join(lines)


def run(args) -> int:
    """Print the robot; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (none are used).
    """
    from tdcr_sys.robot import Robot

    print(format_info(Robot(), "the paper's robot (tdcr_sys.Robot())"))
    return 0
