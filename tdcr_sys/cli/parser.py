"""The ``tdcr-sys`` argument parser, assembled from the command modules."""

from __future__ import annotations

import argparse
import importlib
import re

__all__ = ["COMMANDS", "ERROR_PREFIX", "Parser", "build_parser"]

# What argparse takes for a negative number, not an option: its own pattern
# ("-1", "-.5") misses exponents and the IEEE words, so "--kp -1e-3" was
# "expected one argument" instead of the value's own check ("must be >= 0").
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
)

# Sub-commands in the order ``tdcr-sys --help`` lists them; each is the module
# ``tdcr_sys.cli.<name>`` with a ``register(subparsers)`` function.
COMMANDS = ("info", "scenarios", "simulate", "stability", "statics", "fmu", "diagram", "study")


# The one prefix of every error line (tdcr_sys.cli.main.report_error prints the same).
ERROR_PREFIX = "tdcr-sys: error:"


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one ``tdcr-sys: error:`` line and exit status 2.

    Words like ``-1e-3`` or ``-5e1`` are values, not options (no option of
    ``tdcr-sys`` looks like a number).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`argparse.ArgumentParser`.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # noqa: D401 - argparse API
        """Print ``message`` as one usage-error line and exit with status 2.

        The prefix is the program's, as for every other error; a sub-command's
        line ends with where its options are listed.

        Parameters
        ----------
        message : str
            argparse's description of the error.
        """
        where = f" (see {self.prog} --help)" if self.prog != "tdcr-sys" else ""
        self.exit(2, f"{ERROR_PREFIX} {message}{where}\n")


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
