"""The options that load the rod of ``--plant cosserat``, shared by the commands that take it.

``simulate`` and ``stability`` both put the Cosserat rod in the loop; the
rod's loads are the same options in both (``simulate`` adds when the tip
load starts).  They only parse here: the values are checked where the plant
is built (:func:`tdcr_sys.plants.as_plant`).
"""

from __future__ import annotations

from tdcr_sys.validation import finite_float, positive_float, positive_int

__all__ = [
    "LOADS",
    "ROD_FLAGS",
    "THREADS",
    "add_load_options",
    "add_threads_option",
    "given",
    "load_spec",
]

# flag, metavars, help, the plant option it sets
LOADS = (
    ("--tip-force", ("FX", "FY", "FZ"), "tip force on the rod, base frame, N", "tip_force"),
    ("--tip-moment", ("MX", "MY", "MZ"), "tip moment on the rod, base frame, N*mm", "tip_moment"),
    (
        "--gravity",
        ("GX", "GY", "GZ"),
        "gravitational acceleration on the rod, base frame, m/s^2 (e.g. 9.81 0 0 across the robot)",
        "gravity",
    ),
)
TIME = "--tip-force-time"

# flag, type, metavar, help: the rod's settings of the Cosserat plant FMU (fmu build, build-ssp)
ROD_FLAGS = (
    ("--youngs-modulus", positive_float, "E", "Young's modulus of the backbone, GPa (default 54)"),
    ("--poisson", finite_float, "NU", "Poisson's ratio, in (-1, 0.5] (default 0.3)"),
    ("--backbone-radius", positive_float, "R", "backbone radius, mm, below d (default 0.5)"),
    ("--discs-per-segment", positive_int, "N", "spacer discs per segment (default 10)"),
)


def add_load_options(p, timed: bool) -> None:
    """Add the rod's load options to a parser or an argument group.

    Parameters
    ----------
    p : argparse.ArgumentParser or argparse._ArgumentGroup
        Where the options go.
    timed : bool
        Also ``--tip-force-time`` (s): when the tip force and moment start.
    """
    for flag, axes, what, _ in LOADS:
        p.add_argument(
            flag, type=finite_float, nargs=3, metavar=axes, help=f"{what} (--plant cosserat)"
        )
    if timed:
        p.add_argument(
            TIME,
            type=finite_float,
            metavar="T",
            help="when the tip force and moment start, s (--plant cosserat; default 0)",
        )


THREADS = "--rod-threads"


def add_threads_option(p) -> None:
    """Add ``--rod-threads N``: the compiled engine's rod solver on N threads.

    Parameters
    ----------
    p : argparse.ArgumentParser or argparse._ArgumentGroup
        Where the option goes.
    """
    p.add_argument(
        THREADS,
        type=positive_int,
        metavar="N",
        help="threads of the compiled engine's rod solver, 1 to 8 (--plant cosserat "
        "--engine compiled; default 1; the same result on any number)",
    )


def _dest(flag: str) -> str:
    return flag.lstrip("-").replace("-", "_")


def given(args) -> list[str]:
    """The rod's load options given on the command line, in the order of :data:`LOADS`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command that called :func:`add_load_options`.
    """
    flags = [flag for flag, *_ in LOADS] + [TIME, THREADS]
    return [f for f in flags if getattr(args, _dest(f), None) is not None]


def load_spec(args) -> dict:
    """The plant spec of the Cosserat rod with the loads given (``{"kind": "cosserat", ...}``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command that called :func:`add_load_options`.
    """
    spec = {"kind": "cosserat"}
    for flag, _, _, option in LOADS:
        value = getattr(args, _dest(flag))
        if value is not None:
            spec[option] = value
    when = getattr(args, _dest(TIME), None)
    if when is not None:
        spec["tip_force_time"] = when
    threads = getattr(args, _dest(THREADS), None)
    if threads is not None:
        spec["threads"] = threads
    return spec
