"""The study folder: the case journal, the result tables, the study file and the folder lock.

A study folder holds

* ``cases.jsonl``: one JSON line per finished case (append-only, flushed
  and fsynced per record), the journal that makes a study resumable; the
  latest record of a case key counts, and a line cut short by a kill is
  ignored;
* ``results.parquet`` and ``results.csv``: one row per finished case
  (parameters, metrics, status, error), rewritten atomically from the
  journal;
* ``study.json``: the study last run there (the form
  :func:`tdcr_sys.study.spec.parse_study` reads);
* ``.study.lock``: an exclusive lock held while a run appends to the
  journal.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable
from pathlib import Path

from tdcr_sys.errors import BusyError
from tdcr_sys.files import atomic_write, jsonable, to_json
from tdcr_sys.study.spec import LIST_METRICS, Case, Study, canonical_json, parse_study
from tdcr_sys.validation import is_number

__all__ = [
    "at_limit",
    "has_value",
    "JOURNAL",
    "RESULTS_PARQUET",
    "RESULTS_CSV",
    "STUDY_JSON",
    "Journal",
    "FolderLock",
    "read_journal",
    "result_rows",
    "write_tables",
    "load_results",
    "write_study_json",
    "load_study_folder",
]

JOURNAL = "cases.jsonl"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
STUDY_JSON = "study.json"
_LOCK = ".study.lock"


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


class Journal:
    """Append-only JSON lines, flushed and fsynced per record (survives a kill).

    Parameters
    ----------
    path : Path
        The journal file (created if missing, appended to otherwise).
    """

    def __init__(self, path: Path):
        self.path = path
        needs_newline = path.exists() and path.stat().st_size > 0 and _last_byte(path) != b"\n"
        self.fh = path.open("a", encoding="utf-8")
        if needs_newline:
            # Close a torn line so the next record starts on its own line.
            self.fh.write("\n")

    def append(self, record: dict) -> None:
        """Write one record as a JSON line and force it to disk.

        Parameters
        ----------
        record : dict
            A case record (see :func:`tdcr_sys.study.runner.run_case`).
        """
        self.fh.write(to_json(record, indent=None) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        """Close the file."""
        self.fh.close()


def _last_byte(path: Path) -> bytes:
    with path.open("rb") as fh:
        fh.seek(-1, os.SEEK_END)
        return fh.read(1)


class FolderLock:
    """Exclusive lock on a study folder: two runs must not append to one journal.

    Parameters
    ----------
    out : Path
        The study folder (must exist).

    Raises
    ------
    BusyError
        On entry, if another process holds the lock.
    """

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
            raise BusyError(
                f"another `study run` is using {str(self.path.parent)!r}; wait for it to finish"
            ) from None
        return self

    def __exit__(self, *exc):
        self.fh.close()


def _cell(v):
    """Table cell of a parameter value: vectors become JSON text."""
    v = jsonable(v)
    if isinstance(v, (list, dict)):
        return to_json(v, indent=None, separators=(",", ":"))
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

    Parameters
    ----------
    study : Study
        The study (parameter and metric columns).
    cases : list of Case
        All cases, in case order.
    latest : dict
        Latest journal record per case key (see :func:`read_journal`).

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
                None if v is None else (v if isinstance(v, str) else to_json(v, indent=None))
                for v in vals
            ]
        elif typ == pa.float64():
            vals = [None if v is None else float(v) for v in vals]
        arrays[col] = pa.array(vals, type=typ)
    return pa.table(arrays) if arrays else pa.table({})


def _csv_text(columns, rows) -> str:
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
    pq_path = atomic_write(out / RESULTS_PARQUET, lambda tmp: pq.write_table(table, tmp))
    csv_path = atomic_write(out / RESULTS_CSV, _csv_text(columns, rows))
    return {"parquet": pq_path, "csv": csv_path}


def load_results(out_dir) -> list[dict]:
    """Rows of ``DIR/results.parquet`` as dicts (one per finished case).

    Parameters
    ----------
    out_dir : str or Path
        A study folder written by :func:`tdcr_sys.study.runner.run_study`.

    Raises
    ------
    FileNotFoundError
        If the folder holds no results table.
    """
    import pyarrow.parquet as pq

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    return pq.read_table(path).to_pylist()


def write_study_json(out: Path, study: Study, log) -> Path:
    """Write ``DIR/study.json`` atomically, noting when it described another study.

    Parameters
    ----------
    out : Path
        The study folder.
    study : Study
        The study being run.
    log : callable
        ``log(str)`` for the note.

    Returns
    -------
    Path
        The file written.
    """
    path = out / STUDY_JSON
    text = to_json(study.to_dict(), indent=2) + "\n"
    if path.exists() and path.read_text(encoding="utf-8") != text:
        log(f"note: {str(path)!r} described another study; cases are matched by their parameters")
    return atomic_write(path, text)


def load_study_folder(out_dir) -> Study:
    """The study last run in a folder (from ``DIR/study.json``).

    Parameters
    ----------
    out_dir : str or Path
        The study's output folder.

    Raises
    ------
    FileNotFoundError
        If the folder holds no ``study.json``.
    """
    path = Path(out_dir) / STUDY_JSON
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    return parse_study(json.loads(path.read_text(encoding="utf-8")), source=STUDY_JSON)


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


def has_value(value) -> bool:
    """Whether a table cell holds a finite number (None, NaN and text do not).

    Parameters
    ----------
    value : object
        One cell of the results table.
    """
    return is_number(value) and math.isfinite(value)
