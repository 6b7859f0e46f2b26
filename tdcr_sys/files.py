"""Result files: one atomic writer and one JSON sanitiser for every command.

A result file is written to a temporary file beside its final name,
flushed to disk (``fsync``) and renamed over it, so an interrupted run never
leaves a half-written file that looks complete.  JSON goes through
:func:`jsonable`, which turns numpy arrays and scalars, tuples and paths
into plain JSON types.

A process killed outright (SIGKILL, a crash) cannot remove its temporary
files.  Their names carry the writer's process id, so a later run removes
those of writers that are gone: :class:`FolderLock` in the folder it locks,
:func:`scratch_folder` in the system's temporary folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import tempfile
import time
from pathlib import Path

import numpy as np

from tdcr_sys.errors import BusyError

__all__ = [
    "jsonable",
    "to_json",
    "atomic_write",
    "atomic_write_set",
    "StagedFile",
    "FolderLock",
    "signals_held",
    "scratch_folder",
    "remove_stale",
    "remove_staged",
]

# The temporary files this process made and has not yet placed or removed
# (see remove_staged): a file a SIGTERM strands between its creation and its
# owner's hands is still removed.
_STAGED: set = set()

# A temporary name beside a result: ".<name>.<pid>-<mkstemp's 8 characters>.tmp",
# and the old seal moved aside by atomic_write_set: ".<name>.<pid>.old".
_STALE_NAMES = (
    re.compile(r"^\..+\.(?P<pid>\d+)-[a-z0-9_]{8}\.tmp$"),
    re.compile(r"^\..+\.(?P<pid>\d+)\.old$"),
)
# The same without a process id, as tdcr_sys 0.1.0 wrote them: removed once
# they are older than any run of that version that could still be writing.
_LEGACY_NAMES = (re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$"),)
LEGACY_AGE_S = 3600.0
# The package's folders in the system's temporary folder (see scratch_folder).
SCRATCH_PREFIXES = ("tdcr_fmu_", "tdcr_ssp_", "tdcr_cc_", "tdcr_check_")


def jsonable(value):
    """``value`` with numpy arrays/scalars, tuples and paths turned into JSON types.

    Parameters
    ----------
    value : object
        Nested dicts, lists, tuples, numpy arrays and scalars, paths, plain types.
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        # np.bool_ too: json.dumps would otherwise meet it again and fail
        return value.item()
    if isinstance(value, (tuple, list)):
        return [jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def to_json(value, indent: int | None = 2, **kwargs) -> str:
    """JSON text of ``value`` after :func:`jsonable`.

    Parameters
    ----------
    value : object
        What to serialise.
    indent : int or None, optional
        Indentation (``None``: one line).
    **kwargs
        Passed to :func:`json.dumps` (e.g. ``sort_keys``, ``separators``).
    """
    return json.dumps(jsonable(value), indent=indent, **kwargs)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _mkstemp(path: Path):
    """A new temporary file beside ``path``, with the mode any new file gets: (fd, name)."""
    # the process id in the name tells a later run whether the writer is gone;
    # made and registered with the signals held, so none falls between the two
    with signals_held():
        fd, tmp = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.{os.getpid()}-", suffix=".tmp"
        )
        _STAGED.add(tmp)
    try:
        # mkstemp creates 0600; a result file gets the mode any new file gets
        os.chmod(tmp, 0o666 & ~_umask())
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    return fd, tmp


class StagedFile:
    """A temporary file beside ``path``, written bit by bit, that becomes ``path`` when placed.

    For results written while a run goes on (streamed in chunks): the data
    never sits in memory as a whole.  Give the object as the data of
    :func:`atomic_write_set`, which syncs it and renames it into place with
    the rest of its set.  Until then ``path`` is untouched; :meth:`discard`
    (also on leaving a ``with`` block with an error) removes the temporary
    file.  The file gets the mode any new file gets (``0666`` less the umask).

    Parameters
    ----------
    path : str or Path
        Final file name; its folder must exist.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.tmp = None
        fd, tmp = _mkstemp(self.path)
        try:
            os.close(fd)
        except BaseException:
            # a SIGTERM (turned into an exception) here would leave a file
            # nobody holds: the object is never returned to be discarded
            os.unlink(tmp)
            raise
        self.tmp = tmp

    def discard(self) -> None:
        """Remove the temporary file (nothing happens once it is placed or removed)."""
        if self.tmp is not None and os.path.exists(self.tmp):
            os.unlink(self.tmp)
        _STAGED.discard(self.tmp)
        self.tmp = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is not None:
            self.discard()


def _stage(path: Path, data) -> str:
    """Write ``data`` to a synced temporary file beside ``path``; return its name."""
    if isinstance(data, StagedFile):
        if data.tmp is None:
            raise FileNotFoundError(f"the staged file for {str(path)!r} is gone")
        fd = os.open(data.tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        return data.tmp
    fd, tmp = _mkstemp(path)
    try:
        if callable(data):
            os.close(fd)
            fd = -1
            data(tmp)
            fd = os.open(tmp, os.O_RDONLY)
        else:
            raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
            view = memoryview(raw)
            while view:
                view = view[os.write(fd, view) :]
        os.fsync(fd)
        os.close(fd)
        fd = -1
    except BaseException as exc:
        if fd >= 0:
            os.close(fd)
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # a full disk is reported by the write, which names no file: name ours
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    return tmp


def atomic_write(path, data) -> Path:
    """Write ``data`` to ``path`` atomically: temporary file, fsync, rename.

    The file gets the permissions of any new file (``0666`` less the umask).

    Parameters
    ----------
    path : str or Path
        Final file name; its folder must exist.
    data : str, bytes, callable or StagedFile
        Text (written as UTF-8 with ``\\n`` line ends), bytes, a function
        ``writer(tmp_path)`` that writes the temporary file itself (e.g.
        ``pyarrow.parquet.write_table``), or a :class:`StagedFile` already
        written.

    Returns
    -------
    Path
        ``path``.
    """
    return atomic_write_set({path: data})[0]


def atomic_write_set(files: dict, seal=None, stale=()) -> list[Path]:
    """Write several files so that a reader never sees a mix of old and new ones.

    Every file is first written in full to a synced temporary file beside its
    final name (an interruption there leaves the old files untouched).  Then
    the old ``seal`` file is moved aside, the others are renamed into place,
    and the new seal is renamed last: a folder shows either the old set, or
    the new set, or (after a crash in the instant between the renames) new
    files without a seal, which marks them incomplete.  If nothing new was in
    place yet, an error puts the old seal back.

    Parameters
    ----------
    files : dict
        Final path -> data (as for :func:`atomic_write`), in writing order.
    seal : str or Path, optional
        The one of ``files`` that certifies the others (e.g. ``summary.json``).
    stale : sequence of str or Path, optional
        Files of an old set that the new set does not replace (e.g. a
        ``result.csv`` when the new results are ``result.parquet``): removed
        once the old seal is aside, before the new files are placed.

    Returns
    -------
    list of Path
        The final paths, in the order given.
    """
    paths = [Path(p) for p in files]
    seal = Path(seal) if seal is not None else None
    staged, aside, placed = [], None, 0
    try:
        for path, data in zip(paths, files.values()):
            staged.append(_stage(path, data))
        if seal is not None and seal.exists():
            aside = seal.with_name(f".{seal.name}.{os.getpid()}.old")
            os.replace(seal, aside)
        for old in stale:
            if os.path.exists(old):
                os.unlink(old)
                placed += 1  # the old set is broken now: its seal must not come back
        # the seal goes last (sorted is stable: the others keep their order)
        for i in sorted(range(len(paths)), key=lambda i: paths[i] == seal):
            os.replace(staged[i], paths[i])
            _STAGED.discard(staged[i])
            placed += 1
        if aside is not None:
            os.unlink(aside)
    except BaseException:
        if aside is not None and aside.exists():
            if placed == 0:
                os.replace(aside, seal)  # nothing new is in place: keep the old set
            else:
                os.unlink(aside)
        for tmp in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
        for data in files.values():
            if isinstance(data, StagedFile):
                data.tmp = None
        raise
    for data in files.values():
        if isinstance(data, StagedFile):
            data.tmp = None  # placed: nothing left to discard
    return paths


class FolderLock:
    """Exclusive advisory lock on an output folder, held while a command writes into it.

    Two processes writing the same results would interleave their files; the
    second one is refused at once instead.  The lock is released when the
    holder exits, even if it is killed.  The holder removes the lock file
    before it lets go; a process that opened the file just before checks,
    once it holds the lock, that the name still leads to the file it holds,
    and starts over if not, so two processes never both hold the folder.
    On entry, the holder removes the temporary files that killed writers
    left in the folder (:func:`remove_stale`).

    Parameters
    ----------
    folder : str or Path
        The folder (must exist).
    name : str, optional
        Lock file name inside it.
    holder : str, optional
        What holds the lock, for the message (e.g. ``"tdcr-sys simulate"``).

    Raises
    ------
    BusyError
        On entry, if another process holds the lock.
    """

    def __init__(self, folder, name: str = ".tdcr-sys.lock", holder: str = "tdcr-sys"):
        self.path = Path(folder) / name
        self.holder = holder
        self.fh = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no advisory locks
            self.fh = self.path.open("a")
            return self
        while True:
            fh = self.path.open("a")
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                held = os.fstat(fh.fileno()).st_ino
                try:
                    current = os.stat(self.path).st_ino
                except FileNotFoundError:
                    current = None
            except OSError:
                fh.close()
                raise BusyError(
                    f"another `{self.holder}` is using {str(self.path.parent)!r}; "
                    "wait for it to finish"
                ) from None
            except BaseException:
                fh.close()
                raise
            if held == current:
                break
            fh.close()  # the last holder removed this file: lock the new one
        self.fh = fh
        try:
            remove_stale(self.path.parent)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc):
        try:
            # removed while still held: see the class docstring
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        finally:
            self.fh.close()


def _pid_gone(pid: int) -> bool:
    """Whether no process ``pid`` runs (one of another user counts as running)."""
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except (PermissionError, OverflowError, OSError):
        return False
    return False


def _is_stale(name: str, mtime: float, fresh=_STALE_NAMES, legacy=_LEGACY_NAMES) -> bool:
    for pattern in fresh:
        m = pattern.match(name)
        if m:
            return _pid_gone(int(m.group("pid")))
    return any(p.match(name) for p in legacy) and time.time() - mtime > LEGACY_AGE_S


def remove_stale(folder, fresh=_STALE_NAMES, legacy=_LEGACY_NAMES) -> list[Path]:
    """Remove the package's temporary files in ``folder`` whose writer is gone.

    A name of ``fresh`` carries its writer's process id (group ``pid``) and
    is removed when no such process runs; a name of ``legacy`` (no id) when
    it is older than :data:`LEGACY_AGE_S`.  Only files of these patterns,
    directly in ``folder``, are touched.

    Parameters
    ----------
    folder : str or Path
        The folder (a missing one holds nothing).
    fresh, legacy : sequence of re.Pattern, optional
        The name patterns (default: the atomic writer's ``.<name>.<pid>-*.tmp``
        and ``.<name>.<pid>.old``).

    Returns
    -------
    list of Path
        The files removed.
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for entry in entries:
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            if _is_stale(entry.name, entry.stat(follow_symlinks=False).st_mtime, fresh, legacy):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except FileNotFoundError:
            continue  # removed by another process meanwhile
    return removed


def _scratch_patterns(prefix: str):
    return (
        (re.compile(rf"^{re.escape(prefix)}(?P<pid>\d+)-[a-z0-9_]{{8}}$"),),
        (re.compile(rf"^{re.escape(prefix)}[a-z0-9_]{{8}}$"),),
    )


def _remove_stale_scratch(base: str) -> None:
    """Remove the scratch folders of :data:`SCRATCH_PREFIXES` in ``base`` whose process is gone."""
    try:
        entries = list(os.scandir(base))
    except OSError:
        return
    uid = os.getuid() if hasattr(os, "getuid") else None
    for entry in entries:
        if not entry.name.startswith(SCRATCH_PREFIXES):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if not entry.is_dir(follow_symlinks=False) or (uid is not None and st.st_uid != uid):
                continue
        except OSError:
            continue
        prefix = next(p for p in SCRATCH_PREFIXES if entry.name.startswith(p))
        fresh, legacy = _scratch_patterns(prefix)
        if _is_stale(entry.name, st.st_mtime, fresh, legacy):
            shutil.rmtree(entry.path, ignore_errors=True)


@contextlib.contextmanager
def scratch_folder(prefix: str):
    """A new folder in the system's temporary folder, removed when the block ends.

    Its name is ``<prefix><pid>-<8 characters>``: folders of processes that
    were killed (and so could not remove theirs) are removed here first.

    Parameters
    ----------
    prefix : str
        One of :data:`SCRATCH_PREFIXES`.

    Yields
    ------
    Path
        The folder.
    """
    if prefix not in SCRATCH_PREFIXES:
        from tdcr_sys.errors import ParameterError

        raise ParameterError(
            f"unknown scratch prefix {prefix!r}; known: {SCRATCH_PREFIXES}",
            name="prefix",
            value=prefix,
            allowed=SCRATCH_PREFIXES,
        )
    _remove_stale_scratch(tempfile.gettempdir())
    path = Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-"))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


_HELD = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s)


def remove_staged(folder=None) -> list[str]:
    """Remove the temporary files this process made and left (all, or those in ``folder``).

    What an interrupted command calls last: a temporary file whose owner
    was unwound before it could discard it (a SIGTERM right after the file
    was made) is removed all the same.  Files already placed or removed
    are only forgotten.

    Parameters
    ----------
    folder : str or Path, optional
        Only the files directly in this folder.

    Returns
    -------
    list of str
        The files removed.
    """
    removed = []
    for tmp in sorted(_STAGED):
        if folder is not None and Path(tmp).parent != Path(folder):
            continue
        _STAGED.discard(tmp)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
            removed.append(tmp)
    return removed


@contextlib.contextmanager
def signals_held():
    """Hold SIGINT and SIGTERM while the block runs; one that came is delivered after it.

    For writers of other libraries (Matplotlib's PDF writer) that do not
    survive an exception raised in the middle of their work: the command
    line turns both signals into exceptions, which would otherwise leave the
    writer's own state broken and its clean-up raise a second, unrelated
    error.  Python runs a signal's handler once the signal is unblocked, so
    the interruption comes right after the block, still inside the caller.
    A no-op where threads cannot block signals (Windows).

    Yields
    ------
    None
    """
    if not hasattr(signal, "pthread_sigmask") or not _HELD:
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
