"""Linear versus nonlinear: how large an offset does the linearization still describe?

From an equilibrium the loop is started at an offset of

* the tip (``"tip"``, mm): a configuration whose tip is ``offset`` mm from
  the target along the direction in which a motor saturates first
  (:func:`tdcr_sys.stability.linear.saturation_error`), found by
  :func:`tdcr_sys.stability.studies.config_with_tip`;
* the null-space configuration (``"null"``, rad): ``psi`` moved by
  ``offset`` rad along the configuration direction of the slowest
  null-space mode, the tip put back on the target (the same function), so
  that only self-motion is left to undo.

The nonlinear loop (the interconnect itself, stepped or integrated) and its
linearization at the equilibrium (``ct.initial_response`` of
:func:`tdcr_sys.stability.linear.linearize_system`) run from the same
start.  The compared signal is the tip error ``e`` (mm) for a tip offset
and the configuration deviation ``psi - psi_eq`` (rad, ``phi`` wrapped)
for a null-space offset; the disagreement is
``max_t |y_nl - y_lin| / max_t |y_lin|``.  The offsets where it reaches
1 % and 5 % are found by ``brentq`` between the doubling offsets of a
scan that bracket them; beyond the scan's last offset (or where no
configuration with the offset tip exists within the tendon limits) the
range is reported as open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.loop import LoopEvaluator
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.linear import (
    linearize_system,
    motor_rate_limit,
    output_rows,
    saturation_error,
)
from tdcr_sys.stability.ranges import RangeStudy
from tdcr_sys.stability.robustness import simulate_states
from tdcr_sys.stability.studies import config_with_tip
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "OFFSET_KINDS",
    "LEVELS",
    "SCAN",
    "AgreementRun",
    "AgreementRange",
    "AgreementStudy",
    "offset_direction",
    "agreement_run",
    "agreement_range",
    "agreement_study",
]

OFFSET_KINDS = ("tip", "null")
# Disagreement levels whose offsets are found (fractions).
LEVELS = (0.01, 0.05)
# Scan of offsets: first value, doublings (tip mm, null rad).
SCAN = {"tip": (0.05, 9), "null": (0.01, 8)}
UNITS = {"tip": "mm", "null": "rad"}
XTOL = 1e-3  # relative tolerance of the offsets found
# Run length in time constants of the compared modes: the tip error
# (task modes) decays to e^-10, the null-space deviation to e^-3.
TIME_CONSTANTS = {"tip": 10.0, "null": 3.0}
STEPS_MAX = 20_000  # discrete steps per run


@dataclass
class _Setup:
    """What every run of one offset kind shares."""

    kind: str
    sys: object
    x_eq: np.ndarray
    lin: object
    rows: list
    direction: np.ndarray
    duration: float
    dt: float


def _slowest_null_direction(eq: Equilibrium, lin, dt: float) -> np.ndarray:
    """Unit configuration direction (6,) of the slowest null-space mode of ``lin``."""
    robot = eq.robot
    a = np.asarray(lin.A)
    c_p = np.asarray(lin.C)[output_rows(lin, "p", 3)]
    c_psi = np.asarray(lin.C)[output_rows(lin, "psi", robot.n_config)]
    lam, vec = np.linalg.eig(a)
    best, slowest = None, -math.inf
    for i in range(lam.size):
        dpsi = np.real_if_close(c_psi @ vec[:, i])
        size = np.linalg.norm(dpsi)
        # null-space modes move psi but not the tip; the common modes move neither
        if size < 1e-6 or np.linalg.norm(c_p @ vec[:, i]) > 1e-6 * size * 50:
            continue
        rate = math.log(abs(lam[i])) if dt else lam[i].real
        if rate > slowest:
            best, slowest = np.real(dpsi) / size, rate
    if best is None:
        raise ParameterError("the loop has no null-space mode (k0 = 0?)", name="k0", value=eq.k0)
    return best if best[np.argmax(np.abs(best))] > 0 else -best


def offset_direction(eq: Equilibrium, kind: str, lin, dt: float) -> np.ndarray:
    """The unit direction of an offset: tip (3,) or configuration (6,).

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    kind : {"tip", "null"}
        Offset of the tip, or of the null-space configuration.
    lin : control.StateSpace
        The loop's linearization at ``eq`` (outputs ``p``, ``psi``).
    dt : float
        Its sample time, s (0 = continuous).
    """
    check_choice("offset kind", kind, OFFSET_KINDS)
    if kind == "tip":
        sat = saturation_error(eq.robot, eq.psi, eq.kp, motor_rate_limit(eq.params))
        return np.asarray(sat["worst_direction"], dtype=float)
    return _slowest_null_direction(eq, lin, dt)


def _duration(eq: Equilibrium, kind: str, lin, dt: float) -> float:
    """Run length, s: TIME_CONSTANTS of the task modes (Kp) or of the slowest null mode."""
    if kind == "tip":
        rate = eq.kp
    else:
        lam = np.linalg.eigvals(np.asarray(lin.A))
        rates = np.log(np.abs(lam)) / dt if dt else lam.real
        # the slowest decaying mode that is not a common mode (rate ~ 0)
        rate = -float(np.max(rates[rates < -1e-6]))
    t = TIME_CONSTANTS[kind] / rate
    if dt:
        return min(max(1, round(t / dt)), STEPS_MAX) * dt
    return t


def _setup(eq: Equilibrium, kind: str, dt: float) -> _Setup:
    check_choice("offset kind", kind, OFFSET_KINDS)
    dt = check_number("dt", dt, 0.0, unit="s")
    sys, x_eq = eq.discrete(dt) if dt else (eq.loop(0), eq.q)
    lin = linearize_system(sys, x_eq)
    name, size = ("e", 3) if kind == "tip" else ("psi", eq.robot.n_config)
    return _Setup(
        kind=kind,
        sys=sys,
        x_eq=np.asarray(x_eq, dtype=float),
        lin=lin,
        rows=output_rows(lin, name, size),
        direction=offset_direction(eq, kind, lin, dt),
        duration=_duration(eq, kind, lin, dt),
        dt=dt,
    )


def _start_config(eq: Equilibrium, s: _Setup, offset: float) -> np.ndarray:
    """Start configuration, rad, at ``offset`` (mm or rad) along the setup's direction."""
    if s.kind == "tip":
        return config_with_tip(eq.robot, eq.psi, eq.target + offset * s.direction)
    return config_with_tip(eq.robot, eq.psi + offset * s.direction, eq.target)


@dataclass
class AgreementRun:
    """The nonlinear loop and its linearization from one offset.

    Attributes
    ----------
    kind : str
        ``"tip"`` or ``"null"``.
    offset : float
        Size of the offset, mm or rad.
    disagreement : float
        ``max_t |y_nl - y_lin| / max_t |y_lin|`` (fraction).
    time : ndarray
        Times, s.
    linear, nonlinear : ndarray
        The compared signal (``e``, mm, or ``psi - psi_eq``, rad), shape
        (3 or 6, len(time)).
    """

    kind: str
    offset: float
    disagreement: float
    time: np.ndarray = field(repr=False)
    linear: np.ndarray = field(repr=False)
    nonlinear: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-ready summary (no time series)."""
        return {"kind": self.kind, "offset": self.offset, "disagreement": self.disagreement}


def _run(eq: Equilibrium, s: _Setup, offset: float) -> AgreementRun:
    import control as ct

    robot = eq.robot
    psi_s = _start_config(eq, s, offset)
    dx = np.zeros(s.x_eq.size)
    dx[: robot.n_tendons] = robot.tendon_lengths(psi_s) - robot.tendon_lengths(eq.psi)
    t, xs = simulate_states(s.sys, s.x_eq + dx, s.duration, s.dt)
    if s.dt:
        steps = np.round(t / s.dt).astype(int)
        full = ct.initial_response(s.lin, T=np.arange(steps[-1] + 1) * s.dt, X0=dx)
        lin_y = np.asarray(full.outputs)[s.rows][:, steps]
    else:
        lin_y = np.asarray(ct.initial_response(s.lin, T=t, X0=dx).outputs)[s.rows]

    ev = LoopEvaluator(s.sys)
    y_eq = ev.output(0.0, s.x_eq)[s.rows]
    nl_y = np.array([ev.output(0.0, x)[s.rows] for x in xs]).T - y_eq[:, None]
    if s.kind == "null":
        nl_y[1::2] = (nl_y[1::2] + math.pi) % (2.0 * math.pi) - math.pi
    diff = np.max(np.linalg.norm(nl_y - lin_y, axis=0))
    scale = np.max(np.linalg.norm(lin_y, axis=0))
    return AgreementRun(
        kind=s.kind,
        offset=float(offset),
        disagreement=float(diff / max(scale, 1e-300)),
        time=t,
        linear=lin_y,
        nonlinear=nl_y,
    )


def agreement_run(eq: Equilibrium, kind: str, offset: float, dt: float = 0.0) -> AgreementRun:
    """Run the nonlinear loop and its linearization from one offset.

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    kind : {"tip", "null"}
        Offset of the tip (mm) or of the null-space configuration (rad).
    offset : float
        Its size (> 0).
    dt : float, optional
        0 for the continuous loop, else the sample time, s.

    Returns
    -------
    AgreementRun
    """
    offset = check_number("offset", offset, 0.0, lo_open=True, unit=UNITS.get(kind, ""))
    return _run(eq, _setup(eq, kind, dt), offset)


@dataclass
class AgreementRange:
    """The offsets of one kind up to which linear and nonlinear loop agree.

    Attributes
    ----------
    kind : str
        ``"tip"`` (mm) or ``"null"`` (rad).
    unit : str
        Unit of the offsets.
    direction : ndarray
        Unit direction of the offsets (tip (3,) or configuration (6,)).
    duration_s : float
        Length of each run, s.
    limits : dict
        Level (fraction, e.g. 0.01) -> the offset where the disagreement
        reaches it (brentq), or the last offset scanned where it does not
        (then ``open[level]``).
    open : dict
        Level -> True where the disagreement stays below the level over the
        whole scan.
    scan : list of (float, float)
        Offsets run and their disagreements (scan and brentq points).
    runs : list of AgreementRun
        The runs at the offsets of ``limits`` (for the plot).
    dt : float
        Sample time, s (0 = continuous).
    """

    kind: str
    unit: str
    direction: np.ndarray
    duration_s: float
    limits: dict
    open: dict
    scan: list
    runs: list
    dt: float

    def to_dict(self) -> dict:
        """JSON-ready (levels as percent strings)."""
        return {
            "kind": self.kind,
            "unit": self.unit,
            "direction": self.direction.tolist(),
            "duration_s": self.duration_s,
            "limits": {f"{100 * lv:g}%": v for lv, v in self.limits.items()},
            "open": {f"{100 * lv:g}%": v for lv, v in self.open.items()},
            "scan": [[float(a), float(r)] for a, r in self.scan],
            "runs": [r.to_dict() for r in self.runs],
        }


def _scan(eq, s: _Setup, found: dict, top: float) -> float:
    """Run the doubling offsets until the disagreement reaches ``top``; return the last offset."""
    first, count = SCAN[s.kind]
    offset = first
    for _ in range(count):
        try:
            found[offset] = _run(eq, s, offset)
        except ParameterError:
            # no configuration with this offset within the tendon limits
            break
        if found[offset].disagreement >= top:
            break
        offset *= 2.0
    return max(found)


def _level_offset(eq, s: _Setup, found: dict, level: float):
    """(offset, open) where the disagreement reaches ``level``, by brentq in the scan's bracket."""
    from scipy.optimize import brentq

    offsets = sorted(found)
    above = [a for a in offsets if found[a].disagreement >= level]
    if not above:
        return offsets[-1], True
    hi = above[0]
    below = [a for a in offsets if a < hi]
    lo = below[-1] if below else hi / 1000.0

    def excess(a):
        if a not in found:
            found[a] = _run(eq, s, a)
        return found[a].disagreement - level

    return float(brentq(excess, lo, hi, xtol=1e-12, rtol=XTOL)), False


def agreement_range(eq: Equilibrium, kind: str, dt: float = 0.0, levels=LEVELS) -> AgreementRange:
    """The offsets where the linearization's response is off by each level (by bisection).

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    kind : {"tip", "null"}
        Offset of the tip (mm) or of the null-space configuration (rad).
    dt : float, optional
        0 for the continuous loop, else the sample time, s.
    levels : sequence of float, optional
        Disagreement levels, fractions in (0, 1) (default 1 % and 5 %).

    Returns
    -------
    AgreementRange
    """
    levels = tuple(check_number("level", lv, 0.0, 1.0, lo_open=True, hi_open=True) for lv in levels)
    s = _setup(eq, kind, dt)
    found: dict = {}
    _scan(eq, s, found, max(levels))
    limits, is_open = {}, {}
    for lv in levels:
        limits[lv], is_open[lv] = _level_offset(eq, s, found, lv)
    runs = [found[limits[lv]] for lv in levels if limits[lv] in found]
    return AgreementRange(
        kind=kind,
        unit=UNITS[kind],
        direction=s.direction,
        duration_s=float(s.duration),
        limits=limits,
        open=is_open,
        scan=sorted((a, r.disagreement) for a, r in found.items()),
        runs=runs,
        dt=s.dt,
    )


@dataclass
class AgreementStudy(RangeStudy):
    """Linear-versus-nonlinear agreement at one operating point.

    Attributes
    ----------
    dt : float
        Sample time, s (0 = continuous).
    kp, k0 : float
        Gains, 1/s.
    ranges : dict
        ``"tip"`` and ``"null"`` -> :class:`AgreementRange`.
    """

    def report(self) -> str:
        """The offsets found (see :func:`tdcr_sys.stability.robustness_report.format_agreement`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.robustness_report import format_agreement

        return format_agreement(self)

    def figures(self) -> dict:
        """Responses at the 1 % and 5 % offsets and the disagreement over the offset.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            ``agreement`` (see :func:`tdcr_sys.plotting.robustness.agreement_figure`).
        """
        from tdcr_sys.plotting.robustness import agreement_figure

        return {"agreement": agreement_figure(self)}


def agreement_study(eq: Equilibrium, dt: float = 0.0, kinds=OFFSET_KINDS) -> AgreementStudy:
    """Agreement ranges of the tip and null-space offsets (see :func:`agreement_range`).

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    dt : float, optional
        0 for the continuous loop, else the sample time, s.
    kinds : sequence of str, optional
        Offset kinds from :data:`OFFSET_KINDS`.

    Returns
    -------
    AgreementStudy
    """
    for k in kinds:
        check_choice("offset kind", k, OFFSET_KINDS)
    ranges = {k: agreement_range(eq, k, dt) for k in kinds}
    return AgreementStudy(dt=float(dt), kp=eq.kp, k0=eq.k0, ranges=ranges)
