"""``tdcr-sys fmu build-ssp``: the whole Fig. 3 loop as an SSP package (plant and controller FMUs)."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add ``fmu build-ssp`` to the ``fmu`` sub-commands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command collection of ``tdcr-sys fmu``.
    """
    p = sub.add_parser(
        "build-ssp",
        help="build the closed loop as an SSP 1.0 package (both FMUs, needs gcc)",
    )
    p.add_argument("--out", default=None, help="output .ssp")
    p.set_defaults(func=run)


def run(args) -> int:
    """Build the SSP package; print its path; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``fmu build-ssp`` arguments.
    """
    from tdcr_sys.fmi.ssp import build_ssp

    print(build_ssp(args.out))
    return 0
