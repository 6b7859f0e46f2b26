"""Local worker processes of a study: one case at a time per worker, each one watched.

:func:`run_local` starts the worker processes itself (it is not a
``ProcessPoolExecutor``), so it knows which case each worker runs:

* a case whose worker dies (killed, out of memory, a crash in compiled
  code) is recorded as failed, ``"worker died: ..."``; a new worker takes
  the place of the dead one and the other cases go on;
* a case that runs longer than its time limit is stopped (its worker is
  killed and replaced) and recorded as failed, ``"timed out after S s"``;
* a worker that dies before it could take a case (it could not start) stops
  the study with :class:`~tdcr_sys.errors.SolverError`: that is no result
  of a case;
* the workers end with the caller.  When the generator is closed or an
  exception (Ctrl-C, or SIGTERM turned into one by the command line)
  passes through it, it kills them.  When the caller is killed outright
  (SIGKILL), each worker sees the end of a pipe that only the caller held
  open and exits at once, so no worker, fork server or resource tracker is
  left holding the caller's stdout and stderr.

Workers ignore SIGINT (Ctrl-C reaches the whole process group): the caller
decides what an interrupt means, and stops them.
"""

from __future__ import annotations

import os
import pickle
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from tdcr_sys.errors import SolverError

__all__ = ["run_local", "failure_record", "error_text", "WORKER_DIED", "TIMED_OUT"]

# Start of the error text of a case whose worker died, and of one that ran too long.
WORKER_DIED = "worker died"
TIMED_OUT = "timed out"
_READY = "ready"  # a worker's first message: it started and takes cases


def error_text(exc: BaseException) -> str:
    """``"Type: message"`` of an exception on one line, at most 1000 characters.

    Parameters
    ----------
    exc : BaseException
        The error.
    """
    msg = " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    text = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
    return text if len(text) <= 1000 else text[:997] + "..."


def failure_record(payload: dict, error: str, elapsed_s: float | None = None) -> dict:
    """The record of a case that gave no result of its own (see :func:`run_local`).

    Parameters
    ----------
    payload : dict
        The case's payload (its ``key`` is used).
    error : str
        The error text.
    elapsed_s : float, optional
        Time the case ran, s (None: unknown).
    """
    return {
        "key": payload["key"],
        "status": "failed",
        "error": error,
        "metrics": {},
        "elapsed_s": elapsed_s,
    }


def _mp_context():
    import multiprocessing as mp

    try:
        ctx = mp.get_context("forkserver")
    except ValueError:  # pragma: no cover - no forkserver (Windows)
        return mp.get_context("spawn")
    # Workers fork from a server process that has imported the runner and the
    # simulation (a new worker starts warm, so a time limit counts the case,
    # not imports), and not from this process, which may hold threads (tqdm,
    # dask) that fork() must not copy.
    ctx.set_forkserver_preload(["tdcr_sys.study.runner", "tdcr_sys.simulate"])
    return ctx


# --------------------------------------------------------------------------
# the worker process


def _exit_with_caller(alive) -> None:
    """Exit this worker as soon as the caller is gone (its end of ``alive`` closes)."""
    try:
        alive.recv()  # the caller never sends: this returns at end of file
    except (EOFError, OSError):
        pass
    os._exit(1)


def _worker(fn: Callable, conn, alive) -> None:
    """Worker main: ``fn(payload)`` for each payload received, the record sent back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_caller, args=(alive,), daemon=True).start()
    try:
        conn.send(_READY)
        while True:
            payload = conn.recv()
            if payload is None:
                return
            try:
                rec = fn(payload)
            except Exception as exc:  # fn should return its errors; a raise is one too
                rec = failure_record(payload, error_text(exc))
            try:
                conn.send(rec)
            except (pickle.PicklingError, TypeError, AttributeError) as exc:
                conn.send(failure_record(payload, error_text(exc)))
    except (EOFError, OSError):
        return  # the caller closed the pipe or is gone


# --------------------------------------------------------------------------
# the caller's side


@dataclass
class _Slot:
    """One worker process and the case it runs."""

    process: object
    conn: object
    ready: bool = False
    payload: dict | None = None
    started: float = 0.0
    dead: bool = False


def _start(ctx, fn, alive) -> _Slot:
    mine, theirs = ctx.Pipe()
    proc = ctx.Process(
        target=_worker, args=(fn, theirs, alive), daemon=True, name="tdcr-study-worker"
    )
    proc.start()
    theirs.close()
    return _Slot(proc, mine)


def _death(exitcode) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            how = f"killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            how = f"killed by signal {-exitcode}"
    else:
        how = f"exit status {exitcode}"
    return (
        f"{WORKER_DIED}: {how} while running this case (out of memory, a crash in compiled "
        "code, or killed from outside)"
    )


def _give(slot: _Slot, payload: dict, data: bytes) -> bool:
    """Send a pickled payload to a worker; False if the worker is gone."""
    try:
        slot.conn.send_bytes(data)
    except OSError:
        slot.dead = True
        return False
    slot.payload, slot.started = payload, time.monotonic()
    return True


def _collect(slot: _Slot, ready: list, timeout_s: float | None) -> dict | None:
    """The record of a busy worker's case if it has one now (result, death or timeout)."""
    if slot.conn in ready or slot.process.sentinel in ready:
        try:
            while slot.conn.poll():
                msg = slot.conn.recv()
                if msg == _READY:
                    slot.ready = True
                    slot.started = time.monotonic()  # the case starts now
                    continue
                slot.payload = None
                return msg
        except (EOFError, OSError, pickle.UnpicklingError):
            pass
        if slot.process.is_alive():
            return None
        slot.process.join()
        slot.dead = True
        if not slot.ready:
            raise SolverError(
                f"a study worker process could not start (exit status {slot.process.exitcode}); "
                "call run_study() under `if __name__ == '__main__':` in a script file, or use "
                "workers=1; the finished cases are kept: run the same command again to resume"
            )
        return failure_record(slot.payload, _death(slot.process.exitcode))
    elapsed = time.monotonic() - slot.started
    if timeout_s is not None and elapsed >= timeout_s:
        slot.process.kill()
        slot.process.join()
        slot.dead = True
        return failure_record(slot.payload, f"{TIMED_OUT} after {timeout_s:g} s", elapsed)
    return None


def _wait_time(busy: list, timeout_s: float | None) -> float | None:
    if timeout_s is None:
        return None
    return max(0.0, min(s.started for s in busy) + timeout_s - time.monotonic())


def _stop(slots: list) -> None:
    """End every worker: SIGTERM, then SIGKILL for one still there after 5 s."""
    for s in slots:
        s.conn.close()
        if s.process.is_alive():
            s.process.terminate()
    deadline = time.monotonic() + 5.0
    for s in slots:
        s.process.join(max(0.0, deadline - time.monotonic()))
        if s.process.is_alive():
            s.process.kill()
            s.process.join()


def run_local(
    fn: Callable, payloads: list, workers: int, timeout_s: float | None = None
) -> Iterator[dict]:
    """Run ``fn(payload)`` for every payload in local worker processes; yield the records.

    Records come as cases finish (see the module docstring for the cases
    that give no result of their own).

    Parameters
    ----------
    fn : callable
        Module-level function ``fn(payload) -> record`` (pickled by name).
    payloads : list of dict
        The cases, each with a ``key``.
    workers : int
        Worker processes (at most one per payload).
    timeout_s : float, optional
        Time limit of one case, s (None: no limit).

    Raises
    ------
    SolverError
        If a worker process could not start.
    """
    from multiprocessing.connection import wait
    from multiprocessing.reduction import ForkingPickler

    ctx = _mp_context()
    alive_r, alive_w = ctx.Pipe(duplex=False)
    todo = deque(payloads)
    slots = []
    try:
        slots = [_start(ctx, fn, alive_r) for _ in range(min(workers, len(todo)))]
        while todo or any(s.payload is not None for s in slots):
            for i, s in enumerate(slots):
                if s.dead and todo:
                    slots[i] = s = _start(ctx, fn, alive_r)
                while s.payload is None and not s.dead and todo:
                    payload = todo.popleft()
                    try:
                        data = bytes(ForkingPickler.dumps(payload))
                    except Exception as exc:  # a payload that cannot be pickled
                        yield failure_record(payload, error_text(exc))
                        continue
                    if not _give(s, payload, data):
                        todo.appendleft(payload)  # the idle worker was gone: a new one runs it
            busy = [s for s in slots if s.payload is not None]
            if not busy:
                continue
            ready = wait(
                [s.conn for s in busy] + [s.process.sentinel for s in busy],
                timeout=_wait_time(busy, timeout_s),
            )
            for s in busy:
                rec = _collect(s, ready, timeout_s)
                if rec is not None:
                    s.payload = None
                    yield rec
    finally:
        _stop(slots)
        alive_w.close()
        alive_r.close()
