"""Result files of a run: the result file (CSV or Parquet) and ``summary.json``, sealed.

:func:`write_results` places a result file streamed during the run (or
writes one from a run held in memory, in chunks) together with
``summary.json``, which records the file's name, rows, SHA-256 and size and
is written last: the pair's seal (see :func:`tdcr_sys.files.atomic_write_set`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tdcr_sys.errors import ParameterError, ResultsExistError
from tdcr_sys.files import atomic_write_set, to_json
from tdcr_sys.recording import CHUNK_STEPS, RESULT_FORMATS, ResultStream
from tdcr_sys.validation import check_choice

__all__ = ["write_results", "summary_dict", "result_file_names"]


def result_file_names() -> list[str]:
    """Names of every result file a run may write (its results in each format, its seal)."""
    return [f"result.{fmt}" for fmt in RESULT_FORMATS] + ["summary.json"]


def summary_dict(result, result_file: dict, companion=None) -> dict:
    """The content of ``summary.json``: each metric once, the companion's, the file's seal.

    Parameters
    ----------
    result : tdcr_sys.simulate.SimulationResult
        The run.
    result_file : dict
        What :meth:`tdcr_sys.recording.ResultStream.close` returned.
    companion : tdcr_sys.simulate.SimulationResult, optional
        The run with the other disturbance setting.

    Returns
    -------
    dict
        ``name``, ``params``, the metrics (top level, as
        ``result.metrics``), ``companion`` (``name``, ``disturbance``,
        ``metrics``; None without one) and ``result_file`` (``file``,
        ``format``, ``record_every``, ``rows``, ``sha256``, ``bytes``).
    """
    summary = {"name": result.name, "params": result.params, **result.metrics}
    summary["companion"] = (
        None
        if companion is None
        else {
            "name": companion.name,
            "disturbance": companion.params.get("disturbance"),
            "metrics": companion.metrics,
        }
    )
    summary["result_file"] = result_file
    return summary


def write_results(
    result,
    out_dir,
    force: bool = False,
    *,
    fmt: str = "csv",
    record_every: int = 1,
    companion=None,
    stream=None,
) -> dict:
    """Write the result file and ``summary.json`` atomically into ``out_dir``, as a pair.

    The result file (``result.csv`` or ``result.parquet``) is the run's
    ``stream`` if it was streamed to disk during the run, else written now
    from the result in chunks.  Both files are complete temporary files
    first; then the old ``summary.json`` (the pair's seal, which records the
    SHA-256 and size of the result file it describes) is moved aside, the
    result file of the other format (an older run's) removed, the new result
    file renamed into place and the new ``summary.json`` last (see
    :func:`tdcr_sys.files.atomic_write_set`).  So whatever happens (an
    error, SIGKILL), a folder never shows one run's result file beside
    another run's ``summary.json``; a result file without a ``summary.json``
    is an incomplete run.

    Parameters
    ----------
    result : tdcr_sys.simulate.SimulationResult
        The run.
    out_dir : str or Path
        Output folder (created if missing).
    force : bool, optional
        Overwrite existing results in ``out_dir``.
    fmt : {"csv", "parquet"}, optional
        Format of the result file written from ``result`` (without ``stream``).
    record_every : int, optional
        Write the steps ``0, N, 2N, ...`` only (>= 1; without ``stream``).
    companion : tdcr_sys.simulate.SimulationResult, optional
        The run with the other disturbance setting: its metrics go into
        ``summary.json``.
    stream : tdcr_sys.recording.ResultStream, optional
        The result file streamed during the run (``simulate(stream=...)``),
        in ``out_dir``.

    Returns
    -------
    dict
        Paths written: ``"results"`` (and ``"csv"`` or ``"parquet"``), ``"json"``.
    """
    out = Path(out_dir)
    json_path = out / "summary.json"
    if not force:
        existing = [n for n in result_file_names() if (out / n).exists()]
        if existing:
            raise ResultsExistError(
                f"output folder {str(out)!r} already holds results ({', '.join(existing)}); "
                "use --force to overwrite"
            )
    out.mkdir(parents=True, exist_ok=True)
    if stream is None:
        stream = _stream_from_memory(result, out, fmt, record_every)
    try:
        if stream.path.parent.resolve() != out.resolve():
            raise ParameterError(
                f"the streamed result file {str(stream.path)!r} is not in {str(out)!r}"
            )
        info = stream.close()
        summary = summary_dict(result, info, companion)
        stale = [out / n for n in result_file_names()[:-1] if n != stream.path.name]
        atomic_write_set(
            {stream.path: stream.staged, json_path: to_json(summary) + "\n"},
            seal=json_path,
            stale=stale,
        )
    except BaseException:
        stream.discard()
        raise
    return {"results": stream.path, stream.fmt: stream.path, "json": json_path}


def _stream_from_memory(result, out, fmt, record_every):
    """The result file of a run held in memory, written in chunks."""
    if result.stride != 1:
        raise ParameterError(
            f"this result keeps every {result.stride}-th step only (max_points); "
            "to write every step, stream the run to disk while it runs "
            "(simulate(..., stream=ResultStream(...)))",
            name="result",
        )
    fmt = check_choice("format", fmt, RESULT_FORMATS)
    stream = ResultStream(out / f"result.{fmt}", fmt, record_every)
    try:
        labels = list(result.outputs.keys())
        stream.open(labels)
        n = result.time.size
        for a in range(0, n, CHUNK_STEPS):
            b = min(n, a + CHUNK_STEPS)
            y = np.vstack([result.outputs[k][a:b] for k in labels])
            stream.write(a, result.time[a:b], y)
    except BaseException:
        stream.discard()
        raise
    return stream
