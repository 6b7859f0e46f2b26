"""The operating point of a stability analysis: an equilibrium of the loop with a fixed target.

``ct.find_operating_point`` only converges from near an equilibrium, so the
equilibrium is first *reached by simulation*: the continuous loop with the
target frozen is stepped with explicit Euler steps (which is the discrete
loop at a step ``h``) from the start configuration (default: straight, as
in the paper's experiments) until the tendon rates are below ``1e-6``
mm/s, then refined with ``ct.find_operating_point`` (Levenberg-Marquardt:
the Jacobian is singular in the three common-mode directions).  An
equilibrium needs ``e = 0`` *and* a zero null-space term
``(I - J# J)(psi0 - psi) = 0``; both are checked with plain numpy, as are
the conditions for a linearization to mean anything: no straight segment
(where ``phi`` is undefined and ``psi(q)`` is not differentiable), a
full-rank task Jacobian and no tendon at a length limit.  Where these
fail, :class:`tdcr_sys.errors.NoEquilibriumError` says why.  An
orientation task's equilibrium (``task="pointing"`` or ``"pose"``) also
has a fixed desired orientation (:mod:`tdcr_sys.stability.tasks`), needs
``e_o = 0`` and takes the null space of its own task Jacobian.

The equilibrium is a 3-parameter family in tendon space (any common mode);
saturation on the way there shifts the common mode, so the reached tendon
lengths differ from ``tendon_lengths(psi)`` by a uniform offset per
segment.  With the paper's null-space objective several targets have no
clean equilibrium: the term drives a bending angle to 0, where it jumps,
and the loop keeps the tip on target while the tendons chatter (e.g.
(30, 0, 135) and the spiral's start (50, 0, 120)).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import control as ct
import numpy as np

from tdcr_sys.errors import NoEquilibriumError, ParameterError, UnreachableError
from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.parameters import TASKS, orientation_task
from tdcr_sys.plants import plant_spec
from tdcr_sys.redundancy import nullspace_term
from tdcr_sys.robot import Robot, beyond_reach
from tdcr_sys.stability.limits import SEARCH_STEPS_MAX, check_config, check_k0, check_kp
from tdcr_sys.stability.report import fmt_vec
from tdcr_sys.stability.search import (
    _SEARCH_KP_MAX,
    _SWITCH_RATE,
    _diagnostics,
    _euler_search,
    _not_settled,
    _Search,
    _search_gains,
    plant_tip,
)
from tdcr_sys.stability.tasks import (
    TASK_STABILITY_PARAMS,
    check_pointing_target,
    fixed_orientation,
    orientation_error_deg,
    task_residuals,
)
from tdcr_sys.validation import check_array, check_names, check_number, distance_text

__all__ = [
    "DEFAULT_TARGET",
    "ERROR_TOL",
    "RATE_CLEAN",
    "STABILITY_PARAMS",
    "Equilibrium",
    "check_target",
    "check_search_time",
    "check_stability_params",
    "find_equilibrium",
    "fixed_target_loop",
    "operating_point",
    "search_step",
]

# The circle's start point (eq. 14 at t = 0), mm: the default target.
DEFAULT_TARGET = (50.0, 0.0, 90.0)

# Equilibrium tests.  Rates in mm/s, errors in mm, null-space term in rad.
_RATE_TOL = 1e-9  # |q_dot| accepted at the refined equilibrium
# |q_dot| (mm/s) beyond which an equilibrium is not clean: the tendons still
# move.  Wider than _RATE_TOL, for a plant solved to a tolerance (the rod's
# statics leave ~1e-7 mm/s of solver noise in the rate).
RATE_CLEAN = 1e3 * _RATE_TOL
ERROR_TOL = 1e-8  # |e| accepted, mm
_NULL_TOL = 1e-8  # |(I - J#J)(psi0 - psi)| accepted
# Below this bending angle (rad) a segment counts as straight: phi is then
# ill-defined and theta = hypot(u, v) is not differentiable in the tendon
# lengths, so there is no smooth linearization.
_STRAIGHT_THETA = 1e-3

# Block parameters the analysis accepts besides kp, k0 and psi0: it
# linearizes about an undisturbed equilibrium, so disturbance parameters
# (and the saturation mode, which only acts beyond the linear region) are
# not among them.
STABILITY_PARAMS = ("damping", "objective", "omega_max", "pulley_radius", "hold")


def check_stability_params(params: dict, task: str = TASKS[0]) -> dict:
    """A copy of ``params`` after refusing names the analysis does not accept.

    Parameters
    ----------
    params : dict
        Block parameters; names from :data:`STABILITY_PARAMS` (their values
        are checked by :func:`tdcr_sys.loop.closed_loop`), and for an
        orientation task those of :data:`tdcr_sys.parameters.TASK_PARAMS`.
    task : str, optional
        The task analysed.
    """
    extra = TASK_STABILITY_PARAMS if orientation_task(task) else ()
    check_names("or unsupported parameter", params, STABILITY_PARAMS + extra)
    return dict(params)


def check_target(robot: Robot, name: str, value) -> np.ndarray:
    """Return a tip position (mm) as a float array (3,) within the robot's reach.

    A position beyond the reach is refused by its coordinates first, so
    that no distance of a huge value is ever computed.

    Parameters
    ----------
    robot : Robot
        Gives the reach, mm.
    name : str
        The name in the message (e.g. ``"target"``).
    value : array_like (3,)
        Tip position, mm.

    Raises
    ------
    UnreachableError
        When the position is farther from the base than the reach.
    """
    p = check_array(name, value, (3,), what="mm")
    reach = robot.reach()
    beyond = beyond_reach(p, reach)
    if beyond is not None:
        far = distance_text(*beyond)
        raise UnreachableError(
            f"{name} ({p[0]:g}, {p[1]:g}, {p[2]:g}) mm is unreachable: it is {far} mm "
            f"from the base, the robot reaches at most {reach:.3f} mm",
            name=name,
            value=p.tolist(),
            allowed=reach,
        )
    return p


def _resolve_target(robot: Robot, target, psi0) -> np.ndarray:
    """Target tip position, mm: given, else FK(psi0), else the circle's start point."""
    if target is None:
        target = robot.tip(psi0) if psi0 is not None else np.array(DEFAULT_TARGET)
    return check_target(robot, "target", target)


def search_step(kp: float, k0: float) -> float:
    """Euler step of the equilibrium search for these gains, s.

    Explicit Euler is stable for h ``|lambda|`` < 2; ``0.2 / rate`` keeps it
    well inside for the task (-Kp, searched at ``min(Kp, 50)``) and
    null-space (~ -k0 times the curvature) modes; at most 0.01 s.

    Parameters
    ----------
    kp, k0 : float
        Gains, 1/s.
    """
    return min(0.01, 0.2 / max(min(kp, _SEARCH_KP_MAX), k0, 1e-9))


def check_search_time(t_max, kp: float, k0: float, name: str = "t_max") -> float:
    """Return ``t_max`` (s) if the search needs at most SEARCH_STEPS_MAX Euler steps for it.

    Parameters
    ----------
    t_max : float
        Longest loop time simulated while searching, s (> 0).
    kp, k0 : float
        Gains, 1/s (checked), which set the Euler step (:func:`search_step`).
    name : str, optional
        The name in the message (e.g. ``"--t-max"``).

    Raises
    ------
    ParameterError
        Beyond the limit, saying the step and the largest ``t_max`` allowed.
    """
    h = search_step(kp, k0)
    longest = SEARCH_STEPS_MAX * h
    try:
        return check_number(name, t_max, 0.0, longest, lo_open=True, unit="s")
    except ParameterError as exc:
        raise ParameterError(
            f"{exc} (the search takes Euler steps of {h:.3g} s at kp = {kp:g}, k0 = {k0:g} "
            f"1/s, at most {SEARCH_STEPS_MAX} of them)",
            name=name,
            value=t_max,
            allowed=exc.allowed,
        ) from None


def fixed_target_loop(
    robot: Robot,
    target,
    dt: float,
    kp,
    k0,
    psi0,
    params: dict,
    task: str = TASKS[0],
    pointing_target=None,
    plant=None,
):
    """The closed loop of :func:`tdcr_sys.loop.closed_loop` with a fixed target, undisturbed.

    Parameters
    ----------
    robot : Robot
        Kinematics.
    target : array_like (3,)
        Fixed target P_d, mm.
    dt : float
        0 for the continuous loop, else the sample time, s.
    kp, k0 : float
        Gains, 1/s.
    psi0 : array_like (6,) or None
        Null-space target, rad (None: straight).
    params : dict
        Further block parameters (see :data:`STABILITY_PARAMS`).
    task : str, optional
        What the loop controls (:data:`tdcr_sys.parameters.TASKS`).
    pointing_target : array_like (3,), optional
        For an orientation task: the point the tip points at, mm
        (:func:`tdcr_sys.stability.tasks.fixed_orientation`).
    plant : Plant, dict or str, optional
        The loop's plant (:func:`tdcr_sys.plants.as_plant`; default the CC plant).
    """
    path = tuple(float(v) for v in target)
    if orientation_task(task):
        path = fixed_orientation(target, task, pointing_target)
    return closed_loop(
        "circle",
        "none",
        dt=dt,
        robot=robot,
        trajectory=path,
        task=task,
        kp=kp,
        k0=k0,
        psi0=None if psi0 is None else list(map(float, psi0)),
        plant=plant,
        **params,
    )


def operating_point(sys, x) -> tuple[np.ndarray, str]:
    """``ct.find_operating_point`` (Levenberg-Marquardt, tight tolerances) from state ``x``.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        A loop without external inputs.
    x : array_like
        Start state, tendon lengths (mm).

    Returns
    -------
    (ndarray, str)
        The state found (mm; may be non-finite) and the root finder's message.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        op = ct.find_operating_point(
            sys,
            x,
            np.zeros(0),
            return_result=True,
            root_method="lm",
            root_kwargs={"options": {"xtol": 1e-14, "ftol": 1e-14}},
        )
    xr = np.asarray(op.states if op.states is not None else op.result.x, dtype=float)
    return xr, str(op.result.message)


@dataclass
class Equilibrium:
    """An equilibrium of the closed loop with a fixed target.

    Attributes
    ----------
    target : ndarray (3,)
        Fixed target P_d, mm.
    q : ndarray (9,)
        Tendon lengths (the loop state), mm.
    psi : ndarray (6,)
        Configuration, rad (theta >= 0, phi in (-pi, pi]).
    p : ndarray (3,)
        Tip position, mm.
    psi0 : ndarray (6,)
        Null-space target, rad.
    kp, k0 : float
        Gains, 1/s.
    error_mm : float
        ``|P_d - P|``, mm.
    nullspace_residual : float
        ``|(I - J#J)(psi0 - psi)|``, rad.
    rate_residual : float
        ``|q_dot|`` of the continuous loop at ``q``, mm/s.
    min_theta : float
        Smallest bending angle, rad.
    jacobian_singular_values : ndarray (3,)
        Singular values of the task Jacobian J, mm/rad.
    tendon_margin_mm : float
        Smallest distance of a tendon to its length limits (eq. 16), mm.
    search : dict
        How it was found: start configuration, loop time simulated (s),
        Euler step (s), steps, the find_operating_point message.
    params : dict
        Extra block parameters (objective, damping, motor).
    robot : Robot
        The robot the equilibrium belongs to.
    cache : dict
        The loops of :meth:`loop` and the states of :meth:`discrete`, by
        sample time: each interconnection is built once.
    task : str
        What the loop controls; for an orientation task
        ``jacobian_singular_values`` and ``nullspace_residual`` are those of
        its task Jacobian (:func:`tdcr_sys.orientation.task_jacobian`).
    pointing_target : ndarray (3,) or None
        The point the tip points at, mm (orientation tasks).
    orientation_error_deg : float
        The angle between the tip's orientation and the desired one, deg.
    plant : Plant or None
        The loop's plant (None: the CC plant); ``p`` is its tip.
    """

    target: np.ndarray
    q: np.ndarray
    psi: np.ndarray
    p: np.ndarray
    psi0: np.ndarray
    kp: float
    k0: float
    error_mm: float
    nullspace_residual: float
    rate_residual: float
    min_theta: float
    jacobian_singular_values: np.ndarray
    tendon_margin_mm: float
    search: dict
    params: dict = field(default_factory=dict)
    robot: Robot = field(default_factory=Robot, repr=False)
    # its loops and discrete equilibria, built once per sample time (see loop())
    cache: dict = field(default_factory=dict, repr=False, compare=False)
    task: str = TASKS[0]
    pointing_target: np.ndarray | None = None
    orientation_error_deg: float = 0.0
    plant: object = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """JSON-ready description (the ``operating_point`` of the analysis' JSON)."""
        out = {
            "psi": self.psi.tolist(),
            "p": self.p.tolist(),
            "q": self.q.tolist(),
            "target": self.target.tolist(),
            "psi0": self.psi0.tolist(),
            "error_mm": self.error_mm,
            "nullspace_residual_rad": self.nullspace_residual,
            "rate_residual_mm_s": self.rate_residual,
            "min_theta_rad": self.min_theta,
            "jacobian_singular_values": self.jacobian_singular_values.tolist(),
            "tendon_margin_mm": self.tendon_margin_mm,
            "search": self.search,
        }
        if self.task != TASKS[0]:
            out["task"] = self.task
            out["pointing_target_mm"] = self.pointing_target.tolist()
            out["orientation_error_deg"] = self.orientation_error_deg
        if self.plant is not None:
            out["plant"] = plant_spec(self.plant) or self.plant.kind
        return out

    def with_kp(self, kp: float) -> Equilibrium:
        """The same equilibrium under another Kp (the equilibrium set does not depend on Kp).

        Parameters
        ----------
        kp : float
            Proportional gain, 1/s.
        """
        return replace(self, kp=float(kp), cache={})

    @property
    def loop_params(self) -> dict:
        """The block parameters of the equilibrium's loop: gains, null-space target, the rest."""
        return {"kp": self.kp, "k0": self.k0, "psi0": list(map(float, self.psi0)), **self.params}

    def loop(self, dt: float = 0.0):
        """The fixed-target loop this equilibrium belongs to (built once per ``dt``).

        Parameters
        ----------
        dt : float, optional
            0 for the continuous loop, else the sample time, s.
        """
        key = ("loop", float(dt))
        if key not in self.cache:
            self.cache[key] = fixed_target_loop(
                self.robot,
                self.target,
                dt,
                self.kp,
                self.k0,
                self.psi0,
                self.params,
                self.task,
                self.pointing_target,
                self.plant,
            )
        return self.cache[key]

    def discrete(self, dt: float):
        """The discrete loop at ``dt`` and its equilibrium state (x = x + dt f(x)), mm.

        Parameters
        ----------
        dt : float
            Sample time, s.

        Returns
        -------
        (ClosedLoop, ndarray)
            The loop and its refined equilibrium state (refined once per ``dt``).
        """
        sys_d = self.loop(dt)
        key = ("state", float(dt))
        if key not in self.cache:
            self.cache[key] = _refine_discrete(sys_d, self.q)
        return sys_d, self.cache[key]


def _refine_discrete(sys_d, x) -> np.ndarray:
    """find_operating_point on the discrete loop (x = x + dt f(x)) from a continuous equilibrium."""
    xr, _ = operating_point(sys_d, x)
    ev = LoopEvaluator(sys_d)
    if np.all(np.isfinite(xr)) and np.linalg.norm(ev.rhs(0.0, xr) - xr) <= np.linalg.norm(
        ev.rhs(0.0, x) - x
    ):
        return xr
    return np.asarray(x, dtype=float)


def _refined(
    robot, sys_a, s: _Search, start, p_d, psi0, kp, k0, params, pointing_target=None
) -> Equilibrium:
    """Refine the searched state with find_operating_point and describe the result.

    The loop's task decides the task Jacobian of the residuals (``sys_a.task``).
    """
    xr, message = operating_point(sys_a, s.x)
    ev_a = LoopEvaluator(sys_a)
    rate_r = float(np.linalg.norm(ev_a.rhs(0.0, xr)))
    if not (np.all(np.isfinite(xr)) and rate_r <= max(s.rate, _RATE_TOL)):
        # find_operating_point made it worse: keep the simulated point.
        xr, rate_r = s.x, float(np.linalg.norm(ev_a.rhs(0.0, s.x)))
    psi = robot.config_from_tendons(xr)
    p = s.tip(xr)
    objective = params.get("objective", "paper")
    lo, hi = robot.tendon_limits()
    task = sys_a.task
    if orientation_task(task):
        res = task_residuals(robot, psi, psi0, task, params)
        null, sv = res["nullspace_residual"], res["singular_values"]
    else:
        null = float(np.linalg.norm(nullspace_term(robot, psi, psi0, objective)))
        sv = np.linalg.svd(robot.task_jacobian(psi), compute_uv=False)
    eq = Equilibrium(
        target=p_d,
        q=xr,
        psi=psi,
        p=p,
        psi0=psi0,
        kp=kp,
        k0=k0,
        error_mm=float(np.linalg.norm(p_d - p)),
        nullspace_residual=null,
        rate_residual=rate_r,
        min_theta=float(np.min(psi[0::2])),
        jacobian_singular_values=sv,
        tendon_margin_mm=float(np.min(np.minimum(xr - lo, hi - xr))),
        search={
            "start_psi": start.tolist(),
            "euler_step_s": s.h,
            "search_kp": min(kp, _SEARCH_KP_MAX),
            "t_simulated_s": s.steps * s.h,
            "steps": s.steps,
            "rate_before_refine_mm_s": s.rate,
            "find_operating_point": message,
        },
        params=params,
        robot=robot,
        task=task,
        plant=None if sys_a.plant.kind == "cc" else sys_a.plant,
    )
    if orientation_task(task):
        eq.pointing_target = np.asarray(pointing_target, dtype=float)
        eq.orientation_error_deg = orientation_error_deg(robot, psi, sys_a.path, task)
    return eq


def _problems(eq: Equilibrium, s: _Search) -> list[str]:
    """What keeps the refined point from being a clean equilibrium (empty if nothing)."""
    err, null, rate_r = eq.error_mm, eq.nullspace_residual, eq.rate_residual
    sv = eq.jacobian_singular_values
    problems = []
    # With damped least squares the loop settles with a small steady error
    # (e = -(k0/Kp) lambda^2 (J J^T)^-1 J z): an equilibrium, not e = 0.
    exact_ik = float(eq.params.get("damping", 0.0)) == 0.0
    if orientation_task(eq.task):
        # the adaptive damping acts only near singularities: then it leaves a steady error
        exact_ik = not task_residuals(eq.robot, eq.psi, eq.psi0, eq.task, eq.params)["damped"]
        angle = eq.orientation_error_deg
        if exact_ik and angle > math.degrees(ERROR_TOL):
            problems.append(f"the orientation error {angle:.2g} deg is not 0")
    if exact_ik and err > ERROR_TOL:
        problems.append(f"|e| = {err:.2g} mm is not 0")
    if exact_ik and eq.k0 > 0 and null > _NULL_TOL:
        problems.append(f"the null-space term |(I - J#J)(psi0 - psi)| = {null:.2g} rad is not 0")
    if rate_r > RATE_CLEAN:
        problems.append(f"the tendons still move (|q_dot| = {rate_r:.2g} mm/s)")
    if err > ERROR_TOL and s.rate < _SWITCH_RATE and sv[-1] < 1e-6 * sv[0]:
        # Stopped, not settled: at a rank-deficient J (e.g. the straight start
        # with an error along the axis) J# e is 0 and the loop never moves.
        problems.append(
            f"the search stopped at psi = {fmt_vec(eq.psi, 3)} rad, where the task Jacobian "
            f"is rank-deficient (singular values {fmt_vec(sv)} mm/rad) and J# e cannot "
            f"remove the error; start the search from a bent configuration (psi_start, "
            f"--start)"
        )
    return problems


def _check_linearizable(eq: Equilibrium, where: str, diag: dict) -> None:
    """Refuse an equilibrium where the linearization is undefined or meaningless."""
    psi, sv, robot = eq.psi, eq.jacobian_singular_values, eq.robot
    if eq.min_theta < _STRAIGHT_THETA:
        straight = [k + 1 for k in range(robot.n_segments) if psi[2 * k] < _STRAIGHT_THETA]
        k = straight[0]
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: the loop settles with segment(s) "
            f"{', '.join(map(str, straight))} straight (theta_{k} = {psi[2 * k - 2]:.2e} rad), "
            f"where phi is undefined and psi(q) is not differentiable; the linearization "
            f"is undefined there",
            diag,
        )
    if sv[-1] < 1e-6 * sv[0]:
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: the task Jacobian is rank-deficient there "
            f"(singular values {fmt_vec(sv)} mm/rad)",
            diag,
        )
    if eq.tendon_margin_mm <= 0.0:
        raise NoEquilibriumError(
            f"no clean equilibrium for {where}: a tendon sits at its length limit "
            f"(margin {eq.tendon_margin_mm:.3g} mm), where the motors hold (a switched regime "
            f"the linearization does not describe)",
            diag,
        )


def find_equilibrium(
    target=None,
    psi0=None,
    kp: float = 30.0,
    k0: float = 1.0,
    robot: Robot | None = None,
    psi_start=None,
    t_max: float = 200.0,
    task: str = TASKS[0],
    pointing_target=None,
    plant=None,
    **params,
) -> Equilibrium:
    """Reach the equilibrium of the loop with a fixed target by simulation, then refine it.

    Parameters
    ----------
    target : array_like (3,), optional
        Fixed target P_d, mm.  Default FK(psi0) if ``psi0`` is given, else
        the circle's start point (50, 0, 90).
    psi0 : array_like (6,), optional
        Null-space target configuration, rad (default straight).
    kp : float, optional
        Proportional gain Kp, 1/s, in (0, 1e6] (:data:`~tdcr_sys.stability.limits.KP_MAX`).
        The search itself runs at ``min(kp, 50)``: the equilibria do not
        depend on Kp.
    k0 : float, optional
        Null-space gain, 1/s, in [0, 1000] (:data:`~tdcr_sys.stability.limits.K0_MAX`;
        0 leaves a whole family of equilibria).
    robot : Robot, optional
        Robot (default the paper's).
    psi_start : array_like (6,), optional
        Start configuration of the search, rad (default straight, as in
        the paper's experiments).  Angles of ``psi0`` and ``psi_start``
        lie within +-2 pi (:data:`~tdcr_sys.stability.limits.ANGLE_MAX`).
    t_max : float, optional
        Longest loop time simulated while searching, s: at most 1e6 Euler
        steps of :func:`search_step` (6667 s at the default gains; see
        :func:`check_search_time`).
    task : {"position", "pointing", "pose"}, optional
        What the loop controls (default the paper's position task).
    pointing_target : array_like (3,), optional
        For an orientation task: the point the tip points at from the
        target, mm (default (0, 0, 250), as the pointing circle; the pose:
        the frame pointing there without roll).
    plant : Plant, dict or str, optional
        The loop's plant (:func:`tdcr_sys.plants.as_plant`; default the CC
        plant): the equilibrium puts its tip on the target, e.g. the
        Cosserat rod's under its load.
    **params
        ``damping``, ``objective``, ``omega_max``, ``pulley_radius``,
        ``hold``; for an orientation task also ``ko`` (the search runs at
        ``min(ko, 50)`` too), ``orientation_weight``, ``adaptive_damping``.

    Returns
    -------
    Equilibrium

    Raises
    ------
    NoEquilibriumError
        When the search does not settle within ``t_max`` or settles where
        the linearization is undefined (a straight segment, a
        rank-deficient J, a tendon at its length limit).
    ParameterError
        For invalid input (UnreachableError for a target out of reach).
    """
    robot = Robot() if robot is None else robot
    params = check_stability_params(params, task)
    kp = check_kp(kp)
    k0 = check_k0(k0)
    search = _search_gains(kp, task, params)
    t_max = check_search_time(t_max, max(kp, search["gain"]), k0)
    nc = robot.n_config
    psi0_arr = np.zeros(nc) if psi0 is None else check_config(psi0, "psi0", nc)
    p_d = _resolve_target(robot, target, None if psi0 is None else psi0_arr)
    start = robot.home() if psi_start is None else check_config(psi_start, "psi_start", nc)
    aim = check_pointing_target(p_d, pointing_target) if orientation_task(task) else None

    h = search_step(max(kp, search.pop("gain")), k0)
    loop = fixed_target_loop(robot, p_d, 0, kp, k0, psi0_arr, params, task, aim, plant)
    rates = [loop.output_labels.index(f"q_dot[{i}]") for i in range(robot.n_tendons)]
    s = _Search(robot, p_d, robot.tendon_lengths(start), h, rates, plant_tip(loop))
    s = _euler_search(loop, s, math.ceil(t_max / h), search)
    diag = _diagnostics(robot, s)
    where = f"target {fmt_vec(p_d)} mm, psi0 = {fmt_vec(psi0_arr, 3)} rad"
    if s.rate >= _SWITCH_RATE:
        why = _not_settled(robot, s, p_d, t_max)
        raise NoEquilibriumError(f"no clean equilibrium for {where}: {why}", diag)

    # Refine on the continuous loop with the requested gains.
    eq = _refined(robot, loop, s, start, p_d, psi0_arr, kp, k0, params, aim)
    eq.cache[("loop", 0.0)] = loop
    diag.update(eq.to_dict())
    problems = _problems(eq, s)
    if problems:
        raise NoEquilibriumError(f"no clean equilibrium for {where}: " + "; ".join(problems), diag)
    _check_linearizable(eq, where, diag)
    return eq
