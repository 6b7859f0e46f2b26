"""What a study runs: the TOML study file, its parts, the cases and their keys.

A *study* is a base run of :func:`tdcr_sys.simulate.simulate` (scenario,
disturbance, dt, duration, solver, block parameters), parameters to
*sweep* (lists or ranges; the cases are their cartesian product),
parameters to *sample* (distributions drawn with a fixed seed, for Monte
Carlo) and the *metrics* to collect (keys of ``summary.json``).  It is
written as a small TOML file (:func:`load_study`) or built from
:class:`Study`, :class:`Base`, :class:`Sample` and the distributions of
:mod:`tdcr_sys.study.sampling`::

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

    [run]
    timeout = 120.0               # s per case (optional; see run_study)
    engine = "compiled"           # the loop in C (optional; default "fast")

Parameter names: ``scenario``, ``disturbance``, ``dt``, ``duration``,
``solver``, ``psi_s``, the block parameters of
:func:`tdcr_sys.parameters.loop_parameters`, the robot fields of
:data:`tdcr_sys.robot.ROBOT_FIELDS`, ``trajectory.<field>`` (a field of the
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

A case is keyed by the sha256 of the canonical JSON of its full parameters
(:func:`case_key`); the key names the case in a study folder, so a study
folder written once can be resumed by any later run.

A study has at most :data:`MAX_CASES` cases and a swept parameter at most
:data:`~tdcr_sys.study.sampling.MAX_SWEEP_VALUES` values; both are counted
from the study file before any value or case is made.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
import sys
import zlib
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import jsonable
from tdcr_sys.parameters import ENGINES, SOLVERS, parameter_names
from tdcr_sys.robot import ROBOT_FIELDS, Robot
from tdcr_sys.scenarios import DISTURBANCES, ORIENTATION_SCENARIOS, SCENARIOS, get_scenario
from tdcr_sys.study.keys import canonical_json, case_key
from tdcr_sys.study.plant_options import check_plant_name, plant_metrics
from tdcr_sys.study.sampling import Choice, in_context, parse_distribution, parse_sweep_values
from tdcr_sys.validation import check_choice, check_integer, check_number

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "Base",
    "Sample",
    "Study",
    "Case",
    "load_study",
    "parse_study",
    "case_key",
    "canonical_json",
    "STUDY_FIELDS",
    "METRIC_KEYS",
    "LIST_METRICS",
    "DERIVED_METRICS",
    "DEFAULT_METRICS",
    "CONSTRAINT_METRICS",
    "HIGHER_IS_BETTER",
    "TIMING_COLUMNS",
    "MAX_CASES",
]

# Cases of one study (grid points x samples).  A million runs of even a
# short circle take days on a workstation; more is a typo (two 100 000-point
# ranges), and making the cases alone would take minutes and gigabytes.
MAX_CASES = 1_000_000

# Fields of a simulate() call that are not block parameters.
STUDY_FIELDS = ("scenario", "disturbance", "dt", "duration", "solver", "psi_s")

# Metrics of simulate().metrics (see tdcr_sys.simulate.compute_metrics);
# the study tests check this list against a real run.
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

_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*)\[(\d+)\]$")
_PARAM_NAMES = frozenset(parameter_names()) | frozenset(ROBOT_FIELDS)  # task's too
_SCENARIOS = {**SCENARIOS, **ORIENTATION_SCENARIOS}  # the paper's and the orientation tasks'
_TOP_KEYS = ("name", "description", "metrics", "base", "sweep", "sample", "run")


def _error(key: str, message: str, value=None, allowed=None) -> ParameterError:
    """The error of study key ``key``: ``"<key>: <message>"``."""
    return ParameterError(f"{key}: {message}", name=key, value=value, allowed=allowed)


def _check_known(key: str, what: str, value, allowed, allowed_text: str | None = None) -> None:
    """Refuse ``value`` unless it is one of ``allowed``, naming the key and the choices."""
    try:
        check_choice(key, value, allowed)
    except ParameterError:
        choices = sorted(allowed) if isinstance(allowed, (set, frozenset)) else list(allowed)
        text = allowed_text if allowed_text is not None else ", ".join(choices)
        raise _error(key, f"unknown {what} {value!r}; allowed: {text}", value, choices) from None


@dataclass
class Base:
    """The base run every case starts from.

    Parameters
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

    Parameters
    ----------
    count : int
        Samples per grid point.
    seed : int
        Seed of the random streams (an integer >= 0).
    params : dict
        Parameter name -> :class:`~tdcr_sys.study.sampling.Distribution`
        (or its TOML table).
    """

    count: int = 1
    seed: int | None = None
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """One run of a study.

    Parameters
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
        Full parameters: scenario, disturbance, dt (s), duration (s),
        solver, psi_s (rad) and params (merged base, swept and sampled
        values).
    key : str
        sha256 of the canonical JSON of ``spec`` (see :func:`case_key`).
    """

    index: int
    grid_point: int
    sample: int | None
    values: dict
    spec: dict
    key: str


def _trajectory_fields(scenario: str) -> list[str]:
    return [f.name for f in dataclasses.fields(get_scenario(scenario).trajectory)]


def _n_config(base_params: dict) -> int:
    """Length of psi for the base robot: 2 per segment of ``base.segment_lengths``."""
    seg = jsonable(base_params.get("segment_lengths"))
    # psi_s and psi0 have 2 angles per segment of the robot actually run,
    # not of the paper's 3-segment robot.
    return 2 * len(seg) if isinstance(seg, list) and seg else Robot().n_config


def _vector_default(name: str, base_params: dict, base_psi_s=None):
    """Base vector of ``name`` for ``name[i]`` parameters, or None."""
    if name == "psi_s":
        if base_psi_s is not None:
            return list(jsonable(base_psi_s))
        return [0.0] * _n_config(base_params)
    if name in base_params:
        v = jsonable(base_params[name])
        return list(v) if isinstance(v, list) else None
    if name == "psi0":
        return [0.0] * _n_config(base_params)
    if name in ROBOT_FIELDS:
        v = jsonable(getattr(Robot(), name, None))
        return list(v) if isinstance(v, list) else None
    return None


def _allowed_text() -> str:
    return (
        ", ".join(STUDY_FIELDS + tuple(sorted(_PARAM_NAMES)))
        + ", trajectory.<field>, plant.kind, plant.<option>, NAME[i] (a vector's element)"
    )


def _check_metrics(metrics) -> list[str]:
    if isinstance(metrics, str) or not isinstance(metrics, Iterable):
        raise ParameterError(
            f"metrics must be a list of metric names, got {metrics!r}",
            name="metrics",
            value=metrics,
            allowed="a list of metric names",
        )
    metrics = list(metrics)
    if not metrics:
        raise _error("metrics", "needs at least one metric", metrics)
    from tdcr_sys.recording import settling_keys
    from tdcr_sys.simulate import SUMMARY_KEYS

    # the orientation tasks' metrics too (a run of the position task has none of them)
    known = METRIC_KEYS + tuple(SUMMARY_KEYS) + tuple(DERIVED_METRICS)
    known = list(dict.fromkeys(known + settling_keys("orientation", "deg") + plant_metrics()))
    for i, m in enumerate(metrics):
        _check_known(f"metrics[{i}]", "metric", m, known)
    if len(set(metrics)) != len(metrics):
        twice = sorted({m for m in metrics if metrics.count(m) > 1})
        raise _error("metrics", f"listed twice: {twice}", twice)
    return metrics


@dataclass
class Study:
    """A design-space study (see the module docstring for the TOML form).

    Parameters
    ----------
    name : str
        Study name.
    base : Base or dict
        The base run.
    sweep : dict
        Parameter name -> list of values (or a range table, see
        :func:`~tdcr_sys.study.sampling.parse_sweep_values`); cases are the
        cartesian product in this order (first slowest).
    sample : Sample or dict or None
        Monte Carlo sampling, crossed with every grid point.
    metrics : list of str
        Metric keys to collect (keys of ``summary.json`` and
        ``min_tendon_margin_mm``, ``max_saturation_fraction_per_motor``);
        :data:`CONSTRAINT_METRICS` are always added.
    description : str
        Free text.
    case_timeout_s : float or None
        Per-case time limit, s (``[run] timeout`` in TOML; None: no limit);
        see :func:`tdcr_sys.study.runner.run_study`.
    engine : {"fast", "control", "compiled"}
        What steps each case's loop (``[run] engine`` in TOML; default
        ``"fast"``); see :func:`tdcr_sys.simulate.simulate`.  Not part of a
        case's key: the engines give the same results (to 1e-9 mm for the
        compiled one), so a folder run with one is resumed with another.

    Raises
    ------
    ParameterError
        Naming the key, for unknown parameter names, empty sweeps, bad
        distributions or unknown metrics.
    """

    name: str = "study"
    base: Base = field(default_factory=Base)
    sweep: dict = field(default_factory=dict)
    sample: Sample | None = None
    metrics: list = field(default_factory=lambda: list(DEFAULT_METRICS))
    description: str = ""
    case_timeout_s: float | None = None
    engine: str = "fast"

    def __post_init__(self):
        if isinstance(self.base, Mapping):
            self.base = _base_from_dict(self.base)
        if isinstance(self.sample, Mapping):
            self.sample = _sample_from_dict(self.sample)
        self._validate()

    # -- validation -------------------------------------------------------
    def _validate(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(
                f"name must be a non-empty string, got {self.name!r}",
                name="name",
                value=self.name,
                allowed="a non-empty string",
            )
        if not isinstance(self.description, str):
            raise ParameterError(
                "description must be a string", name="description", value=self.description
            )
        b = self.base
        if not isinstance(b, Base):
            raise ParameterError(f"base must be a Base or a table, got {b!r}", name="base", value=b)
        self.sweep = {
            str(k): parse_sweep_values(f"sweep.{k}", v) for k, v in _flatten(self.sweep).items()
        }
        self._validate_sample()
        b.params = {str(k): jsonable(v) for k, v in _flatten(b.params).items()}
        both = sorted(set(self.sweep) & set(self.sampled))
        if both:
            raise _error(f"sweep.{both[0]} and sample.{both[0]}", "a parameter is either")
        self._validate_names()
        self._validate_choices()
        check_number("base.dt", b.dt, 0.0, lo_open=True)
        if b.duration is not None:
            check_number("base.duration", b.duration, 0.0, lo_open=True)
        self.metrics = _check_metrics(self.metrics)
        if self.case_timeout_s is not None:
            self.case_timeout_s = check_number(
                "run.timeout", self.case_timeout_s, 0.0, lo_open=True, unit="s"
            )
        check_choice("run.engine", self.engine, ENGINES)
        self._check_case_count()

    def _check_case_count(self):
        """At most :data:`MAX_CASES` cases, counted without making any."""
        n = self.n_cases
        if n > MAX_CASES:
            shape = " x ".join(str(len(v)) for v in self.sweep.values()) or "1"
            raise ParameterError(
                f"the study has {n:,} cases ({shape} grid points x {self.n_samples} samples); "
                f"at most {MAX_CASES:,} are allowed: use fewer sweep values or samples".replace(
                    ",", " "
                ),
                name="cases",
                value=n,
                allowed=f"at most {MAX_CASES} cases",
            )

    def _validate_sample(self):
        if self.sample is None:
            return
        s = self.sample
        if not isinstance(s, Sample):
            raise ParameterError(
                f"sample must be a Sample or a table, got {s!r}", name="sample", value=s
            )
        s.count = check_integer("sample.count", s.count, lo=1, hi=MAX_CASES)
        s.params = {
            str(k): parse_distribution(f"sample.{k}", v) for k, v in _flatten(s.params).items()
        }
        if not s.params:
            raise _error("sample", "no parameter to sample (add e.g. dist_phase = {...})")
        if s.seed is None:
            raise _error("sample.seed", "required for reproducible sampling")
        s.seed = check_integer("sample.seed", s.seed, lo=0)

    def _validate_names(self):
        b = self.base
        scenarios = self._values_of("scenario", [b.scenario])
        where_names = (("base", b.params), ("sweep", self.sweep), ("sample", self.sampled))
        for where, names in where_names:
            for name in names:
                self._check_name(f"{where}.{name}", name, scenarios)
        for where, names in where_names:
            for name in names:
                m = _INDEXED.match(name)
                if m and m.group(1) in self.varied:
                    raise _error(
                        f"{where}.{name}",
                        f"{m.group(1)} is varied as a whole; vary it or its elements",
                    )

    def _validate_choices(self):
        """Scenario, disturbance and solver: in [base], in a sweep or in a sampled choice."""
        for fld, what, allowed in (
            ("scenario", "scenario", _SCENARIOS),
            ("disturbance", "disturbance", DISTURBANCES),
            ("solver", "solver", SOLVERS),
        ):
            _check_known(f"base.{fld}", what, getattr(self.base, fld), allowed)
            if fld in self.sweep:
                for i, v in enumerate(self.sweep[fld]):
                    _check_known(f"sweep.{fld}[{i}]", what, v, allowed)
            if fld in self.sampled and isinstance(self.sampled[fld], Choice):
                for i, v in enumerate(self.sampled[fld].values):
                    _check_known(f"sample.{fld}.values[{i}]", what, v, allowed)

    def _values_of(self, name, default):
        if name in self.sweep:
            return list(self.sweep[name])
        if name in self.sampled:
            d = self.sampled[name]
            if not isinstance(d, Choice):
                raise _error(f"sample.{name}", f"only a choice can sample {name}", d)
            return list(d.values)
        return list(default)

    def _check_name(self, key: str, name: str, scenarios: list) -> None:
        if name.startswith("plant."):
            return check_plant_name(key, name, self.base.params)
        if name.startswith("trajectory."):
            fld = name.split(".", 1)[1]
            for scen in scenarios:
                if scen in _SCENARIOS and fld not in _trajectory_fields(scen):
                    raise _error(
                        key,
                        f"the {scen} trajectory has no field {fld!r}; "
                        f"allowed: {_trajectory_fields(scen)}",
                        fld,
                        _trajectory_fields(scen),
                    )
            return
        m = _INDEXED.match(name)
        if m:
            self._check_element(key, m.group(1), m.group(2))
            return
        if key.startswith("base.") and name in STUDY_FIELDS:
            raise _error(key, f"set {name} in [base] directly, not as a block parameter")
        _check_known(
            key, "parameter", name, _PARAM_NAMES | set(STUDY_FIELDS), allowed_text=_allowed_text()
        )

    def _check_element(self, key: str, vec: str, index: str) -> None:
        """``vec[index]``: an element of a vector parameter whose base vector is known."""
        if index != str(int(index)):
            # psi0[0] and psi0[00] would be two names for one element,
            # one silently overwriting the other.
            raise _error(key, f"write the index without leading zeros: {vec}[{int(index)}]")
        _check_known(key, "parameter", vec, _PARAM_NAMES | {"psi_s"}, allowed_text=_allowed_text())
        default = _vector_default(vec, self.base.params, self.base.psi_s)
        if default is None:
            raise _error(key, f"give base.{vec} as a full vector to vary one of its elements")
        if int(index) >= len(default):
            raise _error(key, f"index out of range, {vec} has {len(default)} elements", index)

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
                out[i][name] = jsonable(v)
        return out

    @property
    def n_cases(self) -> int:
        """Number of cases (grid points times samples), counted without making them."""
        return math.prod(len(v) for v in self.sweep.values()) * self.n_samples

    def cases(self) -> list[Case]:
        """All cases: grid points (first sweep parameter slowest) times samples."""
        return list(self.iter_cases())

    def iter_cases(self) -> Iterator[Case]:
        """The cases one at a time, in the order of :meth:`cases`."""
        names = list(self.sweep)
        grid = itertools.product(*(self.sweep[k] for k in names)) if names else [()]
        samples = self.draw_samples()
        sampled = bool(self.sampled)
        index = 0
        for g, point in enumerate(grid):
            for s, drawn in enumerate(samples):
                values = {**dict(zip(names, point)), **drawn}
                spec = self._spec(values)
                yield Case(
                    index=index,
                    grid_point=g,
                    sample=s if sampled else None,
                    values=values,
                    spec=spec,
                    key=case_key(spec),
                )
                index += 1

    def _spec(self, values: dict) -> dict:
        b = self.base
        spec = {f: jsonable(getattr(b, f)) for f in STUDY_FIELDS}
        # Elements given in [base] (``"psi0[0]" = 0.3``) go into their vector
        # like varied ones; simulate() knows no parameter named ``psi0[0]``.
        params = {k: v for k, v in b.params.items() if not _INDEXED.match(k)}
        indexed = {k: v for k, v in b.params.items() if _INDEXED.match(k)}
        for name, v in values.items():
            if name in STUDY_FIELDS:
                spec[name] = jsonable(v)
            elif _INDEXED.match(name):
                indexed[name] = v
            else:
                params[name] = jsonable(v)
        vectors = {}
        for name, v in indexed.items():
            m = _INDEXED.match(name)
            vec_name = m.group(1)
            if vec_name not in vectors:
                vectors[vec_name] = list(_vector_default(vec_name, b.params, b.psi_s))
            vectors[vec_name][int(m.group(2))] = jsonable(v)
        for name, vec in vectors.items():
            if name == "psi_s":
                spec["psi_s"] = vec
            else:
                params[name] = vec
        if spec["duration"] is None and spec["scenario"] in _SCENARIOS:
            spec["duration"] = _SCENARIOS[spec["scenario"]].duration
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
        run = {}
        if self.case_timeout_s is not None:
            run["timeout"] = self.case_timeout_s
        if self.engine != "fast":
            run["engine"] = self.engine
        if run:
            d["run"] = run
        return d

    def metric_names(self) -> list[str]:
        """Metrics collected per case: the requested ones plus :data:`CONSTRAINT_METRICS`."""
        out = list(self.metrics)
        out += [m for m in CONSTRAINT_METRICS if m not in out]
        return out


def _flatten(d) -> dict:
    """Fold dotted keys: ``{"trajectory": {"radius": x}}`` -> ``{"trajectory.radius": x}``."""
    if not isinstance(d, Mapping):
        raise ParameterError(
            f"expected a table of parameters, got {d!r}", value=d, allowed="a table"
        )
    out = {}
    for k, v in d.items():
        if k in ("trajectory", "plant") and isinstance(v, Mapping):
            for kk, vv in v.items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def _base_from_dict(d: Mapping) -> Base:
    d = _flatten(d)
    fields = {f: d[f] for f in STUDY_FIELDS if f in d}
    params = {k: v for k, v in d.items() if k not in STUDY_FIELDS}
    if "params" in params and isinstance(params["params"], Mapping):
        raise _error("base.params", "put block parameters directly in [base]")
    return Base(**fields, params=params)


def _sample_from_dict(d: Mapping) -> Sample:
    d = dict(d)
    count = d.pop("count", None)
    seed = d.pop("seed", None)
    if count is None:
        raise _error("sample.count", "required (samples per grid point)")
    return Sample(count=count, seed=seed, params=d)


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_RUN_KEYS = ("timeout", "engine")


def _run_table(run: Mapping) -> dict:
    """``[run]``: ``timeout`` (s per case, or None) and ``engine``; no other key."""
    unknown = sorted(set(run) - set(_RUN_KEYS))
    if unknown:
        allowed = ", ".join(_RUN_KEYS)
        raise _error(
            f"run.{unknown[0]}", f"unknown key; allowed: {allowed}", unknown[0], list(_RUN_KEYS)
        )
    return {"case_timeout_s": run.get("timeout"), "engine": run.get("engine", "fast")}


def parse_study(data: Mapping, source: str = "study") -> Study:
    """A :class:`Study` from its TOML/JSON dict.

    Parameters
    ----------
    data : dict
        Top-level keys ``name``, ``description``, ``metrics`` and the tables
        ``base``, ``sweep``, ``sample`` and ``run`` (``timeout``, s per case;
        ``engine``).
    source : str, optional
        Name used in error messages (e.g. the file name).

    Raises
    ------
    ParameterError
        ``"<source>: <key>: <problem>"``, also when ``data`` is not a table.
    """
    if not isinstance(data, Mapping):
        raise ParameterError(
            f"{source}: a study must be a table of {', '.join(_TOP_KEYS)}, "
            f"got {type(data).__name__} {_short(data)}",
            name=source,
            value=data,
            allowed="a table",
        )
    try:
        unknown = sorted(set(data) - set(_TOP_KEYS))
        if unknown:
            raise ParameterError(
                f"unknown key {unknown[0]!r}; allowed: {', '.join(_TOP_KEYS)}",
                name=unknown[0],
                allowed=list(_TOP_KEYS),
            )
        for table in ("base", "sweep", "sample", "run"):
            if table in data and not isinstance(data[table], Mapping):
                raise _error(table, f"must be a table, got {data[table]!r}", data[table])
        base = _base_from_dict(data.get("base", {}))
        sample = _sample_from_dict(data["sample"]) if "sample" in data else None
        return Study(
            name=data.get("name", "study"),
            description=data.get("description", ""),
            base=base,
            sweep=dict(data.get("sweep", {})),
            sample=sample,
            metrics=data.get("metrics", list(DEFAULT_METRICS)),
            **_run_table(data.get("run", {})),
        )
    except (TypeError, ValueError) as exc:
        raise in_context(source, exc) from None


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
    ParameterError
        For a folder, invalid TOML or an invalid study, naming the file and the key.
    """
    path = Path(path)
    if path.exists() and not path.is_file():
        raise ParameterError(
            f"study file {str(path)!r} is not a file (a folder?): give the study's .toml file",
            name="study",
            value=str(path),
        )
    if not path.is_file():
        raise FileNotFoundError(f"study file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ParameterError(f"{path.name}: not a text file", name=path.name) from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path.name}: invalid TOML: {exc}", name=path.name) from None
    data.setdefault("name", path.stem)
    return parse_study(data, source=path.name)
