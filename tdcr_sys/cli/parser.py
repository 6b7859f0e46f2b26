"""The ``tdcr-sys`` argument parser, assembled from the command modules."""

from __future__ import annotations

import argparse
import importlib

__all__ = ["COMMANDS", "Parser", "build_parser"]

# Sub-commands in the order ``tdcr-sys --help`` lists them; each is the module
# ``tdcr_sys.cli.<name>`` with a ``register(subparsers)`` function.
COMMANDS = ("info", "scenarios", "simulate", "stability", "statics", "fmu", "diagram", "study")


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        """Print ``message`` as one usage-error line and exit with status 2.

        Parameters
        ----------
        message : str
            argparse's description of the error.
        """
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``tdcr-sys`` parser with every sub-command (imports no numerics library)."""
    from tdcr_sys import __version__

    parser = Parser(
        prog="tdcr-sys",
        description="Systems model of a three-segment tendon-driven continuum robot: "
        "closed-loop simulation, linearized stability, FMU export, block diagrams "
        "and design-space studies.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in COMMANDS:
        importlib.import_module(f"tdcr_sys.cli.{name}").register(sub)
    return parser
