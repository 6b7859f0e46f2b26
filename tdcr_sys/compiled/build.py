"""Build-on-first-use of the package's C code as shared libraries for ctypes.

:func:`shared_library` compiles one translation unit of the repository's
``fmu/`` folder (a file that includes the rest, e.g. ``blocks_api.c``,
``engine.c`` or ``rod.c``) with the plant FMU's flags
(:data:`tdcr_sys.fmi.description.CFLAGS`: C99, ``-O2``, no fused
multiply-add) into a per-user cache and loads it once per process.

The cache file's name carries a SHA-256 of every ``fmu/*.c`` and
``fmu/*.h``, of the compiler's ``--version`` and of the flags: changed
sources or another compiler build a new library, unchanged ones reuse the
old one without running the compiler.  A library is compiled to a
temporary file and renamed into place (``os.replace``), so that two
processes building the same library at once (the workers of a study) both
get a complete one.

The compiler is ``$CC`` if set, else ``gcc``; the cache folder is
``$TDCR_SYS_CACHE`` if set, else ``$XDG_CACHE_HOME/tdcr_sys``, else
``~/.cache/tdcr_sys``.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

from tdcr_sys import csources
from tdcr_sys.errors import BuildError, FmuError, ParameterError, ToolNotFoundError
from tdcr_sys.files import remove_stale
from tdcr_sys.fmi import build as fmi_build
from tdcr_sys.fmi.description import CFLAGS

__all__ = [
    "SOURCE_DIR",
    "DEFAULT_COMPILER",
    "cache_dir",
    "compiler",
    "library_path",
    "build_library",
    "shared_library",
]

# The package's C sources; a module variable so that tests can point it elsewhere.
SOURCE_DIR = csources.SOURCE_DIR
DEFAULT_COMPILER = "gcc"
_LOADED: dict[Path, ctypes.CDLL] = {}
# one build at a time per process (threads); other processes are safe by os.replace
_LOCK = threading.Lock()
# a library being built: ".<name>-<pid>-<8 characters>.so.part"; before the pid
# was in the name: ".<name>-<8 characters>.so.part"
_PART_NAMES = (re.compile(r"^\.[A-Za-z0-9_]+-(?P<pid>\d+)-[a-z0-9_]{8}\.so\.part$"),)
_LEGACY_PART_NAMES = (re.compile(r"^\.[A-Za-z0-9_]+-[a-z0-9_]{8}\.so\.part$"),)


def cache_dir() -> Path:
    """The folder of the built libraries (not created here).

    Returns
    -------
    Path
        ``$TDCR_SYS_CACHE``, else ``$XDG_CACHE_HOME/tdcr_sys``, else
        ``~/.cache/tdcr_sys``.
    """
    own = os.environ.get("TDCR_SYS_CACHE")
    if own:
        return Path(own)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "tdcr_sys"


def compiler() -> str:
    """The C compiler command: ``$CC`` if set (one program), else ``gcc``.

    Returns
    -------
    str
        The command name or path.
    """
    return os.environ.get("CC") or DEFAULT_COMPILER


def _find_compiler(cc: str) -> str:
    exe = shutil.which(cc)
    if exe is None:
        how = (
            "from the CC environment variable"
            if os.environ.get("CC")
            else "the default; set the CC environment variable to choose another, e.g. CC=clang"
        )
        raise ToolNotFoundError(
            f"C compiler {cc!r} ({how}) not found on PATH: the compiled code of tdcr_sys "
            "(engine='compiled', the C blocks) is built from its C sources on first use; "
            "install one (Debian: apt-get install gcc) or point CC at it"
        )
    return exe


@functools.cache
def _compiler_version(exe: str) -> str:
    """``exe --version`` (part of the cache key: another compiler, another library)."""
    try:
        proc = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as exc:
        raise ToolNotFoundError(f"C compiler {exe!r} does not run: {exc}") from None
    return proc.stdout + proc.stderr


def _check_source(source: str, name: str, source_dir: Path) -> None:
    if not name or not all(c.isalnum() or c == "_" for c in name):
        raise ParameterError(
            f"library name must be letters, digits and '_', got {name!r}",
            name="name",
            value=name,
        )
    if Path(source).name != source or not source.endswith(".c"):
        raise ParameterError(
            f"source must be the name of a .c file in fmu/, got {source!r}",
            name="source",
            value=source,
        )
    if not (source_dir / source).is_file():
        raise ParameterError(
            f"no C source {source!r} in {source_dir}",
            name="source",
            value=source,
            allowed=sorted(p.name for p in source_dir.glob("*.c")),
        )


def _digest(source: str, source_dir: Path, version: str) -> str:
    h = hashlib.sha256()
    for part in (source, version, *CFLAGS, *fmi_build.LDLIBS):
        h.update(part.encode())
        h.update(b"\0")
    files = sorted(p for p in source_dir.iterdir() if p.suffix in (".c", ".h") and p.is_file())
    for path in files:
        h.update(path.name.encode())
        h.update(b"\0")
        h.update(_file_digest(path))
        h.update(b"\0")
    return h.hexdigest()


# sha256 of a source file by (path, mtime_ns, size): a run looks its library
# up once, a study once per case, and reading and hashing every file each time
# cost 1-4 ms; an edited file has a new mtime or size, so it is read again
_FILE_DIGESTS: dict[tuple, bytes] = {}


def _file_digest(path: Path) -> bytes:
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    digest = _FILE_DIGESTS.get(key)
    if digest is None:
        digest = _FILE_DIGESTS[key] = hashlib.sha256(path.read_bytes()).digest()
    return digest


def library_path(source: str, name: str) -> Path:
    """Where the library of ``source`` for the current sources and compiler lives.

    Parameters
    ----------
    source : str
        A ``.c`` file of ``fmu/`` that includes the rest (e.g. ``"blocks_api.c"``).
    name : str
        Library name (e.g. ``"tdcr_blocks"``).

    Returns
    -------
    Path
        ``<cache>/<name>-<sha256 prefix>.so`` (it may not exist yet).

    Raises
    ------
    ToolNotFoundError
        If the compiler is not found.
    ParameterError
        If ``source`` is not a C file of the source folder.
    """
    source_dir = Path(SOURCE_DIR)
    _check_source(source, name, source_dir)
    exe = _find_compiler(compiler())
    digest = _digest(source, source_dir, _compiler_version(exe))
    return cache_dir() / f"{name}-{digest[:24]}.so"


def build_library(source: str, name: str) -> Path:
    """Compile ``fmu/<source>`` into the cache unless an up-to-date library is there.

    Parameters
    ----------
    source : str
        A ``.c`` file of ``fmu/`` that includes the rest.
    name : str
        Library name.

    Returns
    -------
    Path
        The library (built now or before).

    Raises
    ------
    ToolNotFoundError
        If the compiler is not found.
    BuildError
        If the sources do not compile (the message has the compiler's first lines).
    """
    target = library_path(source, name)
    if target.is_file():
        return target
    with _LOCK:
        if target.is_file():
            return target
        target.parent.mkdir(parents=True, exist_ok=True)
        # builds of killed processes (their pid is in the name) are never renamed: remove them
        remove_stale(target.parent, _PART_NAMES, _LEGACY_PART_NAMES)
        fd, tmp = tempfile.mkstemp(
            dir=target.parent, prefix=f".{name}-{os.getpid()}-", suffix=".so.part"
        )
        os.close(fd)
        try:
            cc = compiler()
            try:
                fmi_build.compile_sources(
                    SOURCE_DIR, tmp, source_files=(source,), compiler=_find_compiler(cc)
                )
            except FmuError as exc:
                # compile_sources words it for the FMU; say which library, keep the output
                lines = str(exc).splitlines()
                command = lines[1].removeprefix("command: ") if len(lines) > 1 else ""
                output = "\n".join(lines[2:12])
                what = f"exit {exc.status}" if exc.status else "exit 0 and no library written"
                said = f"; its first lines:\n{output}" if output.strip() else " and printed nothing"
                raise BuildError(
                    f"{cc} failed to compile {source} into the {name} library "
                    f"({what}){said}\ncommand: {command}",
                    command=command.split(),
                    status=exc.status,
                ) from None
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return target


def shared_library(source: str, name: str) -> ctypes.CDLL:
    """The shared library of ``fmu/<source>``, built on first use, loaded once per process.

    Parameters
    ----------
    source : str
        A ``.c`` file of ``fmu/`` that includes the rest (``"blocks_api.c"``,
        ``"engine.c"``, ``"rod.c"``).
    name : str
        Library name (``"tdcr_blocks"``, ``"tdcr_engine"``).

    Returns
    -------
    ctypes.CDLL
        The loaded library (the same object on every call for the same sources).

    Raises
    ------
    ToolNotFoundError
        If it has to be built and no C compiler is found (``$CC`` or ``gcc``).
    BuildError
        If the sources do not compile.
    """
    path = build_library(source, name)
    with _LOCK:
        lib = _LOADED.get(path)
        if lib is None:
            lib = ctypes.CDLL(str(path))
            _LOADED[path] = lib
    return lib
