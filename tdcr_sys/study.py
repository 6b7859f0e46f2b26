"""Design-space studies: parameter sweeps and Monte Carlo over the closed loop.

A *study* is a base run of :func:`tdcr_sys.simulate.simulate` (scenario,
disturbance, dt, duration, solver, block parameters), parameters to
*sweep* (lists or ranges; the cases are their cartesian product),
parameters to *sample* (distributions drawn with a fixed seed, for Monte
Carlo) and the *metrics* to collect (keys of ``summary.json``).  It is
written as a small TOML file (:func:`load_study`) or built from the
dataclasses of this module (:class:`Study`, :class:`Base`,
:class:`Sample` and the distributions :class:`Uniform`, :class:`Normal`,
:class:`LogUniform`, :class:`Choice`, :class:`Integers`)::

    name = "kp_speed_grid"
    metrics = ["settling_time_s", "saturation_fraction"]

    [base]
    scenario = "circle"
    disturbance = "paper"
    duration = 10.0
    k0 = 1.0                      # any block parameter or robot field

    [sweep]
    kp = [5, 10, 30]
    omega_max = { start = 0.25, stop = 1.0, num = 4 }
    trajectory.radius = [40, 50]  # builds the scenario's Circle/Spiral per case

    [sample]
    count = 16
    seed = 7
    dist_phase = { distribution = "uniform", low = 0.0, high = 6.283185 }

Parameter names: ``scenario``, ``disturbance``, ``dt``, ``duration``,
``solver``, ``psi_s``, the block parameters of
:func:`tdcr_sys.loop.loop_parameters`, the robot fields of
:data:`tdcr_sys.loop.ROBOT_FIELDS`, ``trajectory.<field>`` (a field of the
scenario's :class:`~tdcr_sys.scenarios.Circle` or
:class:`~tdcr_sys.scenarios.Spiral`) and ``NAME[i]`` for one element of a
vector parameter (``segment_lengths[2]``, ``psi0[0]``, the start ``psi_s[1]``;
elements of one vector combine).

Cases are the grid points (first sweep parameter slowest) times the
samples.  Every grid point sees the *same* samples (common random numbers),
so differences between grid points are not blurred by sampling noise.
Samples are drawn in the calling process before anything runs, from one
numpy Generator per sampled parameter seeded by ``(seed, parameter name)``:
the values do not depend on the number of workers, adding a sampled
parameter leaves the others' values unchanged, and raising ``count``
extends the sample (the first cases keep their values, so a resumed study
reuses them).

:func:`run_study` runs the cases in local processes (or serially for one
worker) or on a Dask distributed cluster, and records each finished case
at once in ``DIR/cases.jsonl`` (append-only, fsynced: the journal that
makes a study resumable); ``DIR/results.parquet`` and ``DIR/results.csv``
(one row per case: parameters, metrics, status, error) are rewritten
atomically from it while the study runs and at its end.  A case is keyed
by the sha256 of the canonical JSON of its full parameters, so a second
run on the same folder skips the cases already done.  A failing case
(invalid parameters, unreachable trajectory, non-finite values) is
recorded as failed with its message and does not stop the others.

:func:`report` turns a study folder into PNG plots (metrics vs each
parameter with the spread over the others, heat maps over two parameters
with the cases at the tendon limits hatched) and a markdown table of the
best and worst cases.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import sys
import tempfile
import time
import zlib
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tdcr_sys.parameters import loop_parameters
from tdcr_sys.robot import ROBOT_FIELDS, Robot
from tdcr_sys.scenarios import DISTURBANCES, SCENARIOS
from tdcr_sys.validation import finite_float, positive_int

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "Base",
    "Sample",
    "Study",
    "Case",
    "Uniform",
    "Normal",
    "LogUniform",
    "Choice",
    "Integers",
    "Distribution",
    "StudyRun",
    "load_study",
    "parse_study",
    "run_study",
    "run_case",
    "case_key",
    "load_results",
    "load_study_folder",
    "parse_sweep_values",
    "parse_distribution",
    "read_journal",
    "write_tables",
    "at_limit",
    "report",
    "Report",
    "add_cli",
    "METRIC_KEYS",
    "DEFAULT_METRICS",
    "CONSTRAINT_METRICS",
    "TIMING_COLUMNS",
]

# Fields of a simulate() call that are not block parameters.
STUDY_FIELDS = ("scenario", "disturbance", "dt", "duration", "solver", "psi_s")
_SOLVERS = ("fixed", "adaptive")

# Metrics of simulate().metrics (see tdcr_sys.simulate.compute_metrics);
# tests/test_study.py checks this list against a real run.
METRIC_KEYS = (
    "settling_time_s",
    "max_error_after_settling_mm",
    "rms_error_after_settling_mm",
    "max_error_after_5s_mm",
    "max_error_mm",
    "final_error_mm",
    "max_tendon_limit_violation_mm",
    "tendon_min_mm",
    "tendon_max_mm",
    "tendon_margin_mm",
    "max_motor_speed_rad_s",
    "saturation_fraction",
    "saturation_fraction_per_motor",
    "hold_events",
    "hold_steps",
    "wall_time_s",
    "steps",
)
# Per-tendon metrics: one column per element, ``name[i]``.
LIST_METRICS = frozenset(
    {"tendon_min_mm", "tendon_max_mm", "tendon_margin_mm", "saturation_fraction_per_motor"}
)
# Scalars derived from the per-tendon lists (the smallest distance of any
# tendon to its limits is what an engineer reads off first).
DERIVED_METRICS = {
    "min_tendon_margin_mm": lambda m: float(min(m["tendon_margin_mm"])),
    "max_saturation_fraction_per_motor": lambda m: float(max(m["saturation_fraction_per_motor"])),
}
DEFAULT_METRICS = (
    "settling_time_s",
    "max_error_after_settling_mm",
    "rms_error_after_settling_mm",
    "max_motor_speed_rad_s",
    "saturation_fraction",
    "max_tendon_limit_violation_mm",
    "hold_events",
    "min_tendon_margin_mm",
)
# Always collected, so that a report can mark the cases at the tendon limits.
CONSTRAINT_METRICS = ("max_tendon_limit_violation_mm", "hold_events", "min_tendon_margin_mm")
# Metrics where larger is better (for the best/worst table).
HIGHER_IS_BETTER = frozenset({"min_tendon_margin_mm", "tendon_margin_mm"})
# Columns that differ between otherwise identical runs.
TIMING_COLUMNS = ("wall_time_s", "elapsed_s")

JOURNAL = "cases.jsonl"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
STUDY_JSON = "study.json"
_LOCK = ".study.lock"


# --------------------------------------------------------------------------
# distributions


def _number(key: str, value, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{key} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{key} must be finite, got {value!r}")
    if positive and v <= 0:
        raise ValueError(f"{key} must be > 0, got {value!r}")
    return v


def _integer(key: str, value, lo: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{key} must be an integer, got {value!r}")
    if lo is not None and value < lo:
        raise ValueError(f"{key} must be >= {lo}, got {value!r}")
    return int(value)


class Distribution:
    """Base class of the sampling distributions; ``draw(rng, n)`` -> list of n values."""

    kind = ""

    def draw(self, rng: np.random.Generator, n: int) -> list:  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict:
        """TOML/JSON form: ``{"distribution": kind, **fields}``."""
        return {"distribution": self.kind, **dataclasses.asdict(self)}


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on [low, high) (units of the parameter)."""

    low: float
    high: float
    kind = "uniform"

    def __post_init__(self):
        object.__setattr__(self, "low", _number("low", self.low))
        object.__setattr__(self, "high", _number("high", self.high))
        if self.high <= self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")

    def draw(self, rng, n):
        """n values, list of float."""
        return rng.uniform(self.low, self.high, n).tolist()


@dataclass(frozen=True)
class LogUniform(Distribution):
    """Log-uniform on [low, high), 0 < low < high (e.g. gains over decades)."""

    low: float
    high: float
    kind = "loguniform"

    def __post_init__(self):
        object.__setattr__(self, "low", _number("low", self.low, positive=True))
        object.__setattr__(self, "high", _number("high", self.high, positive=True))
        if self.high <= self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")

    def draw(self, rng, n):
        """n values, list of float."""
        return np.exp(rng.uniform(math.log(self.low), math.log(self.high), n)).tolist()


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal(mean, std), optionally truncated to [low, high] by redrawing."""

    mean: float
    std: float
    low: float | None = None
    high: float | None = None
    kind = "normal"

    def __post_init__(self):
        object.__setattr__(self, "mean", _number("mean", self.mean))
        object.__setattr__(self, "std", _number("std", self.std, positive=True))
        for name in ("low", "high"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _number(name, getattr(self, name)))
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if hi <= lo:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")
        # Redrawing needs a reasonable acceptance rate (one draw in ~1000).
        p = 0.5 * (math.erf((hi - self.mean) / (self.std * math.sqrt(2.0))) + 1.0) - 0.5 * (
            math.erf((lo - self.mean) / (self.std * math.sqrt(2.0))) + 1.0
        )
        if p < 1e-3:
            raise ValueError(
                f"[low, high] = [{self.low}, {self.high}] holds only {p:.2g} of the probability "
                f"of normal({self.mean}, {self.std})"
            )

    def draw(self, rng, n):
        """n values, list of float."""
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
    """Uniform integers in [low, high] (both included)."""

    low: int
    high: int
    kind = "integers"

    def __post_init__(self):
        _integer("low", self.low)
        _integer("high", self.high)
        if self.high < self.low:
            raise ValueError(f"high must be >= low, got low = {self.low}, high = {self.high}")

    def draw(self, rng, n):
        """n values, list of int."""
        return rng.integers(self.low, self.high, n, endpoint=True).tolist()


@dataclass(frozen=True)
class Choice(Distribution):
    """One of ``values`` (any parameter values: numbers, names, vectors), with probabilities p."""

    values: tuple
    p: tuple | None = None
    kind = "choice"

    def __post_init__(self):
        if isinstance(self.values, (str, bytes)) or not isinstance(self.values, Iterable):
            raise ValueError(f"values must be a non-empty list, got {self.values!r}")
        vals = tuple(_plain(v) for v in self.values)
        if not vals:
            raise ValueError("values must be a non-empty list")
        object.__setattr__(self, "values", vals)
        if self.p is not None:
            p = [_number(f"p[{i}]", v) for i, v in enumerate(self.p)]
            if len(p) != len(vals) or min(p) < 0 or abs(sum(p) - 1.0) > 1e-9:
                raise ValueError(
                    f"p must be {len(vals)} probabilities >= 0 that add up to 1, got {self.p!r}"
                )
            object.__setattr__(self, "p", tuple(p))

    def draw(self, rng, n):
        """n values, list (elements of ``values``)."""
        idx = rng.choice(len(self.values), size=n, p=self.p)
        return [self.values[int(i)] for i in idx]

    def to_dict(self):
        """TOML/JSON form."""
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
    ValueError
        Naming ``key`` for an unknown kind, a missing or unknown field or a
        bad value.
    """
    if isinstance(spec, Distribution):
        return spec
    if not isinstance(spec, Mapping):
        raise ValueError(
            f"{key}: a sampled parameter needs a table like "
            f'{{ distribution = "uniform", low = 0, high = 1 }}, got {spec!r}'
        )
    spec = dict(spec)
    kind = spec.pop("distribution", None)
    if kind not in DISTRIBUTIONS:
        raise ValueError(
            f"{key}.distribution: unknown distribution {kind!r}; "
            f"allowed: {', '.join(DISTRIBUTIONS)}"
        )
    cls = DISTRIBUTIONS[kind]
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(spec) - set(names))
    if unknown:
        raise ValueError(f"{key}: unknown field(s) {unknown} for {kind}; allowed: {names}")
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    missing = [n for n in required if n not in spec]
    if missing:
        raise ValueError(f"{key}: {kind} needs {missing}")
    try:
        return cls(**spec)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key}: {exc}") from None


# --------------------------------------------------------------------------
# sweeps


def _plain(v):
    """Python scalars/lists from numpy and tuples (JSON-able, hashable canonically)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    if isinstance(v, (tuple, list)):
        return [_plain(a) for a in v]
    return v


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
        integers when ``start`` and ``step`` are integers).

    Returns
    -------
    list
        The values (Python numbers, names or vectors).
    """
    if isinstance(spec, np.ndarray):
        spec = spec.tolist()
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError(f"{key}: needs at least one value")
        return [_plain(v) for v in spec]
    if not isinstance(spec, Mapping):
        raise ValueError(
            f"{key}: a swept parameter needs a list of values or a range "
            f"{{ start, stop, num }} / {{ start, stop, step }}, got {spec!r}"
        )
    spec = dict(spec)
    if "values" in spec:
        if set(spec) != {"values"}:
            raise ValueError(f"{key}: give either values or a range, not both")
        return parse_sweep_values(key, spec["values"])
    allowed = {"start", "stop", "num", "step", "log"}
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise ValueError(f"{key}: unknown field(s) {unknown}; a range has {sorted(allowed)}")
    for name in ("start", "stop"):
        if name not in spec:
            raise ValueError(f"{key}: a range needs start and stop")
    start = _number(f"{key}.start", spec["start"])
    stop = _number(f"{key}.stop", spec["stop"])
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise ValueError(f"{key}.log must be true or false, got {log!r}")
    if ("num" in spec) == ("step" in spec):
        raise ValueError(f"{key}: a range needs exactly one of num or step")
    if "num" in spec:
        num = _integer(f"{key}.num", spec["num"], lo=1)
        if log:
            if start <= 0 or stop <= 0:
                raise ValueError(f"{key}: a log range needs start and stop > 0")
            return np.geomspace(start, stop, num).tolist()
        return np.linspace(start, stop, num).tolist()
    if log:
        raise ValueError(f"{key}: log = true needs num, not step")
    step = _number(f"{key}.step", spec["step"])
    if step == 0 or (stop - start) / step < 0:
        raise ValueError(f"{key}.step must be nonzero and point from start to stop, got {step}")
    # Count the points with a tolerance so that stop is included when it
    # lies on the grid up to round-off (0.1 + 0.1 + 0.1 != 0.3).
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100_000:
        raise ValueError(f"{key}: the range has {n} points; use fewer")
    if all(isinstance(spec[k], (int, np.integer)) for k in ("start", "step")):
        # Integer ranges stay integers, like range(): integer parameters
        # (tendons_per_segment) reject 4.0.
        return [int(spec["start"]) + i * int(spec["step"]) for i in range(n)]
    values = [start + i * step for i in range(n)]
    if abs(values[-1] - stop) <= 1e-9 * abs(step):
        # stop itself, not 0.4 + 2 * 0.1 = 0.6000000000000001.
        values[-1] = stop
    return values


# --------------------------------------------------------------------------
# the study description


@dataclass
class Base:
    """The base run every case starts from.

    Attributes
    ----------
    scenario : str
        ``"circle"`` or ``"spiral"``.
    disturbance : str
        Disturbance preset (``"none"``, ``"paper"``, ``"differential"``).
    dt : float
        Step, s.
    duration : float or None
        Run length, s (None: the scenario's).
    solver : str
        ``"fixed"`` or ``"adaptive"``.
    psi_s : list of float or None
        Start configuration, rad (None: straight).
    params : dict
        Block parameters, robot fields, ``trajectory.<field>`` and
        ``NAME[i]`` (one element of a vector) values.
    """

    scenario: str = "circle"
    disturbance: str = "none"
    dt: float = 1e-3
    duration: float | None = None
    solver: str = "fixed"
    psi_s: list | None = None
    params: dict = field(default_factory=dict)


@dataclass
class Sample:
    """Monte Carlo sampling.

    Attributes
    ----------
    count : int
        Samples per grid point.
    seed : int
        Seed of the random streams (an integer >= 0).
    params : dict
        Parameter name -> :class:`Distribution` (or its TOML table).
    """

    count: int = 1
    seed: int | None = None
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """One run of a study.

    Attributes
    ----------
    index : int
        Position in the study (grid point * samples + sample).
    grid_point : int
        Index of the grid point.
    sample : int or None
        Index of the sample (None without sampling).
    values : dict
        The swept and sampled parameter values of this case.
    spec : dict
        Full parameters: scenario, disturbance, dt, duration, solver,
        psi_s and params (merged base, swept and sampled values).
    key : str
        sha256 of the canonical JSON of ``spec`` (see :func:`case_key`).
    """

    index: int
    grid_point: int
    sample: int | None
    values: dict
    spec: dict
    key: str


def _canonical(v):
    """JSON-ready value for hashing: ints as floats (``30`` and ``30.0`` are one case)."""
    v = _plain(v)
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int):
        return float(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"parameter values must be finite, got {v!r}")
        return v
    if isinstance(v, list):
        return [_canonical(a) for a in v]
    if isinstance(v, Mapping):
        return {str(k): _canonical(a) for k, a in v.items()}
    raise ValueError(f"parameter value {v!r} of type {type(v).__name__} is not supported")


def canonical_json(spec: dict) -> str:
    """Canonical JSON of a case's parameters (sorted keys, no spaces, ints as floats)."""
    return json.dumps(_canonical(spec), sort_keys=True, separators=(",", ":"), allow_nan=False)


def case_key(spec: dict) -> str:
    """Stable key of a case: sha256 (hex) of :func:`canonical_json` of its parameters.

    Parameters
    ----------
    spec : dict
        The case's full parameters.
    """
    return hashlib.sha256(canonical_json(spec).encode()).hexdigest()


_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")


def _trajectory_fields(scenario: str) -> list[str]:
    return [f.name for f in dataclasses.fields(SCENARIOS[scenario].trajectory)]


def _n_config(base_params: dict) -> int:
    """Length of psi for the base robot: 2 per segment of ``base.segment_lengths``."""
    seg = _plain(base_params.get("segment_lengths"))
    # psi_s and psi0 have 2 angles per segment of the robot actually run,
    # not of the paper's 3-segment robot.
    return 2 * len(seg) if isinstance(seg, list) and seg else Robot().n_config


def _vector_default(name: str, base_params: dict, base_psi_s=None):
    """Base vector of ``name`` for ``name[i]`` parameters, or None."""
    if name == "psi_s":
        if base_psi_s is not None:
            return list(_plain(base_psi_s))
        return [0.0] * _n_config(base_params)
    if name in base_params:
        v = _plain(base_params[name])
        return list(v) if isinstance(v, list) else None
    if name == "psi0":
        return [0.0] * _n_config(base_params)
    if name in ROBOT_FIELDS:
        v = _plain(getattr(Robot(), name, None))
        return list(v) if isinstance(v, list) else None
    return None


@dataclass
class Study:
    """A design-space study (see the module docstring for the TOML form).

    Attributes
    ----------
    name : str
        Study name.
    base : Base
        The base run.
    sweep : dict
        Parameter name -> list of values (or a range table, see
        :func:`parse_sweep_values`); cases are the cartesian product in
        this order (first slowest).
    sample : Sample or None
        Monte Carlo sampling, crossed with every grid point.
    metrics : list of str
        Metric keys to collect (keys of ``summary.json`` and
        ``min_tendon_margin_mm``, ``max_saturation_fraction_per_motor``);
        :data:`CONSTRAINT_METRICS` are always added.
    description : str
        Free text.

    Raises
    ------
    ValueError
        Naming the key, for unknown parameter names, empty sweeps, bad
        distributions or unknown metrics.
    """

    name: str = "study"
    base: Base = field(default_factory=Base)
    sweep: dict = field(default_factory=dict)
    sample: Sample | None = None
    metrics: list = field(default_factory=lambda: list(DEFAULT_METRICS))
    description: str = ""

    def __post_init__(self):
        if isinstance(self.base, Mapping):
            self.base = _base_from_dict(self.base)
        if isinstance(self.sample, Mapping):
            self.sample = _sample_from_dict(self.sample)
        self._validate()

    # -- validation -------------------------------------------------------
    def _validate(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ValueError("description must be a string")
        b = self.base
        if not isinstance(b, Base):
            raise ValueError(f"base must be a Base or a table, got {b!r}")
        self.sweep = {
            str(k): parse_sweep_values(f"sweep.{k}", v) for k, v in _flatten(self.sweep).items()
        }
        if self.sample is not None:
            s = self.sample
            if not isinstance(s, Sample):
                raise ValueError(f"sample must be a Sample or a table, got {s!r}")
            s.count = _integer("sample.count", s.count, lo=1)
            s.params = {
                str(k): parse_distribution(f"sample.{k}", v) for k, v in _flatten(s.params).items()
            }
            if not s.params:
                raise ValueError("sample: no parameter to sample (add e.g. dist_phase = {...})")
            if s.params:
                if s.seed is None:
                    raise ValueError("sample.seed: required for reproducible sampling")
                s.seed = _integer("sample.seed", s.seed, lo=0)
            elif s.seed is not None:
                s.seed = _integer("sample.seed", s.seed, lo=0)
        b.params = {str(k): _plain(v) for k, v in _flatten(b.params).items()}
        both = sorted(set(self.sweep) & set(self.sampled))
        if both:
            raise ValueError(f"sweep.{both[0]} and sample.{both[0]}: a parameter is either")
        scenarios = self._values_of("scenario", [b.scenario])
        for where, names in (
            ("base", b.params),
            ("sweep", self.sweep),
            ("sample", self.sampled),
        ):
            for name in names:
                self._check_name(f"{where}.{name}", name, scenarios)
        for where, names in (("base", b.params), ("sweep", self.sweep), ("sample", self.sampled)):
            for name in names:
                m = _INDEXED.match(name)
                if m and m.group(1) in self.varied:
                    raise ValueError(
                        f"{where}.{name}: {m.group(1)} is varied as a whole; "
                        "vary it or its elements"
                    )
        for fld, check in (
            ("scenario", _check_scenario),
            ("disturbance", _check_disturbance),
            ("solver", _check_solver),
        ):
            check(f"base.{fld}", getattr(b, fld))
            if fld in self.sweep:
                for i, v in enumerate(self.sweep[fld]):
                    check(f"sweep.{fld}[{i}]", v)
            if fld in self.sampled and isinstance(self.sampled[fld], Choice):
                for i, v in enumerate(self.sampled[fld].values):
                    check(f"sample.{fld}.values[{i}]", v)
        _number("base.dt", b.dt, positive=True)
        if b.duration is not None:
            _number("base.duration", b.duration, positive=True)
        self.metrics = _check_metrics(self.metrics)

    def _values_of(self, name, default):
        if name in self.sweep:
            return list(self.sweep[name])
        if name in self.sampled:
            d = self.sampled[name]
            if not isinstance(d, Choice):
                raise ValueError(f"sample.{name}: only a choice can sample {name}")
            return list(d.values)
        return list(default)

    def _check_name(self, key: str, name: str, scenarios: list) -> None:
        if name.startswith("trajectory."):
            fld = name.split(".", 1)[1]
            for scen in scenarios:
                if scen in SCENARIOS and fld not in _trajectory_fields(scen):
                    raise ValueError(
                        f"{key}: the {scen} trajectory has no field {fld!r}; "
                        f"allowed: {_trajectory_fields(scen)}"
                    )
            return
        m = _INDEXED.match(name)
        if m:
            vec = m.group(1)
            if m.group(2) != str(int(m.group(2))):
                # psi0[0] and psi0[00] would be two names for one element,
                # one silently overwriting the other.
                raise ValueError(
                    f"{key}: write the index without leading zeros: {vec}[{int(m.group(2))}]"
                )
            if vec not in _PARAM_NAMES and vec != "psi_s":
                raise ValueError(f"{key}: unknown parameter {vec!r}; allowed: {_allowed_text()}")
            default = _vector_default(vec, self.base.params, self.base.psi_s)
            if default is None:
                raise ValueError(
                    f"{key}: give base.{vec} as a full vector to vary one of its elements"
                )
            if int(m.group(2)) >= len(default):
                raise ValueError(f"{key}: index out of range, {vec} has {len(default)} elements")
            return
        if key.startswith("base.") and name in STUDY_FIELDS:
            raise ValueError(f"{key}: set {name} in [base] directly, not as a block parameter")
        if name not in _PARAM_NAMES and name not in STUDY_FIELDS:
            raise ValueError(f"{key}: unknown parameter {name!r}; allowed: {_allowed_text()}")

    # -- cases ------------------------------------------------------------
    @property
    def sampled(self) -> dict:
        """Sampled parameter name -> distribution (empty without sampling)."""
        return dict(self.sample.params) if self.sample is not None else {}

    @property
    def varied(self) -> list[str]:
        """Names of the swept, then the sampled parameters."""
        return list(self.sweep) + list(self.sampled)

    @property
    def n_samples(self) -> int:
        """Samples per grid point (1 without sampling)."""
        return self.sample.count if self.sample is not None and self.sample.params else 1

    def draw_samples(self) -> list[dict]:
        """The Monte Carlo samples, in sample order (empty dicts without sampling).

        Returns
        -------
        list of dict
            ``n_samples`` dicts parameter name -> value.
        """
        n = self.n_samples
        out = [{} for _ in range(n)]
        for name, dist in self.sampled.items():
            # One stream per (seed, name): see the module docstring.
            seq = np.random.SeedSequence(self.sample.seed, spawn_key=(zlib.crc32(name.encode()),))
            values = dist.draw(np.random.Generator(np.random.PCG64(seq)), n)
            for i, v in enumerate(values):
                out[i][name] = _plain(v)
        return out

    def cases(self) -> list[Case]:
        """All cases: grid points (first sweep parameter slowest) times samples."""
        names = list(self.sweep)
        grid = list(itertools.product(*(self.sweep[k] for k in names))) if names else [()]
        samples = self.draw_samples()
        sampled = bool(self.sampled)
        out = []
        for g, point in enumerate(grid):
            for s, drawn in enumerate(samples):
                values = {**dict(zip(names, point)), **drawn}
                spec = self._spec(values)
                out.append(
                    Case(
                        index=len(out),
                        grid_point=g,
                        sample=s if sampled else None,
                        values=values,
                        spec=spec,
                        key=case_key(spec),
                    )
                )
        return out

    def _spec(self, values: dict) -> dict:
        b = self.base
        spec = {f: _plain(getattr(b, f)) for f in STUDY_FIELDS}
        # Elements given in [base] (``"psi0[0]" = 0.3``) go into their vector
        # like varied ones; simulate() knows no parameter named ``psi0[0]``.
        params = {k: v for k, v in b.params.items() if not _INDEXED.match(k)}
        indexed = {k: v for k, v in b.params.items() if _INDEXED.match(k)}
        for name, v in values.items():
            if name in STUDY_FIELDS:
                spec[name] = _plain(v)
            elif _INDEXED.match(name):
                indexed[name] = v
            else:
                params[name] = _plain(v)
        vectors = {}
        for name, v in indexed.items():
            m = _INDEXED.match(name)
            vec_name = m.group(1)
            if vec_name not in vectors:
                vectors[vec_name] = list(_vector_default(vec_name, b.params, b.psi_s))
            vectors[vec_name][int(m.group(2))] = _plain(v)
        for name, vec in vectors.items():
            if name == "psi_s":
                spec["psi_s"] = vec
            else:
                params[name] = vec
        if spec["duration"] is None and spec["scenario"] in SCENARIOS:
            spec["duration"] = SCENARIOS[spec["scenario"]].duration
        spec["params"] = dict(sorted(params.items()))
        return spec

    # -- (de)serialisation ----------------------------------------------------
    def to_dict(self) -> dict:
        """The study as a JSON/TOML-like dict (the form :func:`parse_study` reads)."""
        b = self.base
        base = {f: getattr(b, f) for f in STUDY_FIELDS if getattr(b, f) is not None}
        base.update(b.params)
        d = {
            "name": self.name,
            "description": self.description,
            "metrics": list(self.metrics),
            "base": base,
            "sweep": dict(self.sweep),
        }
        if self.sample is not None:
            d["sample"] = {
                "count": self.sample.count,
                **({"seed": self.sample.seed} if self.sample.seed is not None else {}),
                **{k: v.to_dict() for k, v in self.sample.params.items()},
            }
        return d

    def metric_names(self) -> list[str]:
        """Metrics collected per case: the requested ones plus :data:`CONSTRAINT_METRICS`."""
        out = list(self.metrics)
        out += [m for m in CONSTRAINT_METRICS if m not in out]
        return out


_PARAM_NAMES = frozenset(loop_parameters()) | frozenset(ROBOT_FIELDS)


def _allowed_text() -> str:
    return (
        ", ".join(STUDY_FIELDS + tuple(sorted(_PARAM_NAMES)))
        + ", trajectory.<field>, NAME[i] (an element of a vector parameter)"
    )


def _check_scenario(key, v):
    if not isinstance(v, str) or v not in SCENARIOS:
        raise ValueError(f"{key}: unknown scenario {v!r}; allowed: {', '.join(SCENARIOS)}")


def _check_disturbance(key, v):
    if not isinstance(v, str) or v not in DISTURBANCES:
        raise ValueError(f"{key}: unknown disturbance {v!r}; allowed: {', '.join(DISTURBANCES)}")


def _check_solver(key, v):
    if not isinstance(v, str) or v not in _SOLVERS:
        raise ValueError(f"{key}: unknown solver {v!r}; allowed: {', '.join(_SOLVERS)}")


def _check_metrics(metrics) -> list[str]:
    if isinstance(metrics, str) or not isinstance(metrics, Iterable):
        raise ValueError(f"metrics must be a list of metric names, got {metrics!r}")
    metrics = list(metrics)
    if not metrics:
        raise ValueError("metrics: needs at least one metric")
    from tdcr_sys.simulate import SUMMARY_KEYS

    known = list(dict.fromkeys(METRIC_KEYS + tuple(SUMMARY_KEYS) + tuple(DERIVED_METRICS)))
    for i, m in enumerate(metrics):
        if m not in known:
            raise ValueError(f"metrics[{i}]: unknown metric {m!r}; allowed: {', '.join(known)}")
    if len(set(metrics)) != len(metrics):
        raise ValueError(
            f"metrics: listed twice: {sorted({m for m in metrics if metrics.count(m) > 1})}"
        )
    return metrics


def _flatten(d) -> dict:
    """Fold dotted keys: ``{"trajectory": {"radius": x}}`` -> ``{"trajectory.radius": x}``."""
    if not isinstance(d, Mapping):
        raise ValueError(f"expected a table of parameters, got {d!r}")
    out = {}
    for k, v in d.items():
        if k == "trajectory" and isinstance(v, Mapping):
            for kk, vv in v.items():
                out[f"trajectory.{kk}"] = vv
        else:
            out[k] = v
    return out


def _base_from_dict(d: Mapping) -> Base:
    d = _flatten(d)
    fields = {f: d[f] for f in STUDY_FIELDS if f in d}
    params = {k: v for k, v in d.items() if k not in STUDY_FIELDS}
    if "params" in params and isinstance(params["params"], Mapping):
        raise ValueError("base.params: put block parameters directly in [base]")
    return Base(**fields, params=params)


def _sample_from_dict(d: Mapping) -> Sample:
    d = dict(d)
    count = d.pop("count", None)
    seed = d.pop("seed", None)
    if count is None:
        raise ValueError("sample.count: required (samples per grid point)")
    return Sample(count=count, seed=seed, params=d)


_TOP_KEYS = ("name", "description", "metrics", "base", "sweep", "sample")


def parse_study(data: Mapping, source: str = "study") -> Study:
    """A :class:`Study` from its TOML/JSON dict.

    Parameters
    ----------
    data : dict
        Top-level keys ``name``, ``description``, ``metrics`` and the tables
        ``base``, ``sweep``, ``sample``.
    source : str, optional
        Name used in error messages (e.g. the file name).

    Raises
    ------
    ValueError
        ``"<source>: <key>: <problem>"``.
    """
    try:
        unknown = sorted(set(data) - set(_TOP_KEYS))
        if unknown:
            raise ValueError(f"unknown key {unknown[0]!r}; allowed: {', '.join(_TOP_KEYS)}")
        for table in ("base", "sweep", "sample"):
            if table in data and not isinstance(data[table], Mapping):
                raise ValueError(f"{table}: must be a table, got {data[table]!r}")
        base = _base_from_dict(data.get("base", {}))
        sample = _sample_from_dict(data["sample"]) if "sample" in data else None
        return Study(
            name=data.get("name", "study"),
            description=data.get("description", ""),
            base=base,
            sweep=dict(data.get("sweep", {})),
            sample=sample,
            metrics=data.get("metrics", list(DEFAULT_METRICS)),
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: {exc}") from None


def load_study(path) -> Study:
    """Read a study from a TOML file.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        For invalid TOML or an invalid study, naming the file and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"study file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{path.name}: not a text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path.name}: invalid TOML: {exc}") from None
    data.setdefault("name", path.stem)
    return parse_study(data, source=path.name)


# --------------------------------------------------------------------------
# running one case (in a worker)


def _simulate_kwargs(spec: dict) -> dict:
    from tdcr_sys.scenarios import get_scenario

    params = dict(spec["params"])
    traj_kw = {
        k.split(".", 1)[1]: params.pop(k) for k in list(params) if k.startswith("trajectory.")
    }
    kwargs = {f: spec[f] for f in STUDY_FIELDS if f != "psi_s"}
    if spec.get("psi_s") is not None:
        kwargs["psi_s"] = spec["psi_s"]
    if traj_kw:
        # The scenario's own trajectory with some fields replaced: a Circle
        # stays a Circle (its __post_init__ validates the new values).
        base = get_scenario(spec["scenario"]).trajectory
        try:
            kwargs["trajectory"] = dataclasses.replace(base, **traj_kw)
        except TypeError:
            raise ValueError(
                f"the {spec['scenario']} trajectory has no field(s) {sorted(traj_kw)}"
            ) from None
    kwargs.update(params)
    return kwargs


def _extract_metrics(metrics: dict, names: list[str]) -> dict:
    out = {}
    for name in names:
        v = DERIVED_METRICS[name](metrics) if name in DERIVED_METRICS else metrics[name]
        if isinstance(v, (list, tuple)):
            for i, a in enumerate(v):
                out[f"{name}[{i}]"] = _plain(a)
        else:
            out[name] = _plain(v)
    return out


def run_case(payload: dict) -> dict:
    """Run one case; never raises for a failing simulation.

    Parameters
    ----------
    payload : dict
        ``key``, ``spec`` (see :class:`Case`) and ``metrics`` (names).

    Returns
    -------
    dict
        ``key``, ``status`` (``"ok"`` or ``"failed"``), ``error``
        (``"Type: message"`` or None), ``metrics`` (name -> value) and
        ``elapsed_s`` (whole case, s).
    """
    from tdcr_sys.simulate import simulate

    start = time.perf_counter()
    try:
        result = simulate(**_simulate_kwargs(payload["spec"]))
        metrics = _extract_metrics(result.metrics, payload["metrics"])
        status, error = "ok", None
    except Exception as exc:  # a failing case is a result, not a crash
        status, error, metrics = "failed", _error_text(exc), {}
    return {
        "key": payload["key"],
        "status": status,
        "error": error,
        "metrics": metrics,
        "elapsed_s": time.perf_counter() - start,
    }


def _error_text(exc: BaseException) -> str:
    msg = " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    text = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
    return text if len(text) <= 1000 else text[:997] + "..."


# --------------------------------------------------------------------------
# the study folder: journal and tables


def read_journal(out_dir) -> dict:
    """Latest record per case key from ``DIR/cases.jsonl`` (a torn last line is ignored).

    Parameters
    ----------
    out_dir : str or Path
        The study's output folder.
    """
    path = Path(out_dir) / JOURNAL
    latest = {}
    if not path.exists():
        return latest
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                # A line cut short by a kill: that case was not finished.
                continue
            if isinstance(rec, dict) and "key" in rec and "status" in rec:
                latest[rec["key"]] = rec
    return latest


class _Journal:
    """Append-only JSON lines, flushed and fsynced per record (survives a kill)."""

    def __init__(self, path: Path):
        self.path = path
        needs_newline = path.exists() and path.stat().st_size > 0 and _last_byte(path) != b"\n"
        self.fh = path.open("a", encoding="utf-8")
        if needs_newline:
            # Close a torn line so the next record starts on its own line.
            self.fh.write("\n")

    def append(self, record: dict) -> None:
        self.fh.write(json.dumps(record, default=_plain) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        self.fh.close()


def _last_byte(path: Path) -> bytes:
    with path.open("rb") as fh:
        fh.seek(-1, os.SEEK_END)
        return fh.read(1)


def _cell(v):
    """Table cell of a parameter value: vectors become JSON text."""
    v = _plain(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(",", ":"))
    return v


def _metric_columns(study: Study, records: Iterable[dict]) -> list[str]:
    seen = set()
    for rec in records:
        seen.update(rec.get("metrics", {}))
    cols = []
    for name in study.metric_names():
        if name in LIST_METRICS:
            idx = sorted(
                int(c[len(name) + 1 : -1])
                for c in seen
                if c.startswith(name + "[") and c[-1] == "]"
            )
            cols += [f"{name}[{i}]" for i in idx]
        else:
            cols.append(name)
    return cols


def result_rows(study: Study, cases: list[Case], latest: dict) -> tuple[list[str], list[dict]]:
    """Rows of the results table: one per finished case, in case order.

    Returns
    -------
    columns : list of str
    rows : list of dict
    """
    recs = [latest[c.key] for c in cases if c.key in latest]
    metric_cols = _metric_columns(study, recs)
    columns = (
        ["case", "grid_point", "sample", "key", "status", "error"]
        + study.varied
        + metric_cols
        + ["elapsed_s", "params_json"]
    )
    rows = []
    for c in cases:
        rec = latest.get(c.key)
        if rec is None:
            continue
        row = {
            "case": c.index,
            "grid_point": c.grid_point,
            "sample": c.sample,
            "key": c.key,
            "status": rec["status"],
            "error": rec.get("error"),
        }
        for name in study.varied:
            row[name] = _cell(c.values[name])
        m = rec.get("metrics", {})
        for col in metric_cols:
            row[col] = m.get(col)
        row["elapsed_s"] = rec.get("elapsed_s")
        row["params_json"] = canonical_json(c.spec)
        rows.append(row)
    return columns, rows


def _arrow_type(values):
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if not present:
        return pa.float64()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def _arrow_table(columns, rows):
    import pyarrow as pa

    arrays = {}
    for col in columns:
        vals = [r.get(col) for r in rows]
        typ = _arrow_type(vals)
        if typ == pa.string():
            vals = [
                None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in vals
            ]
        elif typ == pa.float64():
            vals = [None if v is None else float(v) for v in vals]
        arrays[col] = pa.array(vals, type=typ)
    return pa.table(arrays) if arrays else pa.table({})


def _csv_text(columns, rows) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        out = []
        for col in columns:
            v = r.get(col)
            if v is None:
                out.append("")
            elif isinstance(v, bool):
                out.append("true" if v else "false")
            elif isinstance(v, float):
                out.append(repr(v))
            else:
                out.append(str(v))
        w.writerow(out)
    return buf.getvalue()


def _atomic_bytes(path: Path, writer) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        writer(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_tables(out_dir, study: Study, cases: list[Case], latest: dict) -> dict:
    """Rewrite ``results.parquet`` and ``results.csv`` atomically from the records.

    Parameters
    ----------
    out_dir : str or Path
        The study's output folder.
    study : Study
        The study (parameter and metric columns).
    cases : list of Case
        All cases, in case order (one row each).
    latest : dict
        Latest journal record per case key (see :func:`read_journal`).

    Returns
    -------
    dict
        Paths written, by kind (``parquet``, ``csv``).
    """
    import pyarrow.parquet as pq

    out = Path(out_dir)
    columns, rows = result_rows(study, cases, latest)
    table = _arrow_table(columns, rows)
    pq_path, csv_path = out / RESULTS_PARQUET, out / RESULTS_CSV
    _atomic_bytes(pq_path, lambda tmp: pq.write_table(table, tmp))
    text = _csv_text(columns, rows)

    def _write_csv(tmp):
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)

    _atomic_bytes(csv_path, _write_csv)
    return {"parquet": pq_path, "csv": csv_path}


def load_results(out_dir) -> list[dict]:
    """Rows of ``DIR/results.parquet`` as dicts (one per finished case).

    Parameters
    ----------
    out_dir : str or Path
        A study folder written by :func:`run_study`.
    """
    import pyarrow.parquet as pq

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    return pq.read_table(path).to_pylist()


class _FolderLock:
    """Exclusive lock on a study folder: two runs must not append to one journal."""

    def __init__(self, out: Path):
        self.path = out / _LOCK
        self.fh = None

    def __enter__(self):
        self.fh = self.path.open("a")
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no advisory locks
            return self
        try:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise ValueError(
                f"another `study run` is using {str(self.path.parent)!r}; wait for it to finish"
            ) from None
        return self

    def __exit__(self, *exc):
        self.fh.close()


# --------------------------------------------------------------------------
# executors: each yields run_case() records as cases finish


def _failure(payload: dict, exc: BaseException) -> dict:
    return {
        "key": payload["key"],
        "status": "failed",
        "error": _error_text(exc),
        "metrics": {},
        "elapsed_s": None,
    }


def _run_serial(payloads: list[dict]) -> Iterator[dict]:
    for p in payloads:
        yield run_case(p)


def _mp_context():
    import multiprocessing as mp

    try:
        ctx = mp.get_context("forkserver")
    except ValueError:  # pragma: no cover - no forkserver (Windows)
        return mp.get_context("spawn")
    # Workers fork from a server that has imported the model once (~1.5 s of
    # python-control imports), and not from this process, which may hold
    # threads (tqdm, dask) that fork() must not copy.
    ctx.set_forkserver_preload(["tdcr_sys.study"])
    return ctx


def _run_pool(payloads: list[dict], workers: int) -> Iterator[dict]:
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ex = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context())
    futures = {}
    try:
        for p in payloads:
            futures[ex.submit(run_case, p)] = p
        for fut in as_completed(futures):
            try:
                rec = fut.result()
            except BrokenProcessPool:
                raise
            except Exception as exc:  # e.g. a payload that cannot be pickled
                rec = _failure(futures[fut], exc)
            yield rec
    except BrokenProcessPool:
        raise RuntimeError(
            "a worker process died (killed, out of memory, or it could not import the main "
            "script: call run_study() under `if __name__ == '__main__':` in a script file, or "
            "use workers=1); the finished cases are kept: run the same command again to resume"
        ) from None
    finally:
        for fut in futures:
            fut.cancel()
        ex.shutdown(wait=True, cancel_futures=True)


def _run_dask(payloads: list[dict], scheduler) -> Iterator[dict]:
    if not payloads:
        return
    try:
        from dask.distributed import Client, KilledWorker, as_completed
    except ImportError:
        raise RuntimeError(
            "--scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    own = not isinstance(scheduler, Client)
    if own:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise RuntimeError(
                f"cannot connect to the Dask scheduler {scheduler!r}: {_error_text(exc)}"
            ) from None
    else:
        client = scheduler
    futures = client.map(run_case, payloads, pure=False)
    by_key = {f.key: p for f, p in zip(futures, payloads)}
    try:
        for fut in as_completed(futures):
            try:
                rec = fut.result()
            except KilledWorker as exc:
                # The case itself took down the workers it ran on: its result.
                rec = _failure(by_key[fut.key], exc)
            except Exception as exc:
                # run_case() returns every case error, so this is the cluster
                # (lost scheduler, cancelled futures): not a result of the case.
                raise RuntimeError(
                    f"the Dask cluster failed ({_error_text(exc)}); the finished cases are "
                    "kept: run the same command again to resume"
                ) from None
            yield rec
    finally:
        client.cancel(futures)
        if own:
            client.close()


# --------------------------------------------------------------------------
# running a study


@dataclass
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    out_dir : Path
        The study folder.
    cases : int
        Cases in the study.
    executed : int
        Case executions in this call (cases with identical parameters run once).
    ok, failed : int
        Finished cases by status, over the whole folder (this study's cases).
    skipped : int
        Cases already done (or failed, without ``retry_failed``) before this call.
    backend : str
        ``"serial"``, ``"processes(N)"`` or ``"dask(ADDRESS)"``.
    wall_time_s : float
        Time of this call, s.
    files : dict
        Result files by kind.
    """

    out_dir: Path
    cases: int
    executed: int
    ok: int
    failed: int
    skipped: int
    backend: str
    wall_time_s: float
    files: dict = field(default_factory=dict)


def _cpu_count() -> int:
    """CPUs this process may use (the affinity mask in a container), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def _is_done(rec, metric_names, retry_failed: bool) -> bool:
    if rec is None:
        return False
    if rec["status"] == "failed":
        return not retry_failed
    have = rec.get("metrics", {})
    # A case recorded with fewer metrics than now requested is run again.
    for name in metric_names:
        if name in LIST_METRICS:
            if not any(k.startswith(name + "[") for k in have):
                return False
        elif name not in have:
            return False
    return True


def _progress(total: int, enabled: bool, desc: str):
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="case",
        desc=desc,
        mininterval=0.5 if sys.stderr.isatty() else 5.0,
        dynamic_ncols=True,
        leave=True,
    )


def run_study(
    study: Study,
    out_dir,
    workers: int | None = None,
    scheduler=None,
    retry_failed: bool = False,
    progress: bool = False,
    on_record=None,
    flush_interval_s: float = 1.0,
    log=None,
) -> StudyRun:
    """Run (or resume) a study into a folder.

    Parameters
    ----------
    study : Study
        The study.
    out_dir : str or Path
        Study folder (created if missing).  Cases already recorded there
        are skipped.
    workers : int, optional
        Local worker processes (default: the number of CPUs); 1 runs the
        cases in this process.  Ignored with ``scheduler``.
    scheduler : str or dask.distributed.Client, optional
        Address of a running Dask scheduler (``tcp://host:8786``), or a
        client: the cases run on that cluster, whose workers must have
        ``tdcr_sys`` installed.
    retry_failed : bool, optional
        Run the cases recorded as failed again.
    progress : bool, optional
        Show a tqdm bar (cases done / failed / left, ETA) on stderr.
    on_record : callable, optional
        ``on_record(record, n_recorded)`` after each case is recorded
        (progress hooks; an exception raised there stops the study like
        Ctrl-C does, keeping every recorded case).
    flush_interval_s : float, optional
        Least time between two rewrites of the Parquet/CSV tables, s
        (the journal is written at once for every case).
    log : callable, optional
        ``log(str)`` for one-line status messages (default: silent).

    Returns
    -------
    StudyRun
    """
    start = time.perf_counter()
    log = log or (lambda msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = study.cases()
    metric_names = study.metric_names()
    with _FolderLock(out):
        latest = read_journal(out)
        _write_study_json(out, study, log)
        pending, seen = [], set()
        for c in cases:
            if c.key in seen or _is_done(latest.get(c.key), metric_names, retry_failed):
                continue
            seen.add(c.key)
            pending.append({"key": c.key, "spec": c.spec, "metrics": metric_names})
        skipped = sum(1 for c in cases if _is_done(latest.get(c.key), metric_names, retry_failed))
        # The journal keeps each case's parameters, so it stays readable
        # without the study file.
        specs = {p["key"]: p["spec"] for p in pending}
        first_case = {}
        for c in cases:
            first_case.setdefault(c.key, c.index)
        if scheduler is not None:
            backend = f"dask({scheduler if isinstance(scheduler, str) else 'client'})"
            execute = _run_dask(pending, scheduler)
        else:
            n = workers if workers is not None else _cpu_count()
            n = _integer("workers", n, lo=1)
            n = max(1, min(n, len(pending)))
            backend = "serial" if n == 1 else f"processes({n})"
            execute = _run_serial(pending) if n == 1 else _run_pool(pending, n)
        log(
            f"study {study.name!r}: {len(cases)} cases; {skipped} already recorded "
            f"(skipped), {len(pending)} to run ({backend})"
        )
        bar = _progress(len(pending), progress, study.name)
        journal = _Journal(out / JOURNAL)
        counts = {"ok": 0, "failed": 0}
        last_flush = time.perf_counter()
        files = {}
        try:
            for done, rec in enumerate(execute, start=1):
                rec = {**rec, "spec": specs.get(rec["key"], {})}
                journal.append(rec)
                latest[rec["key"]] = rec
                counts[rec["status"]] += 1
                if rec["status"] == "failed":
                    msg = f"case {first_case.get(rec['key'])} failed: {rec['error']}"
                    if bar is not None:
                        bar.write(msg, file=sys.stderr)
                    else:
                        log(msg)
                if bar is not None:
                    bar.set_postfix_str(
                        f"ok {counts['ok']}, failed {counts['failed']}, left {len(pending) - done}",
                        refresh=False,
                    )
                    bar.update(1)
                if time.perf_counter() - last_flush >= flush_interval_s:
                    write_tables(out, study, cases, latest)
                    last_flush = time.perf_counter()
                if on_record is not None:
                    on_record(rec, done)
        except KeyboardInterrupt:
            log(
                f"interrupted: {counts['ok'] + counts['failed']} cases recorded in this run; "
                "run the same command again to resume"
            )
            raise
        finally:
            execute.close()
            journal.close()
            if bar is not None:
                bar.close()
            files = write_tables(out, study, cases, latest)
    ok = sum(1 for c in cases if latest.get(c.key, {}).get("status") == "ok")
    failed = sum(1 for c in cases if latest.get(c.key, {}).get("status") == "failed")
    return StudyRun(
        out_dir=out,
        cases=len(cases),
        executed=counts["ok"] + counts["failed"],
        ok=ok,
        failed=failed,
        skipped=skipped,
        backend=backend,
        wall_time_s=time.perf_counter() - start,
        files={**files, "journal": out / JOURNAL, "study": out / STUDY_JSON},
    )


def _write_study_json(out: Path, study: Study, log) -> None:
    path = out / STUDY_JSON
    text = json.dumps(study.to_dict(), indent=2, default=_plain) + "\n"
    if path.exists() and path.read_text(encoding="utf-8") != text:
        log(f"note: {str(path)!r} described another study; cases are matched by their parameters")

    def _write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    _atomic_bytes(path, _write)


def load_study_folder(out_dir) -> Study:
    """The study last run in a folder (from ``DIR/study.json``).

    Parameters
    ----------
    out_dir : str or Path
        The study's output folder.
    """
    path = Path(out_dir) / STUDY_JSON
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    return parse_study(json.loads(path.read_text(encoding="utf-8")), source=STUDY_JSON)


# --------------------------------------------------------------------------
# report


def at_limit(row: dict, margin_mm: float = 1.0) -> bool:
    """Whether a case reached the tendon limits.

    True when a tendon left its limits (``max_tendon_limit_violation_mm > 0``),
    a motor was held at a limit (``hold_events > 0``) or a tendon came
    closer than ``margin_mm`` (mm) to a limit (``min_tendon_margin_mm``).

    Parameters
    ----------
    row : dict
        One result row (metrics by name).
    margin_mm : float, optional
        Margin below which a tendon counts as at its limit, mm.
    """
    if row.get("status") != "ok":
        return False
    v = row.get("max_tendon_limit_violation_mm")
    h = row.get("hold_events")
    m = row.get("min_tendon_margin_mm")
    return bool(
        (v is not None and v > 0) or (h is not None and h > 0) or (m is not None and m < margin_mm)
    )


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class _Axis:
    """A plot axis for one parameter: categories (swept) or bins (sampled, continuous)."""

    def __init__(self, name: str, rows: list[dict], continuous: bool, bins: int | None):
        self.name = name
        vals = [r.get(name) for r in rows]
        distinct = list(dict.fromkeys(v for v in vals if v is not None))
        numeric = bool(distinct) and all(_finite(v) for v in distinct)
        self.numeric = numeric
        self.continuous = continuous and numeric and len(distinct) > 12
        if self.continuous:
            nb = bins or 8
            lo, hi = min(distinct), max(distinct)
            if hi <= lo:
                hi = lo + 1.0
            self.edges = np.linspace(lo, hi, nb + 1)
            self.labels = [f"{a:.3g}-{b:.3g}" for a, b in zip(self.edges[:-1], self.edges[1:])]
        else:
            self.values = sorted(distinct) if numeric else distinct
            self.labels = [f"{v:.4g}" if numeric else str(v) for v in self.values]
            self.edges = np.arange(len(self.values) + 1) - 0.5

    def __len__(self):
        return len(self.labels)

    def index(self, v) -> int | None:
        if v is None:
            return None
        if self.continuous:
            i = int(np.searchsorted(self.edges, v, side="right")) - 1
            return min(max(i, 0), len(self) - 1)
        return self.values.index(v) if v in self.values else None

    def coord(self, v) -> float:
        """Plot coordinate of a value (real value on a continuous axis, else the index)."""
        return float(v) if self.continuous else float(self.index(v))


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _scalar_metric_columns(study: Study, rows: list[dict], requested: bool = False) -> list[str]:
    names = study.metrics if requested else study.metric_names()
    cols = [m for m in names if m not in LIST_METRICS]
    return [c for c in cols if any(c in r for r in rows)]


def _stats(vals):
    v = np.array([a for a in vals if _finite(a)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, 0
    return float(v.mean()), float(v.std()), int(v.size)


def _plot_vs(study, rows, param, metrics, out: Path, continuous: bool, group: str | None):
    from matplotlib.figure import Figure

    gaxis = _Axis(group, rows, False, None) if group else None
    # Bins of a sampled parameter: about 3 points per bin and line.
    per_line = len(rows) / (len(gaxis) if gaxis is not None else 1)
    axis = _Axis(param, rows, continuous, int(min(10, max(3, round(per_line / 3)))))
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = Figure(figsize=(4.6 * ncols, 3.4 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    groups = [None] if gaxis is None else gaxis.values
    colors = [f"C{i % 10}" for i in range(len(groups))]
    ok = [r for r in rows if r.get("status") == "ok"]
    for ax, metric in zip(axes, metrics):
        for g, color in zip(groups, colors):
            sel = [r for r in ok if g is None or r.get(group) == g]
            label = None if g is None else f"{group} = {gaxis.labels[gaxis.values.index(g)]}"
            pts = [(r[param], r.get(metric)) for r in sel if r.get(param) is not None]
            xs = [axis.coord(x) if not axis.numeric else float(x) for x, y in pts if _finite(y)]
            ys = [float(y) for x, y in pts if _finite(y)]
            ax.scatter(xs, ys, s=10, color=color, alpha=0.35, lw=0)
            if axis.continuous:
                centers = 0.5 * (axis.edges[:-1] + axis.edges[1:])
                bucket = [[] for _ in range(len(axis))]
                for x, y in pts:
                    bucket[axis.index(x)].append(y)
                stats = [_stats(b) for b in bucket]
                xc = centers
            else:
                xc = np.array([float(v) if axis.numeric else i for i, v in enumerate(axis.values)])
                stats = [_stats([y for x, y in pts if x == v]) for v in axis.values]
            mean = np.array([s[0] for s in stats])
            std = np.array([s[1] for s in stats])
            ax.plot(xc, mean, "-o", color=color, ms=3, lw=1.3, label=label)
            ax.fill_between(xc, mean - std, mean + std, color=color, alpha=0.15, lw=0)
        missing = sum(1 for r in rows if not _finite(r.get(metric)))
        ax.set_title(metric + (f"  ({missing} n/a)" if missing else ""), fontsize=9)
        ax.set_xlabel(param)
        if not axis.numeric:
            ax.set_xticks(range(len(axis)), axis.labels, fontsize=8)
        elif _log_scale(axis):
            ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    if gaxis is not None:
        axes[0].legend(fontsize=7)
    fig.suptitle(f"{study.name}: metrics vs {param} (line: mean, band: \u00b1 1 std)", fontsize=10)
    path = out / f"vs_{_safe(param)}.png"
    fig.savefig(path, dpi=110)
    return path


def _log_scale(axis: _Axis) -> bool:
    if axis.continuous or not axis.numeric or len(axis.values) < 3:
        return False
    lo, hi = min(axis.values), max(axis.values)
    return lo > 0 and hi / lo >= 20


def _plot_heatmap(study, rows, xa: _Axis, ya: _Axis, metric, out: Path, margin_mm: float):
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    nx, ny = len(xa), len(ya)
    cell_vals = [[[] for _ in range(nx)] for _ in range(ny)]
    cell_rows = [[[] for _ in range(nx)] for _ in range(ny)]
    for r in rows:
        i, j = xa.index(r.get(xa.name)), ya.index(r.get(ya.name))
        if i is None or j is None:
            continue
        cell_rows[j][i].append(r)
        if r.get("status") == "ok":
            cell_vals[j][i].append(r.get(metric))
    z = np.full((ny, nx), np.nan)
    for j in range(ny):
        for i in range(nx):
            z[j, i] = _stats(cell_vals[j][i])[0]
    fig = Figure(figsize=(1.0 + 0.9 * max(nx, 4), 1.2 + 0.6 * max(ny, 4)), layout="constrained")
    ax = fig.subplots()
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    mesh = ax.pcolormesh(xa.edges, ya.edges, np.ma.masked_invalid(z), cmap=cmap, shading="flat")
    fig.colorbar(mesh, ax=ax, label=metric + " (mean)")
    limit_cells = 0
    for j in range(ny):
        for i in range(nx):
            rs = cell_rows[j][i]
            x0, x1 = xa.edges[i], xa.edges[i + 1]
            y0, y1 = ya.edges[j], ya.edges[j + 1]
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            if any(at_limit(r, margin_mm) for r in rs):
                limit_cells += 1
                ax.add_patch(
                    Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, hatch="///", ec="red", lw=0)
                )
            if not rs:
                continue
            if all(r.get("status") != "ok" for r in rs):
                text = "failed"
            elif math.isnan(z[j, i]):
                text = "never" if metric == "settling_time_s" else "n/a"
            else:
                text = f"{z[j, i]:.3g}"
                # The mean is over the cases with a value: say how many lack one.
                vals = [r.get(metric) for r in rs if r.get("status") == "ok"]
                lacking = sum(1 for v in vals if not _finite(v))
                if lacking:
                    text += f"\n({lacking}/{len(vals)} n/a)"
            if nx * ny <= 150:
                # Light text on the dark end of viridis, dark text elsewhere.
                shade = mesh.norm(z[j, i]) if not math.isnan(z[j, i]) else 1.0
                color = "white" if shade < 0.5 else "black"
                ax.text(cx, cy, text, ha="center", va="center", fontsize=7, color=color)
    for a, setter, lim in ((xa, ax.set_xticks, ax.set_xlim), (ya, ax.set_yticks, ax.set_ylim)):
        if not a.continuous:
            setter(range(len(a)), a.labels, fontsize=8)
        lim(a.edges[0], a.edges[-1])
    # Samples of continuous axes as dots: the cells are bins of them.
    if xa.continuous or ya.continuous:
        xs = [
            xa.coord(r[xa.name])
            for r in rows
            if r.get(xa.name) is not None and r.get(ya.name) is not None
        ]
        ys = [
            ya.coord(r[ya.name])
            for r in rows
            if r.get(xa.name) is not None and r.get(ya.name) is not None
        ]
        ax.scatter(xs, ys, s=6, color="white", edgecolors="black", linewidths=0.3, alpha=0.8)
    ax.set_xlabel(xa.name + (" (binned)" if xa.continuous else ""))
    ax.set_ylabel(ya.name + (" (binned)" if ya.continuous else ""))
    ax.set_title(f"{study.name}: {metric}", fontsize=10)
    handles = [
        Patch(
            fill=False,
            hatch="///",
            ec="red",
            label=f"tendon at a limit (hold, violation or margin < {margin_mm:g} mm): "
            f"{limit_cells} cell(s)",
        )
    ]
    fig.legend(handles=handles, loc="outside lower center", fontsize=7, frameon=False)
    path = out / f"heatmap_{_safe(metric)}__{_safe(xa.name)}__{_safe(ya.name)}.png"
    fig.savefig(path, dpi=110)
    return path


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _md_table(columns, rows) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)).replace("|", "/") for c in columns) + " |")
    return "\n".join(lines)


def _ranked(rows, metric):
    """OK rows best first; rows without a value (e.g. never settled) last."""
    sign = -1.0 if metric.split("[")[0] in HIGHER_IS_BETTER else 1.0
    ok = [r for r in rows if r.get("status") == "ok"]
    have = sorted((r for r in ok if _finite(r.get(metric))), key=lambda r: sign * r[metric])
    none = [r for r in ok if not _finite(r.get(metric))]
    return have + none


@dataclass
class Report:
    """What :func:`report` wrote.

    Attributes
    ----------
    files : list of Path
        PNG figures and ``report.md``.
    markdown : str
        The report text (best/worst table, failures, figure list).
    """

    files: list
    markdown: str


def report(
    out_dir,
    x: str | None = None,
    y: str | None = None,
    rank: str | None = None,
    top: int = 5,
    margin_mm: float = 1.0,
    bins: int | None = None,
) -> Report:
    """Plots and a best/worst table of a study folder.

    Writes ``vs_<param>.png`` (each metric vs one parameter: points, mean
    and a +-1 std band over the other parameters and samples, one line per
    value of another swept parameter), ``heatmap_<metric>__<x>__<y>.png``
    (mean of each metric over two parameters; sampled parameters are
    binned; cells with a case at the tendon limits are hatched, see
    :func:`at_limit`) and ``report.md``.

    Parameters
    ----------
    out_dir : str or Path
        Study folder.
    x, y : str, optional
        Parameters of the heat maps (default: the first two swept
        parameters with more than one value, then sampled ones).
    rank : str, optional
        Metric of the best/worst table (default: the study's first metric).
    top : int, optional
        Rows in the best and in the worst table.
    margin_mm : float, optional
        Tendon margin below which a case counts as at the limits, mm.
    bins : int, optional
        Bins per continuous heat-map axis (default: about 4 cases per cell).

    Returns
    -------
    Report
    """
    out = Path(out_dir)
    study = load_study_folder(out)
    rows = load_results(out)
    if not rows:
        raise ValueError(f"{str(out)!r} holds no finished case yet")
    top = _integer("top", top, lo=1)
    margin_mm = _number("margin_mm", margin_mm)
    metrics = _scalar_metric_columns(study, rows)
    plotted = _scalar_metric_columns(study, rows, requested=True) or metrics
    varied = [p for p in study.varied if len({r.get(p) for r in rows}) > 1]
    for key, name in (("x", x), ("y", y)):
        if name is not None and name not in study.varied:
            raise ValueError(f"--{key}: {name!r} is not a varied parameter; varied: {study.varied}")
    if x is not None and x == y:
        # A heat map needs two parameters; this used to write none, silently.
        raise ValueError(f"--x and --y: give two different parameters, got {x!r} twice")
    rank = rank or plotted[0]
    if rank not in metrics:
        raise ValueError(
            f"--rank: {rank!r} is not a scalar metric of the study; metrics: {metrics}"
        )
    files = []
    sweep_multi = [p for p in study.sweep if p in varied]
    for p in varied:
        # One line per value of another swept parameter (if it has few values).
        others = [q for q in sweep_multi if q != p and len({r.get(q) for r in rows}) <= 8]
        group = others[0] if others else None
        files.append(_plot_vs(study, rows, p, plotted, out, p in study.sampled, group))
    order = [p for p in sweep_multi + [q for q in varied if q in study.sampled] if p not in (x, y)]
    x = x or (order.pop(0) if order else None)
    y = y or (order.pop(0) if order else None)
    heat = []
    if x is not None and y is not None and x != y:
        binned = [p for p in (x, y) if p in study.sampled]
        if bins is None and binned:
            # About 4 cases per cell, 2..10 bins per binned axis.
            if len(binned) == 2:
                per = math.sqrt(len(rows) / 4.0)
            else:
                other = x if y in binned else y
                per = len(rows) / 4.0 / max(1, len(_Axis(other, rows, False, None)))
            bins = int(min(10, max(2, round(per))))
        xa = _Axis(x, rows, x in study.sampled, bins)
        ya = _Axis(y, rows, y in study.sampled, bins)
        for m in plotted:
            heat.append(_plot_heatmap(study, rows, xa, ya, m, out, margin_mm))
    files += heat
    md = _report_markdown(study, rows, metrics, rank, top, margin_mm, files, out)
    md_path = out / "report.md"
    _atomic_bytes(md_path, lambda tmp: Path(tmp).write_text(md, encoding="utf-8"))
    files.append(md_path)
    return Report(files=files, markdown=md)


def _report_markdown(study, rows, metrics, rank, top, margin_mm, files, out) -> str:
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    limits = [r for r in ok if at_limit(r, margin_mm)]
    ranked = _ranked(rows, rank)
    cols = ["case"] + study.varied + [rank] + [m for m in metrics if m != rank]
    better = "higher" if rank.split("[")[0] in HIGHER_IS_BETTER else "lower"
    lines = [
        f"# Study {study.name}",
        "",
        f"{len(rows)} cases: {len(ok)} ok, {len(failed)} failed; {len(limits)} at the tendon "
        f"limits (hold, violation or margin < {margin_mm:g} mm).",
        "",
        f"## Best {min(top, len(ranked))} by {rank} ({better} is better)",
        "",
        _md_table(cols, ranked[:top]),
        "",
        f"## Worst {min(top, len(ranked))} by {rank}",
        "",
        _md_table(cols, list(reversed(ranked))[:top]),
        "",
        "– = no value (settling_time_s and the errors after settling: never settled "
        "within the run).",
        "",
    ]
    if failed:
        lines += [f"## Failed cases ({len(failed)})", ""]
        lines += [_md_table(["case"] + study.varied + ["error"], failed[: 2 * top]), ""]
    lines += ["## Figures", ""]
    lines += [f"- `{Path(f).relative_to(out)}`" for f in files]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# command line


def _cmd_run(args) -> int:
    study = load_study(args.study)
    if args.dry_run:
        cases = study.cases()
        print(f"study {study.name!r}: {len(cases)} cases; parameters varied: {study.varied}")
        for c in cases[:10]:
            print(f"  case {c.index}: {c.values}  key {c.key[:12]}")
        if len(cases) > 10:
            print(f"  ... {len(cases) - 10} more")
        return 0
    if not args.out:
        raise ValueError("study run needs --out DIR (the study folder)")
    res = run_study(
        study,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        retry_failed=args.retry_failed,
        progress=not args.no_progress,
        log=lambda msg: print(msg, flush=True),
    )
    print(
        f"{res.cases} cases: {res.ok} ok, {res.failed} failed "
        f"({res.executed} run now, {res.skipped} recorded before) in {res.wall_time_s:.1f} s"
    )
    if res.failed and not args.retry_failed:
        print("failed cases are kept as results; --retry-failed runs them again")
    print(f"wrote {res.files['parquet']} and {res.files['csv']}")
    return 0


def _cmd_report(args) -> int:
    rep = report(
        args.dir,
        x=args.x,
        y=args.y,
        rank=args.rank,
        top=args.top,
        margin_mm=args.margin,
        bins=args.bins,
    )
    print(rep.markdown, end="")
    print(f"wrote {len(rep.files)} files in {args.dir}")
    return 0


def add_cli(subparsers) -> None:
    """Add ``study run`` and ``study report`` to the ``tdcr-sys`` sub-commands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tdcr-sys`` sub-command collection.
    """
    p = subparsers.add_parser(
        "study", help="design-space studies: parameter sweeps and Monte Carlo"
    )
    sub = p.add_subparsers(dest="study_command", required=True, parser_class=type(p))
    r = sub.add_parser("run", help="run (or resume) a study described in a TOML file")
    r.add_argument("study", metavar="STUDY.toml")
    r.add_argument("--out", metavar="DIR", help="study folder (resumed if present); required")
    r.add_argument(
        "--workers", type=positive_int, help="local worker processes (default: CPU count)"
    )
    r.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)"
    )
    r.add_argument(
        "--retry-failed", action="store_true", help="run the cases recorded as failed again"
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--dry-run", action="store_true", help="list the cases, run nothing")
    r.set_defaults(func=_cmd_run)
    q = sub.add_parser("report", help="plots and best/worst table of a study folder")
    q.add_argument("dir", metavar="DIR")
    q.add_argument("--x", help="heat-map x parameter")
    q.add_argument("--y", help="heat-map y parameter")
    q.add_argument("--rank", metavar="METRIC", help="metric of the best/worst table")
    q.add_argument("--top", type=positive_int, default=5, help="rows per table (default 5)")
    q.add_argument(
        "--margin", type=finite_float, default=1.0, help="tendon margin counted as at the limit, mm"
    )
    q.add_argument("--bins", type=positive_int, help="bins per sampled heat-map axis")
    q.set_defaults(func=_cmd_report)
