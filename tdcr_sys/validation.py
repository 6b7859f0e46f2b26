"""Shared checks of user-supplied numbers, for the API and for argparse.

One place for the wording of "must be a finite number > 0" so that the
library, every sub-command and the study files report bad values alike.
"""

from __future__ import annotations

import argparse
import math

__all__ = [
    "check_number",
    "check_choice",
    "finite_float",
    "positive_float",
    "nonneg_float",
    "positive_int",
]


def check_number(name: str, value, lo: float | None = None, lo_open: bool = False) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming ``name``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        The value to check (bools are refused).
    lo : float, optional
        Lower bound (same unit as ``value``).
    lo_open : bool, optional
        Whether the bound is excluded (``> lo``) rather than included (``>= lo``).
    """
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    return v


def check_choice(name: str, value, allowed) -> str:
    """Return ``value`` if it is one of ``allowed``, or raise ``ValueError`` naming ``name``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        The value to check.
    allowed : sequence of str
        The accepted values; code that branches on them must not see others,
        or a misspelling would silently run another branch.
    """
    if value not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite float.

    Parameters
    ----------
    text : str
        The command-line word.
    """
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0.

    Parameters
    ----------
    text : str
        The command-line word.
    """
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def nonneg_float(text: str) -> float:
    """argparse type: a finite float >= 0.

    Parameters
    ----------
    text : str
        The command-line word.
    """
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1.

    Parameters
    ----------
    text : str
        The command-line word.
    """
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v
