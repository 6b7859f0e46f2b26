"""Running a study: the case worker, the executors and :func:`run_study`.

:func:`run_study` runs the cases in local worker processes
(:mod:`tdcr_sys.study.pool`; in this process for one worker without a time
limit) or on a Dask distributed cluster, and records each finished case
at once in the folder's journal (see :mod:`tdcr_sys.study.storage`); the
result tables are rewritten from it while the study runs and at its end.
A second run on the same folder skips the cases already done (cases are
matched by their key, :func:`tdcr_sys.study.keys.case_key`).

A case is a result whatever happens to it: one that fails (invalid
parameters, unreachable trajectory, non-finite values), whose worker
process dies (``"worker died: ..."``, on Dask too) or that runs longer than
the time limit per case (``"timed out after S s"``, local workers only) is
recorded as failed with its message, and the others go on.  Failed cases
are not run again unless asked (``retry_failed``).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tdcr_sys.errors import NonFiniteError, ParameterError, SolverError, ToolNotFoundError
from tdcr_sys.files import jsonable
from tdcr_sys.parameters import ENGINES
from tdcr_sys.progress import progress_bar
from tdcr_sys.study.plant_options import plant_kwargs
from tdcr_sys.study.pool import WORKER_DIED, error_text, failure_record, run_local
from tdcr_sys.study.spec import DERIVED_METRICS, LIST_METRICS, STUDY_FIELDS, Study
from tdcr_sys.study.storage import (
    JOURNAL,
    STUDY_JSON,
    Journal,
    read_journal,
    study_lock,
    write_study_json,
    write_tables,
)
from tdcr_sys.validation import check_choice, check_integer, check_number

__all__ = ["run_case", "run_study", "StudyRun"]

# --------------------------------------------------------------------------
# one case (in a worker)


def _simulate_kwargs(spec: dict) -> dict:
    from tdcr_sys.scenarios import get_scenario

    params = dict(spec["params"])
    traj_kw = {
        k.split(".", 1)[1]: params.pop(k) for k in list(params) if k.startswith("trajectory.")
    }
    plant_kw = {k.split(".", 1)[1]: params.pop(k) for k in list(params) if k.startswith("plant.")}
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
            raise ParameterError(
                f"the {spec['scenario']} trajectory has no field(s) {sorted(traj_kw)}",
                name="trajectory",
                value=sorted(traj_kw),
            ) from None
    kind = plant_kw.pop("kind", "cc")
    if kind != "cc":
        plant_kw = plant_kwargs(plant_kw)
        kwargs["plant"] = {"kind": kind, **plant_kw}
    kwargs.update(params)
    return kwargs


def _metric_value(name: str, v):
    """A metric as recorded: a JSON number, or None where the run has none (never settled).

    An inf or NaN is no value of a run that succeeded (the "no NaN escapes"
    guarantee): the case fails, naming the metric.
    """
    v = jsonable(v)
    if isinstance(v, float) and not math.isfinite(v):
        raise NonFiniteError(f"metric {name} is {v}: the run is not finite", value=v)
    return v


def _extract_metrics(metrics: dict, names: list[str]) -> dict:
    out = {}
    for name in names:
        if name not in DERIVED_METRICS and name not in metrics:
            raise ParameterError(
                f"the run has no metric {name!r}: the orientation metrics are those of "
                "task 'pointing' or 'pose', the rod's of plant.kind 'cosserat'",
                name=name,
            )
        v = DERIVED_METRICS[name](metrics) if name in DERIVED_METRICS else metrics[name]
        if isinstance(v, (list, tuple)):
            for i, a in enumerate(v):
                out[f"{name}[{i}]"] = _metric_value(f"{name}[{i}]", a)
        else:
            out[name] = _metric_value(name, v)
    return out


def run_case(payload: dict) -> dict:
    """Run one case; never raises for a failing simulation.

    Parameters
    ----------
    payload : dict
        ``key``, ``spec`` (see :class:`tdcr_sys.study.spec.Case`),
        ``metrics`` (names) and optionally ``engine`` (of
        :func:`~tdcr_sys.simulate.simulate`; default ``"fast"``).

    Returns
    -------
    dict
        ``key``, ``status`` (``"ok"`` or ``"failed"``), ``error``
        (``"Type: message"`` or None), ``metrics`` (name -> value; None
        for a metric the run has no value of, e.g. a settling time that
        never came; an inf or NaN metric fails the case) and ``elapsed_s``
        (whole case, s).
    """
    from tdcr_sys.simulate import simulate

    start = time.perf_counter()
    try:
        kwargs = _simulate_kwargs(payload["spec"])
        # a case is its metrics, computed from every step anyway: keep no copy
        # of the run (2 points), which was a fifth of a compiled case's time
        kwargs.update(engine=payload.get("engine", "fast"), max_points=2)
        result = simulate(**kwargs)
        metrics = _extract_metrics(result.metrics, payload["metrics"])
        status, error = "ok", None
    except Exception as exc:  # a failing case is a result, not a crash
        status, error, metrics = "failed", error_text(exc), {}
    return {
        "key": payload["key"],
        "status": status,
        "error": error,
        "metrics": metrics,
        "elapsed_s": time.perf_counter() - start,
    }


# --------------------------------------------------------------------------
# executors: each yields run_case() records as cases finish


def _run_serial(payloads: list[dict]) -> Iterator[dict]:
    for p in payloads:
        yield run_case(p)


def _dask_client(scheduler):
    """(client, owned): a client of ``scheduler`` (an address or a client), connected."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ToolNotFoundError(
            "--scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout="20s"), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise SolverError(
            f"cannot connect to the Dask scheduler {scheduler!r}: {error_text(exc)}"
        ) from None


def _run_dask(payloads: list[dict], client) -> Iterator[dict]:
    if not payloads:
        return
    from dask.distributed import KilledWorker, as_completed

    futures = client.map(run_case, payloads, pure=False)
    by_key = {f.key: p for f, p in zip(futures, payloads)}
    try:
        for fut in as_completed(futures):
            try:
                rec = fut.result()
            except KilledWorker as exc:
                # The case itself took down the workers it ran on: its result.
                rec = failure_record(by_key[fut.key], f"{WORKER_DIED}: {error_text(exc)}")
            except Exception as exc:
                # run_case() returns every case error, so this is the cluster
                # (lost scheduler, cancelled futures): not a result of the case.
                raise SolverError(
                    f"the Dask cluster failed ({error_text(exc)}); the finished cases are "
                    "kept: run the same command again to resume"
                ) from None
            yield rec
    finally:
        client.cancel(futures)


# --------------------------------------------------------------------------
# a study


@dataclass
class StudyRun:
    """What :func:`run_study` did.

    Parameters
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

    def to_dict(self) -> dict:
        """JSON form (paths as text)."""
        return jsonable(dataclasses.asdict(self))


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


def _pending(
    cases, latest: dict, metric_names, retry_failed: bool, engine: str = "fast"
) -> tuple[list, int]:
    """Payloads of the cases to run (each key once) and the number already done."""
    pending, seen = [], set()
    for c in cases:
        if c.key in seen or _is_done(latest.get(c.key), metric_names, retry_failed):
            continue
        seen.add(c.key)
        payload = {"key": c.key, "spec": c.spec, "metrics": metric_names}
        if engine != "fast":
            payload["engine"] = engine
        pending.append(payload)
    skipped = sum(1 for c in cases if _is_done(latest.get(c.key), metric_names, retry_failed))
    return pending, skipped


def _executor(pending: list[dict], n_workers: int, client, timeout_s, where) -> tuple:
    """The backend's name and the iterator of its records."""
    if client is not None:
        return f"dask({where})", _run_dask(pending, client)
    n = max(1, min(n_workers, len(pending)))
    if n == 1 and timeout_s is None:
        return "serial", _run_serial(pending)
    # A case with a time limit runs in a worker process, which can be stopped.
    return f"processes({n})", run_local(run_case, pending, n, timeout_s)


def _engine(study: Study, engine) -> str:
    """The engine of the cases, checked; the compiled one built (or found) here."""
    engine = check_choice("engine", study.engine if engine is None else engine, ENGINES)
    if engine == "compiled":
        from tdcr_sys.compiled.engine import engine_library

        engine_library()
    return engine


def _settings(workers, scheduler, case_timeout_s, study: Study) -> tuple[int, float | None]:
    """The number of local workers and the time limit per case, checked."""
    n = check_integer("workers", workers if workers is not None else _cpu_count(), lo=1)
    timeout = study.case_timeout_s if case_timeout_s is None else case_timeout_s
    if timeout is not None:
        timeout = check_number("case_timeout_s", timeout, 0.0, lo_open=True, unit="s")
        if scheduler is not None:
            raise ParameterError(
                "a time limit per case needs local workers: a Dask cluster cannot stop a "
                "running case (drop --case-timeout / [run] timeout, or --scheduler)",
                name="case_timeout_s",
                value=timeout,
                allowed="None with a Dask scheduler",
            )
    return n, timeout


def _record(
    execute, out: Path, study: Study, cases, latest: dict, pending, *, bar, log, on_record, flush
) -> tuple[dict, dict]:
    """Journal each record of ``execute`` as it arrives; return the counts and the tables.

    ``latest`` is updated in place; the tables are rewritten at most every
    ``flush`` seconds and once at the end, also when interrupted.
    """
    # The journal keeps each case's parameters, so it stays readable
    # without the study file.
    specs = {p["key"]: p["spec"] for p in pending}
    first_case = {}
    for c in cases:
        first_case.setdefault(c.key, c.index)
    journal = Journal(out / JOURNAL)
    counts = {"ok": 0, "failed": 0}
    last_flush = time.perf_counter()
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
            if time.perf_counter() - last_flush >= flush:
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
    return counts, files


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
    case_timeout_s: float | None = None,
    warn=None,
    engine: str | None = None,
) -> StudyRun:
    """Run (or resume) a study into a folder.

    The options are checked and the Dask scheduler connected before the
    folder is created.  A case that fails (invalid parameters, unreachable
    trajectory, non-finite values), whose worker process dies (``"worker
    died: ..."``) or that runs longer than ``case_timeout_s`` (``"timed out
    after S s"``) is recorded as failed and the others go on.  With one
    local worker and no time limit the cases run in this process, where a
    case that crashes the interpreter ends the run (the recorded cases are
    kept).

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
    case_timeout_s : float, optional
        Time limit of one case, s (default: the study's ``[run] timeout``;
        None there too: no limit).  Needs local workers, not ``scheduler``.
    warn : callable, optional
        ``warn(str)`` for problems that do not stop the run, such as
        skipped invalid journal lines (default: ``log``).
    engine : {"fast", "control", "compiled"}, optional
        What steps each case (default: the study's ``[run] engine``); the
        compiled one is built here first: no compiler fails the run, not each case.

    Returns
    -------
    StudyRun

    Raises
    ------
    ParameterError
        For bad options (``workers``, ``case_timeout_s``).
    BusyError
        If another run is using the folder.
    SolverError
        If a worker process could not start or the Dask cluster failed
        (the recorded cases are kept).
    """
    start = time.perf_counter()
    log = log or (lambda msg: None)
    n_workers, timeout = _settings(workers, scheduler, case_timeout_s, study)
    client, own = _dask_client(scheduler) if scheduler is not None else (None, False)
    try:
        res = _run_in_folder(
            study,
            Path(out_dir),
            dict(
                workers=n_workers,
                client=client,
                timeout=timeout,
                where=scheduler if isinstance(scheduler, str) else "client",
                retry_failed=retry_failed,
                engine=_engine(study, engine),
            ),
            dict(progress=progress, on_record=on_record, flush=flush_interval_s, log=log),
            warn or log,
        )
    finally:
        if own:
            client.close()
    res.wall_time_s = time.perf_counter() - start
    return res


def _run_in_folder(study: Study, out: Path, run: dict, hooks: dict, warn) -> StudyRun:
    """Run the pending cases of ``study`` into ``out`` (see :func:`run_study`)."""
    out.mkdir(parents=True, exist_ok=True)
    cases = study.cases()
    metric_names = study.metric_names()
    log = hooks["log"]
    with study_lock(out):
        latest = read_journal(out, warn=warn)
        write_study_json(out, study, log)
        pending, skipped = _pending(cases, latest, metric_names, run["retry_failed"], run["engine"])
        backend, execute = _executor(
            pending, run["workers"], run["client"], run["timeout"], run["where"]
        )
        log(
            f"study {study.name!r}: {len(cases)} cases; {skipped} already recorded "
            f"(skipped), {len(pending)} to run ({backend})"
        )
        bar = progress_bar(len(pending), hooks["progress"], "case", desc=study.name, leave=True)
        hooks = dict(bar=bar, log=log, on_record=hooks["on_record"], flush=hooks["flush"])
        counts, files = _record(execute, out, study, cases, latest, pending, **hooks)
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
        wall_time_s=0.0,
        files={**files, "journal": out / JOURNAL, "study": out / STUDY_JSON},
    )
