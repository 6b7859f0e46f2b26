"""The study folder: the case journal, the result tables, the study file and the folder lock.

A study folder holds

* ``cases.jsonl``: one JSON line per finished case (append-only, flushed
  and fsynced per record), the journal that makes a study resumable; the
  latest record of a case key counts.  A last line cut short by a kill
  (no newline at its end) is dropped silently; any other line that is not
  a valid record (not UTF-8, not JSON, a key that is not text, metrics
  that are not a table of numbers, ...) is skipped with a warning naming
  the file and the line, and its case counts as not run (it runs again);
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

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import FolderLock, atomic_write, jsonable, to_json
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
    "study_lock",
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


_STATUSES = ("ok", "failed")


def _finite_number(v) -> bool:
    return v is None or (is_number(v) and math.isfinite(v))


def _record_problem(rec) -> str | None:
    """What is wrong with a journal record, or None for a valid one."""
    if not isinstance(rec, dict):
        return f"a record is a JSON object, got {type(rec).__name__}"
    if not isinstance(rec.get("key"), str) or not rec["key"]:
        return f"'key' must be text, got {rec.get('key')!r}"
    if rec.get("status") not in _STATUSES:
        return f"'status' must be 'ok' or 'failed', got {rec.get('status')!r}"
    if not isinstance(rec.get("error", None), (str, type(None))):
        return f"'error' must be text or null, got {rec['error']!r}"
    metrics = rec.get("metrics", {})
    if not isinstance(metrics, dict):
        return f"'metrics' must be an object, got {metrics!r}"
    bad = [k for k, v in metrics.items() if not _finite_number(v)]
    if bad:
        return f"metric {bad[0]!r} must be a finite number or null, got {metrics[bad[0]]!r}"
    if not _finite_number(rec.get("elapsed_s")):
        return f"'elapsed_s' must be a finite number or null, got {rec['elapsed_s']!r}"
    if not isinstance(rec.get("spec", {}), dict):
        return f"'spec' must be an object, got {rec['spec']!r}"
    return None


def _parse_line(raw: bytes):
    """(record, problem) of one journal line."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return None, f"not UTF-8 text (byte {exc.start + 1})"
    try:
        rec = json.loads(text)
    except ValueError as exc:  # JSONDecodeError, or a number too long to read
        return None, f"not JSON ({exc})"
    return rec, _record_problem(rec)


def read_journal(out_dir, warn=None) -> dict:
    """Latest record per case key from ``DIR/cases.jsonl``.

    A last line without its newline (cut short by a kill) is dropped; any
    other invalid line is skipped and reported (see the module docstring).

    Parameters
    ----------
    out_dir : str or Path
        The study's output folder.
    warn : callable, optional
        ``warn(str)`` once per skipped line, ``"FILE:LINE: ..."`` (default:
        silent).
    """
    path = Path(out_dir) / JOURNAL
    latest = {}
    if not path.exists():
        return latest
    data = path.read_bytes()
    lines = data.split(b"\n")
    if lines and lines[-1].strip() and _parse_line(lines[-1])[1] is not None:
        lines[-1] = b""  # a record cut short by a kill: that case was not finished
    for lineno, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        rec, problem = _parse_line(raw)
        if problem is not None:
            if warn is not None:
                warn(
                    f"{path}:{lineno}: skipped an invalid journal line ({problem}); "
                    "its case runs again"
                )
            continue
        latest[rec["key"]] = rec
    return latest


class Journal:
    """Append-only JSON lines, flushed and fsynced per record (survives a kill).

    A last line without its newline is a record cut short by a kill: it is
    cut off before the first new record (a complete record there only gets
    its newline), so it is not left as a bad line amid the others.

    Parameters
    ----------
    path : Path
        The journal file (created if missing, appended to otherwise).
    """

    def __init__(self, path: Path):
        self.path = path
        _close_last_line(path)
        self.fh = path.open("a", encoding="utf-8")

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


def _close_last_line(path: Path) -> None:
    """End the file on a newline: keep a complete last record, drop a torn one."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with path.open("r+b") as fh:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(max(0, size - (1 << 20)))
        tail = fh.read()
        if tail.endswith(b"\n"):
            return
        cut = tail.rfind(b"\n") + 1
        if (cut == 0 and size > len(tail)) or _parse_line(tail[cut:])[1] is None:
            # A complete record, or a last line over 1 MiB (no record of
            # ours; it is reported when read): only end it.
            fh.write(b"\n")
        else:
            fh.truncate(size - len(tail) + cut)
        fh.flush()
        os.fsync(fh.fileno())


def study_lock(out: Path) -> FolderLock:
    """The exclusive lock of a study folder: two runs must not append to one journal.

    Parameters
    ----------
    out : Path
        The study folder (must exist).
    """
    return FolderLock(out, _LOCK, holder="study run")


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
                # as result.csv: 12 digits, so that a settling time of 694 steps of 1 ms
                # reads 0.694, not its binary neighbour 0.6940000000000001
                out.append(f"{v:.12g}")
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
    ParameterError
        If the table is not a Parquet file.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    try:
        return pq.read_table(path).to_pylist()
    except pa.ArrowException as exc:
        raise ParameterError(
            f"{str(path)!r} is not a readable Parquet table ({exc}); run `tdcr-sys study run` "
            "again to rewrite it from the journal",
            name=RESULTS_PARQUET,
            value=str(path),
        ) from None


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
    ParameterError
        If ``study.json`` is not UTF-8 JSON text of a study, naming the file.
    """
    path = Path(out_dir) / STUDY_JSON
    if not path.is_file():
        raise FileNotFoundError(f"{str(path)!r} does not exist; run `tdcr-sys study run` first")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:  # UnicodeDecodeError, JSONDecodeError
        raise ParameterError(
            f"{str(path)!r} is not a study file ({_one_line(exc)}); run `tdcr-sys study run` "
            "again to rewrite it",
            name=STUDY_JSON,
            value=str(path),
        ) from None
    return parse_study(data, source=str(path))


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())[:200]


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
