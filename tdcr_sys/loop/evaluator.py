"""Signal-flow evaluation of an interconnected system: one ordered pass per step.

:class:`LoopEvaluator` evaluates the *same* interconnected system (the
same block objects, the same connection matrix, the same parameters) in
signal-flow order, once per step.  python-control's generic
``_compute_static_io`` instead runs a Jacobi fixed point that evaluates
every block ``len(syslist) + 1`` times for the outputs and again for the
state update.  Because each block is a deterministic function of its
inputs, one ordered pass reaches the same fixed point, bit for bit
(``tests/unit/test_loop.py`` checks this against
``ct.input_output_response``).  Runs go through :mod:`tdcr_sys.loop.runner`;
the evaluator is what it steps, and what point evaluations (an
equilibrium's rate, its outputs) call directly.
"""

from __future__ import annotations

import math
import warnings
from array import array

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.errors import NonFiniteError
from tdcr_sys.loop.closed import ClosedLoop
from tdcr_sys.validation import check_names

__all__ = ["LoopEvaluator", "has_feedthrough"]


def has_feedthrough(system) -> bool:
    """Whether a block's outputs may depend on its inputs at the same instant.

    A :class:`tdcr_sys.blocks.Block` declares it; a static system always has
    feedthrough; a ``StateSpace`` has it where ``D != 0``; any other stateful
    system is assumed to have it (the safe evaluation order).

    Parameters
    ----------
    system : control.InputOutputSystem
        The block.
    """
    if isinstance(system, blocks.Block):
        return system.feedthrough
    if system.nstates == 0:
        return True
    if isinstance(system, ct.StateSpace):
        return bool(np.any(system.D))
    return True


def _one_hot_index(rows: np.ndarray):
    """Column of the single 1.0 in each row, or None unless every row has one."""
    rows = np.asarray(rows)
    if rows.ndim != 2:
        return None
    if rows.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    cols = np.argmax(rows != 0, axis=1)
    one_hot = rows[np.arange(rows.shape[0]), cols] == 1.0
    if not (np.all(one_hot) and np.all(np.count_nonzero(rows, axis=1) == 1)):
        return None
    return cols.astype(np.intp)


def _connect(matrix: np.ndarray, idx, y: np.ndarray, exact: bool) -> np.ndarray:
    """``matrix @ y``, gathered by ``idx`` (:func:`_one_hot_index`) where that is exact.

    A one-hot row's product is its source value plus zeros, i.e.
    ``y[j] + 0.0`` (which turns -0.0 into +0.0, as the sum does), as long as
    every value of ``y`` is finite (``exact``; ``0 * inf`` makes the whole
    product NaN).
    """
    if idx is not None and exact:
        u = y[idx]
        u += 0.0
        return u
    return matrix @ y


def _direct(system, fcn: str, wrapper: str) -> bool:
    """Whether python-control's wrapper (``_out``/``_rhs``) may be skipped for ``fcn``.

    Only for a NonlinearIOSystem whose wrapper is python-control's own (not
    overridden) and that has the function: the wrapper then is
    ``np.asarray(fcn(t, x, u, params)).reshape(-1)``, which the evaluator
    reproduces.
    """
    if not isinstance(system, ct.NonlinearIOSystem) or getattr(system, fcn, None) is None:
        return False
    return getattr(type(system), wrapper) is getattr(ct.NonlinearIOSystem, wrapper)


class _AlgebraicLoop(Exception):
    """No signal-flow order exists (the evaluator falls back to python-control's)."""


def _param_holders(syslist):
    """The blocks (also inside nested interconnects) that hold current parameters."""
    for s in syslist:
        if hasattr(s, "_current_params"):
            yield s
        yield from _param_holders(getattr(s, "syslist", ()))


class LoopEvaluator:
    """Evaluate an interconnected system in signal-flow order, one pass per step.

    Uses the interconnect's own blocks, connection matrix and parameters;
    results equal python-control's fixed-point evaluation bit for bit.
    Blocks whose outputs depend on their state only (``nstates > 0`` and
    no direct feedthrough, declared by :class:`tdcr_sys.blocks.Block`'s
    ``feedthrough = False``, as the plant does) break the feedback loop.
    Connections wired one to one (a row of the connection matrix with a
    single 1.0) are gathered by index instead of multiplied, with the
    product's value (see :meth:`_evaluate`); other rows, e.g. a summing
    junction, are multiplied.  The output and update functions of
    python-control systems are called without python-control's
    ``_out``/``_rhs`` wrappers, converting their values as those do.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The loop (e.g. from :func:`closed_loop`).
    params : dict, optional
        Parameter overrides, merged as ``input_output_response`` does; the
        evaluator keeps them even when the same system is evaluated
        elsewhere with other parameters.
    check_finite : bool, optional
        Raise :class:`NonFiniteError` naming block, signal and time when a
        block output is not finite.
    """

    def __init__(self, sys, params=None, check_finite: bool = True):
        self.sys = sys
        if params:
            # python-control would silently ignore a misspelled key
            if isinstance(sys, ClosedLoop):
                params = sys.check_params(params)
            else:
                check_names("parameter", params, sys.params)
        sys._update_params(params)
        # python-control keeps the merged parameters on the block objects,
        # which every evaluator, input_output_response and linearize call on
        # this system shares and overwrites: keep ours and reinstall them on
        # each evaluation.
        self._block_params = [(s, s._current_params) for s in _param_holders(sys.syslist)]
        self.check_finite = check_finite
        cmap = np.asarray(sys.connect_map, dtype=float)
        # python-control's ylist holds all subsystem outputs, then all inputs.
        self.noutputs_all = cmap.shape[1]
        self.ninputs_all = cmap.shape[0]
        subs = sys.syslist
        in_off = np.cumsum([0] + [s.ninputs for s in subs])
        out_off = np.cumsum([0] + [s.noutputs for s in subs])
        st_off = np.cumsum([0] + [s.nstates for s in subs])
        self.slices = []
        for i, s in enumerate(subs):
            rows = cmap[in_off[i] : in_off[i + 1], :]
            self.slices.append(
                (
                    s,
                    np.ascontiguousarray(rows),
                    slice(int(out_off[i]), int(out_off[i + 1])),
                    slice(int(st_off[i]), int(st_off[i + 1])),
                    slice(
                        self.noutputs_all + int(in_off[i]), self.noutputs_all + int(in_off[i + 1])
                    ),
                )
            )
        self.in_slices = [slice(int(in_off[i]), int(in_off[i + 1])) for i in range(len(subs))]
        try:
            self.order = self._flow_order(cmap, subs, out_off, in_off)
        except _AlgebraicLoop as exc:
            # A block that may feed through closes the loop (e.g. a replacement
            # plant that is not a Block with feedthrough=False): fall back to
            # python-control's own fixed point, slower but the same numbers.
            warnings.warn(
                f"{exc}; using python-control's fixed-point evaluation (slower). Build "
                "blocks whose outputs depend on their state only as "
                "tdcr_sys.blocks.Block(..., feedthrough=False).",
                stacklevel=2,
            )
            self.order = None
        self.late = [i for i, s in enumerate(subs) if s.ninputs and not has_feedthrough(s)]
        self.output_map = np.asarray(sys.output_map, dtype=float)
        self._out_index = _one_hot_index(self.output_map)
        self._plan = [] if self.order is None else [self._block_plan(i) for i in self.order]
        self._late_plan = [
            (i, self._gather(i), self.slices[i][1], self.slices[i][4]) for i in self.late
        ]
        self._stateful = [
            (s, xsl, i, _direct(s, "updfcn", "_rhs"))
            for i, (s, _, _, xsl, _) in enumerate(self.slices)
            if s.nstates
        ]

    def _gather(self, i: int):
        """The source indices of block i's inputs, or None where a row is not one-hot 1."""
        return _one_hot_index(self.slices[i][1])

    def _block_plan(self, i: int) -> tuple:
        """What :meth:`evaluate` needs of block i, looked up once."""
        s, rows, ysl, xsl, usl = self.slices[i]
        direct = _direct(s, "outfcn", "_out")
        # A Block's output function refuses a non-finite value (it raises):
        # only the outputs of other systems are checked for the gather.
        finite = direct and getattr(s.outfcn, "refuses_non_finite", False)
        return (i, s, self._gather(i), rows, ysl, xsl, usl, direct, finite)

    def _flow_order(self, cmap, subs, out_off, in_off) -> list[int]:
        owner = np.zeros(cmap.shape[1], dtype=int)
        for i in range(len(subs)):
            owner[out_off[i] : out_off[i + 1]] = i
        deps = []
        for i, s in enumerate(subs):
            rows = cmap[in_off[i] : in_off[i + 1], :]
            src = set(owner[np.nonzero(np.any(rows != 0, axis=0))[0]].tolist())
            deps.append(src if has_feedthrough(s) else set())
        order, done = [], set()
        while len(order) < len(subs):
            ready = [i for i in range(len(subs)) if i not in done and deps[i] <= done]
            if not ready:
                left = [subs[i].name for i in range(len(subs)) if i not in done]
                raise _AlgebraicLoop(
                    f"algebraic loop among blocks {left}: no evaluation order exists"
                )
            for i in ready:
                order.append(i)
                done.add(i)
        return order

    def evaluate(self, t: float, x: np.ndarray):
        """All subsystem outputs and inputs at time t (s) and loop state x.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            Loop state (plant tendon lengths, mm).

        Returns
        -------
        ylist : ndarray
            Stacked subsystem outputs, then inputs (python-control's layout).
        ulist : list of ndarray
            Each subsystem's input vector.
        """
        y, ulist, _ = self._evaluate(t, x)
        return y, ulist

    def _evaluate(self, t: float, x: np.ndarray):
        """:meth:`evaluate`, and whether every output is finite (so gathers are exact).

        A block's inputs are python-control's ``connect_map @ ylist``,
        gathered where that is exact (:func:`_connect`); after an infinite or
        NaN output the products are used.
        """
        self._install_params()
        if self.order is None:
            ul, y = self.sys._compute_static_io(t, x, np.zeros(self.sys.ninputs))
            return y, [ul[sl] for sl in self.in_slices], False
        y = np.zeros(self.noutputs_all + self.ninputs_all)
        ymv = memoryview(y)
        nout = self.noutputs_all
        ulist = [None] * len(self.slices)
        exact = True
        try:
            for i, s, idx, rows, ysl, xsl, usl, direct, finite in self._plan:
                u = _connect(rows, idx, y[:nout], exact)
                ulist[i] = u
                y[usl] = u
                if direct:
                    # python-control's _out without its wrapper: the values
                    # converted to float64 as its asarray does (a list of
                    # numbers through array('d'), the quickest), reshaped
                    # where a plain assignment cannot take them
                    out = s.outfcn(t, x[xsl], u, s._current_params)
                    try:
                        if type(out) is list:
                            ymv[ysl] = array("d", out)
                        else:
                            y[ysl] = out
                    except (TypeError, ValueError, OverflowError):
                        y[ysl] = np.asarray(out).reshape(-1)
                else:
                    y[ysl] = s._out(t, x[xsl], u)
                if exact and not finite and not np.isfinite(y[ysl]).all():
                    exact = False
        except Exception as exc:
            # A NaN upstream often surfaces as a failure downstream (e.g. an
            # SVD that does not converge): report the first non-finite output.
            if self.check_finite and not math.isfinite(float(y.sum())):
                self._raise_nonfinite(t, y, exc)
            raise
        # Blocks evaluated before their sources (state-output blocks) get
        # their final inputs now, as python-control's converged pass does.
        for i, idx, rows, usl in self._late_plan:
            u = _connect(rows, idx, y[:nout], exact)
            ulist[i] = u
            y[usl] = u
        if self.check_finite and not math.isfinite(float(y.sum())):
            self._raise_nonfinite(t, y)
        return y, ulist, exact

    def _outputs(self, y: np.ndarray, exact: bool) -> np.ndarray:
        """The loop outputs ``output_map @ y``, gathered where that is exact."""
        return _connect(self.output_map, self._out_index, y, exact)

    def _raise_nonfinite(self, t, y, cause=None):
        """Name the first block (in signal-flow order) with a non-finite output."""
        for i in self.order:
            s, _, ysl, _, _ = self.slices[i]
            ys = y[ysl]
            if not np.all(np.isfinite(ys)):
                bad = int(np.argmin(np.isfinite(ys)))
                value = float(ys[bad])
                raise NonFiniteError.at(s.name, s.output_labels[bad], value, t) from cause
        raise NonFiniteError(
            f"a non-finite block input appeared at t = {t:.6g} s", time=float(t)
        ) from cause

    def output(self, t: float, x: np.ndarray) -> np.ndarray:
        """Loop outputs at time t (s) and state x.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            Loop state (plant tendon lengths, mm).
        """
        y, _, exact = self._evaluate(t, x)
        return self._outputs(y, exact)

    def _install_params(self) -> None:
        """Put this evaluator's parameters back on the blocks (see ``__init__``)."""
        for s, p in self._block_params:
            s._current_params = p

    def rhs(self, t: float, x: np.ndarray, y_u=None) -> np.ndarray:
        """State update (discrete) or derivative (continuous) at t (s) and x.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            Loop state (plant tendon lengths, mm).
        y_u : tuple, optional
            ``evaluate(t, x)`` when the caller has it already.
        """
        if y_u is None:
            y, ulist = self.evaluate(t, x)
        else:
            y, ulist = y_u[:2]
            self._install_params()
        out = np.zeros(self.sys.nstates)
        for s, xsl, i, direct in self._stateful:
            if direct:
                # python-control's _rhs without its wrapper (as in _evaluate)
                new = s.updfcn(t, x[xsl], ulist[i], s._current_params)
                try:
                    out[xsl] = new
                except ValueError:
                    out[xsl] = np.asarray(new).reshape(-1)
            else:
                out[xsl] = s._rhs(t, x[xsl], ulist[i])
        return out

    def step(self, t: float, x: np.ndarray):
        """One discrete step: ``(loop outputs at t, next state)``.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            Loop state (plant tendon lengths, mm).
        """
        y_u = self._evaluate(t, x)
        return self._outputs(y_u[0], y_u[2]), self.rhs(t, x, y_u)
