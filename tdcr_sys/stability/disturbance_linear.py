"""The linear model of the disturbance: the loop's own blocks with the disturbance as input.

:func:`disturbed_loop` is the fixed-target loop whose motor block takes
the disturbance ``delta`` (mm/s per tendon) as an input, through the
block's own output function (saturation, compensation and hold are the
motor's); :func:`disturbance_model` linearizes it with ``ct.linearize``
(central differences); :func:`disturbance_gains` and
:func:`common_mode_integrator` read its frequency response
(:func:`tdcr_sys.stability.mimo.response`).  Used by
:mod:`tdcr_sys.stability.disturbance` and, for the disturbance cut, by
:mod:`tdcr_sys.stability.frequency`; :data:`PAPER_FREQUENCIES` and
:func:`disturbance_shape` live here for both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdcr_sys import blocks
from tdcr_sys.loop import ClosedLoop
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.linear import linearize_system, output_rows
from tdcr_sys.stability.mimo import response
from tdcr_sys.validation import check_array

__all__ = [
    "CASES",
    "PAPER_FREQUENCIES",
    "DisturbanceGain",
    "disturbance_shape",
    "motor_with_disturbance_input",
    "disturbed_loop",
    "disturbance_model",
    "segment_means",
    "disturbance_gains",
    "common_mode_integrator",
]

PAPER_FREQUENCIES = (2.0 * math.pi / 30.0, 1.0)
# Runs: (frequency rad/s, phase rad) of sin(omega t + phase).  "constant" is
# the worst bounded input of an integrator: sin(0 t + pi/2) = 1.
CASES = {
    "circle": (PAPER_FREQUENCIES[0], 0.0),
    "spiral": (PAPER_FREQUENCIES[1], 0.0),
    "constant": (0.0, 0.5 * math.pi),
}


def disturbance_shape(robot, amplitude=None, weights=None) -> np.ndarray:
    """Disturbance amplitude per tendon, ``a_k w_kj`` (mm/s); default the paper's.

    Parameters
    ----------
    robot : Robot
        Gives the number of segments and tendons per segment.
    amplitude : array_like (n,), optional
        ``a_k`` per segment, mm/s (default the paper's ``k``).
    weights : array_like (n, m) or (m,), optional
        ``w_kj`` per tendon (default 1: uniform, the paper's).
    """
    n, m = robot.n_segments, robot.tendons_per_segment
    a = np.arange(1.0, n + 1.0) if amplitude is None else amplitude
    a = check_array("amplitude", a, (n,), what="disturbance amplitude per segment, mm/s")
    w = np.ones((n, m)) if weights is None else np.asarray(weights, dtype=float)
    if w.shape == (m,):
        w = np.tile(w, (n, 1))
    w = check_array("weights", w, (n, m), what="disturbance weight per tendon")
    return (a[:, None] * w).reshape(-1)


def motor_with_disturbance_input(motor, robot):
    """The motor block with the disturbance ``delta`` (mm/s per tendon) as an input.

    The block's own output function runs with the disturbance profile set
    to the input (amplitude 1, weights ``delta``, frequency 0, phase
    pi/2), so saturation, compensation ``c`` and the hold are the motor's.

    Parameters
    ----------
    motor : control.NonlinearIOSystem
        The loop's ``motor`` block (:func:`tdcr_sys.blocks.motor_block`).
    robot : Robot
        Gives the number of segments and tendons.
    """
    n, m, nt = robot.n_segments, robot.tendons_per_segment, robot.n_tendons
    own = motor.outfcn
    ones = [1.0] * n

    def outfcn(t, x, u, params):
        merged = dict(params)
        merged.update(
            dist_amplitude=ones,
            dist_weights=np.reshape(u[2 * nt :], (n, m)).tolist(),
            dist_frequency=0.0,
            dist_phase=0.5 * math.pi,
        )
        return own(t, x, u[: 2 * nt], merged)

    return blocks.Block(
        None,
        outfcn,
        inputs=list(motor.input_labels) + blocks.signal("delta", nt),
        outputs=list(motor.output_labels),
        params=dict(motor.params),
        name=motor.name,
        dt=motor.dt,
    )


def disturbed_loop(eq: Equilibrium, dt: float):
    """The fixed-target loop of ``eq`` with the disturbance as input ``delta`` (mm/s, 9).

    Outputs ``e`` (mm), ``q`` (mm), ``p`` (mm) and ``psi`` (rad).  Built
    once per equilibrium and ``dt``; the compensation ``c`` is a parameter
    (``params={"compensation": c}``).

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.

    Returns
    -------
    ClosedLoop
        The loop's blocks with the motor taking ``delta``, and the loop's context.
    """
    key = ("disturbed", float(dt))
    if key in eq.cache:
        return eq.cache[key]
    loop = eq.loop(dt)
    robot = loop.robot
    nt = robot.n_tendons
    subs = [
        motor_with_disturbance_input(s, robot) if s.name == "motor" else s for s in loop.syslist
    ]
    outs = (
        blocks.signal("e", 3)
        + blocks.signal("q", nt)
        + blocks.signal("p", 3)
        + blocks.signal("psi", robot.n_config)
    )
    sys = ClosedLoop(
        subs,
        loop.context,
        outs,
        loop.params,
        loop.dt,
        "disturbed_loop",
        inputs=blocks.signal("motor.delta", nt),
    )
    eq.cache[key] = sys
    return sys


def disturbance_model(eq: Equilibrium, dt: float, compensation: float, eps: float = 1e-4):
    """The linearized loop from the disturbance ``delta`` to ``e``, ``q``, ``p``, ``psi``.

    Parameters
    ----------
    eq : Equilibrium
        Operating point.
    dt : float
        0 for the continuous loop, else the sample time, s.
    compensation : float
        c in [0, 1].
    eps : float, optional
        Difference step, mm.

    Returns
    -------
    (control.StateSpace, ndarray)
        The linearization (inputs ``delta[i]`` mm/s) and the equilibrium state, mm.
    """
    x = eq.discrete(dt)[1] if dt else np.asarray(eq.q, dtype=float)
    sys = disturbed_loop(eq, dt)
    params = sys.check_params({"compensation": compensation})
    return linearize_system(sys, x, np.zeros(sys.ninputs), params=params, eps=eps), x


def segment_means(robot) -> np.ndarray:
    """Rows that take the mean of each segment's tendon lengths (n, 9): the common modes.

    Parameters
    ----------
    robot : Robot
        Gives the number of segments and tendons per segment.
    """
    m = robot.tendons_per_segment
    return np.kron(np.eye(robot.n_segments), np.ones((1, m)) / m)


@dataclass
class DisturbanceGain:
    """Linear steady-state response to ``delta = shape sin(omega t)`` at one frequency.

    Attributes
    ----------
    time_domain : str
        ``"continuous"`` or ``"discrete"``.
    compensation : float
        c.
    omega_rad_s : float
        Frequency, rad/s.
    e_amplitude_mm : list of float
        Amplitude of each tip-error axis, mm.
    q_amplitude_mm : list of float
        Amplitude of each tendon length, mm.
    common_mode_amplitude_mm : list of float
        Amplitude of each segment's mean tendon length, mm.
    integrator_mm : list of float
        ``(1 - c) |mean_j delta_kj| / omega``: a pure integrator's amplitude, mm.
    max_gain_e, max_gain_q : float
        Largest singular value of ``H_e``, ``H_q`` (mm per mm/s, any direction of delta).
    """

    time_domain: str
    compensation: float
    omega_rad_s: float
    e_amplitude_mm: list
    q_amplitude_mm: list
    common_mode_amplitude_mm: list
    integrator_mm: list
    max_gain_e: float
    max_gain_q: float

    def to_dict(self) -> dict:
        """JSON-ready (mm, rad/s, mm per mm/s)."""
        return dict(self.__dict__)


def disturbance_gains(lin, robot, shape, compensation: float, frequencies) -> list:
    """Gains of the linearized loop at ``frequencies`` (rad/s) for the disturbance ``shape``.

    Parameters
    ----------
    lin : control.StateSpace
        From :func:`disturbance_model`.
    robot : Robot
        Gives the segments.
    shape : array_like (9,)
        Disturbance amplitude per tendon, mm/s.
    compensation : float
        c, for the integrator's prediction.
    frequencies : sequence of float
        rad/s, > 0 (and below pi/dt for a discrete model).
    """
    means = segment_means(robot)
    e_rows, q_rows = output_rows(lin, "e", 3), output_rows(lin, "q", robot.n_tendons)
    h = response(lin, frequencies)
    out = []
    for i, w in enumerate(frequencies):
        he, hq = h[i][e_rows], h[i][q_rows]
        out.append(
            DisturbanceGain(
                time_domain="discrete" if lin.dt else "continuous",
                compensation=float(compensation),
                omega_rad_s=float(w),
                e_amplitude_mm=np.abs(he @ shape).tolist(),
                q_amplitude_mm=np.abs(hq @ shape).tolist(),
                common_mode_amplitude_mm=np.abs(means @ hq @ shape).tolist(),
                integrator_mm=((1.0 - compensation) * np.abs(means @ shape) / w).tolist(),
                max_gain_e=float(np.linalg.svd(he, compute_uv=False)[0]),
                max_gain_q=float(np.linalg.svd(hq, compute_uv=False)[0]),
            )
        )
    return out


def common_mode_integrator(lin, robot, frequencies) -> dict:
    """The common-mode integrator from a uniform disturbance on one segment to its mean length.

    For a pure integrator ``-(1 - c)/s`` (discrete: ``-(1 - c) dt/(z - 1)``)
    the scaled gain ``|s H|`` (discrete ``|z - 1| |H| / dt``) is ``1 - c``
    at every frequency.

    Parameters
    ----------
    lin : control.StateSpace
        From :func:`disturbance_model`.
    robot : Robot
        Gives the segments.
    frequencies : sequence of float
        rad/s, > 0.

    Returns
    -------
    dict
        ``scaled_gain`` (per frequency, per segment), ``coupling`` (largest
        scaled gain into another segment's mean), ``to_e_mm_per_mm_s``
        (largest ``|H_e|`` of a uniform disturbance), ``poles_at_integrator``
        (poles within 1e-6 of 0, or of 1 when discrete) and ``frequencies``.
    """
    nt = robot.n_tendons
    means = segment_means(robot)
    uniform = means.T * robot.tendons_per_segment  # (9, n): 1 on segment k's tendons
    e_rows, q_rows = output_rows(lin, "e", 3), output_rows(lin, "q", nt)
    h = response(lin, frequencies)
    scaled, coupling, to_e = [], 0.0, 0.0
    for i, w in enumerate(frequencies):
        gain = np.abs(np.exp(1j * w * lin.dt) - 1.0) / lin.dt if lin.dt else w
        cm = np.abs(means @ h[i][q_rows] @ uniform) * gain
        scaled.append(np.diag(cm).tolist())
        coupling = max(coupling, float(np.max(cm - np.diag(np.diag(cm)))))
        to_e = max(to_e, float(np.max(np.abs(h[i][e_rows] @ uniform))))
    at = 1.0 if lin.dt else 0.0
    return {
        "frequencies": [float(w) for w in frequencies],
        "scaled_gain": scaled,
        "coupling": coupling,
        "to_e_mm_per_mm_s": to_e,
        "poles_at_integrator": int(np.sum(np.abs(lin.poles() - at) < 1e-6)),
    }
