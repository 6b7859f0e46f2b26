"""The values of a study's varied parameters: sweep lists and ranges, sampling distributions.

A swept parameter takes a list of values or a range (``{start, stop, num}``
or ``{start, stop, step}``), see :func:`parse_sweep_values`.  A sampled
parameter takes a distribution table ``{distribution = KIND, ...}``, see
:func:`parse_distribution`; every distribution draws with
``draw(rng, n)`` so that the first k of n values do not depend on n (a
study whose ``count`` is raised keeps the values of its first cases).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import jsonable
from tdcr_sys.validation import check_bool, check_integer, check_number

__all__ = [
    "Distribution",
    "Uniform",
    "LogUniform",
    "Normal",
    "Integers",
    "Choice",
    "DISTRIBUTIONS",
    "parse_distribution",
    "parse_sweep_values",
    "MAX_SWEEP_VALUES",
]

# Values of one swept parameter (a list, a num range or a step range): more
# is a typo (a step of 1e-6 for 1e-3), and the limit is checked before any
# value is made.
MAX_SWEEP_VALUES = 100_000


def in_context(where: str, exc: Exception, name=None) -> ParameterError:
    """``exc`` as a :class:`ParameterError` whose message starts with ``where: ``.

    Parameters
    ----------
    where : str
        Where the value was given (a study key such as ``sample.k0``, or a file name).
    exc : Exception
        The error of the value (its ``name``, ``value`` and ``allowed`` are kept).
    name : str, optional
        Parameter name of the new error (default: that of ``exc``, else ``where``).
    """
    inner = getattr(exc, "name", None) if isinstance(exc, ParameterError) else None
    return ParameterError(
        f"{where}: {exc}",
        name=name or inner or where,
        value=getattr(exc, "value", None),
        allowed=getattr(exc, "allowed", None),
    )


def _order_error(low, high, strict: bool = True) -> ParameterError:
    rel = ">" if strict else ">="
    return ParameterError(
        f"high must be {rel} low, got low = {low}, high = {high}",
        name="high",
        value=high,
        allowed=f"{rel} {low}",
    )


class Distribution:
    """Base class of the sampling distributions; ``draw(rng, n)`` -> list of n values."""

    kind = ""

    def draw(self, rng: np.random.Generator, n: int) -> list:  # pragma: no cover - abstract
        """Draw ``n`` values.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        raise NotImplementedError

    def to_dict(self) -> dict:
        """TOML/JSON form: ``{"distribution": kind, **fields}``."""
        return {"distribution": self.kind, **dataclasses.asdict(self)}


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on [low, high) (units of the parameter).

    Parameters
    ----------
    low, high : float
        Bounds, ``low < high``.
    """

    low: float
    high: float
    kind = "uniform"

    def __post_init__(self):
        object.__setattr__(self, "low", check_number("low", self.low))
        object.__setattr__(self, "high", check_number("high", self.high))
        if self.high <= self.low:
            raise _order_error(self.low, self.high)

    def draw(self, rng, n):
        """n values, list of float.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        return rng.uniform(self.low, self.high, n).tolist()


@dataclass(frozen=True)
class LogUniform(Distribution):
    """Log-uniform on [low, high), 0 < low < high (e.g. gains over decades).

    Parameters
    ----------
    low, high : float
        Bounds, ``0 < low < high``.
    """

    low: float
    high: float
    kind = "loguniform"

    def __post_init__(self):
        object.__setattr__(self, "low", check_number("low", self.low, 0.0, lo_open=True))
        object.__setattr__(self, "high", check_number("high", self.high, 0.0, lo_open=True))
        if self.high <= self.low:
            raise _order_error(self.low, self.high)

    def draw(self, rng, n):
        """n values, list of float.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        return np.exp(rng.uniform(math.log(self.low), math.log(self.high), n)).tolist()


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal(mean, std), optionally truncated to [low, high] by redrawing.

    Parameters
    ----------
    mean : float
        Mean.
    std : float
        Standard deviation, > 0.
    low, high : float, optional
        Truncation bounds (None: unbounded on that side).
    """

    mean: float
    std: float
    low: float | None = None
    high: float | None = None
    kind = "normal"

    def __post_init__(self):
        object.__setattr__(self, "mean", check_number("mean", self.mean))
        object.__setattr__(self, "std", check_number("std", self.std, 0.0, lo_open=True))
        for name in ("low", "high"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_number(name, getattr(self, name)))
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if hi <= lo:
            raise _order_error(self.low, self.high)
        # Redrawing needs a reasonable acceptance rate (one draw in ~1000).
        p = 0.5 * (math.erf((hi - self.mean) / (self.std * math.sqrt(2.0))) + 1.0) - 0.5 * (
            math.erf((lo - self.mean) / (self.std * math.sqrt(2.0))) + 1.0
        )
        if p < 1e-3:
            raise ParameterError(
                f"[low, high] = [{self.low}, {self.high}] holds only {p:.2g} of the probability "
                f"of normal({self.mean}, {self.std})",
                name="low",
                value=(self.low, self.high),
                allowed="bounds holding at least 1e-3 of the probability",
            )

    def draw(self, rng, n):
        """n values, list of float.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        if self.low is None and self.high is None:
            return rng.normal(self.mean, self.std, n).tolist()
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        out = []
        # One value at a time, so the first k values do not depend on n.
        for _ in range(n):
            v = rng.normal(self.mean, self.std)
            while not lo <= v <= hi:
                v = rng.normal(self.mean, self.std)
            out.append(float(v))
        return out


@dataclass(frozen=True)
class Integers(Distribution):
    """Uniform integers in [low, high] (both included).

    Parameters
    ----------
    low, high : int
        Bounds, ``low <= high``.
    """

    low: int
    high: int
    kind = "integers"

    def __post_init__(self):
        check_integer("low", self.low)
        check_integer("high", self.high)
        if self.high < self.low:
            raise _order_error(self.low, self.high, strict=False)

    def draw(self, rng, n):
        """n values, list of int.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        return rng.integers(self.low, self.high, n, endpoint=True).tolist()


@dataclass(frozen=True)
class Choice(Distribution):
    """One of ``values`` (any parameter values: numbers, names, vectors), with probabilities p.

    Parameters
    ----------
    values : sequence
        The values to choose from (at least one).
    p : sequence of float, optional
        Their probabilities, >= 0, adding up to 1 (default: equal).
    """

    values: tuple
    p: tuple | None = None
    kind = "choice"

    def __post_init__(self):
        if isinstance(self.values, (str, bytes)) or not isinstance(self.values, Iterable):
            raise ParameterError(
                f"values must be a non-empty list, got {self.values!r}",
                name="values",
                value=self.values,
                allowed="a non-empty list",
            )
        vals = tuple(jsonable(v) for v in self.values)
        if not vals:
            raise ParameterError(
                "values must be a non-empty list",
                name="values",
                value=[],
                allowed="a non-empty list",
            )
        object.__setattr__(self, "values", vals)
        if self.p is not None:
            p = [check_number(f"p[{i}]", v) for i, v in enumerate(self.p)]
            if len(p) != len(vals) or min(p) < 0 or abs(sum(p) - 1.0) > 1e-9:
                raise ParameterError(
                    f"p must be {len(vals)} probabilities >= 0 that add up to 1, got {self.p!r}",
                    name="p",
                    value=self.p,
                    allowed=f"{len(vals)} probabilities adding up to 1",
                )
            object.__setattr__(self, "p", tuple(p))

    def draw(self, rng, n):
        """n values, list (elements of ``values``).

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own random stream.
        n : int
            Number of values.
        """
        idx = rng.choice(len(self.values), size=n, p=self.p)
        return [self.values[int(i)] for i in idx]

    def to_dict(self):
        """TOML/JSON form: ``{"distribution": "choice", "values": [...], "p": [...]}``."""
        d = {"distribution": self.kind, "values": list(self.values)}
        if self.p is not None:
            d["p"] = list(self.p)
        return d


DISTRIBUTIONS = {c.kind: c for c in (Uniform, LogUniform, Normal, Integers, Choice)}


def parse_distribution(key: str, spec) -> Distribution:
    """A distribution from its table ``{distribution = KIND, ...}``.

    Parameters
    ----------
    key : str
        Where it was given (``sample.dist_phase``), for error messages.
    spec : dict or Distribution
        ``distribution`` (one of uniform, loguniform, normal, integers,
        choice) and that distribution's fields.

    Raises
    ------
    ParameterError
        Naming ``key`` for an unknown kind, a missing or unknown field or a
        bad value.
    """
    if isinstance(spec, Distribution):
        return spec
    if not isinstance(spec, Mapping):
        raise ParameterError(
            f"{key}: a sampled parameter needs a table like "
            f'{{ distribution = "uniform", low = 0, high = 1 }}, got {spec!r}',
            name=key,
            value=spec,
            allowed="a distribution table",
        )
    spec = dict(spec)
    kind = spec.pop("distribution", None)
    if kind not in DISTRIBUTIONS:
        raise ParameterError(
            f"{key}.distribution: unknown distribution {kind!r}; "
            f"allowed: {', '.join(DISTRIBUTIONS)}",
            name=f"{key}.distribution",
            value=kind,
            allowed=list(DISTRIBUTIONS),
        )
    cls = DISTRIBUTIONS[kind]
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(spec) - set(names))
    if unknown:
        raise ParameterError(
            f"{key}: unknown field(s) {unknown} for {kind}; allowed: {names}",
            name=key,
            value=unknown,
            allowed=names,
        )
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    missing = [n for n in required if n not in spec]
    if missing:
        raise ParameterError(f"{key}: {kind} needs {missing}", name=key, allowed=required)
    try:
        return cls(**spec)
    except (TypeError, ValueError) as exc:
        inner = getattr(exc, "name", None) if isinstance(exc, ParameterError) else None
        raise in_context(key, exc, name=f"{key}.{inner}" if inner else key) from None


def _range_error(key: str, message: str, spec=None) -> ParameterError:
    return ParameterError(f"{key}: {message}", name=key, value=spec)


def parse_sweep_values(key: str, spec) -> list:
    """The values of a swept parameter.

    Parameters
    ----------
    key : str
        Where it was given (``sweep.kp``), for error messages.
    spec : list or dict
        A list of values; or ``{values = [...]}``; or a range
        ``{start, stop, num}`` (``num`` points, both ends included;
        ``log = true`` for geometric spacing) or ``{start, stop, step}``
        (``start, start + step, ...`` up to and including ``stop``;
        integers when ``start`` and ``step`` are integers).  At most
        :data:`MAX_SWEEP_VALUES` values, checked before any is made.

    Returns
    -------
    list
        The values (Python numbers, names or vectors).

    Raises
    ------
    ParameterError
        Naming ``key``, for an empty list, a malformed range or more than
        :data:`MAX_SWEEP_VALUES` values.
    """
    if isinstance(spec, np.ndarray):
        spec = spec.tolist()
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise _range_error(key, "needs at least one value", spec)
        _check_points(key, len(spec), "list")
        return [jsonable(v) for v in spec]
    if not isinstance(spec, Mapping):
        raise _range_error(
            key,
            "a swept parameter needs a list of values or a range "
            f"{{ start, stop, num }} / {{ start, stop, step }}, got {spec!r}",
            spec,
        )
    spec = dict(spec)
    if "values" in spec:
        if set(spec) != {"values"}:
            raise _range_error(key, "give either values or a range, not both", spec)
        return parse_sweep_values(key, spec["values"])
    allowed = {"start", "stop", "num", "step", "log"}
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise _range_error(key, f"unknown field(s) {unknown}; a range has {sorted(allowed)}", spec)
    for name in ("start", "stop"):
        if name not in spec:
            raise _range_error(key, "a range needs start and stop", spec)
    start = check_number(f"{key}.start", spec["start"])
    stop = check_number(f"{key}.stop", spec["stop"])
    log = _log_flag(key, spec.get("log", False))
    if ("num" in spec) == ("step" in spec):
        raise _range_error(key, "a range needs exactly one of num or step", spec)
    if "num" in spec:
        num = check_integer(f"{key}.num", spec["num"], lo=1, hi=MAX_SWEEP_VALUES)
        if log:
            if start <= 0 or stop <= 0:
                raise _range_error(key, "a log range needs start and stop > 0", spec)
            return np.geomspace(start, stop, num).tolist()
        return np.linspace(start, stop, num).tolist()
    if log:
        raise _range_error(key, "log = true needs num, not step", spec)
    return _step_range(key, spec, start, stop)


def _check_points(key: str, n: float, what: str) -> None:
    """Refuse more than :data:`MAX_SWEEP_VALUES` values for one swept parameter."""
    if n > MAX_SWEEP_VALUES:
        if math.isinf(n):
            count = "more than 1e308"
        else:
            count = f"{n:,}".replace(",", " ") if n < 1e15 else f"about {float(n):.3g}"
        raise ParameterError(
            f"{key}: the {what} gives {count} values; a swept parameter takes at most "
            f"{MAX_SWEEP_VALUES:,} values".replace(",", " "),
            name=key,
            value=n,
            allowed=f"at most {MAX_SWEEP_VALUES} values",
        )


def _log_flag(key: str, value) -> bool:
    try:
        return check_bool(f"{key}.log", value)
    except ParameterError:
        # TOML spells the flags in lower case.
        raise ParameterError(
            f"{key}.log must be true or false, got {value!r}",
            name=f"{key}.log",
            value=value,
            allowed=[True, False],
        ) from None


def _step_range(key: str, spec: dict, start: float, stop: float) -> list:
    """``start, start + step, ...`` up to and including ``stop``."""
    step = check_number(f"{key}.step", spec["step"])
    if step == 0 or (stop - start) / step < 0:
        raise ParameterError(
            f"{key}.step must be nonzero and point from start to stop, got {step}",
            name=f"{key}.step",
            value=step,
            allowed="nonzero, from start towards stop",
        )
    # Count the points with a tolerance so that stop is included when it
    # lies on the grid up to round-off (0.1 + 0.1 + 0.1 != 0.3).  The count
    # is checked as a float first: (stop - start) / step overflows to inf
    # for a step of 1e-310.
    span = (stop - start) / step + 1e-9
    n = int(math.floor(span)) + 1 if math.isfinite(span) else math.inf
    _check_points(key, n, f"range in steps of {step:g}")
    if all(isinstance(spec[k], (int, np.integer)) for k in ("start", "step")):
        # Integer ranges stay integers, like range(): integer parameters
        # (tendons_per_segment) reject 4.0.
        return [int(spec["start"]) + i * int(spec["step"]) for i in range(n)]
    values = [start + i * step for i in range(n)]
    if abs(values[-1] - stop) <= 1e-9 * abs(step):
        # stop itself, not 0.4 + 2 * 0.1 = 0.6000000000000001.
        values[-1] = stop
    return values
