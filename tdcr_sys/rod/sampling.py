"""Points along a solved rod: discs, backbone samples, internal wrench, base reaction.

A solved state knows the strains at the start of every shooting interval.
One more integration that keeps every step gives the state at the step
boundaries; a sample between two boundaries is one further RK4 step (with
its Magnus pose step) of the remaining length, all samples at once.  The
samples are therefore on the same discretisation as the solution itself.
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.rod import ode
from tdcr_sys.rod.continuation import State, pose_chain
from tdcr_sys.rod.shooting import System

__all__ = ["sample", "base_reaction"]


def _locate(system: System, s: np.ndarray):
    """Interval, step and remaining length of every arc length ``s`` (mm)."""
    total = system.model.total_length
    s = np.clip(s, 0.0, total)
    ends = system.s0 + system.h[:, 0] * system.steps
    j = np.minimum(np.searchsorted(ends, s, side="left"), system.n_int - 1)
    local = np.maximum(s - system.s0[j], 0.0)
    k = np.minimum(np.floor(local / system.h[j, 0]).astype(int), system.steps - 1)
    rest = np.maximum(local - k * system.h[j, 0], 0.0)
    return j, k, rest


def sample(system: System, state: State, s) -> dict:
    """Pose, strains and internal wrench of the backbone at arc lengths ``s``.

    Parameters
    ----------
    system : System
        The shooting system of ``state``.
    state : State
        A solved state.
    s : array_like, shape (S,)
        Arc lengths from the base, mm, in ``[0, total length]``.

    Returns
    -------
    dict
        ``s`` (S,), ``positions`` (S, 3) mm, ``rotations`` (S, 3, 3),
        ``strains`` (S, 6) ``(v, u)`` in the body frame (u in 1/mm),
        ``force`` (S, 3) N and ``moment`` (S, 3) N*mm: the backbone's
        internal wrench in the base frame (what the distal part of the rod
        exerts on the proximal part through the cross-section).
    """
    s = np.asarray(s, dtype=float)
    ev = system.evaluate(state.x, state.loads, keep=True)
    starts_r, starts_p = pose_chain(system, ev)
    j, k, rest = _locate(system, s)
    y_k = ev.rows["ys"][k, j]
    tau = system.tensions(state.x, state.loads) * system.mask[j]
    step = ode.integrate(
        system.rhs, system.tab, y_k, tau, system.mu[j], system.mask[j], rest[:, None], 1
    )
    rot_k = ev.rows["rots"][k, j]
    pos_k = ev.rows["poss"][k, j]
    rel_r = rot_k @ step["rot"]
    rel_p = pos_k + (rot_k @ step["pos"][:, :, None])[:, :, 0]
    rot = starts_r[j] @ rel_r
    pos = starts_p[j] + (starts_r[j] @ rel_p[:, :, None])[:, :, 0]
    xi = step["y"][:, :6]
    n_local = system.tab.kse * (xi[:, :3] - [0.0, 0.0, 1.0])
    m_local = system.tab.kbt * xi[:, 3:]
    return {
        "s": s,
        "positions": pos,
        "rotations": rot,
        "strains": xi,
        "force": (rot @ n_local[:, :, None])[:, :, 0],
        "moment": (rot @ m_local[:, :, None])[:, :, 0],
    }


def base_reaction(system: System, state: State) -> tuple[np.ndarray, np.ndarray]:
    """What the clamp at the base exerts on the backbone: force (N) and moment (N*mm).

    The negative of the backbone's internal wrench just above the base (the
    tendons pull on the actuators, not on the clamp), base frame, moment
    about the base disc's centre.

    Parameters
    ----------
    system : System
        The shooting system of ``state``.
    state : State
        A solved state.
    """
    xi = system.strains(state.x)[0]
    force = system.tab.kse * (xi[:3] - [0.0, 0.0, 1.0])
    moment = system.tab.kbt * xi[3:]
    return -force, -moment
