"""Result files: one atomic writer and one JSON sanitiser for every command.

A result file is written to a temporary file beside its final name,
flushed to disk (``fsync``) and renamed over it, so an interrupted run never
leaves a half-written file that looks complete.  JSON goes through
:func:`jsonable`, which turns numpy arrays and scalars, tuples and paths
into plain JSON types.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["jsonable", "to_json", "atomic_write"]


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


def atomic_write(path, data) -> Path:
    """Write ``data`` to ``path`` atomically: temporary file, fsync, rename.

    The file gets the permissions of any new file (``0666`` less the umask).

    Parameters
    ----------
    path : str or Path
        Final file name; its folder must exist.
    data : str, bytes or callable
        Text (written as UTF-8 with ``\\n`` line ends), bytes, or a function
        ``writer(tmp_path)`` that writes the temporary file itself (e.g.
        ``pyarrow.parquet.write_table``).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp creates 0600; a result file gets the mode any new file gets
        os.chmod(tmp, 0o666 & ~_umask())
        if callable(data):
            os.close(fd)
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
        os.replace(tmp, path)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
