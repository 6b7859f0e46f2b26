"""The key of a case: sha256 of the canonical JSON of its full parameters.

The key names a case in a study folder (its journal line and its result
row), so a folder written once is resumed by any later run of the same
parameters.  Canonical means: keys sorted, no spaces, integers written as
floats (``30`` and ``30.0`` are one case) and ``-0.0`` written as ``0.0``
(the two compare equal and give the same run, so they are one case).
Non-finite values are refused.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import jsonable, to_json

__all__ = ["canonical_json", "case_key"]


def _canonical(v):
    """JSON-ready value for hashing: ints as floats, -0.0 as 0.0, mappings with text keys."""
    v = jsonable(v)
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int):
        return float(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ParameterError(
                f"parameter values must be finite, got {v!r}", value=v, allowed="finite"
            )
        return 0.0 if v == 0.0 else v
    if isinstance(v, list):
        return [_canonical(a) for a in v]
    if isinstance(v, Mapping):
        return {str(k): _canonical(a) for k, a in v.items()}
    raise ParameterError(
        f"parameter value {v!r} of type {type(v).__name__} is not supported", value=v
    )


def canonical_json(spec: dict) -> str:
    """Canonical JSON of a case's parameters (sorted keys, no spaces, ints as floats).

    Parameters
    ----------
    spec : dict
        The case's full parameters (see :attr:`tdcr_sys.study.spec.Case.spec`).
    """
    return to_json(
        _canonical(spec), indent=None, sort_keys=True, separators=(",", ":"), allow_nan=False
    )


def case_key(spec: dict) -> str:
    """Stable key of a case: sha256 (hex) of :func:`canonical_json` of its parameters.

    Parameters
    ----------
    spec : dict
        The case's full parameters.
    """
    return hashlib.sha256(canonical_json(spec).encode()).hexdigest()
