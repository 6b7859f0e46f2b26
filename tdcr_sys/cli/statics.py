"""``tdcr-sys statics``: equilibrium of the robot as a Cosserat rod under tendon and tip loads.

Prints the tip position and frame, the tensions and the displacements;
``--json`` prints one object, ``--plot FILE`` draws the backbone beside the
constant-curvature shape of the same tendon lengths.  Exit status 0, or 2
for bad input or no equilibrium found (one line on stderr).
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

from tdcr_sys.validation import path_text

__all__ = ["register", "run"]

# the paper's robot (docs/model.md) and the rod defaults (docs/model_rod.md);
# written out so that --help imports no numerics (a test holds them equal)
_PAPER_LENGTHS = (50.0, 50.0, 50.0)
_PAPER_D = 4.0
_PAPER_DISC_RADIUS = 5.0
_DEFAULT_E_GPA = 54.0
_DEFAULT_NU = 0.3
_DEFAULT_RADIUS = 0.5
_DEFAULT_DISCS = 10
_DEFAULT_DENSITY = 6450.0
# A command-line word that is a number, also negative with an exponent
# (argparse's own test takes "-1e-3" for an option).
_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def register(subparsers) -> None:
    """Add the ``statics`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "statics",
        help="equilibrium of the robot as a Cosserat rod (tensions or displacements given)",
        description=(
            "Statics of the tendon-driven robot as a Cosserat rod (Rucker and Webster 2011): "
            "given tendon tensions, or tendon displacements (then the tensions are solved; "
            "slack tendons carry none), a tip force and moment and gravity. Prints the tip "
            "position and frame, tensions and displacements. Robot defaults are the paper's."
        ),
    )
    p._negative_number_matcher = _NUMBER
    _robot_options(p.add_argument_group("robot"))
    _material_options(p.add_argument_group("backbone and tendons"))
    _load_options(p.add_argument_group("actuation and loads (give --tensions or --displacements)"))
    _output_options(p.add_argument_group("numerics and output"))
    p.set_defaults(func=run)


def _robot_options(geo) -> None:
    geo.add_argument(
        "--segment-lengths",
        type=float,
        nargs="+",
        metavar="L",
        help=f"arc length of each segment, mm ({' '.join(f'{x:g}' for x in _PAPER_LENGTHS)})",
    )
    geo.add_argument(
        "--hole-radius",
        type=float,
        metavar="D",
        help=f"radius of the tendon hole circle, mm ({_PAPER_D:g})",
    )
    geo.add_argument(
        "--hole-angles-deg",
        type=float,
        nargs="+",
        metavar="A",
        help="hole angles, degrees from the disc's x axis: one triple for every "
        "segment (tendons of different segments then share the angles), or one "
        "triple per segment (default: 120 degrees apart, the segments turned "
        "by 360/(3n) degrees)",
    )
    geo.add_argument(
        "--disc-radius",
        type=float,
        metavar="R",
        help=f"spacer disc radius, mm (> hole radius; {_PAPER_DISC_RADIUS:g}, or "
        f"{_PAPER_DISC_RADIUS / _PAPER_D:g} times --hole-radius)",
    )
    geo.add_argument(
        "--discs",
        type=int,
        metavar="N",
        help=f"spacer discs per segment, the last at its end ({_DEFAULT_DISCS})",
    )


def _material_options(mat) -> None:
    mat.add_argument(
        "--youngs-modulus",
        type=float,
        metavar="E",
        help=f"Young's modulus of the backbone, GPa ({_DEFAULT_E_GPA:g}, nitinol)",
    )
    mat.add_argument(
        "--poisson",
        type=float,
        metavar="NU",
        help=f"Poisson's ratio, in (-1, 0.5] ({_DEFAULT_NU:g})",
    )
    mat.add_argument(
        "--backbone-radius",
        type=float,
        metavar="R",
        help=f"backbone radius, mm, below the hole radius ({_DEFAULT_RADIUS:g})",
    )
    mat.add_argument(
        "--backbone-density",
        type=float,
        metavar="RHO",
        help=f"backbone density for gravity, kg/m^3 ({_DEFAULT_DENSITY:g})",
    )
    mat.add_argument(
        "--disc-mass", type=float, metavar="M", help="mass of one spacer disc for gravity, g (0)"
    )
    mat.add_argument(
        "--tendon-stiffness",
        type=float,
        metavar="EA",
        help="axial stiffness E*A of a tendon, N (default: inextensible)",
    )
    mat.add_argument(
        "--tendon-model",
        choices=("continuous", "discrete"),
        default="continuous",
        help="tendon load spread along the backbone (continuous, Rucker and "
        "Webster) or straight tendon pieces between the discs (discrete)",
    )
    mat.add_argument(
        "--joints",
        choices=("rucker-webster", "consistent"),
        default="rucker-webster",
        help="where tendons end (continuous model): the backbone takes their pull "
        "(rucker-webster, as published) or also the kink of the tendons that run on "
        "(consistent: the robot is in equilibrium exactly)",
    )


def _load_options(act) -> None:
    how = act.add_mutually_exclusive_group(required=True)
    how.add_argument(
        "--tensions",
        type=float,
        nargs="+",
        metavar="T",
        help="tendon tensions, N (>= 0), in the tendon order of q: 3 per segment",
    )
    how.add_argument(
        "--displacements",
        type=float,
        nargs="+",
        metavar="D",
        help="tendon displacements, mm, shortening positive, from the straight "
        "robot's lengths (L_straight - q); the tensions are solved",
    )
    for opt, axes, what in (
        ("--tip-force", ("FX", "FY", "FZ"), "tip force, base frame, N (0 0 0)"),
        ("--tip-moment", ("MX", "MY", "MZ"), "tip moment, base frame, N*mm (0 0 0)"),
        (
            "--gravity",
            ("GX", "GY", "GZ"),
            "gravitational acceleration, base frame, m/s^2 (0 0 0; e.g. 0 0 -9.81)",
        ),
    ):
        act.add_argument(opt, type=float, nargs=3, metavar=axes, default=(0.0, 0.0, 0.0), help=what)


def _output_options(num) -> None:
    num.add_argument(
        "--steps-per-segment",
        type=int,
        metavar="N",
        help="RK4 steps per segment (16; discrete model: 2 per disc)",
    )
    num.add_argument("--json", action="store_true", help="print one JSON object")
    num.add_argument(
        "--plot",
        type=path_text,
        metavar="FILE",
        help="draw the backbone beside the constant-curvature shape into FILE (.png, .pdf or .svg)",
    )
    num.add_argument("--force", action="store_true", help="overwrite an existing --plot FILE")


def _robot(args):
    """The robot of the options (the paper's where an option is not given)."""
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.robot import Robot

    lengths = tuple(args.segment_lengths) if args.segment_lengths else _PAPER_LENGTHS
    d = _PAPER_D if args.hole_radius is None else args.hole_radius
    if args.disc_radius is not None:
        disc = args.disc_radius
    elif args.hole_radius is None:
        disc = _PAPER_DISC_RADIUS
    else:
        disc = d * _PAPER_DISC_RADIUS / _PAPER_D
    kw = {"segment_lengths": lengths, "d": d, "disc_radius": disc}
    n = len(lengths)
    angles = args.hole_angles_deg
    if angles is not None:
        if len(angles) not in (3, 3 * n):
            raise ParameterError(
                f"--hole-angles-deg takes 3 angles (for every segment) or {3 * n} (3 per "
                f"segment), got {len(angles)}",
                name="--hole-angles-deg",
                value=angles,
            )
        rows = [angles[3 * k : 3 * k + 3] for k in range(len(angles) // 3)]
        if len(rows) == 1:
            rows = rows * n
            kw["shared_holes"] = n > 1
        kw["hole_angles"] = [[math.radians(a) for a in row] for row in rows]
    return Robot(**kw)


def _model(args):
    from tdcr_sys.rod.model import RodModel

    kw = {"robot": _robot(args), "tendon_model": args.tendon_model, "joints": args.joints}
    for opt, field in (
        ("youngs_modulus", "youngs_modulus"),
        ("poisson", "poisson"),
        ("backbone_radius", "backbone_radius"),
        ("backbone_density", "backbone_density"),
        ("disc_mass", "disc_mass"),
        ("tendon_stiffness", "tendon_stiffness"),
        ("discs", "discs_per_segment"),
    ):
        val = getattr(args, opt)
        if val is not None:
            kw[field] = val
    return RodModel(**kw)


def _check_plot(args):
    from tdcr_sys.errors import ParameterError, ResultsExistError
    from tdcr_sys.plotting.style import FORMATS

    if args.plot is None:
        return None
    path = Path(args.plot)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ParameterError(
            f"--plot {args.plot!r}: the file name must end in one of "
            f"{', '.join('.' + f for f in FORMATS)}",
            name="--plot",
            value=args.plot,
            allowed=FORMATS,
        )
    if path.exists() and not args.force:
        raise ResultsExistError(f"--plot {args.plot!r} exists; use --force to overwrite it")
    if path.is_dir():
        raise ParameterError(f"--plot {args.plot!r} is a folder", name="--plot", value=args.plot)
    return path, fmt


def _write_plot(result, path: Path, fmt: str) -> None:
    from tdcr_sys.files import atomic_write
    from tdcr_sys.plotting.style import DPI, style_context

    fig = result.figures()["statics"]
    buf = io.BytesIO()
    meta = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
    with style_context():
        fig.savefig(buf, format=fmt, dpi=DPI, metadata=meta)
    atomic_write(path, buf.getvalue())


def run(args) -> int:
    """Solve and print the statics; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``statics`` arguments.
    """
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.files import to_json
    from tdcr_sys.rod.statics import statics

    plot = _check_plot(args)
    model = _model(args)
    for opt in ("tensions", "displacements"):
        given = getattr(args, opt)
        if given is not None and len(given) != model.n_tendons:
            raise ParameterError(
                f"--{opt} takes {model.robot.tendons_per_segment} values per segment, "
                f"{model.n_tendons} in all, got {len(given)}",
                name=f"--{opt}",
                value=given,
            )
    result = statics(
        tensions=args.tensions,
        displacements=args.displacements,
        model=model,
        tip_force=args.tip_force,
        tip_moment=args.tip_moment,
        gravity=args.gravity,
        steps_per_segment=args.steps_per_segment,
    )
    if plot is not None:
        _write_plot(result, *plot)
    if args.json:
        print(to_json(result.to_dict()))
    else:
        print(result.report(), end="")
        if plot is not None:
            print(f"figure: {plot[0]}")
    return 0
