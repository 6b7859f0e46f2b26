"""Recording a run while it goes: metrics, result files in chunks, a bounded copy.

:func:`tdcr_sys.simulate.simulate` hands its steps to a :class:`Recorder`
in chunks of :data:`CHUNK_STEPS`.  The recorder feeds every step to
:class:`RunningMetrics` (the metrics never need the whole run), every
``every``-th step to a :class:`ResultStream` (``result.csv`` or
``result.parquet``, written to a staged file while the run goes on), and
keeps a copy in memory that is either every step (today's API) or at most
``max_points`` evenly spaced steps (the figures of a long run).  So memory
does not grow with the duration unless every step is kept.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from tdcr_sys.errors import SolverError
from tdcr_sys.files import StagedFile
from tdcr_sys.so3 import orientation_angles
from tdcr_sys.validation import check_choice, check_integer

__all__ = [
    "Signals",
    "CHUNK_STEPS",
    "RESULT_FORMATS",
    "ExactSum",
    "RunningMetrics",
    "settling_keys",
    "orientation_signals",
    "ResultStream",
    "Keeper",
    "Recording",
    "Recorder",
    "Trace",
    "RunEnd",
    "kept_indices",
]

# Steps per chunk: small enough to be negligible in memory (~2 MB), large
# enough that numpy, not Python, does the work per step.
CHUNK_STEPS = 4096

RESULT_FORMATS = ("csv", "parquet")

# Rows per Parquet row group (~30 MB of float64 at 60 signals).
_PARQUET_GROUP = 65_536

# Offset of the binary exponents in ExactSum: 2**-1126 is the weight of the
# lowest bit of the smallest subnormal double's 53-bit mantissa.
_EXP_SHIFT = 1126


class Signals(dict):
    """Named outputs: ``sig['p[0]']`` is one signal, ``sig['p']`` the stacked vector (k, N)."""

    def __missing__(self, key):
        rows = [self[f"{key}[{i}]"] for i in range(self._count(key))]
        if not rows:
            raise KeyError(f"no signal {key!r}; signals: {sorted(self.vectors())}")
        return np.vstack(rows)

    def _count(self, key):
        n = 0
        while f"{key}[{n}]" in self.keys():
            n += 1
        return n

    def vectors(self) -> list[str]:
        """Names of the vector signals (``p``, ``psi``, ...)."""
        seen = []
        for k in self.keys():
            base = k.split("[")[0]
            if base not in seen:
                seen.append(base)
        return seen


class ExactSum:
    """The exact sum of many finite doubles, rounded once at the end.

    Each value is split into a 53-bit integer mantissa and a binary
    exponent; the mantissas (in two 27-bit halves, so that numpy's float
    sums of a chunk are exact) are summed per exponent and added into one
    Python integer.  The result is the correctly rounded sum, the same as
    :func:`math.fsum` of all values, however they are split into chunks.
    """

    def __init__(self):
        self.total = 0
        self.count = 0

    def add(self, values) -> None:
        """Add finite values (any shape).

        Parameters
        ----------
        values : ndarray
            Finite float64 values.
        """
        v = np.asarray(values, dtype=float).ravel()
        self.count += v.size
        for start in range(0, v.size, 1 << 24):
            self._add_part(v[start : start + (1 << 24)])

    def _add_part(self, v):
        if v.size == 0:
            return
        mant, exp = np.frexp(v)
        m = mant * 2.0**53  # an integer, exactly
        hi = np.floor(m / 2.0**27)
        lo = m - hi * 2.0**27
        idx = exp.astype(np.int64) - 53 + _EXP_SHIFT
        # < 2**24 values of < 2**27 each: every bin sum is below 2**51, exact
        sum_hi = np.bincount(idx, weights=hi)
        sum_lo = np.bincount(idx, weights=lo)
        for k in np.nonzero(sum_hi + sum_lo)[0]:
            self.total += ((int(sum_hi[k]) << 27) + int(sum_lo[k])) << int(k)

    def reset(self) -> None:
        """Start again from zero."""
        self.total = 0
        self.count = 0

    def value(self) -> float:
        """The sum, correctly rounded to a double."""
        return float(Fraction(self.total, 1 << _EXP_SHIFT))


def settling_keys(what: str = "", unit: str = "mm") -> tuple:
    """The names of the six settling metrics of one error signal, in print order.

    Parameters
    ----------
    what : str, optional
        ``""`` for the tip error (``settling_time_s``, ``max_error_mm``,
        ...) or ``"orientation"`` (``orientation_settling_time_s``,
        ``max_orientation_error_deg``, ...).
    unit : str, optional
        The error's unit, the names' suffix (``mm``, ``deg``).

    Returns
    -------
    tuple of str
        Settling time, the largest error after 5 s, the largest, the final,
        the largest and the RMS after settling.
    """
    err = f"{what}_error" if what else "error"
    return (
        f"{what}_settling_time_s" if what else "settling_time_s",
        f"max_{err}_after_5s_{unit}",
        f"max_{err}_{unit}",
        f"final_{err}_{unit}",
        f"max_{err}_after_settling_{unit}",
        f"rms_{err}_after_settling_{unit}",
    )


def orientation_signals(labels) -> tuple | None:
    """``("rot", "dir_d")`` or ``("rot", "rot_d")`` when a loop's outputs carry an orientation.

    Parameters
    ----------
    labels : sequence of str
        Output labels of the loop.

    Returns
    -------
    tuple of str or None
        The measured and the desired orientation's signal names, or None
        (the position task).
    """
    labels = set(labels)
    if "rot[0]" not in labels:
        return None
    return ("rot", "dir_d" if "dir_d[0]" in labels else "rot_d")


class _Settling:
    """One error signal's settling, chunk by chunk: the tail restarted at each excursion.

    Parameters
    ----------
    tol : float
        The settling bound, in the error's unit.
    """

    def __init__(self, tol: float):
        self.tol = float(tol)
        self.n = 0
        self.last_above = -1
        self.tail_max = -math.inf
        self.tail_sq = ExactSum()
        self.late_max = None
        self.err_max = -math.inf
        self.final = math.nan

    def add(self, times, err) -> None:
        """Take the errors of the next steps.

        Parameters
        ----------
        times : ndarray, shape (n,)
            Their times, s.
        err : ndarray, shape (n,)
            Their errors (>= 0).
        """
        above = np.nonzero(err >= self.tol)[0]
        if above.size:
            self.last_above = self.n + int(above[-1])
            self.tail_max = -math.inf
            self.tail_sq.reset()
            tail = err[above[-1] + 1 :]
        else:
            tail = err
        if tail.size:
            self.tail_max = max(self.tail_max, float(tail.max()))
            self.tail_sq.add(tail**2)
        late = err[times >= 5.0]
        if late.size:
            self.late_max = max(self.late_max or -math.inf, float(late.max()))
        self.err_max = max(self.err_max, float(err.max()))
        self.final = float(err[-1])
        self.n += err.size

    def result(self, dt: float, keys: tuple) -> dict:
        """The six metrics under ``keys`` (:func:`settling_keys`).

        Parameters
        ----------
        dt : float
            Step, s: the settling time is ``k * dt``.
        keys : tuple of str
            Their names.
        """
        settle, late, top, final, tail_max, rms = keys
        m = {}
        m[settle] = None if self.last_above == self.n - 1 else float((self.last_above + 1) * dt)
        m[late] = self.late_max
        m[top] = self.err_max
        m[final] = self.final
        if m[settle] is None:
            m[tail_max] = None
            m[rms] = None
        else:
            m[tail_max] = self.tail_max
            m[rms] = float(np.sqrt(self.tail_sq.value() / self.tail_sq.count))
        return m


class RunningMetrics:
    """The metrics of :func:`tdcr_sys.simulate.compute_metrics`, step chunk by step chunk.

    Running maxima, minima and counts, and the settling tail restarted
    whenever ``|e|`` reaches the settling bound: the result equals
    ``compute_metrics`` on the whole run exactly.  A loop of an orientation
    task (outputs ``rot`` and ``dir_d`` or ``rot_d``) also gets the
    orientation error's metrics, in degrees (:func:`tdcr_sys.so3.orientation_angles`).

    Parameters
    ----------
    labels : sequence of str
        Output labels of the loop (``e[0]``, ``q[0]``, ``omega[0]``, ``hold[0]``, ...).
    robot : Robot
        Gives the tendon limits, mm.
    params : dict
        Loop parameters (``omega_max``, rad/s).
    settle_tol : float, optional
        Error bound for settling, mm.
    angle_tol : float, optional
        Orientation error bound for settling, deg.
    """

    def __init__(self, labels, robot, params, settle_tol: float = 1.0, angle_tol: float = 1.0):
        self.labels = list(labels)
        self.tol = float(settle_tol)
        self.lo, self.hi = robot.tendon_limits()
        self.wmax = float(params["omega_max"])
        self.n = 0
        self.position = _Settling(settle_tol)
        self.oriented = orientation_signals(self.labels)
        self.orientation = _Settling(angle_tol) if self.oriented else None
        self.q_min = self.q_max = self.viol = None
        self.w_max = -math.inf
        self.sat_any = 0
        self.sat_each = None
        self.hold_prev = None
        self.hold_events = 0
        self.hold_steps = 0

    def add(self, times, y) -> None:
        """Take the next steps.

        Parameters
        ----------
        times : ndarray, shape (n,)
            Their times, s.
        y : ndarray, shape (n_outputs, n)
            Their outputs.
        """
        sig = Signals(zip(self.labels, y))
        err = np.linalg.norm(sig["e"], axis=0)
        self.position.add(times, err)
        if self.oriented:
            rot, desired = self.oriented
            self.orientation.add(times, np.degrees(orientation_angles(sig[rot], sig[desired])))
        self._tendons(sig["q"])
        self._motors(sig["omega"], sig["hold"])
        self.n += err.size

    def _tendons(self, q):
        violation = np.maximum(self.lo[:, None] - q, q - self.hi[:, None]).max(axis=1)
        if self.q_min is None:
            self.q_min, self.q_max, self.viol = q.min(axis=1), q.max(axis=1), violation
        else:
            self.q_min = np.minimum(self.q_min, q.min(axis=1))
            self.q_max = np.maximum(self.q_max, q.max(axis=1))
            self.viol = np.maximum(self.viol, violation)

    def _motors(self, omega, hold_sig):
        omega = np.abs(omega)
        self.w_max = max(self.w_max, float(omega.max()))
        sat = omega >= self.wmax * (1.0 - 1e-12)
        self.sat_any += int(np.count_nonzero(np.any(sat, axis=0)))
        each = np.count_nonzero(sat, axis=1)
        self.sat_each = each if self.sat_each is None else self.sat_each + each
        hold = hold_sig > 0.5
        # a hold flag already set before this chunk is no new event
        prev = np.zeros(hold.shape[0], bool) if self.hold_prev is None else self.hold_prev
        starts = hold & ~np.column_stack([prev, hold[:, :-1]])
        self.hold_events += int(np.count_nonzero(starts))
        self.hold_steps += int(np.count_nonzero(np.any(hold, axis=0)))
        self.hold_prev = hold[:, -1]

    def result(self, dt: float) -> dict:
        """The metrics so far, in the order the CLI prints them (see ``compute_metrics``).

        Parameters
        ----------
        dt : float
            Step, s: the settling time is ``k * dt``.
        """
        if self.n == 0:
            raise SolverError("no steps were recorded")
        m = self.position.result(dt, settling_keys())
        if self.orientation is not None:
            m.update(self.orientation.result(dt, settling_keys("orientation", "deg")))
        m["max_tendon_limit_violation_mm"] = float(max(0.0, self.viol.max()))
        m["tendon_min_mm"] = self.q_min.tolist()
        m["tendon_max_mm"] = self.q_max.tolist()
        m["tendon_margin_mm"] = (-self.viol).tolist()
        m["max_motor_speed_rad_s"] = self.w_max
        m["saturation_fraction"] = self.sat_any / self.n
        m["saturation_fraction_per_motor"] = (self.sat_each / self.n).tolist()
        m["hold_events"] = self.hold_events
        m["hold_steps"] = self.hold_steps
        return m


class ResultStream:
    """A result file written in chunks while the run goes on: ``time`` and every output.

    The rows go to a :class:`tdcr_sys.files.StagedFile` beside ``path``;
    ``path`` itself appears only when the caller places the staged file
    (with ``summary.json``, its seal: see
    :func:`tdcr_sys.simulate.write_results`).  CSV rows are written as
    ``%.12g``; Parquet holds float64 columns of the same names.

    Parameters
    ----------
    path : str or Path
        Final file name (``.../result.csv``); its folder must exist.
    fmt : {"csv", "parquet"}, optional
        File format.
    every : int, optional
        Keep the steps ``0, every, 2 every, ...`` (>= 1).
    """

    def __init__(self, path, fmt: str = "csv", every: int = 1):
        self.fmt = check_choice("format", fmt, RESULT_FORMATS)
        self.every = check_integer("record_every", every, 1)
        self.staged = StagedFile(path)
        self.path = self.staged.path
        self.rows = 0
        self.labels = None
        self._fh = self._writer = self._hash = None
        self._pending = []
        self.info = None

    def open(self, labels) -> None:
        """Start the file with its columns (called by the run once it knows them).

        Parameters
        ----------
        labels : sequence of str
            Output labels; the first column is ``time``.
        """
        self.labels = ["time"] + list(labels)
        if self.fmt == "csv":
            self._fh = open(self.staged.tmp, "wb")  # noqa: SIM115 - closed in close()
            self._hash = hashlib.sha256()
            self._fmt_row = ",".join(["%.12g"] * len(self.labels))
            self._emit((",".join(self.labels) + "\n").encode("utf-8"))

    def _emit(self, raw: bytes) -> None:
        self._fh.write(raw)
        self._hash.update(raw)

    def write(self, start: int, times, y) -> None:
        """Write the kept rows of the steps ``start, start + 1, ...``.

        Parameters
        ----------
        start : int
            Index of the first step of the chunk.
        times : ndarray, shape (n,)
            Their times, s.
        y : ndarray, shape (n_outputs, n)
            Their outputs.
        """
        first = (-start) % self.every
        rows = np.vstack([times[first :: self.every], y[:, first :: self.every]])
        if rows.shape[1] == 0:
            return
        self.rows += rows.shape[1]
        if self.fmt == "csv":
            fmt = self._fmt_row
            text = "\n".join([fmt % tuple(r) for r in rows.T.tolist()]) + "\n"
            self._emit(text.encode("utf-8"))
            return
        self._pending.append(rows)
        if sum(r.shape[1] for r in self._pending) >= _PARQUET_GROUP:
            self._flush_parquet()

    def _flush_parquet(self):
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not self._pending:
            return
        block = np.hstack(self._pending)
        self._pending = []
        table = pa.Table.from_arrays([pa.array(c) for c in block], names=self.labels)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.staged.tmp, table.schema)
        self._writer.write_table(table)

    def close(self) -> dict:
        """Finish the file; return what ``summary.json`` records of it.

        Returns
        -------
        dict
            ``file`` (name), ``format``, ``record_every``, ``rows``,
            ``sha256`` and ``bytes`` of the finished file.
        """
        if self.info is not None:
            return self.info
        if self.fmt == "csv":
            self._fh.close()
            digest = self._hash.hexdigest()
        else:
            self._flush_parquet()
            if self._writer is None:
                self._empty_parquet()
            self._writer.close()
            digest = _file_sha256(self.staged.tmp)
        self.info = {
            "file": self.path.name,
            "format": self.fmt,
            "record_every": self.every,
            "rows": self.rows,
            "sha256": digest,
            "bytes": os.path.getsize(self.staged.tmp),
        }
        return self.info

    def _empty_parquet(self):
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([(name, pa.float64()) for name in self.labels])
        self._writer = pq.ParquetWriter(self.staged.tmp, schema)

    def discard(self) -> None:
        """Close and remove the staged file (an interrupted or failed run)."""
        for handle in (self._fh, self._writer):
            if handle is not None:
                try:
                    handle.close()
                except Exception:  # noqa: BLE001 - the file goes anyway
                    pass
        self.staged.discard()


def _file_sha256(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def kept_indices(n: int, max_points: int | None) -> tuple[int, int]:
    """Stride and count of the kept copy of ``n`` steps.

    Parameters
    ----------
    n : int
        Number of recorded steps (``steps + 1``).
    max_points : int or None
        At most this many kept steps (>= 2), or None: every step.

    Returns
    -------
    (int, int)
        The stride ``s`` (steps ``0, s, 2 s, ...`` and always the last) and
        the number of kept steps.
    """
    if max_points is None or n <= max_points:
        return 1, n
    stride = -(-(n - 1) // (max_points - 1))
    count = (n - 1) // stride + 1 + (1 if (n - 1) % stride else 0)
    return stride, count


class Keeper:
    """The in-memory copy of a run: every step, or evenly spaced ones and the last.

    Parameters
    ----------
    n : int
        Number of steps to come (``steps + 1``).
    n_outputs, n_states : int
        Rows of the outputs and states.
    max_points : int or None
        At most this many kept steps, or None: every step.
    """

    def __init__(self, n: int, n_outputs: int, n_states: int, max_points: int | None):
        self.n = n
        self.stride, count = kept_indices(n, max_points)
        self.index = np.empty(count, dtype=np.int64)
        self.y = np.empty((n_outputs, count))
        self.x = np.empty((n_states, count))
        self.filled = 0

    def add(self, start: int, y, x) -> None:
        """Copy the kept steps of a chunk.

        Parameters
        ----------
        start : int
            Index of the chunk's first step.
        y, x : ndarray
            The chunk's outputs and states (one column per step).
        """
        n = y.shape[1]
        if self.stride == 1:
            # every step is kept: slices, not a boolean mask (~30x the copy)
            sl = slice(self.filled, self.filled + n)
            self.index[sl] = np.arange(start, start + n)
            self.y[:, sl] = y
            self.x[:, sl] = x
            self.filled += n
            return
        idx = np.arange(start, start + n)
        keep = (idx % self.stride == 0) | (idx == self.n - 1)
        k = int(np.count_nonzero(keep))
        sl = slice(self.filled, self.filled + k)
        self.index[sl] = idx[keep]
        self.y[:, sl] = y[:, keep]
        self.x[:, sl] = x[:, keep]
        self.filled += k


@dataclass(frozen=True)
class RunEnd:
    """How a run ended.

    Attributes
    ----------
    steps : int
        Index of the last step recorded.
    state : ndarray
        The state after it (fixed solver), or at it (adaptive solver, and
        the control engine's last step: python-control gives the states at
        the sample times only).
    stopped : bool
        The recorder ended the run before its last step.
    """

    steps: int
    state: np.ndarray
    stopped: bool


class Recording:
    """What a run hands its steps to: the recorder interface of :func:`tdcr_sys.loop.runner.run`.

    The runner calls :meth:`add` once per chunk of steps, in order, then
    :meth:`stop` with the state the chunk ended in; a recorder that
    returns True there ends the run (e.g. an equilibrium search that has
    settled).
    """

    def add(self, start: int, times, y, x) -> None:
        """Take a chunk of steps.

        Parameters
        ----------
        start : int
            Index of the chunk's first step.
        times : ndarray, shape (n,)
            Their times, s.
        y, x : ndarray
            Their loop outputs and states, one column per step (the state
            a step starts from, and the outputs there).
        """
        raise NotImplementedError(f"{type(self).__name__} does not implement add()")

    def stop(self, state) -> bool:
        """Whether the run ends after this chunk (default: never before its last step).

        Parameters
        ----------
        state : ndarray
            The state after the chunk's last step.
        """
        return False


class Trace(Recording):
    """A run kept in memory: some output rows and the states, every ``every``-th step.

    Parameters
    ----------
    rows : sequence of int, optional
        Loop output rows to keep (default all).
    every : int, optional
        Keep steps ``0, every, 2 every, ...`` (default every step).

    Attributes
    ----------
    time : ndarray
        Times of the kept steps, s.
    y : ndarray, shape (len(rows), N)
        The kept outputs.
    x : ndarray, shape (n_states, N)
        The kept states.
    """

    def __init__(self, rows=None, every: int = 1):
        self.rows = None if rows is None else list(rows)
        self.every = check_integer("every", every, 1)
        self._t, self._y, self._x = [], [], []

    def add(self, start: int, times, y, x) -> None:
        """Keep the chunk's steps whose index is a multiple of ``every``.

        Parameters
        ----------
        start : int
            Index of the chunk's first step.
        times : ndarray, shape (n,)
            Their times, s.
        y, x : ndarray
            Their outputs and states, one column per step.
        """
        first = (-start) % self.every
        keep = slice(first, None, self.every)
        self._t.append(np.array(times[keep], dtype=float))
        yk = y[:, keep] if self.rows is None else y[self.rows][:, keep]
        self._y.append(np.array(yk, dtype=float))
        self._x.append(np.array(x[:, keep], dtype=float))

    @property
    def time(self) -> np.ndarray:
        """Times of the kept steps, s."""
        return np.concatenate(self._t) if self._t else np.zeros(0)

    @property
    def y(self) -> np.ndarray:
        """Kept outputs, one column per kept step."""
        return np.hstack(self._y)

    @property
    def x(self) -> np.ndarray:
        """Kept states, one column per kept step."""
        return np.hstack(self._x)


class Recorder(Recording):
    """Where a run's steps go: metrics (every step), a result file, the kept copy.

    Parameters
    ----------
    labels : sequence of str
        Output labels of the loop.
    metrics : RunningMetrics
        Takes every step.
    keeper : Keeper
        The in-memory copy.
    stream : ResultStream, optional
        The result file, if the run writes one.
    plant_metrics : object, optional
        The plant's own metrics (:meth:`tdcr_sys.plants.base.Plant.metrics`).
    """

    def __init__(self, labels, metrics, keeper, stream=None, plant_metrics=None):
        self.labels = list(labels)
        self.metrics = metrics
        self.plant_metrics = plant_metrics
        self.keeper = keeper
        self.stream = stream
        if stream is not None:
            stream.open(self.labels)

    def add(self, start: int, times, y, x) -> None:
        """Take a chunk of steps.

        Parameters
        ----------
        start : int
            Index of the chunk's first step.
        times : ndarray, shape (n,)
            Their times, s.
        y, x : ndarray
            Their outputs and states, one column per step.

        Raises
        ------
        SolverError
            At the first step with a non-finite output or state.
        """
        bad = ~(np.all(np.isfinite(y), axis=0) & np.all(np.isfinite(x), axis=0))
        if np.any(bad):
            k = int(np.argmax(bad))
            raise SolverError(
                f"the simulation produced non-finite values at t = {times[k]:g} s "
                f"(step {start + k})"
            )
        self.metrics.add(times, y)
        if self.plant_metrics is not None:
            self.plant_metrics.add(times, y)
        self.keeper.add(start, y, x)
        if self.stream is not None:
            self.stream.write(start, times, y)
