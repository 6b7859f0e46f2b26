"""Design-space studies: parameter sweeps and Monte Carlo over the closed loop.

A study (:class:`Study`, read from TOML by :func:`load_study`) is a base run
of :func:`tdcr_sys.simulate.simulate`, parameters to sweep and to sample,
and the metrics to collect; :func:`run_study` runs its cases into a
resumable folder and :func:`report` draws figures and a best/worst table
from it.

Modules: :mod:`~tdcr_sys.study.spec` (the study file and its cases),
:mod:`~tdcr_sys.study.keys` (the key of a case),
:mod:`~tdcr_sys.study.sampling` (sweep ranges and distributions),
:mod:`~tdcr_sys.study.runner` (executors, :func:`run_study`),
:mod:`~tdcr_sys.study.pool` (local worker processes),
:mod:`~tdcr_sys.study.storage` (journal, result tables, folder lock) and
:mod:`~tdcr_sys.study.report`.

Rules a user can count on:

* limits: at most :data:`MAX_CASES` (1 000 000) cases per study and
  :data:`MAX_SWEEP_VALUES` (100 000) values per swept parameter (also
  ``sample.count`` <= :data:`MAX_CASES`), counted from the study before
  any value or case is made;
* every case is a result: one that fails, whose worker process dies
  (``"worker died: ..."``, locally as on Dask) or that runs longer than the
  time limit per case (``[run] timeout`` in the study file or
  ``case_timeout_s``; ``"timed out after S s"``) is recorded as failed and
  the others go on;
* ``0.0`` and ``-0.0`` (and ``30`` and ``30.0``) give the same case key;
* local workers end with the caller, also when it is killed;
* invalid journal lines are skipped with a warning naming the file and the
  line, and their cases run again.
"""

from tdcr_sys.study.report import Report, report
from tdcr_sys.study.runner import StudyRun, run_case, run_study
from tdcr_sys.study.sampling import (
    MAX_SWEEP_VALUES,
    Choice,
    Distribution,
    Integers,
    LogUniform,
    Normal,
    Uniform,
    parse_distribution,
    parse_sweep_values,
)
from tdcr_sys.study.spec import (
    CONSTRAINT_METRICS,
    DEFAULT_METRICS,
    LIST_METRICS,
    MAX_CASES,
    METRIC_KEYS,
    TIMING_COLUMNS,
    Base,
    Case,
    Sample,
    Study,
    canonical_json,
    case_key,
    load_study,
    parse_study,
)
from tdcr_sys.study.storage import (
    JOURNAL,
    RESULTS_CSV,
    RESULTS_PARQUET,
    STUDY_JSON,
    at_limit,
    load_results,
    load_study_folder,
    read_journal,
    write_tables,
)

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
    "canonical_json",
    "load_results",
    "load_study_folder",
    "parse_sweep_values",
    "parse_distribution",
    "read_journal",
    "write_tables",
    "at_limit",
    "report",
    "Report",
    "METRIC_KEYS",
    "LIST_METRICS",
    "DEFAULT_METRICS",
    "CONSTRAINT_METRICS",
    "TIMING_COLUMNS",
    "JOURNAL",
    "RESULTS_PARQUET",
    "RESULTS_CSV",
    "STUDY_JSON",
    "MAX_CASES",
    "MAX_SWEEP_VALUES",
]
