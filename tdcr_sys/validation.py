"""The checks of user-supplied values, for the API, the study files and the CLI.

Every input check of the package goes through this module, so that a bad
value is refused alike wherever it enters and the message always names the
parameter, the value and what is allowed.  Failures raise
:class:`tdcr_sys.errors.ParameterError` (a ``ValueError``) carrying
``.name``, ``.value`` and ``.allowed``; the ``argparse`` types at the end
raise ``argparse.ArgumentTypeError`` so that argparse reports them as usage
errors.

What counts as a number
-----------------------
As in python-control, a number is a real numeric object: ``int``,
``float``, a numpy integer or floating scalar, or a 0-d numeric array.
Strings (even ``"4"``), ``bool`` and ``numpy.bool_`` (``True`` is not 1 mm),
``None`` and complex values are refused.  Arrays follow the same rule
element-wise: a numeric dtype is required, ragged nesting is refused, and
values must be finite unless a check says otherwise.  Only the command line
converts text to numbers, in its own argparse types.
"""

from __future__ import annotations

import argparse
import math
import numbers

import numpy as np

from tdcr_sys.errors import ParameterError

__all__ = [
    "is_number",
    "is_integer",
    "check_number",
    "check_integer",
    "check_array",
    "check_choice",
    "check_bool",
    "check_names",
    "finite_float",
    "positive_float",
    "nonneg_float",
    "positive_int",
    "path_text",
    "check_run_name",
    "distance_text",
]


def is_number(value) -> bool:
    """True for one real number (int, float, numpy scalar, 0-d array), not bool or str.

    Parameters
    ----------
    value : object
        The value to test.
    """
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_integer(value) -> bool:
    """True for one integer (int or numpy integer), not bool.

    Parameters
    ----------
    value : object
        The value to test.
    """
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _bound_text(lo, hi, lo_open, hi_open, unit) -> str:
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{u}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}{u}"
    return f"{'<' if hi_open else '<='} {hi:g}{u}"


def check_number(
    name: str,
    value,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as a finite float within its bounds, or raise ``ParameterError``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        The value to check (see the module docstring for what is a number).
    lo, hi : float, optional
        Lower and upper bounds (same unit as ``value``).
    lo_open, hi_open : bool, optional
        Whether a bound is excluded (``> lo``, ``< hi``) rather than included.
    unit : str, optional
        Unit named in the message (e.g. ``"mm"``).
    """
    if not is_number(value):
        raise ParameterError(
            f"{name} must be a number, got {value!r}", name=name, value=value, allowed="a number"
        )
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(
            f"{name} must be finite, got {value!r}", name=name, value=value, allowed="finite"
        )
    below = lo is not None and (v <= lo if lo_open else v < lo)
    above = hi is not None and (v >= hi if hi_open else v > hi)
    if below or above:
        allowed = _bound_text(lo, hi, lo_open, hi_open, unit)
        raise ParameterError(
            f"{name} must be {allowed}, got {value!r}", name=name, value=value, allowed=allowed
        )
    return v


def check_integer(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int within its bounds, or raise ``ParameterError``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        The value to check: an int or numpy integer (not bool, not a float).
    lo, hi : int, optional
        Inclusive bounds.
    """
    if not is_integer(value):
        raise ParameterError(
            f"{name} must be an integer, got {value!r}", name=name, value=value, allowed="integer"
        )
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        allowed = _bound_text(lo, hi, False, False, "")
        raise ParameterError(
            f"{name} must be {allowed}, got {value!r}", name=name, value=value, allowed=allowed
        )
    return int(value)


def check_array(
    name: str,
    value,
    shape: tuple | None = None,
    *,
    what: str = "",
    finite: bool = True,
    shapes: tuple = (),
) -> np.ndarray:
    """Return ``value`` as a float array of the given shape, or raise ``ParameterError``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : array_like
        Real numbers (see the module docstring); strings, bools, None and
        ragged nesting are refused.
    shape : tuple of int, optional
        Required shape; ``None`` accepts any shape.
    what : str, optional
        What the values are, with their unit (e.g. ``"tendon lengths, mm"``),
        for the message.
    finite : bool, optional
        Whether every element must be finite (default True).
    shapes : tuple of tuple, optional
        Further accepted shapes (e.g. ``((), (3, 3))`` for a scalar or a
        matrix gain); the caller broadcasts them.
    """
    about = f" ({what})" if what else ""
    try:
        raw = np.asarray(value)
    except ValueError:
        raise ParameterError(
            f"{name} must be a rectangular array of real numbers{about}, got {value!r}",
            name=name,
            value=value,
            allowed="real numbers",
        ) from None
    accepted = ((shape,) if shape is not None else ()) + tuple(shapes)
    if accepted and raw.shape not in accepted:
        want = " or ".join(str(s) for s in accepted)
        raise ParameterError(
            f"{name} must be of shape {want}{about}, got shape {raw.shape}: {value!r}",
            name=name,
            value=value,
            allowed=f"shape {want}",
        )
    if raw.dtype.kind not in "iuf":
        raise ParameterError(
            f"{name} must be real numbers{about}, got {value!r}",
            name=name,
            value=value,
            allowed="real numbers",
        )
    arr = raw.astype(float)
    if finite and not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"{name} must be finite{about}, got {value!r}", name=name, value=value, allowed="finite"
        )
    return arr


def check_choice(name: str, value, allowed):
    """Return ``value`` if it is one of ``allowed``, or raise ``ParameterError``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        The value to check.
    allowed : sequence
        The accepted values; code that branches on them must not see others,
        or a misspelling would silently run another branch.
    """
    try:
        ok = value in allowed
    except TypeError:  # unhashable value against a set or dict
        ok = False
    if not ok:
        raise ParameterError(
            f"{name} must be one of {list(allowed)}, got {value!r}",
            name=name,
            value=value,
            allowed=list(allowed),
        )
    return value


def check_bool(name: str, value) -> bool:
    """Return ``value`` as a bool if it is ``True`` or ``False``, or raise ``ParameterError``.

    Parameters
    ----------
    name : str
        The parameter's name, used in the message.
    value : object
        ``bool`` or ``numpy.bool_``; 0 and 1 are not flags.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(
            f"{name} must be True or False, got {value!r}",
            name=name,
            value=value,
            allowed=[True, False],
        )
    return bool(value)


def check_names(what: str, names, allowed) -> None:
    """Raise ``ParameterError`` if any of ``names`` is not in ``allowed``.

    Parameters
    ----------
    what : str
        What the names are (e.g. ``"parameter"``), for the message.
    names : iterable of str
        The names given.
    allowed : iterable of str
        The names accepted.
    """
    allowed = sorted(allowed)
    unknown = sorted(set(names) - set(allowed))
    if unknown:
        raise ParameterError(
            f"unknown {what}(s) {unknown}; allowed: {allowed}",
            name=unknown[0],
            value=unknown,
            allowed=allowed,
        )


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


def path_text(text: str) -> str:
    """argparse type: a non-empty file or folder name.

    Parameters
    ----------
    text : str
        The command-line word; ``""`` (e.g. an unset shell variable) is refused
        rather than read as "no file" or as the current folder.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a file or folder name, got {text!r}")
    return text


def check_run_name(name) -> str:
    """Refuse a run name that cannot be part of a file name.

    Parameters
    ----------
    name : str
        A run or trajectory name (e.g. a CSV file's stem).

    Returns
    -------
    str
        ``name``.
    """
    if not isinstance(name, str) or name in ("", ".", "..") or any(c in name for c in "/\\\0"):
        raise ParameterError(
            f"name must be a non-empty text usable in a file name (no '/', '\\' or NUL), "
            f"got {name!r}",
            name="name",
            value=name,
        )
    return name


def distance_text(dist: float, exact: bool = True) -> str:
    """A distance of :func:`beyond_reach` for a message: ``"212.132"``, ``"1.41421e+308"``
    or, for a lower bound, ``"at least 1e+308"`` (mm, unit not included).

    Parameters
    ----------
    dist : float
        The distance, mm.
    exact : bool, optional
        False: ``dist`` is a lower bound.
    """
    if not exact:
        return f"at least {dist:g}"
    return f"{dist:.3f}" if dist < 1e6 else f"{dist:.6g}"
