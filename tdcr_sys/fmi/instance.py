"""One FMU instance of ours opened with FMPy: what FmuPlant and FmuController share.

:class:`FmuInstance` checks and extracts the archive, loads the binary,
instantiates it with a logger that keeps the FMU's messages in ``log``,
turns FMPy's exceptions into :class:`~tdcr_sys.errors.FmuError` quoting
the FMU's own message, and terminates, frees and deletes the extracted
files on :meth:`~FmuInstance.close`.  What an FMU is stepped or evaluated
with (CoSimulation ``doStep``, ModelExchange at exact times) stays with
its wrapper (:mod:`tdcr_sys.fmi.plant`, :mod:`tdcr_sys.fmi.controller`).

.. warning::
   An FMU is a program: opening one loads the ``.so`` inside it and runs its
   native code with the rights of the Python process.  Use only FMUs you
   trust.  The archive is bounded before it is extracted
   (:func:`tdcr_sys.fmi.check.check_archive`).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import itertools
import os
import shutil
import weakref
from pathlib import Path

from tdcr_sys.errors import FmuError, TdcrError
from tdcr_sys.fmi.check import check_archive

__all__ = ["FmuInstance", "read_model_description"]

# FMI status from which a log message explains a failed call (fmi2/fmi3 Error, Fatal)
ERROR_STATUS = 3
WARNING_STATUS = 1  # fmi2Warning, fmi3Warning: the call succeeded, the log says what is off


# FMPy's native logger proxy formats the FMU's printf-style message and passes it
# to ONE process-wide Python logger (the last one registered).  So there is one
# logger here, never freed, that routes each message by the instance's
# componentEnvironment to its sink; messages of instances made with FMPy's
# default callbacks (no environment) are printed, as FMPy's own logger does.
_SINKS: dict[int, object] = {}
_NEXT_ENV = itertools.count(1)


def _route(env, name, status, category, message) -> None:
    sink = _SINKS.get(env or 0)
    if sink is not None:
        sink.append((int(status), message.decode("utf-8", "replace")))
    elif not env:
        from fmpy.fmi1 import printLogMessage

        printLogMessage(env, name, status, category, message)


_ROUTER = None  # the fmi2CallbackLoggerTYPE of _route, made on first use


class _SinkKeeper:
    """Keeps an instance's sink routed while referenced (``env``: its componentEnvironment)."""

    def __init__(self, env: int):
        self.env = env


def collecting_callbacks(sink):
    """FMI 2 callbacks whose logger appends ``(status, message)`` to ``sink``.

    Parameters
    ----------
    sink : collections.deque or list
        Where each message goes, as ``(FMI status, text)``.

    Returns
    -------
    tuple
        The ``fmi2CallbackFunctions`` struct and a keeper object; both must
        stay referenced while the FMU instance lives (the sink is dropped
        with the keeper).
    """
    global _ROUTER
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    if _ROUTER is None:
        _ROUTER = fmi2CallbackLoggerTYPE(_route)
    env = next(_NEXT_ENV)
    _SINKS[env] = sink
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _ROUTER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = env
    # the proxy formats the printf-style message before _route sees it
    addLoggerProxy(ctypes.byref(callbacks))
    keeper = _SinkKeeper(env)
    weakref.finalize(keeper, _SINKS.pop, env, None)
    return callbacks, keeper


def collecting_log_message(sink):
    """FMI 3 ``logMessage`` callback appending ``(status, message)`` to ``sink``.

    FMI 3 messages come formatted, with ``#`` written as ``##`` (``#vr#``
    marks a value reference); the sink gets them with ``#`` restored.

    Parameters
    ----------
    sink : collections.deque or list
        Where each message goes, as ``(FMI status, text)``.

    Returns
    -------
    callable
        ``log(env, status, category, message)`` for FMPy's ``instantiate``.
    """

    def log(env, status, category, message):
        sink.append((int(status), message.decode("utf-8", "replace").replace("##", "#")))

    return log


def read_model_description(path: Path):
    """The model description of the FMU at ``path`` as FMPy reads it.

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.

    Returns
    -------
    fmpy.model_description.ModelDescription
        Its ``modelDescription.xml``.

    Raises
    ------
    FmuError
        If ``path`` is no zip archive or has no readable model description
        (``function="read_model_description"``).
    """
    import fmpy

    try:
        return fmpy.read_model_description(str(path))
    except Exception as exc:  # not a zip archive, no or a broken modelDescription.xml
        raise FmuError(
            f"{path} is not a readable FMU: {exc}",
            function="read_model_description",
            path=str(path),
        ) from exc


def _release(loaded: list, unzip: str) -> None:
    """Terminate and free the loaded FMU binaries and delete the extracted files."""
    for fmu in loaded:
        with contextlib.suppress(Exception):
            fmu.terminate()
        with contextlib.suppress(Exception):
            fmu.freeInstance()
    loaded.clear()
    shutil.rmtree(unzip, ignore_errors=True)


class FmuInstance:
    """An FMU of ours extracted, loaded and instantiated through FMPy, with its log kept.

    A subclass gives its FMU's checks (``_read_description``) and the
    words of its messages (``_what``, ``_closed_name``), then calls
    ``_load`` and ``_instantiate`` in its ``_open``; the instance
    is ``self._fmu``.  A failure while opening closes what was opened.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.

    Attributes
    ----------
    path : Path
        The ``.fmu`` file.
    log : collections.deque of (int, str)
        The FMU's last 200 log messages with their FMI status (3 = fmi2Error,
        fmi3Error).
    fmi3 : bool
        The FMU is an FMI 3.0 FMU.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    FmuError
        If the archive is too large to extract
        (:func:`~tdcr_sys.fmi.check.check_archive`) or its model description
        is unreadable or not the subclass's.

    Notes
    -----
    This runs the FMU's native code: use only FMUs you trust.
    """

    _what = "FMU"  # how an FmuError names the FMU: "FMU step at t = ... failed: ..."
    _closed_name = "FmuInstance"  # "the FmuInstance is closed"
    _catch_any = False  # also wrap non-FMPy exceptions raised inside _fmi_errors

    def __init__(self, path: str | Path):
        import fmpy

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no FMU file at {path}")
        self.path = path
        check_archive(path)
        self._md = self._read_description(path)
        self.fmi3 = self._md.fmiVersion.startswith("3.")
        self._unzip = fmpy.extract(str(path))
        self._closed = False
        # a finalizer, not __del__: it also runs at interpreter exit, before the
        # modules it needs are torn down; it holds the loaded binary, never self
        self._loaded: list = []
        self._release = weakref.finalize(self, _release, self._loaded, self._unzip)
        # keep the FMU's messages (FMPy's default logger only prints them) so that
        # a failing call can say why
        self.log: collections.deque[tuple[int, str]] = collections.deque(maxlen=200)

    @classmethod
    def _read_description(cls, path: Path):
        """The model description of ``path``; a subclass checks it is its FMU."""
        return read_model_description(path)

    def _load(self, fmu_class, identifier: str, instance_name: str, detail: str = "") -> None:
        """Load the binary of ``identifier`` from ``self._unzip`` into ``self._fmu``.

        Parameters
        ----------
        fmu_class : type
            FMPy's ``FMU2Slave``, ``FMU3Slave``, ``FMU2Model`` or ``FMU3Model``.
        identifier : str
            The model identifier (the binary's name).
        instance_name : str
            FMI instance name.
        detail : str, optional
            Said after "cannot load the FMU's binary" when loading fails.
        """
        cwd = os.getcwd()  # FMPy changes into the binary's folder and stays there if loading fails
        try:
            self._fmu = fmu_class(
                guid=self._md.guid,
                unzipDirectory=self._unzip,
                modelIdentifier=identifier,
                instanceName=instance_name,
            )
        except Exception as exc:  # FMPy: a bare Exception, OSError or AttributeError
            raise FmuError(
                f"{self.path}: cannot load the FMU's binary{detail}: {exc}",
                function="load",
                path=str(self.path),
            ) from exc
        finally:
            os.chdir(cwd)
        self._loaded.append(self._fmu)

    def _instantiate(self) -> None:
        """Instantiate ``self._fmu`` with a logger that keeps the messages in ``self.log``."""
        try:
            if self.fmi3:
                # FMI 3: without loggingOn the FMU must not log, not even errors
                self._logger = collecting_log_message(self.log)
                self._fmu.instantiate(loggingOn=True, logMessage=self._logger)
            else:
                self._callbacks, self._logger = collecting_callbacks(self.log)
                self._fmu.instantiate(callbacks=self._callbacks)
        except Exception as exc:  # FMPy only says "Failed to instantiate"; the FMU logged why
            raise FmuError(
                f"{self._what} instantiation failed: {self._last_error(exc)}",
                function="instantiate",
                path=str(self.path),
            ) from exc

    def _last_error(self, exc: BaseException) -> str:
        """The FMU's last error message, or ``exc``'s text if it logged none."""
        errors = [m for status, m in self.log if status >= ERROR_STATUS]
        return errors[-1] if errors else str(exc)

    @contextlib.contextmanager
    def _fmi_errors(self, what: str):
        """Turn FMPy's exceptions into an FmuError ``"<_what> <what> failed: <FMU's message>"``."""
        from fmpy.fmi1 import FMICallException

        try:
            yield
        except FMICallException as exc:
            raise FmuError(
                f"{self._what} {what} failed: {self._last_error(exc)}",
                function=exc.function,
                status=exc.status,
                path=str(self.path),
            ) from exc
        except TdcrError:  # ours (e.g. an unknown parameter name) is clear as it is
            raise
        except Exception as exc:
            if not self._catch_any:
                raise
            raise FmuError(
                f"{self._what} {what} failed: {self._last_error(exc)}", path=str(self.path)
            ) from exc

    def _check_open(self) -> None:
        if self._closed:
            raise FmuError(f"the {self._closed_name} is closed", path=str(self.path))

    def close(self) -> None:
        """Terminate and free the FMU instance and delete its extracted files."""
        if self._closed:
            return
        self._closed = True
        self._release()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
