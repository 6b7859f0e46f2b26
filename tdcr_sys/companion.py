"""The companion run of ``tdcr-sys simulate``, on the second core when there is one.

Panel (d) of the paper's figure and ``summary.json`` need a second run with
the other disturbance setting.  It is independent of the main run, so it
runs in a child process while the main run goes on in this one; on a single
core it runs after the main run instead.  Both give the same numbers (the
child runs the same :func:`tdcr_sys.simulate.simulate` on the same inputs).

A plain :class:`multiprocessing.Process` with a pipe, not a pool: the
caller must be able to stop the child at once (an error, Ctrl-C, SIGTERM),
and the child ends by itself when its caller dies (it watches its parent).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time

from tdcr_sys.errors import SolverError, TdcrError

__all__ = ["CompanionRun", "cores"]


def cores() -> int:
    """Cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _block_sigterm():
    """Block SIGTERM in this thread; the mask to restore (None where masks do not exist)."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})


def _restore_mask(mask) -> None:
    if mask is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _watch_parent(parent: int) -> None:
    """End this child when the process that started it is gone (killed, say)."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            os._exit(1)


def plant_of_spec(plant_spec):
    """What ``simulate(plant=...)`` takes for a plant spec (None: the CC plant).

    An FMU's spec ``{"kind": "fmu", "path": file or None, "dt": s}`` gives an
    open FMU block (closed by the caller); any other is passed on as the
    spec (:func:`tdcr_sys.plants.as_plant` builds it for the loop's robot).

    Parameters
    ----------
    plant_spec : dict or None
        ``{"kind": ..., **options}``.
    """
    if plant_spec is None or plant_spec.get("kind") != "fmu":
        return plant_spec
    from tdcr_sys.fmi.plant import fmu_plant_block

    return fmu_plant_block(plant_spec["path"], dt=plant_spec["dt"])


def _run(kwargs, plant_spec):
    from tdcr_sys.simulate import KEEP_POINTS, simulate

    plant = plant_of_spec(plant_spec)
    try:
        return simulate(plant=plant, max_points=KEEP_POINTS, progress=False, **kwargs)
    finally:
        if hasattr(plant, "fmu"):
            # a child process ends with os._exit: no finalizer would delete the FMU's files
            plant.fmu.close()


def _child(conn, kwargs, plant_spec, parent):
    # the caller stops this process; Ctrl-C in a terminal reaches it too
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # SIGTERM was blocked across the fork (see CompanionRun): one sent since
    # then ends this process now, by the default action
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    try:
        message = ("ok", _run(kwargs, plant_spec).to_payload())
    except Exception as exc:  # noqa: BLE001 - sent to the caller, which raises it
        message = ("error", exc)
    try:
        conn.send(message)
    except Exception as exc:  # noqa: BLE001 - an exception that does not pickle
        conn.send(("error", SolverError(f"companion run failed: {exc}")))
    conn.close()


class CompanionRun:
    """A run started now (in a child process) or later (in this one), collected by :meth:`result`.

    Parameters
    ----------
    kwargs : dict
        Arguments of :func:`tdcr_sys.simulate.simulate` (no ``plant``).
    plant_spec : dict, optional
        The plant's spec (:func:`plant_of_spec`; each process builds its
        own), None for the Python plant.
    parallel : bool, optional
        Run in a child process (default: when there is more than one core).
    """

    def __init__(self, kwargs: dict, plant_spec=None, parallel: bool | None = None):
        self.kwargs = dict(kwargs)
        self.plant_spec = plant_spec
        self.parallel = cores() > 1 if parallel is None else bool(parallel)
        self.proc = self.conn = None
        if self.parallel:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            self.conn, child_end = ctx.Pipe(duplex=False)
            self.proc = ctx.Process(
                target=_child,
                args=(child_end, self.kwargs, plant_spec, os.getpid()),
                name="tdcr-sys companion",
                daemon=True,
            )
            # Until _child resets it, a forked child has the caller's SIGTERM
            # handler, which unwinds like Ctrl-C: a SIGTERM from stop() in that
            # window made the child return into the caller's own code (the
            # command line, or a test runner) and carry on as a copy of it.
            # Blocked here, such a signal waits until the child has reset it.
            blocked = _block_sigterm()
            try:
                self.proc.start()
            finally:
                _restore_mask(blocked)
            child_end.close()

    def result(self):
        """The companion's :class:`~tdcr_sys.simulate.SimulationResult` (waits for it).

        Raises
        ------
        TdcrError
            What the run raised (e.g. ``ParameterError``), or ``SolverError``
            if its process died.
        """
        if not self.parallel:
            return _run(self.kwargs, self.plant_spec)
        from tdcr_sys.simulate import SimulationResult

        try:
            kind, data = self.conn.recv()
        except EOFError:
            self.proc.join(5.0)
            raise SolverError(
                f"the companion run's process ended without a result "
                f"(exit code {self.proc.exitcode})"
            ) from None
        finally:
            self.stop()
        if kind == "error":
            if isinstance(data, (TdcrError, OSError)):
                raise data
            raise SolverError(f"companion run failed: {type(data).__name__}: {data}")
        return SimulationResult.from_payload(data, self._system(data["params"]))

    def _system(self, params):
        """The companion's loop, rebuilt here (python-control systems do not pickle).

        With the Python plant: only ``system.robot`` and ``system.params``
        are read from it (figures); an FMU is not loaded a third time.
        """
        from tdcr_sys.loop import closed_loop

        kw = self.kwargs
        dt = kw.get("dt", 1e-3) if kw.get("solver", "fixed") == "fixed" else 0
        extra = {
            k: v
            for k, v in kw.items()
            if k not in ("scenario", "disturbance", "dt", "duration", "solver", "psi_s")
            and k not in ("trajectory", "robot", "engine")
        }
        return closed_loop(
            kw.get("scenario", "circle"),
            params["disturbance"],
            dt=dt,
            robot=kw.get("robot"),
            trajectory=kw.get("trajectory"),
            **extra,
        )

    def stop(self) -> None:
        """End the child process if it still runs (nothing happens in serial mode)."""
        if self.proc is None:
            return
        if self.proc.is_alive():
            self.proc.terminate()
        self.proc.join(5.0)
        if self.proc.is_alive():  # pragma: no cover - a child that ignores SIGTERM
            self.proc.kill()
            self.proc.join()
        self.conn.close()
        self.proc = None
