"""The block framework of tdcr_sys and the small arithmetic its blocks share.

:class:`Block` is a python-control ``NonlinearIOSystem`` that declares its
feedthrough and refuses a non-finite output; :func:`signal` names indexed
signals.  The helpers below are shared by the paper's six blocks
(:mod:`tdcr_sys.blocks`) and the orientation tasks' blocks
(:mod:`tdcr_sys.task_blocks`): one definition of each operation, in the
order the C twin (fmu/blocks.c) repeats it.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from tdcr_sys.errors import NonFiniteError
from tdcr_sys.parameters import IK_OBJECTIVES
from tdcr_sys.robot import wrap_scalar
from tdcr_sys.validation import check_choice, check_number

__all__ = ["Block", "signal", "dt_kw", "gain_matrix", "feedback", "dot", "null_target"]


def signal(name: str, size: int) -> list[str]:
    """Indexed signal names ``name[0]`` to ``name[size-1]``.

    Parameters
    ----------
    name : str
        Signal base name.
    size : int
        Number of elements.
    """
    return [f"{name}[{i}]" for i in range(size)]


class Block(ct.NonlinearIOSystem):
    """A python-control ``NonlinearIOSystem`` that declares how it may be evaluated.

    Like a pydrake system declaring its ports, a block says whether its
    outputs depend on its inputs at the same instant (``feedthrough``): the
    signal-flow evaluator of :mod:`tdcr_sys.loop` orders the blocks by it,
    and the diagrams draw the feedback from blocks without feedthrough.
    Its output function refuses to return a non-finite value: python-control
    reports a NaN as "algebraic loop detected" (NaN != NaN in its fixed-point
    test), so the check names the block that made it.

    Parameters
    ----------
    updfcn : callable or None
        State update ``f(t, x, u, params)`` (None for a static block).
    outfcn : callable
        Output ``g(t, x, u, params)``, a list of floats.
    feedthrough : bool, optional
        Whether the outputs depend on the inputs directly (default True;
        the plant, whose outputs are functions of its state, has False).
    caption : str, optional
        One line for diagrams (default: the diagram's caption for the name).
    **kwargs
        Passed to :class:`control.NonlinearIOSystem` (``name``, ``inputs``,
        ``outputs``, ``states``, ``params``, ``dt``).
    """

    def __init__(self, updfcn, outfcn, *, feedthrough: bool = True, caption=None, **kwargs):
        name = kwargs["name"]
        outputs = kwargs["outputs"]

        def checked(t, x, u, params):
            out = outfcn(t, x, u, params)
            if not math.isfinite(sum(out)):
                # (a sum of huge finite values can overflow: look at each one)
                bad = next((i for i, v in enumerate(out) if not math.isfinite(v)), None)
                if bad is not None:
                    raise NonFiniteError.at(name, outputs[bad], out[bad], t)
            return out

        # (the loop evaluator skips its own finiteness test on these outputs)
        checked.refuses_non_finite = True
        super().__init__(updfcn, checked, **kwargs)
        self.feedthrough = bool(feedthrough)
        self.caption = caption


def dt_kw(dt: float) -> dict:
    """``{"dt": dt}`` for a block: 0 (continuous) or a sample time, s.

    Parameters
    ----------
    dt : float
        0 for continuous time, else the sample time, s.
    """
    dt = check_number("dt", dt, 0.0, unit="s (0 = continuous time)")
    return {"dt": dt} if dt > 0 else {"dt": 0}


def gain_matrix(kp):
    """Kp as a scalar float or a 3x3 nested tuple.

    Parameters
    ----------
    kp : float or array_like (3, 3)
        Gain, 1/s.
    """
    if type(kp) is float:
        # (the controller's hot path: np.asarray and float() give it back as it is)
        return kp
    arr = np.asarray(kp, dtype=float)
    if arr.ndim == 0:
        return float(arr)
    return tuple(tuple(r) for r in arr.reshape(3, 3).tolist())


def feedback(g, rate, err) -> tuple:
    """``rate + g err`` for a gain ``g`` of :func:`gain_matrix` (a float or 3x3 tuples).

    Parameters
    ----------
    g : float or tuple
        Gain, 1/s.
    rate, err : sequence of 3 floats
        Feed-forward rate (mm/s or rad/s) and error (mm or rad).
    """
    if isinstance(g, float):
        return (rate[0] + g * err[0], rate[1] + g * err[1], rate[2] + g * err[2])
    return tuple(
        r + g[i][0] * err[0] + g[i][1] * err[1] + g[i][2] * err[2] for i, r in enumerate(rate)
    )


def dot(a, b) -> float:
    """Dot product of two float sequences: a plain left-to-right sum from 0.0.

    Not ``sum()``, which is compensated (Neumaier) from Python 3.12 on: the
    C blocks (fmu/blocks.c) do this plain sum, so the two agree bit for bit
    on every Python version (the 0.0 start is that of ``sum()`` up to 3.11,
    signs of zero included).  Unrolled for the paper's 6 configuration
    angles, which is also faster than ``sum(map(mul, a, b))``.

    Parameters
    ----------
    a, b : sequence of float
        Equal lengths.
    """
    if len(a) == 6:
        a0, a1, a2, a3, a4, a5 = a
        b0, b1, b2, b3, b4, b5 = b
        return 0.0 + a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 + a4 * b4 + a5 * b5
    acc = 0.0
    for x, y in zip(a, b):
        acc += x * y
    return acc


def null_target(psi: list, params: dict) -> list:
    """The null-space pull ``z`` of eq. 11 at ``psi`` for the IK's ``params`` (rad).

    Parameters
    ----------
    psi : list of float
        Configuration, rad.
    params : dict
        The IK's parameters (``psi0``, ``objective``).
    """
    nc = len(psi)
    target = params["psi0"]
    target = [0.0] * nc if target is None else target
    paper = params["objective"] == "paper"
    if not paper:
        check_choice("objective", params["objective"], IK_OBJECTIVES)
    z = [0.0] * nc
    for i in range(0, nc, 2):
        z[i] = float(target[i]) - psi[i]
        if paper:
            # wrapped so the pull takes the short way round
            z[i + 1] = wrap_scalar(float(target[i + 1]) - psi[i + 1])
    return z
