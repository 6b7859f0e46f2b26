"""The closed loop of Fig. 3 and an efficient evaluator for it.

:func:`closed_loop` wires the six blocks of :mod:`tdcr_sys.blocks` with
``ct.interconnect`` by signal name only, so any block can be replaced by
another system with the same signal names.

:class:`LoopEvaluator` evaluates the *same* interconnected system (the
same block objects, the same connection matrix, the same parameters) in
signal-flow order, once per step.  python-control's generic
``_compute_static_io`` instead runs a Jacobi fixed point that evaluates
every block ``len(syslist) + 1`` times for the outputs and again for the
state update (SPEC section 12).  Because each block is a deterministic
function of its inputs, one ordered pass reaches the same fixed point,
bit for bit; ``tests/test_loop.py`` checks this against
``ct.input_output_response``.
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.robot import ROBOT_FIELDS, Robot
from tdcr_sys.scenarios import (
    FunctionTrajectory,
    StaticPoint,
    disturbance_params,
    get_scenario,
)
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "closed_loop",
    "LoopEvaluator",
    "LOOP_OUTPUTS",
    "loop_parameters",
    "validate_params",
    "initial_state",
    "NonFiniteError",
]

# Outputs of the closed loop, in this order (SPEC section 7 names).
LOOP_OUTPUTS = ("p", "p_d", "e", "psi", "q", "q_dot_cmd", "q_dot", "omega", "hold")


NonFiniteError = blocks.NonFiniteOutput


def loop_parameters() -> dict:
    """All block parameter names with their defaults (a merged copy of ``BLOCK_PARAMS``)."""
    out = {}
    for values in blocks.BLOCK_PARAMS.values():
        out.update(values)
    return out


def _float_array(value, message: str) -> np.ndarray:
    """``value`` as a float array, or ``ValueError(message)`` if it is not numeric.

    numpy's own errors ("could not convert string to float", "inhomogeneous
    shape") do not say which parameter was wrong nor what is allowed.
    """
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(message) from None


def validate_params(params: dict, robot: Robot) -> dict:
    """Check block parameter names and values; return a normalised copy.

    Parameters
    ----------
    params : dict
        Block parameters (see :data:`tdcr_sys.blocks.BLOCK_PARAMS`).
    robot : Robot
        Gives the sizes of psi0, amplitudes and weights.

    Raises
    ------
    ValueError
        For an unknown name or a value outside its allowed range.
    """
    allowed = loop_parameters()
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; allowed: {sorted(allowed)}")
    out = dict(params)
    if "kp" in out:
        msg = f"kp must be a finite scalar or 3x3 matrix (1/s), got {out['kp']!r}"
        kp = _float_array(out["kp"], msg) if not isinstance(out["kp"], bool) else None
        if kp is None or kp.shape not in ((), (3, 3)) or not np.all(np.isfinite(kp)):
            raise ValueError(msg)
        if kp.ndim == 0 and kp < 0:
            raise ValueError(f"kp must be >= 0 (1/s), got {out['kp']!r}")
        out["kp"] = float(kp) if kp.ndim == 0 else kp.tolist()
    for name, lo, lo_open in (
        ("k0", 0.0, False),
        ("damping", 0.0, False),
        ("omega_max", 0.0, True),
        ("pulley_radius", 0.0, True),
        ("dist_frequency", None, False),
        ("dist_phase", None, False),
    ):
        if name in out:
            out[name] = check_number(name, out[name], lo, lo_open)
    if "compensation" in out:
        c = check_number("compensation", out["compensation"], 0.0)
        if c > 1.0:
            raise ValueError(f"compensation must be in [0, 1], got {out['compensation']!r}")
        out["compensation"] = c
    if "objective" in out:
        check_choice("objective", out["objective"], blocks.IK_OBJECTIVES)
    if "saturation" in out:
        check_choice("saturation", out["saturation"], blocks.SATURATIONS)
    if "hold" in out and not isinstance(out["hold"], (bool, np.bool_)):
        raise ValueError(f"hold must be True or False, got {out['hold']!r}")
    if out.get("psi0") is not None:
        msg = f"psi0 must be {robot.n_config} finite angles (rad), got {out['psi0']!r}"
        psi0 = _float_array(out["psi0"], msg)
        if psi0.shape != (robot.n_config,) or not np.all(np.isfinite(psi0)):
            raise ValueError(msg)
        out["psi0"] = psi0.tolist()
    if out.get("dist_amplitude") is not None:
        msg = (
            f"dist_amplitude must be {robot.n_segments} finite numbers (mm/s), "
            f"got {out['dist_amplitude']!r}"
        )
        amp = _float_array(out["dist_amplitude"], msg)
        if amp.ndim == 0:
            amp = np.full(robot.n_segments, float(amp))
        if amp.shape != (robot.n_segments,) or not np.all(np.isfinite(amp)):
            raise ValueError(msg)
        out["dist_amplitude"] = amp.tolist()
    if out.get("dist_weights") is not None:
        shape = (robot.n_segments, robot.tendons_per_segment)
        msg = (
            f"dist_weights must be {shape} (or {robot.tendons_per_segment}) finite numbers, "
            f"got {out['dist_weights']!r}"
        )
        w = _float_array(out["dist_weights"], msg)
        if w.shape == (robot.tendons_per_segment,):
            w = np.tile(w, (robot.n_segments, 1))
        if w.shape != shape or not np.all(np.isfinite(w)):
            raise ValueError(msg)
        out["dist_weights"] = w.tolist()
    return out


def split_params(params: dict) -> tuple[dict, dict]:
    """Split keyword parameters into robot fields and block parameters."""
    robot_kw = {k: v for k, v in params.items() if k in ROBOT_FIELDS}
    rest = {k: v for k, v in params.items() if k not in ROBOT_FIELDS}
    return robot_kw, rest


def closed_loop(
    scenario="circle",
    disturbance: str = "none",
    dt: float = 1e-3,
    robot: Robot | None = None,
    trajectory=None,
    plant=None,
    name: str = "tdcr",
    **params,
) -> ct.InterconnectedSystem:
    """The closed loop of Fig. 3 as a python-control interconnected system.

    Parameters
    ----------
    scenario : str, optional
        ``"circle"`` or ``"spiral"`` (SPEC section 8): sets the trajectory
        (unless ``trajectory`` is given) and the disturbance frequency.
    disturbance : {"none", "paper", "differential"}, optional
        Disturbance preset (SPEC section 5).
    dt : float, optional
        Sample time, s; 0 builds the continuous-time loop.
    robot : Robot, optional
        Robot geometry; default ``Robot(**robot_fields)`` from ``params``.
    trajectory : object, optional
        Replaces the scenario's trajectory: an object with ``position(t)``
        and ``velocity(t)``, a callable ``t -> (x, y, z)`` (mm; velocity by
        central differences), or a 3-vector (a fixed target, mm).
    plant : control.InputOutputSystem, optional
        Replaces the FK plant (same signal names, no direct feedthrough).
    name : str, optional
        Name of the interconnected system.
    **params
        Block parameters (``kp``, ``k0``, ``psi0``, ``damping``,
        ``objective``, ``omega_max``, ``pulley_radius``, ``dist_*``,
        ``compensation``, ``hold``, ``saturation``) and robot fields.  Unknown names raise
        ``ValueError``.

    Returns
    -------
    control.InterconnectedSystem
        No inputs; outputs ``p, p_d, e, psi, q, q_dot_cmd, q_dot, omega,
        hold`` (indexed names); states ``plant_q[0..]`` (mm).  Its
        ``params`` hold the validated block parameters.
    """
    robot_kw, block_kw = split_params(params)
    if robot is None:
        robot = Robot(**robot_kw)
    elif robot_kw:
        raise ValueError(f"give either robot= or robot fields, not both ({sorted(robot_kw)})")
    scen = get_scenario(scenario) if isinstance(scenario, str) else scenario
    dist = disturbance_params(disturbance, robot.n_segments, robot.tendons_per_segment)
    merged = {"dist_frequency": scen.dist_frequency, **dist, **block_kw}
    merged = validate_params(merged, robot)
    if trajectory is None:
        trajectory = scen.trajectory
    elif callable(trajectory) and not hasattr(trajectory, "position"):
        trajectory = FunctionTrajectory(trajectory)
    elif not (hasattr(trajectory, "position") and hasattr(trajectory, "velocity")):
        msg = (
            "trajectory must be an object with position(t) and velocity(t), a callable "
            f"t -> (x, y, z) (mm) or a 3-vector (mm), got {trajectory!r}"
        )
        trajectory = StaticPoint(tuple(_float_array(trajectory, msg).ravel().tolist()))
    defaults = loop_parameters()
    full = {**defaults, **merged}

    syslist = [
        blocks.trajectory_block(trajectory, dt),
        blocks.controller_block(dt, kp=full["kp"]),
        blocks.ik_block(
            robot,
            dt,
            k0=full["k0"],
            psi0=full["psi0"],
            damping=full["damping"],
            objective=full["objective"],
        ),
        blocks.tendon_map_block(robot, dt),
        blocks.motor_block(robot, dt, **{k: full[k] for k in blocks.BLOCK_PARAMS["motor"]}),
        plant if plant is not None else blocks.plant_block(robot, dt),
    ]
    outlist = []
    for sig in LOOP_OUTPUTS:
        size = _signal_size(syslist, sig)
        outlist += blocks.signal(sig, size)
    sys = ct.interconnect(
        syslist,
        inplist=[],
        outlist=outlist,
        outputs=outlist,
        name=name,
        params=full,
        dt=(dt if dt > 0 else 0),
    )
    sys.robot = robot
    sys.trajectory = trajectory
    sys.scenario = scen
    return sys


def _signal_size(syslist, sig: str) -> int:
    for s in syslist:
        n = sum(1 for lab in s.output_labels if lab.startswith(sig + "["))
        if n:
            return n
    raise ValueError(f"no block of the loop outputs signal {sig!r}")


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
    no direct feedthrough, declared by a ``direct_feedthrough = False``
    attribute, as :func:`tdcr_sys.blocks.plant_block` does) break the
    feedback loop.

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
            if hasattr(sys, "robot"):
                params = validate_params(params, sys.robot)
            else:
                unknown = sorted(set(params) - set(sys.params))
                if unknown:
                    raise ValueError(
                        f"unknown parameter(s) {unknown}; allowed: {sorted(sys.params)}"
                    )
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
        except ValueError as exc:
            # A block that may feed through closes the loop (e.g. a replacement
            # plant that does not declare direct_feedthrough = False): fall back
            # to python-control's own fixed point, slower but the same numbers.
            warnings.warn(
                f"{exc}; using python-control's fixed-point evaluation (slower). Declare "
                "`direct_feedthrough = False` on blocks whose outputs depend on their "
                "state only.",
                stacklevel=2,
            )
            self.order = None
        self.late = [i for i, s in enumerate(subs) if s.ninputs and not self._feedthrough(s)]
        self.output_map = np.asarray(sys.output_map, dtype=float)

    @staticmethod
    def _feedthrough(s) -> bool:
        if hasattr(s, "direct_feedthrough"):
            return bool(s.direct_feedthrough)
        if s.nstates == 0:
            return True
        if isinstance(s, ct.StateSpace):
            return bool(np.any(s.D))
        # Unknown stateful blocks are assumed to feed through (safe order).
        return True

    def _flow_order(self, cmap, subs, out_off, in_off) -> list[int]:
        owner = np.zeros(cmap.shape[1], dtype=int)
        for i in range(len(subs)):
            owner[out_off[i] : out_off[i + 1]] = i
        deps = []
        for i, s in enumerate(subs):
            rows = cmap[in_off[i] : in_off[i + 1], :]
            src = set(owner[np.nonzero(np.any(rows != 0, axis=0))[0]].tolist())
            deps.append(src if self._feedthrough(s) else set())
        order, done = [], set()
        while len(order) < len(subs):
            ready = [i for i in range(len(subs)) if i not in done and deps[i] <= done]
            if not ready:
                left = [subs[i].name for i in range(len(subs)) if i not in done]
                raise ValueError(f"algebraic loop among blocks {left}: no evaluation order exists")
            for i in ready:
                order.append(i)
                done.add(i)
        return order

    def evaluate(self, t: float, x: np.ndarray):
        """All subsystem outputs and inputs at time t (s) and loop state x.

        Returns
        -------
        ylist : ndarray
            Stacked subsystem outputs, then inputs (python-control's layout).
        ulist : list of ndarray
            Each subsystem's input vector.
        """
        self._install_params()
        if self.order is None:
            ul, y = self.sys._compute_static_io(t, x, np.zeros(self.sys.ninputs))
            return y, [ul[sl] for sl in self.in_slices]
        y = np.zeros(self.noutputs_all + self.ninputs_all)
        nout = self.noutputs_all
        ulist = [None] * len(self.slices)
        try:
            for i in self.order:
                s, rows, ysl, xsl, usl = self.slices[i]
                u = rows @ y[:nout]
                ulist[i] = u
                y[usl] = u
                y[ysl] = s._out(t, x[xsl], u)
        except Exception as exc:
            # A NaN upstream often surfaces as a failure downstream (e.g. an
            # SVD that does not converge): report the first non-finite output.
            if self.check_finite and not math.isfinite(float(y.sum())):
                self._raise_nonfinite(t, y, exc)
            raise
        # Blocks evaluated before their sources (state-output blocks) get
        # their final inputs now, as python-control's converged pass does.
        for i in self.late:
            s, rows, ysl, xsl, usl = self.slices[i]
            u = rows @ y[:nout]
            ulist[i] = u
            y[usl] = u
        if self.check_finite and not math.isfinite(float(y.sum())):
            self._raise_nonfinite(t, y)
        return y, ulist

    def _raise_nonfinite(self, t, y, cause=None):
        """Name the first block (in signal-flow order) with a non-finite output."""
        for i in self.order:
            s, _, ysl, _, _ = self.slices[i]
            ys = y[ysl]
            if not np.all(np.isfinite(ys)):
                bad = int(np.argmin(np.isfinite(ys)))
                raise NonFiniteError(
                    f"block {s.name!r} produced a non-finite value {ys[bad]} on signal "
                    f"{s.output_labels[bad]!r} at t = {t:.6g} s"
                ) from cause
        raise NonFiniteError(f"a non-finite block input appeared at t = {t:.6g} s") from cause

    def output(self, t: float, x: np.ndarray) -> np.ndarray:
        """Loop outputs at time t (s) and state x."""
        y, _ = self.evaluate(t, x)
        return self.output_map @ y

    def _install_params(self) -> None:
        """Put this evaluator's parameters back on the blocks (see ``__init__``)."""
        for s, p in self._block_params:
            s._current_params = p

    def rhs(self, t: float, x: np.ndarray, y_u=None) -> np.ndarray:
        """State update (discrete) or derivative (continuous) at t (s) and x."""
        if y_u is None:
            y, ulist = self.evaluate(t, x)
        else:
            y, ulist = y_u
            self._install_params()
        out = np.zeros(self.sys.nstates)
        for i, (s, _, _, xsl, _) in enumerate(self.slices):
            if s.nstates:
                out[xsl] = s._rhs(t, x[xsl], ulist[i])
        return out

    def step(self, t: float, x: np.ndarray):
        """One discrete step: ``(loop outputs at t, next state)``."""
        y_u = self.evaluate(t, x)
        return self.output_map @ y_u[0], self.rhs(t, x, y_u)


def initial_state(sys, psi_s=None) -> np.ndarray:
    """Loop state (plant tendon lengths, mm) for a start configuration.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        A loop from :func:`closed_loop` (gives the robot).
    psi_s : array_like, optional
        Start configuration, rad (default straight).
    """
    robot = sys.robot
    psi = robot.home() if psi_s is None else np.asarray(psi_s, dtype=float)
    return robot.tendon_lengths(psi)
