"""The run an SSP package describes, refused where :func:`tdcr_sys.simulate.simulate` refuses it.

:func:`tdcr_sys.fmi.ssp.build_ssp` checks before it builds that the
package's run is one ``simulate`` would run: the same step limits, a
duration that is a whole multiple of ``dt``, and a first controller output
that is finite (a package that fails at its first step makes some
importers abort the process).
"""

from __future__ import annotations

import numpy as np

__all__ = ["check_run_settings", "start_pose"]


def check_run_settings(robot, scen, trajectory, disturbance, psi, dt, duration, params):
    """``(dt, stop time)`` of a package's run, refused where simulate() refuses it.

    What :func:`tdcr_sys.fmi.ssp.build_ssp` checks before it builds: the run
    the package describes is one :func:`tdcr_sys.simulate.simulate` would
    run, with the same step limits and a duration that is a whole multiple
    of ``dt``, and a first controller output that is finite.

    Parameters
    ----------
    robot : Robot
        The robot of both FMUs.
    scen : Scenario
        The scenario (its trajectory, disturbance frequency, duration).
    trajectory : object or None
        Replaces the scenario's path.
    disturbance : str
        Disturbance preset.
    psi : list of float
        The plant's start configuration, rad.
    dt : float
        Communication step, s.
    duration : float or None
        Stop time, s (None: the scenario's).
    params : dict
        Block parameters.

    Returns
    -------
    (float, float)
        ``dt`` and the stop time, s.

    Raises
    ------
    ParameterError
        For a step count or duration simulate() refuses.
    NonFiniteError
        If the controller's first output is not finite.
    """
    from tdcr_sys.parameters import check_run_length

    stop = scen.duration if duration is None else duration
    check_run_length(dt, stop, "fixed")
    _check_first_step(robot, scen, trajectory, disturbance, psi, params)
    return float(dt), float(stop)


def _check_first_step(robot, scen, trajectory, disturbance, psi, params) -> None:
    """Refuse settings whose controller output is not finite at the start pose.

    :func:`tdcr_sys.simulate.simulate` stops such a run at its first step
    (``NonFiniteError``, e.g. ``kp = 1e308``: ``Kp e`` overflows); a package
    of them would make every importer fail on its first step, some by
    aborting.  The Python blocks' chain (what the controller FMU mirrors) is
    evaluated at t = 0 with the plant's outputs at ``psi_s``.
    """
    from tdcr_sys.errors import NonFiniteError
    from tdcr_sys.fmi.check import controller_reference
    from tdcr_sys.scenarios import disturbance_params

    with np.errstate(over="ignore", invalid="ignore"):
        path = scen.trajectory if trajectory is None else trajectory
        dist = disturbance_params(disturbance, robot.n_segments, robot.tendons_per_segment)
        settings = {"dist_frequency": scen.dist_frequency, **dist, **params}
        chain = controller_reference(robot, path, settings)
        pose = np.array(psi)
        out = chain(0.0, robot.tip(pose), pose, robot.tendon_lengths(pose))
    if not np.all(np.isfinite(out)):
        raise NonFiniteError(
            "the controller's first output at the start pose is not finite with these "
            f"settings ({dict(params)}); simulate refuses the same run at t = 0",
            block="controller",
            time=0.0,
        )


def start_pose(robot, psi_s) -> list[float]:
    """The plant's start configuration, refused where tendons leave their limits.

    Parameters
    ----------
    robot : Robot
        The plant's robot.
    psi_s : array_like (6,) or None
        The start configuration, rad (None: straight).

    Returns
    -------
    list of float
        The configuration, rad.

    Raises
    ------
    ParameterError
        If a tendon's length at ``psi_s`` is outside its limits.
    """
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.validation import check_array

    psi = [0.0] * 6 if psi_s is None else check_array("psi_s", psi_s, (6,)).tolist()
    lo, hi = robot.tendon_limits()
    q0 = robot.tendon_lengths(np.array(psi))
    if np.any(q0 < lo) or np.any(q0 > hi):
        raise ParameterError(
            f"psi_s puts tendons outside their length limits (theta_max = {robot.theta_max:g})",
            name="psi_s",
            value=psi,
        )
    return psi
