"""The mechanics plant: the robot as a Cosserat rod that bends under load.

The CC plant is the model the controller inverts, so a loop on it tests the
controller against itself.  This plant is the field's stand-in for the real
robot (docs/model_rod.md): its state is the commanded tendon lengths ``q``
(mm), which the motors move at ``q_dot`` (mm/s) as for the CC plant; at
every step the rod's statics are solved for those lengths (tendons taut at
their length or slack, :class:`tdcr_sys.rod.statics.RodSolver`, warm-started
from the previous step) under the tip load of that time and gravity.  Its
outputs are what the controller can measure:

* ``p`` -- the rod's tip (mm): what a tracker sees;
* ``psi`` -- the CC configuration of ``q`` (rad): what the encoders tell,
  the exact inverse of the tendon map, as the CC plant's;
* ``q`` -- the tendon lengths (mm);
* ``tension`` -- the tendon tensions (N), a signal of this plant only;
* ``rot`` -- the tip frame (row-major), for the orientation tasks.

The tip load is a force (N) and a moment (N*mm) in the base frame at the
tip disc's centre: constant, a step from a time on, or any function of
time; the outputs then depend on the time too (still not on ``q_dot``: no
direct feedthrough).
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.block import Block, dt_kw, signal
from tdcr_sys.errors import ConvergenceError, ParameterError
from tdcr_sys.plants.base import Plant
from tdcr_sys.rod.model import RodModel
from tdcr_sys.rod.statics import MAX_THREADS, RodSolver, in_loop
from tdcr_sys.validation import check_array, check_integer, check_number

__all__ = ["CosseratPlant", "TipLoad", "RodMetrics", "step_load"]


class TipLoad:
    """A tip load of time: ``force(t)`` (N) and ``moment(t)`` (N*mm), base frame.

    Parameters
    ----------
    force : array_like (3,) or callable, optional
        A constant force, N, or ``t -> (fx, fy, fz)``.
    moment : array_like (3,) or callable, optional
        A constant moment, N*mm, or ``t -> (mx, my, mz)``.
    start : float, optional
        Time from which a constant load acts, s (0: always); before it
        the tip is free.
    """

    def __init__(self, force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0), start: float = 0.0):
        self.start = check_number("tip_force_time", start, 0.0, unit="s")
        self._force = _of_time("tip_force", force, "N")
        self._moment = _of_time("tip_moment", moment, "N mm")

    def force(self, t: float) -> np.ndarray:
        """The tip force at time ``t``, N.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self._force(t) if t >= self.start else np.zeros(3)

    def moment(self, t: float) -> np.ndarray:
        """The tip moment at time ``t``, N*mm.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return self._moment(t) if t >= self.start else np.zeros(3)

    def describe(self) -> dict:
        """What summaries record of the load (constant parts; a function is named so)."""
        return {
            "tip_force_N": getattr(self._force, "value", "function of time"),
            "tip_moment_Nmm": getattr(self._moment, "value", "function of time"),
            "tip_force_time_s": self.start,
        }


def _of_time(name: str, value, unit: str):
    """``t -> ndarray (3,)`` of a constant vector or of a callable, checked when called."""
    if callable(value):

        def of_t(t):
            v = np.asarray(value(t), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ParameterError(
                    f"{name}(t) must return 3 finite numbers, {unit}; at t = {t:g} s it "
                    f"returned {v!r}",
                    name=name,
                    value=v.tolist(),
                )
            return v

        return of_t
    v = check_array(name, value, (3,), what=f"x, y, z in the base frame, {unit}")

    def constant(t):
        return v

    constant.value = v.tolist()
    return constant


def step_load(force=(0.0, 0.0, 0.0), time: float = 0.0, moment=(0.0, 0.0, 0.0)) -> TipLoad:
    """A constant tip force (N) and moment (N*mm) from ``time`` (s) on: the CLI's ``--tip-force``.

    Parameters
    ----------
    force : array_like (3,), optional
        Tip force, base frame, N.
    time : float, optional
        When the load starts, s.
    moment : array_like (3,), optional
        Tip moment, base frame, N*mm.
    """
    return TipLoad(force, moment, time)


class CosseratPlant(Plant):
    """The robot as a Cosserat rod (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The robot's geometry (its CC model gives ``psi`` and the straight
        tendon lengths).
    rod : RodModel, optional
        Material, backbone, discs and tendons (default ``RodModel(robot=robot)``:
        the project's nitinol backbone, docs/model_rod.md).
    load : TipLoad, optional
        The tip load (default none).
    gravity : array_like (3,), optional
        Gravitational acceleration in the base frame, m/s^2 (default none).
    threads : int, optional
        Threads of the compiled engine's C rod solver (1 to 8, default 1):
        each evaluation's shooting intervals split among them, the same
        solution bit for bit.  The Python solver is serial.
    **solver
        Options of :class:`tdcr_sys.rod.statics.RodSolver` (``steps_per_segment``,
        ``intervals_per_segment``, ``tol``, ``max_iter``).
    """

    kind = "cosserat"

    def __init__(
        self, robot, rod: RodModel | None = None, load=None, gravity=None, threads=1, **solver
    ):
        super().__init__(robot)
        self.threads = check_integer("threads", threads, 1, MAX_THREADS)
        if rod is None:
            rod = RodModel(robot=robot)
        if not isinstance(rod, RodModel):
            raise ParameterError(f"rod must be a tdcr_sys.rod.RodModel, got {rod!r}", name="rod")
        if rod.robot != robot:
            raise ParameterError(
                "the rod's robot differs from the loop's: build the RodModel from the same Robot",
                name="rod",
            )
        self.rod = rod
        self.load = TipLoad() if load is None else load
        if not isinstance(self.load, TipLoad):
            raise ParameterError(
                f"load must be a tdcr_sys.plants.cosserat.TipLoad, got {load!r}", name="load"
            )
        zero = (0.0, 0.0, 0.0)
        what = "x, y, z in the base frame, m/s^2"
        self.gravity = check_array("gravity", zero if gravity is None else gravity, (3,), what=what)
        self.solver_options = dict(solver)
        #: solves and Newton iterations of every block's solver so far (benchmarks read it)
        self.solver_stats = {"solves": 0, "iterations": 0}
        self._straight = np.asarray(rod.straight_lengths(), dtype=float)
        self._tip = None  # the warm outputs of tip(), made on its first call

    def __getstate__(self):
        # the warm solver of tip() is a closure: a copy starts its own
        return {**self.__dict__, "_tip": None}

    #: the rod's fields a spec may set (:class:`tdcr_sys.rod.model.RodModel`)
    ROD_OPTIONS = (
        "youngs_modulus",
        "poisson",
        "backbone_radius",
        "discs_per_segment",
        "backbone_density",
        "disc_mass",
        "tendon_stiffness",
        "tendon_model",
        "joints",
    )

    #: every option of a spec (:meth:`from_options`): the load, then the rod's fields
    OPTIONS = ("tip_force", "tip_force_time", "tip_moment", "gravity", "threads", *ROD_OPTIONS)
    #: the metrics a run on this plant adds (:class:`RodMetrics`)
    METRICS = ("max_tension_N", "max_tension_per_tendon_N", "max_cc_gap_mm", "max_cc_gap_time_s")

    @classmethod
    def from_options(
        cls,
        robot,
        tip_force=(0.0, 0.0, 0.0),
        tip_force_time: float = 0.0,
        tip_moment=(0.0, 0.0, 0.0),
        gravity=(0.0, 0.0, 0.0),
        threads=1,
        **rod,
    ) -> CosseratPlant:
        """The rod plant of a spec: a step tip load, gravity and the rod's fields.

        Parameters
        ----------
        robot : Robot
            The loop's robot.
        tip_force : array_like (3,), optional
            Tip force from ``tip_force_time`` on, base frame, N.
        tip_force_time : float, optional
            When the tip load starts, s (default 0).
        tip_moment : array_like (3,), optional
            Tip moment from ``tip_force_time`` on, base frame, N*mm.
        gravity : array_like (3,), optional
            Gravitational acceleration, base frame, m/s^2.
        threads : int, optional
            Threads of the compiled engine's rod solver (1 to 8).
        **rod
            Fields of :class:`tdcr_sys.rod.model.RodModel` (:attr:`ROD_OPTIONS`:
            ``youngs_modulus`` GPa, ``poisson``, ``backbone_radius`` mm, ...).
        """
        unknown = sorted(set(rod) - set(cls.ROD_OPTIONS))
        if unknown:
            raise ParameterError(
                f"unknown option(s) of the cosserat plant: {', '.join(unknown)}",
                name=unknown[0],
                allowed=cls.OPTIONS,
            )
        if rod.get("tendon_stiffness", 0.0) is None:
            rod["tendon_stiffness"] = math.inf  # JSON's way of saying inextensible
        model = RodModel(robot=robot, **rod)
        load = step_load(tip_force, tip_force_time, tip_moment)
        return cls(robot, model, load, gravity, threads=threads)

    def options(self) -> dict | None:
        """The spec's options (:meth:`from_options`); None if the load is a function of time."""
        load = self.load.describe()
        if not isinstance(load["tip_force_N"], list) or not isinstance(
            load["tip_moment_Nmm"], list
        ):
            return None
        if self.solver_options:
            return None
        defaults = RodModel(robot=self.robot)
        rod = {
            name: getattr(self.rod, name)
            for name in self.ROD_OPTIONS
            if getattr(self.rod, name) != getattr(defaults, name)
        }
        if math.isinf(rod.get("tendon_stiffness", 0.0)):
            rod["tendon_stiffness"] = None
        return {
            "tip_force": load["tip_force_N"],
            "tip_force_time": load["tip_force_time_s"],
            "tip_moment": load["tip_moment_Nmm"],
            "gravity": self.gravity.tolist(),
            **({"threads": self.threads} if self.threads != 1 else {}),
            **rod,
        }

    def block(self, dt: float, orientation: bool = False):
        """The rod plant's block at ``dt`` (s, 0: continuous), with its own warm-started solver.

        Parameters
        ----------
        dt : float
            0 for continuous time, else the sample time, s.
        orientation : bool, optional
            Also output the tip frame ``rot[0..8]`` (row-major).

        Returns
        -------
        tdcr_sys.block.Block
            Input ``q_dot`` (mm/s); outputs ``p`` (mm), ``psi`` (rad), ``q``
            (mm), ``tension`` (N) and with ``orientation`` ``rot``; states
            ``q`` (mm).
        """
        robot = self.robot
        nt = robot.n_tendons
        kw = dt_kw(dt)
        step = kw["dt"]
        outputs = self.outputs_of(orientation)

        if step > 0:

            def updfcn(t, x, u, params):
                return x + step * u

        else:

            def updfcn(t, x, u, params):
                return u

        def outfcn(t, x, u, params):
            return outputs(t, x)

        labels = signal("p", 3) + signal("psi", robot.n_config) + signal("q", nt)
        labels += signal("tension", nt) + (signal("rot", 9) if orientation else [])
        return Block(
            updfcn,
            outfcn,
            inputs=signal("q_dot", nt),
            outputs=labels,
            states=signal("q", nt),
            name="plant",
            feedthrough=False,
            caption="Cosserat rod: the statics of q under the tip load",
            **kw,
        )

    def outputs_of(self, orientation: bool = False):
        """``outputs(t, q) -> list``: the plant's outputs at a time (s) and tendon lengths (mm).

        One warm-started solver per call of this method; the last
        evaluation is kept, so asking again at the same time and state
        (python-control does, and a step's evaluation and its recording)
        solves nothing.

        Parameters
        ----------
        orientation : bool, optional
            Also the tip frame, row-major.
        """
        robot, load, gravity = self.robot, self.load, self.gravity
        solver = RodSolver(self.rod, **self.solver_options)
        inverse = robot.config_from_tendons_list
        straight = self._straight
        stats = self.solver_stats
        last = [None, None]

        def outputs(t: float, x) -> list:
            q = np.asarray(x, dtype=float)
            key = (float(t), q.tobytes())
            if last[0] == key:
                return last[1]
            ql = q.tolist()
            psi = inverse(ql)
            if not math.isfinite(sum(psi)):
                # no rod solves these lengths (the block reports the NaN on p)
                rest = [math.nan] * (len(ql) + (9 if orientation else 0))
                return [math.nan] * 3 + psi + ql + rest
            try:
                res = solver.solve_displacements(
                    straight - q,
                    tip_force=load.force(t),
                    tip_moment=load.moment(t),
                    gravity=gravity,
                )
            except ConvergenceError as exc:
                raise in_loop(exc, t, ql) from exc
            stats["solves"] += 1
            stats["iterations"] += int(res.iterations)
            if not res.converged:
                raise ConvergenceError(
                    f"the rod's statics did not converge at t = {t:.6g} s "
                    f"(residual {res.residual:.3g})",
                    residual=res.residual,
                )
            out = [*res.tip_mm.tolist(), *psi, *ql, *res.tensions_N.tolist()]
            if orientation:
                out += np.asarray(res.tip_rotation, dtype=float).reshape(-1).tolist()
            last[0], last[1] = key, out
            return out

        return outputs

    def tip(self, states) -> np.ndarray:
        """The rod's tip (mm) at each column of a run's states, under the steady load.

        The steady load is the tip load from its start on (a function of
        time: its value at the start) and gravity; a run's recorded ``p`` is
        the tip under the load of its time.  What an equilibrium's tip is.
        The solver is warm-started from the previous column (and call), so
        where a load has two equilibria the tip is the one reached
        continuously from the previous state.

        Parameters
        ----------
        states : array_like, shape (n_states, N)
            Tendon lengths, mm.
        """
        # One warm solver for every call: the equilibrium search asks for the
        # tip of each chunk of its run, and a cold start under load takes
        # hundreds of times as long as a warm step.
        if self._tip is None:
            self._tip = self.outputs_of()
        outputs = self._tip
        q = np.asarray(states, dtype=float)[: self.robot.n_tendons]
        t = self.load.start
        return np.array([outputs(t, col)[:3] for col in q.T]).reshape(-1, 3).T

    def describe(self) -> str:
        """``cosserat``."""
        return "cosserat"

    def metrics(self, labels, engine: str = "fast"):
        """The rod's metrics: peak tension (N) and the rod-vs-CC tip gap (mm).

        Parameters
        ----------
        labels : sequence of str
            The loop's output labels (``p``, ``psi``, ``tension``).
        engine : str
            The run's engine: on ``"compiled"`` the CC tips come from the C
            kinematics (the engine's twin, a batch per chunk).

        Returns
        -------
        RodMetrics
        """
        return RodMetrics(labels, self.robot, engine)

    def record(self) -> dict:
        """What a run's summary records of the plant: the rod, the load, gravity."""
        return {
            "plant": "cosserat",
            "rod": self.rod.as_dict(),
            **self.load.describe(),
            "gravity_m_s2": self.gravity.tolist(),
        }


def _compiled_tips(robot):
    """CC tips (mm) of ``psi`` columns (rad) by the C kinematics, a batch at a time."""
    from tdcr_sys.compiled.blocks import tip

    def tips(psi):
        return tip(robot, np.ascontiguousarray(psi.T)).T

    return tips


class RodMetrics:
    """A run's peak tendon tension and how far the rod's tip is from the CC tip of ``psi``.

    The CC tip of the measured ``psi`` (the encoders' configuration) is
    where the controller believes the tip is; the rod's tip (``p``) is
    where it is.  Their distance is the model error the loop rejects.

    Parameters
    ----------
    labels : sequence of str
        The loop's output labels.
    robot : Robot
        The CC kinematics.
    engine : str
        The run's engine: ``"compiled"`` takes the CC tips from the C
        kinematics in one batch per chunk (the per-step Python tips were a
        tenth of a compiled run's time), any other from :class:`Robot`.
    """

    def __init__(self, labels, robot, engine: str = "fast"):
        labels = list(labels)
        self.robot = robot
        self._cc_tips = _compiled_tips(robot) if engine == "compiled" else self._python_tips
        self.p_rows = [labels.index(f"p[{i}]") for i in range(3)]
        self.psi_rows = [labels.index(f"psi[{i}]") for i in range(robot.n_config)]
        self.t_rows = [labels.index(f"tension[{i}]") for i in range(robot.n_tendons)]
        self.tension_max = -math.inf
        self.tension_each = np.full(robot.n_tendons, -math.inf)
        self.gap_max = -math.inf
        self.gap_at = math.nan

    def add(self, times, y) -> None:
        """Take a chunk of steps.

        Parameters
        ----------
        times : ndarray, shape (n,)
            Their times, s.
        y : ndarray
            The loop's outputs, one column per step.
        """
        tension = y[self.t_rows]
        self.tension_each = np.maximum(self.tension_each, tension.max(axis=1))
        self.tension_max = float(self.tension_each.max())
        cc = self._cc_tips(y[self.psi_rows])
        gap = np.linalg.norm(y[self.p_rows] - cc, axis=0)
        k = int(np.argmax(gap))
        if gap[k] > self.gap_max:
            self.gap_max, self.gap_at = float(gap[k]), float(times[k])

    def _python_tips(self, psi):
        """CC tips (mm), one column per column of ``psi`` (rad)."""
        return np.array([self.robot.tip_shared(col.tolist()) for col in psi.T]).T

    def result(self) -> dict:
        """``max_tension_N``, ``max_tension_per_tendon_N``, ``max_cc_gap_mm`` and its time, s."""
        return {
            "max_tension_N": self.tension_max,
            "max_tension_per_tendon_N": self.tension_each.tolist(),
            "max_cc_gap_mm": self.gap_max,
            "max_cc_gap_time_s": self.gap_at,
        }
