"""One stability analysis: the loop linearized at an equilibrium, its modes, ranks and verdict.

:func:`analyze` starts from :func:`tdcr_sys.loop.closed_loop` with a fixed
target, i.e. the same six blocks the simulator runs, finds the operating
point (:mod:`tdcr_sys.stability.equilibrium`) and linearizes that
interconnect with ``ct.linearize`` (:mod:`tdcr_sys.stability.linear`); no
matrix is written by hand.

At FK(psi0) the continuous loop has exactly -Kp (x3), -k0 (x3), 0 (x3);
elsewhere -Kp (x3) stays exact while the null-space modes carry the
curvature of P(psi) = P_d (at (50, 0, 90), psi0 = 0, Kp = 30: -2.789,
-1.712, -0.524).  The discrete loop has 1 + dt lambda, so its boundary is
Kp dt = 2 (and k0 dt ``|lambda_null(k0 = 1)|`` = 2).  Damped least squares
(``damping > 0``) moves the equilibrium off target by
``(k0/Kp) lambda^2 (J J^T)^-1 J z`` and perturbs the -Kp modes.

The orientation tasks (``task="pointing"`` or ``"pose"``,
:mod:`tdcr_sys.stability.tasks`) add the orientation modes at -Ko (x2 for
pointing, x3 for the pose) and keep one null-space mode (pointing) or none
(pose); their discrete loop's gain limits are found on the linearization
(:func:`tdcr_sys.stability.tasks.discrete_gain_limits`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.errors import ParameterError
from tdcr_sys.parameters import TASKS, loop_parameters, orientation_task
from tdcr_sys.protocol import Result
from tdcr_sys.robot import Robot
from tdcr_sys.stability.equilibrium import (
    ERROR_TOL,
    Equilibrium,
    check_stability_params,
    find_equilibrium,
)
from tdcr_sys.stability.limits import check_dt, check_eps, check_k0, check_kp
from tdcr_sys.stability.linear import (
    actuated_plant,
    classify_modes,
    common_mode_vectors,
    complex_pairs,
    controllable_subspace,
    linearize_system,
    loop_margins,
    loop_ranks,
    motor_rate_limit,
    output_rows,
    saturation_error,
)
from tdcr_sys.stability.report import eigenvalue_key, fmt_vec, group_summary
from tdcr_sys.stability.tasks import (
    ORIENTATION_KINDS,
    classify_task_modes,
    discrete_gain_limits,
    task_residuals,
    task_saturation,
)
from tdcr_sys.validation import check_array

__all__ = ["StabilityAnalysis", "analyze", "verdict", "classify"]


@dataclass
class StabilityAnalysis(Result):
    """Result of :func:`analyze`.

    Attributes
    ----------
    equilibrium : Equilibrium
        The operating point.
    dt : float
        Sample time of the analysed loop, s (0 = continuous).
    modes : list of Mode
        Modes of the analysed loop (discrete when ``dt > 0``).
    modes_continuous : list of Mode
        Modes of the continuous loop.
    ranks : dict
        Controllability/observability ranks (plant, actuated plant, closed loop).
    margins : dict
        See :func:`tdcr_sys.stability.linear.loop_margins`.
    saturation : dict
        See :func:`tdcr_sys.stability.linear.saturation_error`.
    stable : bool
        All task-space and null-space modes asymptotically stable (the three
        common modes are marginal integrators, unobservable from (p, psi)
        and uncontrollable from v_cmd, but driven by the motor inputs and
        an uncompensated disturbance).
    verdict : str
        One paragraph.
    checks : dict
        Internal consistency numbers (discrete vs ``1 + dt lambda``,
        common-mode subspace angle, forward vs central difference).
    a_matrix : ndarray
        Linearized A of the analysed loop.
    gain_limits : dict or None
        For an orientation task's discrete loop: the largest stable Kp and
        Ko (:func:`tdcr_sys.stability.tasks.discrete_gain_limits`).
    """

    equilibrium: Equilibrium
    dt: float
    modes: list
    modes_continuous: list
    ranks: dict
    margins: dict
    saturation: dict
    stable: bool
    verdict: str
    checks: dict
    a_matrix: np.ndarray = field(repr=False, default=None)
    gain_limits: dict | None = None

    @property
    def task(self) -> str:
        """What the analysed loop controls (the equilibrium's task)."""
        return self.equilibrium.task

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the analysed loop (complex), in mode order."""
        return np.array([m.eigenvalue for m in self.modes])

    def eigenvalues_of(self, kind: str, continuous: bool = False) -> np.ndarray:
        """Eigenvalues of one kind, sorted by real part.

        Parameters
        ----------
        kind : str
            ``"task"``, ``"orientation"``, ``"null"`` or ``"common"``.
        continuous : bool, optional
            Of the continuous loop rather than the analysed one.
        """
        modes = self.modes_continuous if continuous else self.modes
        return np.array(sorted((m.eigenvalue for m in modes if m.kind == kind), key=eigenvalue_key))

    def to_dict(self) -> dict:
        """JSON-ready: ``eigenvalues``, ``operating_point``, ``stable`` and the details."""
        eq = self.equilibrium
        out = {
            "eigenvalues": complex_pairs(m.eigenvalue for m in self.modes),
            "time_domain": "discrete" if self.dt else "continuous",
            "dt": self.dt,
            "eigenvalues_continuous": complex_pairs(m.eigenvalue for m in self.modes_continuous),
            "modes": [m.to_dict() for m in self.modes],
            "operating_point": eq.to_dict(),
            "equilibrium_found": True,
            "stable": bool(self.stable),
            "verdict": self.verdict,
            "params": {"kp": eq.kp, "k0": eq.k0, "psi0": eq.psi0.tolist(), **eq.params},
            "ranks": self.ranks,
            "margins": self.margins,
            "linear_region": self.saturation,
            "checks": self.checks,
        }
        if self.task != TASKS[0]:
            out["task"] = self.task
            out["discrete_gain_limits"] = self.gain_limits
        return out

    def report(self) -> str:
        """The readable table (see :func:`tdcr_sys.stability.report.format_report`)."""
        from tdcr_sys.stability.report import format_report

        return format_report(self)

    def figures(self) -> dict:
        """The eigenvalue maps: ``stability_point``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            See :func:`tdcr_sys.plotting.stability.point_figure`.
        """
        from tdcr_sys.plotting.stability import point_figure

        return {"stability_point": point_figure(self)}

    def plot(self, path):
        """Deprecated (use :meth:`save`): write the eigenvalue maps to one file.

        Parameters
        ----------
        path : str or Path
            File to write (``.png``, ``.pdf`` or ``.svg``).

        Returns
        -------
        Path
        """
        from tdcr_sys.plotting.style import save_figure

        return save_figure(self.figures()["stability_point"], path)


def _not_decaying(modes, dt, tol=1e-9) -> list:
    """Modes (task, null) that are not asymptotically stable."""
    bad = []
    for m in modes:
        if m.kind == "common":
            continue
        if (abs(m.eigenvalue) >= 1.0 - tol) if dt else (m.eigenvalue.real >= -tol):
            bad.append(m)
    return bad


def _stable_text(modes, dt, eq, counts) -> str:
    dom = "z" if dt else "s"
    slow = max(
        (m for m in modes if m.kind != "common" and m.time_constant),
        key=lambda m: m.time_constant,
        default=None,
    )
    slow_txt = (
        f" Slowest: {slow.kind} mode, time constant {slow.time_constant:.3g} s." if slow else ""
    )
    groups = " and ".join(
        f"{name} modes at {dom} = {group_summary(modes, kind)}"
        for kind, name in (
            ("task", "task-space"),
            ("orientation", "orientation"),
            ("null", "null-space"),
        )
        if counts[kind]
    )
    steady = (
        f" With damped least squares the tip settles {eq.error_mm:.2g} mm off target."
        if eq.error_mm > ERROR_TOL
        else ""
    )
    return f"STABLE: {groups} all decay.{slow_txt}{steady}"


def verdict(modes, dt, eq, sat, ranks) -> tuple[bool, str]:
    """Whether the loop is asymptotically stable, and one paragraph saying so and why.

    Parameters
    ----------
    modes : list of Mode
        Modes of the analysed loop.
    dt : float
        Sample time, s (0 = continuous).
    eq : Equilibrium
        The operating point.
    sat : dict
        From :func:`tdcr_sys.stability.linear.saturation_error`.
    ranks : dict
        Ranks of ``plant``, ``actuated_plant`` and ``closed_loop``.
    """
    bad = _not_decaying(modes, dt)
    dom = "z" if dt else "s"
    counts = {k: sum(1 for m in modes if m.kind == k) for k in ORIENTATION_KINDS}
    n = ranks["closed_loop"]["states"]
    cm = (
        f"The {counts['common']} common-mode modes ({group_summary(modes, 'common')}) are "
        f"marginal: unobservable from (p, psi) (closed loop "
        f"{ranks['closed_loop']['observability_p_psi']}/{n}) and uncontrollable from v_cmd "
        f"(actuated plant {ranks['actuated_plant'].get('controllability')}/{n}), but "
        f"controllable pure integrators from the motor inputs q_dot (plant "
        f"{ranks['plant'].get('controllability')}/{n}) and so from the disturbance, unless it "
        f"is compensated exactly: a uniform tendon rate on a segment integrates into its "
        f"tendon lengths and the loop does not react. The loop is not bounded-input stable "
        f"from the disturbance to q: an uncompensated constant one drifts a segment's "
        f"tendons at its rate until one reaches a length limit (tdcr-sys stability "
        f"--disturbance)."
    )
    angle = (
        f" and the orientation error below {sat['worst_orientation_deg']:.3g} deg"
        if "worst_orientation_deg" in sat
        else ""
    )
    valid = (
        f"Valid while no motor saturates (|e| below {sat['worst_direction_mm']:.3g} mm in the "
        f"worst direction{angle}) and no tendon reaches a limit (margin "
        f"{eq.tendon_margin_mm:.2f} mm)."
    )
    if not bad:
        return True, f"{_stable_text(modes, dt, eq, counts)} {cm} {valid}"
    kinds = sorted({m.kind for m in bad})
    marginal = all(
        (abs(abs(m.eigenvalue) - 1.0) < 1e-7) if dt else abs(m.eigenvalue.real) < 1e-7 for m in bad
    )
    what = "; ".join(f"{k} modes at {dom} = {group_summary(bad, k)}" for k in kinds)
    if marginal:
        extra = (
            " With k0 = 0 every configuration on P(psi) = P_d is an equilibrium."
            if "null" in kinds and eq.k0 == 0
            else ""
        )
        return False, f"MARGINALLY STABLE (not asymptotically): {what}.{extra} {cm}"
    hint = ""
    if dt and "task" in kinds:
        hint = f" Kp dt = {eq.kp * dt:.4g}: the discrete loop needs 0 < Kp dt < 2."
    if dt and "orientation" in kinds:
        ko = float(eq.params.get("ko", loop_parameters(eq.task)["ko"]))
        hint += f" Ko dt = {ko * dt:.4g}: the discrete loop needs 0 < Ko dt < 2."
    return False, f"UNSTABLE: {what}.{hint}"


def classify(lin, dt, robot: Robot, weight: float | None = None):
    """Modes of a linearized loop, grouped from its ``p`` and ``psi`` output rows.

    An orientation task's loop (outputs ``e_o`` too) is grouped by
    :func:`tdcr_sys.stability.tasks.classify_task_modes`.

    Parameters
    ----------
    lin : control.StateSpace
        Linearized loop (outputs ``p`` and ``psi``, maybe ``e_o``).
    dt : float
        Sample time, s (0 = continuous).
    robot : Robot
        Gives the size of ``psi`` and the common-mode vectors.
    weight : float, optional
        An orientation task's ``orientation_weight``, mm/rad (default the
        robot's length).
    """
    if "e_o[0]" in lin.output_labels:
        return classify_task_modes(lin, dt, robot, weight)
    nc = robot.n_config
    return classify_modes(
        lin.A, lin.C[output_rows(lin, "p", 3)], lin.C[output_rows(lin, "psi", nc)], dt, robot
    )


def _reuse(eq: Equilibrium, target, psi0, kp, k0, params) -> Equilibrium:
    """``eq`` (under ``kp``), after refusing other target, psi0, k0 or parameters."""
    # The equilibrium fixes target, psi0 and the block parameters; other
    # values would be ignored without a word, so they are refused.
    defaults = loop_parameters(eq.task)
    for name, value in check_stability_params(params, eq.task).items():
        mine = eq.params.get(name, defaults[name])
        if value != mine:
            raise ParameterError(
                f"{name} = {value!r} differs from the equilibrium's "
                f"{mine!r}; search again (analyze without equilibrium=)",
                name=name,
                value=value,
                allowed=mine,
            )
    for name, value, mine, unit in (
        ("target", target, eq.target, "mm"),
        ("psi0", psi0, eq.psi0, "rad"),
    ):
        if value is not None and not np.array_equal(
            check_array(name, value, (mine.size,), what=unit), mine
        ):
            raise ParameterError(
                f"{name} {fmt_vec(value)} {unit} differs from the equilibrium's "
                f"{fmt_vec(mine)}; search again (analyze without equilibrium=)",
                name=name,
                value=value,
                allowed=mine.tolist(),
            )
    if k0 is not None and check_k0(k0) != eq.k0:
        raise ParameterError(
            f"k0 = {k0} differs from the equilibrium's k0 = {eq.k0}; search again "
            f"(the equilibrium can depend on k0)",
            name="k0",
            value=k0,
            allowed=eq.k0,
        )
    if kp is not None and check_kp(kp) != eq.kp:
        eq = eq.with_kp(kp)
    return eq


def _continuous_part(eq: Equilibrium, eps: float):
    """Continuous loop, its central-difference linearization, modes and difference checks."""
    sys_c = eq.loop(0)
    lin_c = linearize_system(sys_c, eq.q, eps=eps)
    cls_c = classify(lin_c, 0, eq.robot, sys_c.params.get("orientation_weight"))
    fwd = ct.linearize(sys_c, eq.q, np.zeros(0), eps=1e-6).A
    checks = {
        "common_mode_subspace_angle_rad": cls_c.common_mode_angle,
        "forward_vs_central_difference": float(
            np.max(np.abs(fwd - lin_c.A)) / max(np.max(np.abs(lin_c.A)), 1e-300)
        ),
    }
    return sys_c, lin_c, cls_c, checks


def _discrete_part(eq: Equilibrium, dt: float, eps: float, cls_c):
    """Discrete loop at dt, its equilibrium state, linearization, modes and 1 + dt lambda check."""
    from scipy.optimize import linear_sum_assignment

    sys_d, x_d = eq.discrete(dt)
    lin = linearize_system(sys_d, x_d, eps=eps)
    cls = classify(lin, dt, eq.robot, sys_d.params.get("orientation_weight"))
    pred = 1.0 + dt * cls_c.eigenvalues
    cost = np.abs(cls.eigenvalues[:, None] - pred[None, :])
    r, c = linear_sum_assignment(cost)
    return sys_d, x_d, lin, cls, float(np.max(cost[r, c]))


def _open_loop_part(robot: Robot, sys_a, lin, x_a, dt: float, eps: float, checks: dict):
    """Ranks of plant, actuated plant and loop; the actuated plant's linearization."""
    nc = robot.n_config
    plant = blocks.plant_block(robot, dt)
    lin_plant = linearize_system(plant, x_a, np.zeros(robot.n_tendons), eps=eps)
    lin_open = linearize_system(actuated_plant(sys_a), x_a, np.zeros(3), eps=eps)
    vc, _ = controllable_subspace(lin_open.A, lin_open.B, dt)
    checks["common_mode_in_controllable_subspace"] = float(
        np.max(np.abs(vc.T @ common_mode_vectors(robot))) if vc.size else 0.0
    )
    ranks = {
        "plant": {"input": "q_dot (9)", **loop_ranks(lin_plant, dt, nc)},
        "actuated_plant": {"input": "v_cmd (3)", **loop_ranks(lin_open, dt, nc)},
        "closed_loop": {"input": "none", **loop_ranks(lin, dt, nc)},
    }
    return lin_open, ranks


def analyze(
    target=None,
    psi0=None,
    kp: float | None = None,
    k0: float | None = None,
    dt: float = 0.0,
    robot: Robot | None = None,
    psi_start=None,
    t_max: float = 200.0,
    eps: float = 1e-4,
    equilibrium: Equilibrium | None = None,
    task: str | None = None,
    pointing_target=None,
    **params,
) -> StabilityAnalysis:
    """Linearized stability of the closed loop at an operating point.

    Parameters
    ----------
    target : array_like (3,), optional
        Fixed target, mm (default FK(psi0) or (50, 0, 90)).
    psi0 : array_like (6,), optional
        Null-space target, rad (default straight).
    kp, k0 : float, optional
        Gains, 1/s (default 30 and 1, or those of ``equilibrium``): kp in
        (0, 1e6], k0 in [0, 1000] (see :mod:`tdcr_sys.stability.limits`).
    dt : float, optional
        0 analyses the continuous loop; else the discrete loop at dt, s,
        in [1e-5, 1].
    robot : Robot, optional
        Robot (default the paper's).
    psi_start : array_like (6,), optional
        Start configuration of the equilibrium search, rad.
    t_max : float, optional
        Longest simulated search, s (at most 1e6 Euler steps, see
        :func:`tdcr_sys.stability.equilibrium.check_search_time`).
    eps : float, optional
        Difference step of the linearization, mm, in [1e-7, 1].
    equilibrium : Equilibrium, optional
        Reuse an equilibrium found before (its target, psi0, k0 and
        parameters are used; ``kp`` may differ, since the equilibrium set
        does not depend on Kp).  A ``target``, ``psi0``, ``k0`` or
        parameter given with it must equal the equilibrium's.
    task : {"position", "pointing", "pose"}, optional
        What the loop controls (default position, or the equilibrium's).
    pointing_target : array_like (3,), optional
        Where an orientation task's tip points at, mm (default (0, 0, 250)).
    **params
        ``damping``, ``objective``, ``omega_max``, ``pulley_radius``,
        ``hold``; for an orientation task also ``ko``,
        ``orientation_weight``, ``adaptive_damping``.

    Returns
    -------
    StabilityAnalysis

    Raises
    ------
    NoEquilibriumError
        Where there is no clean equilibrium.
    ParameterError
        For invalid input.
    """
    robot = Robot() if robot is None else robot
    dt = check_dt(dt)
    eps = check_eps(eps)
    eq = _operating_point(
        equilibrium, target, psi0, kp, k0, robot, psi_start, t_max, task, pointing_target, params
    )
    robot = eq.robot
    sys_c, lin_c, cls_c, checks = _continuous_part(eq, eps)
    lin, cls, sys_a, x_a = lin_c, cls_c, sys_c, eq.q
    if dt > 0:
        sys_a, x_a, lin, cls, checks["discrete_vs_1_plus_dt_lambda"] = _discrete_part(
            eq, dt, eps, cls_c
        )
    lin_open, ranks = _open_loop_part(robot, sys_a, lin, x_a, dt, eps, checks)
    margins = loop_margins(lin_open, dt, eq.kp)
    sat, limits = _linear_region(eq, sys_c.params, dt, eps)
    stable, text = verdict(cls.modes, dt, eq, sat, ranks)
    text += _damping_note(eq, sys_c.params)
    return StabilityAnalysis(
        equilibrium=eq,
        dt=dt,
        modes=cls.modes,
        modes_continuous=cls_c.modes,
        ranks=ranks,
        margins=margins,
        saturation=sat,
        stable=stable,
        verdict=text,
        checks=checks,
        a_matrix=lin.A,
        gain_limits=limits,
    )


def _operating_point(
    equilibrium, target, psi0, kp, k0, robot, psi_start, t_max, task, pointing_target, params
) -> Equilibrium:
    """The equilibrium :func:`analyze` linearizes about: found, or the one given, checked."""
    if equilibrium is not None:
        _same_task(equilibrium, task, pointing_target)
        return _reuse(equilibrium, target, psi0, kp, k0, params)
    return find_equilibrium(
        target,
        psi0,
        30.0 if kp is None else kp,
        1.0 if k0 is None else k0,
        robot,
        psi_start,
        t_max,
        TASKS[0] if task is None else task,
        pointing_target,
        **params,
    )


def _linear_region(eq: Equilibrium, params: dict, dt: float, eps: float):
    """``(saturation, gain limits)``: where the motors saturate, and an orientation task's
    discrete gain limits (None for the position task or the continuous loop)."""
    rate = motor_rate_limit(params)
    if not orientation_task(eq.task):
        return saturation_error(eq.robot, eq.psi, eq.kp, rate), None
    sat = task_saturation(eq.robot, eq.psi, eq.task, eq.kp, params, rate)
    return sat, (discrete_gain_limits(eq, dt, eps) if dt > 0 else None)


def _damping_note(eq: Equilibrium, params: dict) -> str:
    """What the verdict adds where an orientation task's IK is damped at the equilibrium."""
    if not orientation_task(eq.task):
        return ""
    if not task_residuals(eq.robot, eq.psi, eq.psi0, eq.task, params)["damped"]:
        return ""
    return (
        " The IK's damping acts at this equilibrium (a singular value of the task Jacobian "
        f"is {eq.jacobian_singular_values[-1]:.3g} mm/rad): it couples position and "
        "orientation, so a mode grouped as task-space (seen in p) may turn the tip too."
    )


def _same_task(eq: Equilibrium, task, pointing_target) -> None:
    """Refuse a task or pointing target other than a reused equilibrium's."""
    if task is not None and task != eq.task:
        raise ParameterError(
            f"task {task!r} differs from the equilibrium's {eq.task!r}; search again "
            "(analyze without equilibrium=)",
            name="task",
            value=task,
            allowed=eq.task,
        )
    given = None if pointing_target is None else check_array("pointing_target", pointing_target)
    if given is not None and (
        eq.pointing_target is None or not np.array_equal(given, eq.pointing_target)
    ):
        raise ParameterError(
            f"pointing_target {fmt_vec(pointing_target)} mm differs from the equilibrium's; "
            "search again (analyze without equilibrium=)",
            name="pointing_target",
            value=pointing_target,
        )
