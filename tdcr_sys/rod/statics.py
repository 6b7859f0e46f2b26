"""The public face of the rod statics: :func:`statics`, :class:`RodSolver`, :class:`StaticsResult`.

``statics(tensions=...)`` or ``statics(displacements=...)`` solves one
load case from the unloaded robot; :class:`RodSolver` keeps its last
solution and Jacobian, so a sequence of nearby load cases (a control loop
calling it every millisecond) costs about one integration of the rod each.
Units: mm, N, N*mm, m/s^2 for gravity; see docs/model_rod.md.
"""

from __future__ import annotations

import functools

import numpy as np

from tdcr_sys.errors import ConvergenceError, ParameterError
from tdcr_sys.protocol import Result
from tdcr_sys.rod import continuation as cont
from tdcr_sys.rod.model import RodModel
from tdcr_sys.rod.sampling import base_reaction, sample
from tdcr_sys.rod.shooting import Loads, System
from tdcr_sys.validation import check_array, check_integer, check_number

__all__ = [
    "statics",
    "in_loop",
    "RodSolver",
    "StaticsResult",
    "DEFAULT_STEPS_PER_SEGMENT",
    "DEFAULT_INTERVALS_PER_SEGMENT",
    "DEFAULT_TOL",
    "BACKBONE_POINTS_PER_SEGMENT",
    "MAX_THREADS",
]

# RK4 steps per segment of the continuous model: the tip within 1e-7 of the
# robot's length of a fine solution for the loads of docs/model_rod.md
# (tests/unit/rod/test_accuracy.py holds it); the discrete model takes
# DISCRETE_STEPS_PER_PIECE steps per piece between discs.
DEFAULT_STEPS_PER_SEGMENT = 32
DISCRETE_STEPS_PER_PIECE = 2
# shooting intervals per segment: integrated side by side, they cut the
# sequential steps (the cost) without changing the solution
DEFAULT_INTERVALS_PER_SEGMENT = 8
DEFAULT_TOL = 1e-8
DEFAULT_MAX_ITER = 30
DEFAULT_MIN_STEP = 2.0**-12
BACKBONE_POINTS_PER_SEGMENT = 20
_MODES = ("tension", "displacement")
_HISTORY = 3  # solutions kept for the warm start's extrapolation
# most threads of the C solver's evaluations (ROD_MAX_THREADS of fmu/rod_pool.c)
MAX_THREADS = 8


@functools.cache
def _blas():
    """The process's BLAS thread pools (threadpoolctl), found once."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _vector(name: str, value, unit: str) -> np.ndarray:
    return check_array(name, value, (3,), what=f"x, y, z in the base frame, {unit}")


def in_loop(exc: ConvergenceError, t: float, q) -> ConvergenceError:
    """A failed solve of a loop's rod plant, told when and at which lengths it failed.

    The Python plant and its C twin raise the same error through this.

    Parameters
    ----------
    exc : ConvergenceError
        The solver's error (its residual, iterations and fraction are kept).
    t : float
        Loop time, s.
    q : sequence of float
        Tendon lengths, mm.
    """
    lengths = ", ".join(f"{v:.6g}" for v in q)
    return ConvergenceError(
        f"the rod plant at t = {t:.6g} s, tendon lengths q = ({lengths}) mm: {exc}",
        residual=exc.residual,
        iterations=exc.iterations,
        fraction=exc.fraction,
    )


class RodSolver:
    """Warm-started solver of the rod statics: keeps its last solution and Jacobian.

    Each call starts from the previous solution (same mode and gravity on
    or off) with its Jacobian (a chord step, refreshed when a step does not
    shrink the residual enough); if that fails, the loads are moved from
    the previous ones to the new ones by continuation.  The first call, or
    one after :meth:`reset`, starts from the unloaded robot.

    Parameters
    ----------
    model : RodModel, optional
        The robot (default ``RodModel()``: the paper's robot).
    steps_per_segment : int, optional
        RK4 steps per segment (continuous model: a multiple of
        ``intervals_per_segment``; discrete model: a multiple of the discs
        per segment).  Default 32 (continuous), 2 per disc (discrete).
    intervals_per_segment : int, optional
        Shooting intervals per segment of the continuous model (default 8,
        or the largest divisor of ``steps_per_segment`` up to 8);
        the result does not depend on it beyond the tolerance.
    tol : float, optional
        Largest scaled residual accepted (forces in ``EI/L^2``, moments in
        ``EI/L``, tensions in ``EI/(L d)``, lengths in ``d``).  Default 1e-8.
    max_iter : int, optional
        Most Newton steps per attempt (default 30).
    """

    def __init__(
        self,
        model: RodModel | None = None,
        *,
        steps_per_segment: int | None = None,
        intervals_per_segment: int | None = None,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
    ):
        self.model = RodModel() if model is None else model
        if not isinstance(self.model, RodModel):
            raise ParameterError(
                f"model must be a tdcr_sys.rod.RodModel, got {type(model).__name__}",
                name="model",
                value=model,
            )
        discrete = self.model.tendon_model == "discrete"
        per = self.model.discs_per_segment if discrete else None
        if steps_per_segment is None:
            steps_per_segment = (
                per * DISCRETE_STEPS_PER_PIECE if discrete else DEFAULT_STEPS_PER_SEGMENT
            )
        sps = check_integer("steps_per_segment", steps_per_segment, 1, 100_000)
        if intervals_per_segment is None:
            # the default, or the largest divisor of the steps below it
            ips = max(i for i in range(1, DEFAULT_INTERVALS_PER_SEGMENT + 1) if sps % i == 0)
        else:
            ips = check_integer("intervals_per_segment", intervals_per_segment, 1, 1000)
        unit = per if discrete else ips
        if sps % unit:
            what = "discs per segment" if discrete else "intervals_per_segment"
            raise ParameterError(
                f"steps_per_segment must be a multiple of the {what} ({unit}), got {sps}",
                name="steps_per_segment",
                value=sps,
                allowed=f"multiples of {unit}",
            )
        self.steps_per_segment = sps
        self.intervals_per_segment = ips
        self.tol = check_number("tol", tol, 0.0, lo_open=True)
        self.max_iter = check_integer("max_iter", max_iter, 1, 10_000)
        self._systems: dict = {}
        self._key = None
        self._history: list = []  # the last converged states of self._key, oldest first

    def reset(self) -> None:
        """Forget the last solutions: the next call starts from the unloaded robot."""
        self._key, self._history = None, []

    def _system(self, mode: str, gravity: bool) -> System:
        key = (mode, gravity)
        if key not in self._systems:
            self._systems[key] = System(
                self.model, self.steps_per_segment, self.intervals_per_segment, mode, gravity
            )
        return self._systems[key]

    def _loads(self, mode, values, tip_force, tip_moment, gravity) -> Loads:
        m = self.model
        if mode == "tension":
            tau = check_array(
                "tensions", values, (m.n_tendons,), what="N, in the tendon order of q"
            )
            if np.any(tau < 0.0):
                raise ParameterError(
                    f"tensions must be >= 0 N (a tendon cannot push), got {tau.tolist()}",
                    name="tensions",
                    value=values,
                    allowed=">= 0",
                )
            act = (tau, None)
        else:
            disp = check_array(
                "displacements", values, (m.n_tendons,), what="mm, shortening positive"
            )
            free = m.straight_lengths() - disp
            if np.any(free <= 0.0):
                raise ParameterError(
                    "displacements must leave every tendon a positive length (below its "
                    f"straight length {m.straight_lengths().tolist()} mm), got {disp.tolist()}",
                    name="displacements",
                    value=values,
                )
            act = (None, free)
        return Loads(
            *act,
            _vector("tip_force", tip_force, "N"),
            _vector("tip_moment", tip_moment, "N*mm"),
            _vector("gravity", gravity, "m/s^2"),
        )

    def _solve(self, mode, values, tip_force, tip_moment, gravity) -> StaticsResult:
        loads = self._loads(mode, values, tip_force, tip_moment, gravity)
        grav = bool(np.any(loads.gravity != 0.0))
        system = self._system(mode, grav)
        key = (mode, grav)
        if key != self._key:
            self._key, self._history = key, []
        # the Newton matrices are a few hundred rows: BLAS threads only contend
        # for them (a solve took 5x longer with two threads on two busy cores)
        with _blas().limit(limits=1, user_api="blas"):
            state, iterations = cont.solve(
                system, loads, self.tol, self.max_iter, DEFAULT_MIN_STEP, self._history
            )
        self._history = (self._history + [state])[-_HISTORY:]
        return StaticsResult(system, state, iterations)

    def solve_tensions(
        self,
        tensions,
        *,
        tip_force=(0.0, 0.0, 0.0),
        tip_moment=(0.0, 0.0, 0.0),
        gravity=(0.0, 0.0, 0.0),
    ) -> StaticsResult:
        """Equilibrium for given tendon tensions.

        Parameters
        ----------
        tensions : array_like, shape (n m,)
            Tendon tensions, N (>= 0), in the tendon order of ``q``.
        tip_force : array_like, shape (3,), optional
            Force at the tip disc's centre, base frame, N.
        tip_moment : array_like, shape (3,), optional
            Moment at the tip, base frame, N*mm.
        gravity : array_like, shape (3,), optional
            Gravitational acceleration, base frame, m/s^2 (e.g. ``(0, 0, -9.81)``).

        Returns
        -------
        StaticsResult

        Raises
        ------
        ConvergenceError
            If no equilibrium is found.
        """
        return self._solve("tension", tensions, tip_force, tip_moment, gravity)

    def solve_displacements(
        self,
        displacements,
        *,
        tip_force=(0.0, 0.0, 0.0),
        tip_moment=(0.0, 0.0, 0.0),
        gravity=(0.0, 0.0, 0.0),
    ) -> StaticsResult:
        """Equilibrium for given tendon displacements; the tensions are solved.

        A tendon is either taut at its commanded length (stretched by its
        tension if ``tendon_stiffness`` is finite) or slack with zero tension.

        Parameters
        ----------
        displacements : array_like, shape (n m,)
            Tendon displacements, mm, shortening positive, from the straight
            robot's lengths: ``displacement = L_straight - q``.
        tip_force : array_like, shape (3,), optional
            Force at the tip disc's centre, base frame, N.
        tip_moment : array_like, shape (3,), optional
            Moment at the tip, base frame, N*mm.
        gravity : array_like, shape (3,), optional
            Gravitational acceleration, base frame, m/s^2.

        Returns
        -------
        StaticsResult

        Raises
        ------
        ConvergenceError
            If no equilibrium is found.
        """
        return self._solve("displacement", displacements, tip_force, tip_moment, gravity)


def statics(
    tensions=None,
    displacements=None,
    *,
    model: RodModel | None = None,
    tip_force=(0.0, 0.0, 0.0),
    tip_moment=(0.0, 0.0, 0.0),
    gravity=(0.0, 0.0, 0.0),
    steps_per_segment: int | None = None,
    intervals_per_segment: int | None = None,
    tol: float = DEFAULT_TOL,
) -> StaticsResult:
    """Statics of the TDCR as a Cosserat rod, from the unloaded robot.

    Give exactly one of ``tensions`` and ``displacements``.  The
    equilibrium returned is the one reached continuously from the robot
    under its actuation alone (an exact arc per segment) as the tip load
    and gravity grow from zero.

    Parameters
    ----------
    tensions : array_like, shape (n m,), optional
        Tendon tensions, N (>= 0), in the tendon order of ``q``.
    displacements : array_like, shape (n m,), optional
        Tendon displacements, mm, shortening positive (``L_straight - q``);
        the tensions are then solved (slack tendons carry none).
    model : RodModel, optional
        The robot (default ``RodModel()``).
    tip_force : array_like, shape (3,), optional
        Force at the tip disc's centre, base frame, N.
    tip_moment : array_like, shape (3,), optional
        Moment at the tip, base frame, N*mm.
    gravity : array_like, shape (3,), optional
        Gravitational acceleration, base frame, m/s^2.
    steps_per_segment : int, optional
        RK4 steps per segment (see :class:`RodSolver`).
    intervals_per_segment : int, optional
        Shooting intervals per segment (see :class:`RodSolver`).
    tol : float, optional
        Largest scaled residual accepted.

    Returns
    -------
    StaticsResult

    Raises
    ------
    ParameterError
        For bad input (negative tension, both or neither actuation given, ...).
    ConvergenceError
        If no equilibrium is found.
    """
    if (tensions is None) == (displacements is None):
        raise ParameterError(
            "give exactly one of tensions (N) and displacements (mm)",
            name="tensions",
            value=(tensions, displacements),
            allowed="tensions or displacements",
        )
    solver = RodSolver(
        model,
        steps_per_segment=steps_per_segment,
        intervals_per_segment=intervals_per_segment,
        tol=tol,
    )
    kw = {"tip_force": tip_force, "tip_moment": tip_moment, "gravity": gravity}
    if tensions is not None:
        return solver.solve_tensions(tensions, **kw)
    return solver.solve_displacements(displacements, **kw)


class StaticsResult(Result):
    """One equilibrium of the rod: tip, discs, backbone, tensions, displacements.

    The tip, tensions and displacements are computed when the result is
    made; discs, backbone samples, base reaction and the constant-curvature
    comparison on first use (one more integration of the solved rod).

    Parameters
    ----------
    system : System
        The shooting system solved.
    state : State
        Its converged state.
    iterations : int
        Newton steps taken.

    Attributes
    ----------
    tip_mm : ndarray, shape (3,)
        Tip disc centre, base frame, mm.
    tip_rotation : ndarray, shape (3, 3)
        Tip disc frame (columns: its axes in the base frame).
    tensions_N : ndarray, shape (n m,)
        Tendon tensions, N (slack tendons 0).
    displacements_mm : ndarray, shape (n m,)
        Tendon displacements, mm, shortening positive (``L_straight - free length``).
    path_lengths_mm : ndarray, shape (n m,)
        Length of every tendon's path from the base disc to its last disc, mm.
    slack : ndarray of bool, shape (n m,)
        Tendons without tension.
    converged : bool
        Whether the residual is within the tolerance.
    iterations : int
        Newton steps taken.
    residual : float
        Largest scaled residual at the solution.
    """

    def __init__(self, system: System, state, iterations: int):
        self._system = system
        self._state = state
        self.model = system.model
        self.mode = system.mode
        loads = state.loads
        self.tip_force_N = loads.force.copy()
        self.tip_moment_Nmm = loads.moment.copy()
        self.gravity_m_s2 = loads.gravity.copy()
        self.tip_mm = cont.tip_of(system, state.ev)
        self.tip_rotation = state.ev.rot_tip[0]
        tau = np.array(system.tensions(state.x, loads), dtype=float)
        # the complementarity holds to the tolerance: a slack tendon's tension
        # is zero to within tol * T_ref, shown as zero
        tau[np.abs(tau) <= 10.0 * state.residual * system.tau_ref] = 0.0
        self.tensions_N = tau
        self.path_lengths_mm = state.ev.lengths[0].copy()
        if self.mode == "displacement":
            free = loads.lengths
        else:
            free = self.path_lengths_mm / (1.0 + tau / self.model.tendon_stiffness)
        self.displacements_mm = self.model.straight_lengths() - free
        self.slack = tau == 0.0
        self.converged = bool(state.converged)
        self.iterations = int(iterations)
        self.residual = float(state.residual)

    # ------------------------------------------------------------ lazy numbers
    @functools.cached_property
    def _discs(self) -> dict:
        return sample(self._system, self._state, self.model.disc_arc_lengths())

    @functools.cached_property
    def backbone(self) -> dict:
        """Samples along the backbone (see :func:`tdcr_sys.rod.sampling.sample`).

        ``BACKBONE_POINTS_PER_SEGMENT`` points per segment plus the base:
        ``s`` (mm), ``positions`` (mm), ``rotations``, ``strains``,
        ``force`` (N) and ``moment`` (N*mm) of the backbone's cross-section.
        """
        s = [0.0]
        start = 0.0
        for length in self.model.robot.segment_lengths:
            s += list(
                start
                + length
                * np.arange(1, BACKBONE_POINTS_PER_SEGMENT + 1)
                / BACKBONE_POINTS_PER_SEGMENT
            )
            start += length
        return sample(self._system, self._state, np.array(s))

    def sample(self, s) -> dict:
        """The backbone at arc lengths ``s`` (mm): see :func:`tdcr_sys.rod.sampling.sample`.

        Parameters
        ----------
        s : array_like, shape (S,)
            Arc lengths from the base, mm, in ``[0, total length]``.

        Returns
        -------
        dict
            ``s``, ``positions`` (mm), ``rotations``, ``strains`` ``(v, u)``,
            ``force`` (N) and ``moment`` (N*mm) of the cross-section, base frame.
        """
        s = check_array("s", s, what="arc lengths, mm").reshape(-1)
        total = self.model.total_length
        if np.any(s < 0.0) or np.any(s > total):
            raise ParameterError(
                f"s must lie in [0, {total:g}] mm, got {s.min():g} to {s.max():g}",
                name="s",
                value=s,
                allowed=f"[0, {total:g}]",
            )
        return sample(self._system, self._state, s)

    @property
    def discs_mm(self) -> np.ndarray:
        """Disc centres, base frame, mm: one row per disc, the base disc first."""
        return self._discs["positions"]

    @property
    def disc_rotations(self) -> np.ndarray:
        """Disc frames (columns: axes in the base frame), the base disc first."""
        return self._discs["rotations"]

    @functools.cached_property
    def base_reaction(self) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and moment (N*mm, about the base disc centre) of the clamp on the backbone."""
        return base_reaction(self._system, self._state)

    @functools.cached_property
    def cc(self) -> dict:
        """The constant-curvature robot of the same free tendon lengths (Robot kinematics).

        ``psi`` (2n, rad), ``tip_mm`` (3,), ``backbone_mm`` (samples, 3),
        ``tip_distance_mm``: how far the rod's tip is from it.
        """
        robot = self.model.robot
        q = self.model.straight_lengths() - self.displacements_mm
        psi = robot.config_from_tendons(q)
        tip = robot.tip(psi)
        return {
            "psi": psi,
            "tip_mm": tip,
            "backbone_mm": robot.backbone(psi, BACKBONE_POINTS_PER_SEGMENT),
            "tip_distance_mm": float(np.linalg.norm(tip - self.tip_mm)),
        }

    # ------------------------------------------------------------ protocol
    def to_dict(self) -> dict:
        """The result's numbers as JSON types (what ``tdcr-sys statics --json`` prints)."""
        force, moment = self.base_reaction
        cc = self.cc
        return {
            "mode": self.mode,
            "tip_mm": self.tip_mm.tolist(),
            "tip_rotation": self.tip_rotation.tolist(),
            "discs_mm": self.discs_mm.tolist(),
            "tensions_N": self.tensions_N.tolist(),
            "displacements_mm": self.displacements_mm.tolist(),
            "path_lengths_mm": self.path_lengths_mm.tolist(),
            "slack": self.slack.tolist(),
            "tip_force_N": self.tip_force_N.tolist(),
            "tip_moment_Nmm": self.tip_moment_Nmm.tolist(),
            "gravity_m_s2": self.gravity_m_s2.tolist(),
            "base_force_N": force.tolist(),
            "base_moment_Nmm": moment.tolist(),
            "backbone_mm": self.backbone["positions"].tolist(),
            "backbone_s_mm": self.backbone["s"].tolist(),
            "cc_psi": cc["psi"].tolist(),
            "cc_tip_mm": cc["tip_mm"].tolist(),
            "cc_tip_distance_mm": cc["tip_distance_mm"],
            "converged": self.converged,
            "iterations": self.iterations,
            "residual": self.residual,
            "model": self.model.as_dict(),
            "steps_per_segment": int(
                self._system.steps * self._system.n_int // self.model.n_segments
            ),
        }

    def report(self) -> str:
        """The result as text: tip position and frame, tensions, displacements."""
        from tdcr_sys.rod.report import statics_text

        return statics_text(self)

    def figures(self) -> dict:
        """``{"statics": Figure}``: the backbone beside the constant-curvature shape."""
        from tdcr_sys.plotting.rod import statics_figure

        cc = self.cc
        return {
            "statics": statics_figure(
                backbone_mm=self.backbone["positions"],
                discs_mm=self.discs_mm,
                cc_backbone_mm=cc["backbone_mm"],
                tip_mm=self.tip_mm,
                cc_tip_mm=cc["tip_mm"],
                segment_points=BACKBONE_POINTS_PER_SEGMENT,
                disc_radius=self.model.robot.disc_radius,
                disc_rotations=self.disc_rotations,
            )
        }
