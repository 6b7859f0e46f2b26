"""Running a study: the case worker, the executors and :func:`run_study`.

:func:`run_study` runs the cases in local processes (or serially for one
worker) or on a Dask distributed cluster, and records each finished case
at once in the folder's journal (see :mod:`tdcr_sys.study.storage`); the
result tables are rewritten from it while the study runs and at its end.
A second run on the same folder skips the cases already done (cases are
matched by their key, :func:`tdcr_sys.study.spec.case_key`).  A failing
case (invalid parameters, unreachable trajectory, non-finite values) is
recorded as failed with its message and does not stop the others.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tdcr_sys.errors import ParameterError, SolverError, ToolNotFoundError
from tdcr_sys.files import jsonable
from tdcr_sys.progress import progress_bar
from tdcr_sys.study.spec import DERIVED_METRICS, LIST_METRICS, STUDY_FIELDS, Study
from tdcr_sys.study.storage import (
    JOURNAL,
    STUDY_JSON,
    FolderLock,
    Journal,
    read_journal,
    write_study_json,
    write_tables,
)
from tdcr_sys.validation import check_integer

__all__ = ["run_case", "run_study", "StudyRun"]

# --------------------------------------------------------------------------
# one case (in a worker)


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
            raise ParameterError(
                f"the {spec['scenario']} trajectory has no field(s) {sorted(traj_kw)}",
                name="trajectory",
                value=sorted(traj_kw),
            ) from None
    kwargs.update(params)
    return kwargs


def _extract_metrics(metrics: dict, names: list[str]) -> dict:
    out = {}
    for name in names:
        v = DERIVED_METRICS[name](metrics) if name in DERIVED_METRICS else metrics[name]
        if isinstance(v, (list, tuple)):
            for i, a in enumerate(v):
                out[f"{name}[{i}]"] = jsonable(a)
        else:
            out[name] = jsonable(v)
    return out


def run_case(payload: dict) -> dict:
    """Run one case; never raises for a failing simulation.

    Parameters
    ----------
    payload : dict
        ``key``, ``spec`` (see :class:`tdcr_sys.study.spec.Case`) and
        ``metrics`` (names).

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
    # Workers fork from a server process that has imported this module,
    # and not from this process, which may hold threads (tqdm, dask) that
    # fork() must not copy.
    ctx.set_forkserver_preload([__name__])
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
        raise SolverError(
            "a worker process died (killed, out of memory, or it could not import the main "
            "script: call run_study() under `if __name__ == '__main__':` in a script file, or "
            "use workers=1); the finished cases are kept: run the same command again to resume"
        ) from None
    finally:
        for fut in futures:
            fut.cancel()
        ex.shutdown(wait=True, cancel_futures=True)


def _dask_client(scheduler):
    """(client, owned): a client of ``scheduler`` (an address or a client)."""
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
            f"cannot connect to the Dask scheduler {scheduler!r}: {_error_text(exc)}"
        ) from None


def _run_dask(payloads: list[dict], scheduler) -> Iterator[dict]:
    if not payloads:
        return
    client, own = _dask_client(scheduler)
    from dask.distributed import KilledWorker, as_completed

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
                raise SolverError(
                    f"the Dask cluster failed ({_error_text(exc)}); the finished cases are "
                    "kept: run the same command again to resume"
                ) from None
            yield rec
    finally:
        client.cancel(futures)
        if own:
            client.close()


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


def _pending(cases, latest: dict, metric_names, retry_failed: bool) -> tuple[list, int]:
    """Payloads of the cases to run (each key once) and the number already done."""
    pending, seen = [], set()
    for c in cases:
        if c.key in seen or _is_done(latest.get(c.key), metric_names, retry_failed):
            continue
        seen.add(c.key)
        pending.append({"key": c.key, "spec": c.spec, "metrics": metric_names})
    skipped = sum(1 for c in cases if _is_done(latest.get(c.key), metric_names, retry_failed))
    return pending, skipped


def _executor(pending: list[dict], workers, scheduler) -> tuple[str, Iterator[dict]]:
    """The backend's name and the iterator of its records."""
    if scheduler is not None:
        backend = f"dask({scheduler if isinstance(scheduler, str) else 'client'})"
        return backend, _run_dask(pending, scheduler)
    n = workers if workers is not None else _cpu_count()
    n = check_integer("workers", n, lo=1)
    n = max(1, min(n, len(pending)))
    if n == 1:
        return "serial", _run_serial(pending)
    return f"processes({n})", _run_pool(pending, n)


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

    Raises
    ------
    BusyError
        If another run is using the folder.
    SolverError
        If a worker process or the Dask cluster failed (the recorded cases
        are kept).
    """
    start = time.perf_counter()
    log = log or (lambda msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = study.cases()
    metric_names = study.metric_names()
    with FolderLock(out):
        latest = read_journal(out)
        write_study_json(out, study, log)
        pending, skipped = _pending(cases, latest, metric_names, retry_failed)
        backend, execute = _executor(pending, workers, scheduler)
        log(
            f"study {study.name!r}: {len(cases)} cases; {skipped} already recorded "
            f"(skipped), {len(pending)} to run ({backend})"
        )
        bar = progress_bar(len(pending), progress, "case", desc=study.name, leave=True)
        hooks = dict(bar=bar, log=log, on_record=on_record, flush=flush_interval_s)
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
        wall_time_s=time.perf_counter() - start,
        files={**files, "journal": out / JOURNAL, "study": out / STUDY_JSON},
    )
