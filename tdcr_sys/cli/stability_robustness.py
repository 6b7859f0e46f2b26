"""``tdcr-sys stability`` options of the robustness analysis (placeholder until it lands)."""

from __future__ import annotations

__all__ = ["add_arguments", "check", "results"]


def add_arguments(p) -> None:
    """Add this analysis's options to the ``stability`` parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """


def check(args) -> dict:
    """Check this analysis's option values; return what :func:`results` needs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    return {}


def results(an, opt, args):
    """Yield (name, result, texts, plot) for each analysis asked for.

    Parameters
    ----------
    an : tdcr_sys.stability.StabilityAnalysis
        The analysis at the operating point.
    opt : dict
        What :func:`check` returned.
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    yield from ()
