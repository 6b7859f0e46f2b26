"""The CC plant behind a first-order motor lag, which the controller does not model.

The robustness analysis (:mod:`tdcr_sys.stability.robustness`, error
``tau``) asks how slow the motors may be: the tendons then move at a lagged
rate ``v`` with ``tau v' = q_dot - v``.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys import blocks
from tdcr_sys.plants.base import Plant
from tdcr_sys.validation import check_number

__all__ = ["LaggedPlant", "lagged_plant_block"]


class LaggedPlant(Plant):
    """The CC plant with a motor lag of time constant ``tau`` (s, > 0).

    Parameters
    ----------
    robot : Robot
        The plant's robot.
    tau : float
        Time constant of the lag, s (> 0).
    """

    kind = "lagged"

    def __init__(self, robot, tau: float):
        super().__init__(robot)
        self.tau = check_number("tau", tau, 0.0, lo_open=True, unit="s")

    def options(self) -> dict:
        """``{"tau": s}``: the lag rebuilds the plant."""
        return {"tau": self.tau}

    def block(self, dt: float, orientation: bool = False):
        """:func:`lagged_plant_block` at ``dt`` (s, 0: continuous).

        Parameters
        ----------
        dt : float
            0 for continuous time, else the sample time, s.
        orientation : bool, optional
            Also output the tip rotation ``rot[0..8]``.
        """
        return lagged_plant_block(self.robot, self.tau, dt, orientation=orientation)

    def initial_state(self, q0) -> np.ndarray:
        """Tendon lengths ``q0`` (mm) at rest: the lagged rates start at 0 mm/s.

        Parameters
        ----------
        q0 : array_like
            Tendon lengths, mm.
        """
        q0 = np.asarray(q0, dtype=float)
        return np.concatenate([q0, np.zeros(q0.size)])


def lagged_plant_block(
    robot, tau: float, dt: float = 0, name: str = "plant", orientation: bool = False
):
    """The FK plant behind a first-order motor lag: tendons move at a lagged rate.

    States ``q`` (tendon lengths, mm) and ``v`` (tendon rates, mm/s);
    input ``q_dot`` (the motors' rate, mm/s): ``tau v' = q_dot - v``,
    ``q' = v``.  In discrete time the exact zero-order-hold step of these
    equations, so that ``tau = 0`` is the plain plant's ``q + dt q_dot``:
    ``a = exp(-dt/tau)``, ``v+ = a v + (1 - a) q_dot``,
    ``q+ = q + tau (1 - a) v + (dt - tau (1 - a)) q_dot``.  Outputs as
    :func:`tdcr_sys.blocks.plant_block` (no direct feedthrough).

    Parameters
    ----------
    robot : Robot
        Kinematics (inverse tendon map, forward kinematics).
    tau : float
        Time constant of the lag, s (> 0).
    dt : float, optional
        0 for continuous time, else the sample time in s.
    name : str, optional
        Block name.
    orientation : bool, optional
        Also output the tip rotation ``rot[0..8]`` (row-major).

    Returns
    -------
    tdcr_sys.blocks.Block
        Input ``q_dot`` (mm/s); outputs ``p``, ``psi``, ``q`` (and ``rot``)
        as the plain plant; states ``q[0..nm-1]`` (mm), then
        ``v[0..nm-1]`` (mm/s).
    """
    tau = check_number("tau", tau, 0.0, lo_open=True, unit="s")
    nt = robot.n_tendons
    outputs = blocks.plant_outputs(robot, orientation)
    step = check_number("dt", dt, 0.0, unit="s (0 = continuous time)")
    if step > 0:
        a = math.exp(-step / tau)
        gain_v, gain_u = tau * (1.0 - a), step - tau * (1.0 - a)

        def updfcn(t, x, u, params):
            q, v = x[:nt], x[nt:]
            return np.concatenate([q + gain_v * v + gain_u * u, a * v + (1.0 - a) * u])

    else:

        def updfcn(t, x, u, params):
            return np.concatenate([x[nt:], (u - x[nt:]) / tau])

    def outfcn(t, x, u, params):
        return outputs(x[:nt].tolist())

    return blocks.Block(
        updfcn,
        outfcn,
        inputs=blocks.signal("q_dot", nt),
        outputs=blocks.signal("p", 3)
        + blocks.signal("psi", robot.n_config)
        + blocks.signal("q", nt)
        + (blocks.signal("rot", 9) if orientation else []),
        states=blocks.signal("q", nt) + blocks.signal("v", nt),
        name=name,
        feedthrough=False,
        dt=step,
    )
