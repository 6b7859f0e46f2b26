"""Robustness of the loop to model error: how wrong may the controller's model be?

The controller (IK and tendon map, eqs. 10-11) uses a kinematic model of
the robot; the plant is the robot itself.  Four errors are studied, each
in the controller's model only (:func:`tdcr_sys.loop.closed_loop`'s
``model_robot``) or in the actuation:

* ``d``: the model's hole-circle radius is ``factor * d``;
* ``length``: the model's segment lengths are ``factor * S_k``;
* ``hole_angle``: every hole angle of the model is off by ``offset`` rad
  (a clocking error of the discs);
* ``tau``: a first-order lag of time constant ``tau`` s between the motors
  and the tendons (:func:`tdcr_sys.loop.lagged_plant_block`), which the
  controller does not model.

For each, the loop with the error has its own equilibrium (found with
``ct.find_operating_point`` from the nominal one: the target is the same,
the null-space condition is the model's); it is linearized
(:func:`tdcr_sys.stability.linear.linearize_system`) and the stability
measure is the spectral radius (discrete) or the largest real part
(continuous) of the modes other than the three common modes (the uniform
change of one segment's tendons, a pure integrator of the plant that no
model error changes: eigenvalue exactly 0, or 1, which is deflated).  The
stable range is the interval around the nominal value where the measure
stays below 1 (or 0); its ends are found by bisection (``brentq``) between
the points of a scan that bracket a crossing.  The linear result is then
confirmed by simulating the nonlinear loop with the error, from a small
offset of the tip, at points inside and outside each end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import NoEquilibriumError, ParameterError
from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.loop.runner import run
from tdcr_sys.plants.lagged import LaggedPlant
from tdcr_sys.recording import Trace
from tdcr_sys.robot import Robot
from tdcr_sys.stability.equilibrium import RATE_CLEAN, Equilibrium, operating_point
from tdcr_sys.stability.linear import common_mode_vectors, linearize_system
from tdcr_sys.stability.ranges import RangeStudy
from tdcr_sys.stability.report import plant_label
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "MODEL_ERRORS",
    "NOMINAL",
    "SEARCH_RANGES",
    "check_error",
    "model_robot",
    "error_loop",
    "error_equilibrium",
    "stability_measure",
    "error_linearization",
    "simulate_states",
    "simulate_deviation",
    "ConfirmationRun",
    "confirm",
    "StableRange",
    "RangeStudy",
    "RobustnessStudy",
    "stable_range",
    "robustness_study",
]

MODEL_ERRORS = ("d", "length", "hole_angle", "tau")
# The value of each error that is no error at all.
NOMINAL = {"d": 1.0, "length": 1.0, "hole_angle": 0.0, "tau": 0.0}
# Where the ends of the stable range are looked for: factors (d, length),
# rad (hole_angle), s (tau).  Beyond them a range is reported as open.
SEARCH_RANGES = {
    "d": (4.0**-4, 4.0**5),
    "length": (4.0**-4, 4.0**4),
    "hole_angle": (-math.pi, math.pi),
    "tau": (0.0, 10.0),
}
# Scan outwards from the nominal value: factors grow fourfold (d, length),
# the hole-angle offset by 0.5 rad, tau tenfold from 1 ms.  A crossing
# between two scan points is then found by brentq to XTOL (relative).
HOLE_STEP = 0.5  # rad
TAU_FIRST, TAU_GROWTH = 1e-3, 10.0  # s, factor
XTOL = 1e-3
# Confirmation runs: a tip offset of START_MM along (1, 1, 1)/sqrt(3),
# inside and outside each end by CONFIRM_MARGIN (of the distance to the
# nominal value; a factor's distance is its logarithm), long enough that
# the linearization predicts a change of the deviation by GROWTH_TARGET.
START_MM = 0.01
CONFIRM_MARGIN = 0.1
GROWTH_TARGET = 20.0
RUN_TIME_RANGE = (0.5, 10.0)  # s
RUN_STEPS_MAX = 10_000  # discrete steps per run
UNITS = {"d": "x d", "length": "x S", "hole_angle": "rad", "tau": "s"}


def check_error(kind: str, value) -> float:
    """Return ``value`` (float) if it is an allowed value of model error ``kind``.

    Parameters
    ----------
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    value : float
        Factor on ``d`` or on the segment lengths (> 0), hole-angle offset
        (rad, within +-pi) or motor time constant (s, >= 0).

    Raises
    ------
    ParameterError
        For an unknown kind or a value outside its range.
    """
    check_choice("model error", kind, MODEL_ERRORS)
    if kind in ("d", "length"):
        return check_number(kind, value, 0.0, lo_open=True, unit="(factor on the model)")
    if kind == "hole_angle":
        return check_number(kind, value, -math.pi, math.pi, unit="rad")
    return check_number(kind, value, 0.0, unit="s")


def model_robot(robot: Robot, kind: str, value: float) -> Robot:
    """The controller's model of ``robot`` with one kinematic error.

    Parameters
    ----------
    robot : Robot
        The true robot (the plant).
    kind : {"d", "length", "hole_angle"}
        Which parameter is wrong.
    value : float
        Factor on ``d`` or on every segment length, or the offset of every
        hole angle, rad (see :func:`check_error`).

    Returns
    -------
    Robot
        The model (its disc radius is widened where a larger ``d`` needs
        it: the disc radius is not used by the controller).
    """
    value = check_error(kind, value)
    if kind == "tau":
        raise ParameterError(
            "a motor lag is not a kinematic model error (use error_loop)", name="kind", value=kind
        )
    d = robot.d * value if kind == "d" else robot.d
    lengths = tuple(s * value for s in robot.segment_lengths) if kind == "length" else None
    gamma = robot.gamma + (value if kind == "hole_angle" else 0.0)
    return Robot(
        segment_lengths=lengths or robot.segment_lengths,
        d=d,
        disc_radius=max(robot.disc_radius, 2.0 * d),
        tendons_per_segment=robot.tendons_per_segment,
        hole_angles=gamma.tolist(),
        theta_max=robot.theta_max,
    )


def error_loop(eq: Equilibrium, dt: float, kind: str, value: float):
    """The fixed-target loop of ``eq`` with one model error.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point (target, gains, parameters, robot).
    dt : float
        0 for the continuous loop, else the sample time, s.
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    value : float
        Its value (see :func:`check_error`).

    Returns
    -------
    control.InterconnectedSystem
        The loop; with ``tau > 0`` its states are ``q`` then the tendon
        rates ``v`` (mm/s).
    """
    value = check_error(kind, value)
    kw = {} if eq.plant is None else {"plant": eq.plant}
    if kind == "tau":
        if eq.plant is not None:
            raise ParameterError(
                f"the motor lag (tau) is studied on the CC plant; the equilibrium's plant is "
                f"{eq.plant.kind!r}: study the model errors of the controller instead",
                name="tau",
            )
        if value > 0:
            kw["plant"] = LaggedPlant(eq.robot, value)
    else:
        kw["model_robot"] = model_robot(eq.robot, kind, value)
    return closed_loop(
        "circle",
        "none",
        dt=dt,
        robot=eq.robot,
        trajectory=tuple(float(v) for v in eq.target),
        kp=eq.kp,
        k0=eq.k0,
        psi0=eq.psi0.tolist(),
        **eq.params,
        **kw,
    )


def _start_state(eq: Equilibrium, sys) -> np.ndarray:
    """The nominal equilibrium as a state of ``sys`` (zero tendon rates for a lag)."""
    return sys.plant.initial_state(eq.q)


def error_equilibrium(eq: Equilibrium, sys, dt: float) -> np.ndarray:
    """The equilibrium state of a loop with a model error, from the nominal one.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    sys : control.InterconnectedSystem
        The loop with the error (:func:`error_loop`).
    dt : float
        Its sample time, s (0 = continuous).

    Returns
    -------
    ndarray
        State (mm, and mm/s for the lag's rates).

    Raises
    ------
    NoEquilibriumError
        When ``ct.find_operating_point`` finds no state whose rate (or
        step) is at most ``RATE_CLEAN`` (1e-6 mm/s, the nominal
        equilibrium's test): the error has moved the equilibrium too far
        (e.g. beyond the tendon limits).
    """
    x0 = _start_state(eq, sys)
    ev = LoopEvaluator(sys)

    def rate(x):
        return np.linalg.norm(ev.rhs(0.0, x) - (x if dt else 0.0)) / (dt if dt else 1.0)

    # A wrong tendon map or a lag keeps the nominal equilibrium (psi_dot = 0
    # there whatever maps it to tendon rates): no search needed then.
    x, message = x0, "the nominal equilibrium"
    if not rate(x0) < 1e-9:
        x, message = operating_point(sys, x0)
        if not np.all(np.isfinite(x)):
            x = x0
    rate = rate(x)
    # the nominal equilibrium's own test: a plant solved to a tolerance (the
    # rod) leaves solver noise in the rate
    if not rate <= RATE_CLEAN:
        raise NoEquilibriumError(
            f"no equilibrium of the loop with this model error near the nominal one "
            f"(|q_dot| = {rate:.3g} mm/s after find_operating_point: {message})",
            {"rate_mm_s": float(rate)},
        )
    return x


def _live_block(a: np.ndarray, robot: Robot, dt: float) -> np.ndarray:
    """A restricted to the complement of the common modes (which ``A`` leaves fixed).

    The common modes span an invariant subspace V (``A V = 0``, or ``V``
    in discrete time); in an orthonormal basis ``[V W]`` the matrix is
    block triangular, so ``W^T A W`` holds every other eigenvalue.
    """
    v = np.zeros((a.shape[0], robot.n_segments))
    v[: robot.n_tendons] = common_mode_vectors(robot)
    q, _ = np.linalg.qr(np.hstack([v, np.eye(a.shape[0])]))
    w = q[:, robot.n_segments :]
    return w.T @ a @ w


def error_linearization(eq: Equilibrium, dt: float, kind: str, value: float, eps: float = 1e-4):
    """The loop with a model error, its equilibrium, linearization and stability measure.

    The measure is the largest ``|z|`` (discrete) or real part (continuous,
    1/s) of the modes other than the three common modes (see the module
    docstring); the loop is stable where it is < 1 (discrete) or < 0.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    value : float
        Its value (see :func:`check_error`).
    eps : float, optional
        Linearization step, mm.

    Returns
    -------
    (control.InterconnectedSystem, ndarray, control.StateSpace, float)
        The loop, its equilibrium state, its linearization there and the
        measure (dimensionless, or 1/s).
    """
    sys = error_loop(eq, dt, kind, value)
    x = error_equilibrium(eq, sys, dt)
    lin = linearize_system(sys, x, eps=eps)
    lam = np.linalg.eigvals(_live_block(np.asarray(lin.A), eq.robot, dt))
    measure = float(np.max(np.abs(lam))) if dt else float(np.max(lam.real))
    return sys, x, lin, measure


def stability_measure(eq: Equilibrium, dt: float, kind: str, value: float, eps: float = 1e-4):
    """The stability measure of :func:`error_linearization` alone.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    value : float
        Its value (see :func:`check_error`).
    eps : float, optional
        Linearization step, mm.
    """
    return error_linearization(eq, dt, kind, value, eps)[3]


def _decay_rate(measure: float, dt: float) -> float:
    """The measure as a rate, 1/s (``ln |z| / dt`` in discrete time)."""
    return math.log(max(measure, 1e-300)) / dt if dt else measure


def _start_offset(eq: Equilibrium, nstates: int) -> np.ndarray:
    """State offset (mm) that moves the tip by START_MM along (1, 1, 1)/sqrt(3)."""
    robot = eq.robot
    direction = np.ones(3) / math.sqrt(3.0)
    dpsi = np.linalg.pinv(robot.task_jacobian(eq.psi)) @ (START_MM * direction)
    dx = np.zeros(nstates)
    dx[: robot.n_tendons] = robot.tendon_jacobian(eq.psi) @ dpsi
    return dx


def _run_time(rate: float, dt: float) -> float:
    """Run length (s): the linear deviation changes by GROWTH_TARGET, within the limits."""
    lo, hi = RUN_TIME_RANGE
    if dt:
        hi = min(hi, RUN_STEPS_MAX * dt)
    t = math.log(GROWTH_TARGET) / max(abs(rate), 1e-12)
    t = min(max(t, lo), hi)
    return round(t / dt) * dt if dt else t


def simulate_states(sys, x0, duration: float, dt: float, samples: int = 400):
    """States of the nonlinear loop from ``x0`` over ``duration``.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        A loop without inputs.
    x0 : array_like
        Start state (mm, and mm/s for a lag's rates).
    duration : float
        Simulated time, s (a whole number of steps when discrete).
    dt : float
        0: the runner's adaptive solver (LSODA,
        :data:`tdcr_sys.loop.runner.TOLERANCES`; the loop is stiff where a
        model error makes the task modes fast) on the continuous loop;
        else the discrete loop stepped ``duration/dt`` times.
    samples : int, optional
        About how many time samples to return (discrete: every k-th step,
        0 keeps every step).

    Returns
    -------
    (ndarray, ndarray)
        Times (s, equally spaced) and states, shape (len(times), nstates).
    """
    x0 = np.asarray(x0, dtype=float)
    if dt:
        n = int(round(duration / dt))
        keep = max(1, n // samples) if samples else 1
        trace = Trace(rows=[], every=keep)
        run(sys, x0, (n // keep) * keep, trace)
    else:
        trace = Trace(rows=[])
        t_eval = np.linspace(0.0, duration, samples + 1)
        run(sys, x0, samples, trace, dt=duration / samples, solver="adaptive", times=t_eval)
    return trace.time, trace.x.T


def simulate_deviation(sys, x_eq, dx, duration: float, dt: float, robot: Robot):
    """The nonlinear loop from ``x_eq + dx``: times and configuration deviation.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        A loop without inputs (e.g. :func:`error_loop`).
    x_eq : array_like
        Its equilibrium state (mm, and mm/s for a lag's rates).
    dx : array_like
        Start offset of the state.
    duration : float
        Simulated time, s (a whole number of steps when discrete).
    dt : float
        0 for the continuous loop, else the sample time, s (see
        :func:`simulate_states`).
    robot : Robot
        The plant's kinematics (``psi`` from the tendon lengths).

    Returns
    -------
    (ndarray, ndarray)
        Times (s) and ``|psi(t) - psi_eq|`` (rad): the deviation modulo the
        common modes, which ``psi`` does not see.
    """
    x_eq = np.asarray(x_eq, dtype=float)
    t, xs = simulate_states(sys, x_eq + np.asarray(dx, dtype=float), duration, dt)
    nt = robot.n_tendons
    psi_eq = robot.config_from_tendons(x_eq[:nt])
    dev = np.array([_psi_distance(robot.config_from_tendons(x[:nt]), psi_eq) for x in xs])
    return t, dev


def _psi_distance(psi, psi_eq) -> float:
    """``|psi - psi_eq|`` with the phi differences wrapped, rad."""
    d = np.asarray(psi) - np.asarray(psi_eq)
    d[1::2] = (d[1::2] + math.pi) % (2.0 * math.pi) - math.pi
    return float(np.linalg.norm(d))


@dataclass
class ConfirmationRun:
    """One simulation of the nonlinear loop with a model error, beside its linearization.

    Attributes
    ----------
    kind : str
        The model error.
    value : float
        Its value (factor, rad or s).
    expected_stable : bool
        What the linearization says (measure < 1, or < 0).
    measure : float
        The linearization's stability measure there (``|z|``, or 1/s).
    duration_s : float
        Simulated time, s.
    linear_ratio : float
        ``|dpsi|`` at the end over its start value, of the linearized loop
        from the same start (``ct.initial_response``).
    nonlinear_ratio : float
        The same of the nonlinear loop.
    peak_rad : float
        Largest ``|dpsi|`` of the nonlinear run, rad.
    time : ndarray
        Times, s.
    deviation : ndarray
        ``|psi - psi_eq|`` of the nonlinear run, rad.
    linear_deviation : ndarray
        The same of the linearized loop.
    """

    kind: str
    value: float
    expected_stable: bool
    measure: float
    duration_s: float
    linear_ratio: float
    nonlinear_ratio: float
    peak_rad: float
    time: np.ndarray = field(repr=False)
    deviation: np.ndarray = field(repr=False)
    linear_deviation: np.ndarray = field(repr=False)

    @property
    def stable_in_simulation(self) -> bool:
        """The nonlinear deviation shrank over the run."""
        return bool(self.nonlinear_ratio < 1.0)

    @property
    def confirms(self) -> bool:
        """Simulation and linearization agree on stability."""
        return self.stable_in_simulation == self.expected_stable

    def to_dict(self) -> dict:
        """JSON-ready summary (no time series)."""
        return {
            "kind": self.kind,
            "value": self.value,
            "expected_stable": self.expected_stable,
            "measure": self.measure,
            "duration_s": self.duration_s,
            "linear_ratio": self.linear_ratio,
            "nonlinear_ratio": self.nonlinear_ratio,
            "peak_rad": self.peak_rad,
            "stable_in_simulation": self.stable_in_simulation,
            "confirms": self.confirms,
        }


def confirm(eq: Equilibrium, dt: float, kind: str, value: float) -> ConfirmationRun:
    """Simulate the loop with one model error from a small tip offset; compare with the linear.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    value : float
        Its value (see :func:`check_error`).
    """
    import control as ct

    sys, x, lin, measure = error_linearization(eq, dt, kind, value)
    stable = measure < (1.0 if dt else 0.0)
    duration = _run_time(_decay_rate(measure, dt), dt)
    dx = _start_offset(eq, sys.nstates)
    t, dev = simulate_deviation(sys, x, dx, duration, dt, eq.robot)
    rows = [lin.output_labels.index(f"psi[{i}]") for i in range(eq.robot.n_config)]
    if dt:
        steps = np.round(t / dt).astype(int)
        resp = ct.initial_response(lin, T=np.arange(steps[-1] + 1) * dt, X0=dx)
        lin_y = np.asarray(resp.outputs)[rows][:, steps]
    else:
        lin_y = np.asarray(ct.initial_response(lin, T=t, X0=dx).outputs)[rows]
    lin_dev = np.linalg.norm(lin_y, axis=0)
    return ConfirmationRun(
        kind=kind,
        value=float(value),
        expected_stable=bool(stable),
        measure=measure,
        duration_s=float(duration),
        linear_ratio=float(lin_dev[-1] / lin_dev[0]),
        nonlinear_ratio=float(dev[-1] / dev[0]),
        peak_rad=float(np.max(dev)),
        time=t,
        deviation=dev,
        linear_deviation=lin_dev,
    )


@dataclass
class StableRange:
    """The range of one model error for which the linearized loop stays stable.

    Attributes
    ----------
    kind : str
        The model error (``d``, ``length``, ``hole_angle``, ``tau``).
    unit : str
        Unit of its values.
    nominal : float
        The value that is no error.
    lower, upper : float
        Ends of the stable interval around ``nominal`` (found by brentq
        between scan points), or the ends of the search where no crossing
        was found there (then ``lower_open`` / ``upper_open``).
    lower_open, upper_open : bool
        No instability found up to that end of the search.
    scan : list of (float, float)
        The scanned values and their stability measures.
    runs : list of ConfirmationRun
        Nonlinear simulations inside and outside each end.
    dt : float
        Sample time of the analysed loop, s (0 = continuous).
    """

    kind: str
    unit: str
    nominal: float
    lower: float
    upper: float
    lower_open: bool
    upper_open: bool
    scan: list
    runs: list
    dt: float

    @property
    def confirmed(self) -> bool:
        """Every confirmation run agrees with the linearization."""
        return all(r.confirms for r in self.runs)

    def to_dict(self) -> dict:
        """JSON-ready (the scan as pairs, the runs' summaries)."""
        return {
            "kind": self.kind,
            "unit": self.unit,
            "nominal": self.nominal,
            "lower": self.lower,
            "upper": self.upper,
            "lower_open": self.lower_open,
            "upper_open": self.upper_open,
            "measure": "spectral radius" if self.dt else "largest real part, 1/s",
            "scan": [[float(v), float(m)] for v, m in self.scan],
            "runs": [r.to_dict() for r in self.runs],
            "confirmed": self.confirmed,
        }


def _scan_values(kind: str, side: int) -> list:
    """Scan points from the nominal value outwards (side +1 or -1), the search end last."""
    lo, hi = SEARCH_RANGES[kind]
    out = []
    if kind in ("d", "length"):
        v = 1.0
        while lo < v < hi:
            v = v * 4.0**side
            out.append(min(max(v, lo), hi))
    elif kind == "hole_angle":
        n = int(math.ceil(math.pi / HOLE_STEP))
        out = [side * min(HOLE_STEP * k, math.pi) for k in range(1, n + 1)]
    elif side > 0:
        v = TAU_FIRST
        while v < hi:
            out.append(v)
            v *= TAU_GROWTH
        out.append(hi)
    return out


def _find_end(eq, dt, kind, side, level, scan):
    """(end, open) on one side of the nominal value; adds the scanned points to ``scan``."""
    from scipy.optimize import brentq

    def excess(v):
        return stability_measure(eq, dt, kind, v) - level

    prev = NOMINAL[kind]
    values = _scan_values(kind, side)
    for v in values:
        m = excess(v)
        scan.append((v, m + level))
        if m >= 0.0:
            end = brentq(excess, min(prev, v), max(prev, v), xtol=1e-12, rtol=XTOL)
            return float(end), False
        prev = v
    return (float(values[-1]) if values else float(NOMINAL[kind])), True


def _confirm_points(kind: str, end: float, is_open: bool) -> list:
    """(value, expected inside) pairs: inside and outside an end, or just inside an open one."""
    nominal = NOMINAL[kind]
    if end == nominal:
        return []
    if kind in ("d", "length"):
        inside = end * (nominal / end) ** CONFIRM_MARGIN
        outside = end * (end / nominal) ** CONFIRM_MARGIN
    else:
        inside = end - CONFIRM_MARGIN * (end - nominal)
        outside = end + CONFIRM_MARGIN * (end - nominal)
    lo, hi = SEARCH_RANGES[kind]
    points = [(inside, True)] if not is_open else [(end, True)]
    if not is_open and lo <= outside <= hi:
        points.append((outside, False))
    return points


def stable_range(eq: Equilibrium, dt: float, kind: str, confirm_runs: bool = True) -> StableRange:
    """The stable range of one model error, on the linearization, confirmed by simulation.

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kind : {"d", "length", "hole_angle", "tau"}
        The model error.
    confirm_runs : bool, optional
        Also simulate inside and outside each end (:func:`confirm`).

    Returns
    -------
    StableRange
    """
    check_choice("model error", kind, MODEL_ERRORS)
    level = 1.0 if dt else 0.0
    scan = [(NOMINAL[kind], stability_measure(eq, dt, kind, NOMINAL[kind]))]
    ends = {}
    for side in (-1, 1):
        ends[side] = _find_end(eq, dt, kind, side, level, scan)
    runs = []
    if confirm_runs:
        for side in (-1, 1):
            for value, _ in _confirm_points(kind, *ends[side]):
                runs.append(confirm(eq, dt, kind, value))
    return StableRange(
        kind=kind,
        unit=UNITS[kind],
        nominal=NOMINAL[kind],
        lower=ends[-1][0],
        upper=ends[1][0],
        lower_open=ends[-1][1],
        upper_open=ends[1][1],
        scan=sorted(scan),
        runs=runs,
        dt=float(dt),
    )


@dataclass
class RobustnessStudy(RangeStudy):
    """Stable ranges of every model error at one operating point.

    Attributes
    ----------
    dt : float
        Sample time of the analysed loop, s (0 = continuous).
    kp, k0 : float
        Gains, 1/s.
    ranges : dict
        Model error name -> :class:`StableRange`.
    plant : str or None
        The loop's plant when it is not the CC model
        (:func:`tdcr_sys.stability.report.plant_label`), else None.
    """

    plant: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready: the loop, its plant (when not the CC model) and each range."""
        out = super().to_dict()
        if self.plant is not None:
            out["plant"] = self.plant
        return out

    def report(self) -> str:
        """The ranges and their runs as text (:func:`.robustness_report.format_robustness`)."""
        from tdcr_sys.stability.robustness_report import format_robustness

        return format_robustness(self)

    def figures(self) -> dict:
        """The measure over each error and the runs: ``robustness_ranges``, ``robustness_runs``."""
        from tdcr_sys.plotting.robustness import robustness_ranges_figure, robustness_runs_figure

        return {
            "robustness_ranges": robustness_ranges_figure(self),
            "robustness_runs": robustness_runs_figure(self),
        }


def robustness_study(eq: Equilibrium, dt: float, kinds=MODEL_ERRORS, confirm_runs: bool = True):
    """Stable ranges of the model errors ``kinds`` (see :func:`stable_range`).

    Parameters
    ----------
    eq : Equilibrium
        The nominal operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kinds : sequence of str, optional
        Model errors from :data:`MODEL_ERRORS` (default all four).
    confirm_runs : bool, optional
        Also simulate inside and outside each end.

    Returns
    -------
    RobustnessStudy
    """
    for k in kinds:
        check_choice("model error", k, MODEL_ERRORS)
    dt = check_number("dt", dt, 0.0, unit="s")
    ranges = {k: stable_range(eq, dt, k, confirm_runs) for k in kinds}
    plant = None if eq.plant is None else plant_label(eq.plant)
    return RobustnessStudy(dt=dt, kp=eq.kp, k0=eq.k0, ranges=ranges, plant=plant)
