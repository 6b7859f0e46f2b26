"""The allowed ranges of the stability analysis and its studies, checked before anything runs.

Each limit keeps the arithmetic finite and the work bounded; a value
outside is refused with :class:`tdcr_sys.errors.ParameterError` naming the
range, before any search, linearization or simulation starts.

* ``kp`` in (0, :data:`KP_MAX`] 1/s: the linearization stays finite (its
  difference step is shrunk to keep the motors unclipped) and the default
  gain sweep at the shortest sample time (``Kp dt`` up to 2.5 at
  :data:`DT_MIN`) stays inside.
* ``k0`` in [0, :data:`K0_MAX`] 1/s: the equilibrium search takes Euler
  steps of ``0.2 / k0`` s, so ``k0`` sets how many steps ``t_max`` costs.
* ``dt`` 0 (continuous) or in [:data:`DT_MIN`, :data:`DT_MAX`] s: below
  ``DT_MIN`` the discrete eigenvalues ``1 + dt lambda`` of the slow modes
  are too close to 1 for the verdict's tolerances, and the studies'
  runs of a few seconds would take millions of steps; ``DT_MAX`` is
  beyond any sampled controller of this robot (the task modes need
  ``Kp dt < 2``, i.e. ``Kp < 2`` 1/s there).
* ``t_max``: at most :data:`SEARCH_STEPS_MAX` Euler steps of the search
  (see :func:`tdcr_sys.stability.equilibrium.check_search_time`).
* Sweep points in [:data:`SWEEP_POINTS_MIN`, :data:`SWEEP_POINTS_MAX`],
  path points in [1, :data:`PATH_POINTS_MAX`]: each point is one
  linearization (a sweep) or one equilibrium search (a path), a fraction
  of a second to about a second each.
* The studies' nonlinear runs: at most :data:`SIM_STEPS_MAX` loop steps
  in all per study.
* Configurations (``psi0``, start): every angle within
  +-:data:`ANGLE_MAX` rad.
* The linearization step ``eps`` in [:data:`EPS_MIN`, :data:`EPS_MAX`] mm.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import check_array, check_integer, check_number

__all__ = [
    "KP_MAX",
    "K0_MAX",
    "DT_MIN",
    "DT_MAX",
    "SEARCH_STEPS_MAX",
    "SWEEP_POINTS_MIN",
    "SWEEP_POINTS_MAX",
    "PATH_POINTS_MAX",
    "SIM_STEPS_MAX",
    "ANGLE_MAX",
    "EPS_MIN",
    "EPS_MAX",
    "check_kp",
    "check_k0",
    "check_dt",
    "check_eps",
    "check_gains",
    "check_config",
    "check_sim_steps",
]

KP_MAX = 1e6  # 1/s
K0_MAX = 1e3  # 1/s
DT_MIN = 1e-5  # s
DT_MAX = 1.0  # s
SEARCH_STEPS_MAX = 1_000_000  # Euler steps of one equilibrium search
SWEEP_POINTS_MIN = 3
SWEEP_POINTS_MAX = 1000
PATH_POINTS_MAX = 1000
SIM_STEPS_MAX = 1_000_000  # loop steps of one study's nonlinear runs together
ANGLE_MAX = 2.0 * math.pi  # rad
EPS_MIN = 1e-7  # mm
EPS_MAX = 1.0  # mm


def check_kp(value, name: str = "kp") -> float:
    """Return the proportional gain as a float in (0, KP_MAX] 1/s, or raise ``ParameterError``.

    Parameters
    ----------
    value : float
        Kp, 1/s.
    name : str, optional
        The name in the message (e.g. ``"--kp"``).
    """
    return check_number(name, value, 0.0, KP_MAX, lo_open=True, unit="1/s")


def check_k0(value, name: str = "k0") -> float:
    """Return the null-space gain as a float in [0, K0_MAX] 1/s, or raise ``ParameterError``.

    Parameters
    ----------
    value : float
        k0, 1/s.
    name : str, optional
        The name in the message (e.g. ``"--k0"``).
    """
    return check_number(name, value, 0.0, K0_MAX, unit="1/s")


def check_dt(value, name: str = "dt", continuous: bool = True) -> float:
    """Return a sample time: 0 (if ``continuous``) or in [DT_MIN, DT_MAX] s.

    Parameters
    ----------
    value : float
        Sample time, s.
    name : str, optional
        The name in the message (e.g. ``"--dt"``).
    continuous : bool, optional
        Whether 0 (the continuous loop) is allowed.

    Raises
    ------
    ParameterError
        For anything else, with the allowed values in the message.
    """
    # A discrete-only sample time is first refused as "> 0", the rule of
    # every discrete loop, then by its range.
    v = check_number(name, value, None if continuous else 0.0, lo_open=True)
    if continuous and v == 0.0:
        return 0.0
    try:
        return check_number(name, v, DT_MIN, DT_MAX, unit="s")
    except ParameterError as exc:
        if not continuous:
            raise
        allowed = f"0 (continuous) or {exc.allowed}"
        raise ParameterError(
            f"{name} must be {allowed}, got {value!r}", name=name, value=value, allowed=allowed
        ) from None


def check_eps(value, name: str = "eps") -> float:
    """Return the linearization step as a float in [EPS_MIN, EPS_MAX] mm.

    Parameters
    ----------
    value : float
        Difference step, mm.
    name : str, optional
        The name in the message.
    """
    return check_number(name, value, EPS_MIN, EPS_MAX, unit="mm")


def check_gains(value, name: str) -> np.ndarray:
    """Return gains to sweep as a 1-D float array, 1 to SWEEP_POINTS_MAX values in (0, KP_MAX].

    Parameters
    ----------
    value : array_like
        Gains, 1/s.
    name : str
        The name in the message (e.g. ``"kp_values"``).
    """
    arr = check_array(name, value, what="gains, 1/s")
    if arr.ndim != 1:
        raise ParameterError(
            f"{name} must be one-dimensional (gains, 1/s), got shape {arr.shape}",
            name=name,
            value=value,
            allowed="a 1-D array",
        )
    check_integer(f"len({name})", arr.size, 1, SWEEP_POINTS_MAX)
    for i, v in enumerate(arr):
        check_number(f"{name}[{i}]", float(v), 0.0, KP_MAX, lo_open=True, unit="1/s")
    return arr


def check_config(value, name: str, size: int) -> np.ndarray:
    """Return a configuration as a float array of ``size`` angles within +-ANGLE_MAX rad.

    Parameters
    ----------
    value : array_like
        Angles theta_1 phi_1 ... , rad.
    name : str
        The name in the message (e.g. ``"psi0"``).
    size : int
        Number of angles (the robot's ``n_config``).
    """
    arr = check_array(name, value, (size,), what="rad: theta_1 phi_1 ...")
    for i, v in enumerate(arr):
        check_number(f"{name}[{i}]", float(v), -ANGLE_MAX, ANGLE_MAX, unit="rad")
    return arr


def check_sim_steps(name: str, steps: int, what: str) -> int:
    """Return ``steps`` if at most SIM_STEPS_MAX, else raise ``ParameterError`` saying why.

    Parameters
    ----------
    name : str
        The parameter that sets the count (e.g. ``"dt"``), for the message.
    steps : int
        Loop steps the study would simulate in all.
    what : str
        How the count arises (e.g. ``"8 runs of 1.5 s at dt = 1e-05 s"``).
    """
    if steps > SIM_STEPS_MAX:
        allowed = f"at most {SIM_STEPS_MAX} simulated steps"
        raise ParameterError(
            f"{name}: {what} would simulate {steps} loop steps; allowed: {allowed}",
            name=name,
            value=steps,
            allowed=allowed,
        )
    return int(steps)
