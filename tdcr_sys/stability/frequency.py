"""Frequency-domain analysis of the loop at three cuts: loop transfers, margins, disturbance.

Every transfer comes from the loop's own interconnect, rewired and
linearized (:func:`tdcr_sys.stability.linear.linearize_system`, central
differences of ``ct.linearize``); no matrix is written by hand:

* ``v_cmd`` (3x3): the loop broken between controller and IK
  (:func:`tdcr_sys.stability.linear.actuated_plant`).  Because
  ``J J# = I``, ``L = Kp/s I`` (continuous) and ``Kp dt/(z - 1) I``
  (discrete, zero-order hold at ``dt``): phase margin 90 deg, resp. a gain
  margin ``2/(Kp dt)`` at the Nyquist frequency.
* ``motor`` (9x9): the loop broken at the plant's input ``q_dot``, the
  tendon rates the motors deliver.  At an unsaturated operating point the
  motor block is the identity (``q_dot = q_dot_cmd``), so cutting before
  or after it gives the same ``L``; here a motor lag, a delay or the
  disturbance enter.  ``L = -A/s`` with ``A`` the closed loop's dynamics;
  its three common-mode directions are in the null space of ``L`` on both
  sides, so ``S = I`` there at every frequency.
* ``disturbance``: not a cut but the closed loop with an input ``delta``
  (mm/s per tendon) acting as the motor model does (``q_dot = r omega -
  delta``, compensated by ``c delta``), to the tip error ``e`` (mm) and the
  tendon lengths ``q`` (mm).  The common mode is a pure integrator from
  ``delta`` to ``q``: ``|q| = (1 - c) |delta| / omega``.

``L``, ``S = (I + L)^-1`` and ``T = L (I + L)^-1`` are python-control
``StateSpace`` objects (``ct.feedback``); margins are loop-at-a-time (one
channel broken, the others closed) and simultaneous (:mod:`tdcr_sys.stability.mimo`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.stability import mimo
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.linear import actuated_plant, linearize_system
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "CUTS",
    "PAPER_FREQUENCIES",
    "motor_cut_plant",
    "disturbance_system",
    "LoopTransfer",
    "loop_transfer",
    "CutMargins",
    "cut_margins",
    "DisturbanceResponse",
    "disturbance_response",
    "FrequencyAnalysis",
    "frequency_analysis",
]

CUTS = ("v_cmd", "motor", "disturbance")
# The paper's disturbance frequencies: the circle's 2 pi/30 and the spiral's 1 rad/s.
PAPER_FREQUENCIES = (2 * math.pi / 30, 1.0)
_CUT_TEXT = {
    "v_cmd": "controller output v_cmd (mm/s), 3 task axes",
    "motor": "plant input q_dot (mm/s), the 9 motor-driven tendon rates",
}


def _owners(loop) -> dict:
    owner = {}
    for s in loop.syslist:
        for lab in s.output_labels:
            owner.setdefault(lab, s.name)
    return owner


def _rewired(loop, keep_cut: bool, ext: str, outlist: list, outputs: list, name: str):
    """The loop's blocks with an external input at the plant's ``q_dot`` (cut or added to)."""
    owner = _owners(loop)
    nt = loop.robot.n_tendons
    conns = [
        [f"{s.name}.{lab}", f"{owner[lab]}.{lab}"]
        for s in loop.syslist
        for lab in s.input_labels
        if keep_cut or not (s.name == "plant" and lab.startswith("q_dot["))
    ]
    with warnings.catch_warnings():
        # The rewired loop leaves some outputs (omega, hold, ...) unused on purpose.
        warnings.simplefilter("ignore")
        sys = ct.interconnect(
            loop.syslist,
            connections=conns,
            inplist=blocks.signal("plant.q_dot", nt),
            inputs=blocks.signal(ext, nt),
            outlist=outlist,
            outputs=outputs,
            params=loop.params,
            dt=loop.dt,
            name=name,
        )
    sys.robot = loop.robot
    return sys


def motor_cut_plant(loop) -> ct.InterconnectedSystem:
    """The closed loop's own blocks, cut at the plant input ``q_dot``.

    Input ``u_in`` (mm/s, 9) drives the plant; output ``u_fb`` is the
    motors' ``q_dot`` that would have driven it, so the loop transfer is
    ``L = -d u_fb / d u_in``.  Also outputs ``p`` (mm) and ``q`` (mm).

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`tdcr_sys.loop.closed_loop`.
    """
    nt = loop.robot.n_tendons
    return _rewired(
        loop,
        False,
        "u_in",
        blocks.signal("motor.q_dot", nt)
        + blocks.signal("plant.p", 3)
        + blocks.signal("plant.q", nt),
        blocks.signal("u_fb", nt) + blocks.signal("p", 3) + blocks.signal("q", nt),
        "motor_cut",
    )


def disturbance_system(loop) -> ct.InterconnectedSystem:
    """The closed loop with an extra tendon-rate input ``w`` added at the plant input.

    ``q_dot(plant) = q_dot(motor) + w``; the motor model's disturbance is
    ``w = -(1 - c) delta``.  Outputs ``e`` (mm) and ``q`` (mm).

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`tdcr_sys.loop.closed_loop`.
    """
    nt = loop.robot.n_tendons
    return _rewired(
        loop,
        True,
        "w",
        blocks.signal("controller.e", 3) + blocks.signal("plant.q", nt),
        blocks.signal("e", 3) + blocks.signal("q", nt),
        "disturbed_loop",
    )


def _state(eq: Equilibrium, dt: float):
    """The loop at ``dt`` (0 = continuous) and its equilibrium state, mm."""
    if dt:
        return eq.discrete(dt)
    return eq.loop(0), np.asarray(eq.q, dtype=float)


@dataclass
class LoopTransfer:
    """The loop broken at one cut, linearized: L, S and T.

    Attributes
    ----------
    cut : str
        ``"v_cmd"`` or ``"motor"``.
    dt : float
        Sample time, s (0 = continuous).
    open_loop : control.StateSpace
        Linearized cut interconnect (all its outputs).
    L : control.StateSpace
        Loop transfer at the cut (negative-feedback convention), square.
    S : control.StateSpace
        Sensitivity ``(I + L)^-1`` (``ct.feedback``).
    T : control.StateSpace
        Complementary sensitivity ``L (I + L)^-1``.
    channels : list of str
        The cut's signals, in channel order.
    kp : float
        Kp of the loop, 1/s.
    """

    cut: str
    dt: float
    open_loop: ct.StateSpace = field(repr=False)
    L: ct.StateSpace = field(repr=False)
    S: ct.StateSpace = field(repr=False)
    T: ct.StateSpace = field(repr=False)
    channels: list
    kp: float

    def grid(self, n: int = mimo.GRID_POINTS) -> np.ndarray:
        """Frequency grid two decades around the closed-loop poles, rad/s.

        Parameters
        ----------
        n : int, optional
            Number of points.
        """
        return mimo.frequency_grid(self.S.poles(), self.dt, n)


def loop_transfer(eq: Equilibrium, cut: str, dt: float = 0.0, eps: float = 1e-4) -> LoopTransfer:
    """Linearize the loop cut at ``v_cmd`` or at the motors; L, S, T as ``StateSpace``.

    Parameters
    ----------
    eq : Equilibrium
        The operating point (:func:`tdcr_sys.stability.find_equilibrium`).
    cut : {"v_cmd", "motor"}
        Where the loop is broken.
    dt : float, optional
        0 for the continuous loop, else the discrete loop's sample time, s.
    eps : float, optional
        Difference step of the linearization, mm.
    """
    cut = check_choice("cut", cut, ("v_cmd", "motor"))
    dt = check_number("dt", dt, 0.0)
    loop, x = _state(eq, dt)
    if cut == "v_cmd":
        sys, n, ret = actuated_plant(loop), 3, "v_fb"
    else:
        sys, n, ret = motor_cut_plant(loop), loop.robot.n_tendons, "u_fb"
    lin = linearize_system(sys, x, np.zeros(n), eps=eps)
    rows = [lin.output_labels.index(f"{ret}[{i}]") for i in range(n)]
    chans = [lab.replace("_in", "") for lab in lin.input_labels]
    tb = dt if dt else 0
    loop_l = ct.ss(lin.A, lin.B, -lin.C[rows], -lin.D[rows], tb, inputs=chans, outputs=chans)
    eye = ct.ss([], [], [], np.eye(n))
    sens = ct.feedback(eye, loop_l)
    comp = ct.feedback(loop_l, eye)
    names = [f"{cut}[{i}]" for i in range(n)] if cut == "motor" else chans
    return LoopTransfer(cut, dt, lin, loop_l, sens, comp, names, float(eq.kp))


@dataclass
class CutMargins:
    """Loop-at-a-time and simultaneous margins at one cut.

    Attributes
    ----------
    cut : str
        ``"v_cmd"`` or ``"motor"``.
    dt : float
        Sample time, s (0 = continuous).
    channels : list of dict
        Per channel, the others closed: ``gain_margin`` (factor; None =
        infinite), ``gain_margin_db``, ``phase_margin_deg``,
        ``gain_crossover_rad_s``, ``phase_crossover_rad_s``,
        ``delay_margin_s``, ``delay_margin_samples``, ``order`` and
        ``python_control`` (``ct.stability_margins`` of the same channel).
    mimo : dict
        ``S_inf``, ``T_inf`` (factors) with their frequencies,
        ``closed_loop_unstable_poles`` (the guarantees below are None when
        it is not 0), ``min_sigma_I_plus_L``, ``guaranteed_from_min_sigma``, the disk
        margins ``disk_balanced`` (diagonal perturbations, mu upper bound)
        and ``disk_balanced_full_block`` (any coupled perturbation), and
        ``delay_margin_s`` / ``delay_margin_samples`` for one delay in every
        channel.
    analytic : dict
        The closed-form values where they exist (``v_cmd`` cut) beside the
        computed ones.
    omega : ndarray
        The frequency grid, rad/s.
    transfer : LoopTransfer
        L, S and T.
    """

    cut: str
    dt: float
    channels: list
    mimo: dict
    analytic: dict
    omega: np.ndarray = field(repr=False)
    transfer: LoopTransfer = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-ready (frequencies in rad/s, margins as factors, dB, deg, s)."""
        return {
            "cut": self.cut,
            "signal": _CUT_TEXT[self.cut],
            "dt": self.dt,
            "channel_names": self.transfer.channels,
            "loop_at_a_time": self.channels,
            "simultaneous": self.mimo,
            "analytic": self.analytic,
            "omega_range_rad_s": [float(self.omega[0]), float(self.omega[-1])],
        }


def _analytic(lt: LoopTransfer) -> dict:
    """Closed forms of the ``v_cmd`` cut: L = Kp/s I, or Kp dt/(z - 1) I."""
    if lt.cut != "v_cmd":
        return {}
    kp, dt = lt.kp, lt.dt
    if not dt:
        return {
            "loop": "Kp/s I",
            "phase_margin_deg": 90.0,
            "gain_margin": None,
            "gain_crossover_rad_s": kp,
            "delay_margin_s": math.pi / (2 * kp),
            "S_inf": 1.0,
        }
    a = kp * dt
    if a >= 2:
        return {"loop": "Kp dt/(z - 1) I", "stable": False}
    wc = 2 / dt * math.asin(a / 2)
    return {
        "loop": "Kp dt/(z - 1) I",
        "gain_margin": 2 / a,
        "phase_crossover_rad_s": math.pi / dt,
        "phase_margin_deg": 90.0 - math.degrees(wc * dt / 2),
        "gain_crossover_rad_s": wc,
        "delay_margin_s": (math.pi / 2 - wc * dt / 2) / wc,
        "S_inf": 2 / (2 - a),
    }


def _unstable_poles(lt: LoopTransfer) -> int:
    """Closed-loop poles outside the stability region (the common modes at 0 or 1 are not)."""
    poles = lt.S.poles()
    if lt.dt:
        return int(np.sum(np.abs(poles) > 1.0 + 1e-8))
    return int(np.sum(poles.real > 1e-8 * max(1.0, float(np.max(np.abs(poles), initial=0.0)))))


def cut_margins(lt: LoopTransfer, omega=None) -> CutMargins:
    """Margins of one cut: loop-at-a-time per channel and simultaneous (MIMO).

    Parameters
    ----------
    lt : LoopTransfer
        From :func:`loop_transfer`.
    omega : array_like, optional
        Frequency grid, rad/s (default :meth:`LoopTransfer.grid`).
    """
    omega = lt.grid() if omega is None else np.asarray(omega, dtype=float)
    w_lo, w_hi = float(omega[0]), (math.pi / lt.dt if lt.dt else float(omega[-1]))
    channels = [
        mimo.siso_margins(mimo.loop_at_a_time(lt.L, i), w_lo, w_hi) for i in range(lt.L.ninputs)
    ]
    for name, ch in zip(lt.channels, channels):
        ch["channel"] = name
    sim = mimo.sensitivity_margins(lt.S, lt.T, lt.L, omega)
    sim["closed_loop_unstable_poles"] = _unstable_poles(lt)
    if sim["closed_loop_unstable_poles"]:
        # Margins measure the distance to instability of a stable loop; for
        # an unstable one the guarantees do not hold and are not reported.
        sim["guaranteed_from_min_sigma"] = None
        sim["disk_balanced"] = sim["disk_balanced_full_block"] = None
    else:
        sim["disk_balanced"] = mimo.disk_margin(lt.S, omega, 0.0, structured=True)
        sim["disk_balanced_full_block"] = mimo.disk_margin(lt.S, omega, 0.0, structured=False)
    tau, w_tau = mimo.simultaneous_delay_margin(lt.L, omega)
    sim["delay_margin_s"] = tau
    sim["delay_margin_samples"] = None if tau is None or not lt.dt else tau / lt.dt
    sim["delay_crossover_rad_s"] = w_tau
    return CutMargins(lt.cut, lt.dt, channels, sim, _analytic(lt), omega, lt)


@dataclass
class DisturbanceResponse:
    """The closed loop's response to a tendon-rate disturbance ``delta``.

    Attributes
    ----------
    dt : float
        Sample time, s (0 = continuous).
    compensation : float
        c: the motors add ``c delta`` (so ``(1 - c) delta`` acts).
    system : control.StateSpace
        ``delta`` (mm/s, 9) to ``e`` (mm, 3) and ``q`` (mm, 9).
    gains : list of dict
        At each frequency (rad/s): the largest gain to ``e`` and to ``q``
        (mm per mm/s, any direction of ``delta``), and the amplitudes of
        ``e`` and ``q`` under the paper's disturbance shape (segment ``k``:
        ``k`` mm/s on each of its tendons).
    common_mode : dict
        The common-mode integrator: ``|q| omega / |delta|`` for a uniform
        ``delta`` on one segment (``1 - c`` for a pure integrator) at each
        frequency, and the poles of the ``delta -> q`` map at 0 (continuous)
        or 1 (discrete).
    omega : ndarray
        Grid of the plots, rad/s.
    """

    dt: float
    compensation: float
    system: ct.StateSpace = field(repr=False)
    gains: list
    common_mode: dict
    omega: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-ready (gains in mm per mm/s, frequencies in rad/s)."""
        return {
            "cut": "disturbance",
            "signal": "tendon-rate disturbance delta (mm/s) to tip error e and tendon lengths q",
            "dt": self.dt,
            "compensation": self.compensation,
            "gains": self.gains,
            "common_mode": self.common_mode,
        }


def _paper_shape(robot) -> np.ndarray:
    """The paper's disturbance direction: segment k's tendons all get amplitude k (mm/s)."""
    m = robot.tendons_per_segment
    return np.repeat(np.arange(1, robot.n_segments + 1, dtype=float), m)


def disturbance_response(
    eq: Equilibrium,
    dt: float = 0.0,
    compensation: float = 0.0,
    frequencies=PAPER_FREQUENCIES,
    eps: float = 1e-4,
) -> DisturbanceResponse:
    """The linearized transfer from a tendon-rate disturbance to the tip error and tendons.

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    dt : float, optional
        0 for the continuous loop, else the sample time, s.
    compensation : float, optional
        c in [0, 1]: the share of the disturbance the motors cancel (0 = the
        loop alone rejects it).
    frequencies : sequence of float, optional
        Where the gains are reported, rad/s (default the paper's 2 pi/30 and 1).
    eps : float, optional
        Difference step of the linearization, mm.
    """
    dt = check_number("dt", dt, 0.0)
    c = check_number("compensation", compensation, 0.0, 1.0)
    loop, x = _state(eq, dt)
    nt = loop.robot.n_tendons
    lin = linearize_system(disturbance_system(loop), x, np.zeros(nt), eps=eps)
    outs = lin.output_labels
    dist = ct.ss(
        lin.A,
        -(1.0 - c) * lin.B,
        lin.C,
        -(1.0 - c) * lin.D,
        dt if dt else 0,
        inputs=blocks.signal("delta", nt),
        outputs=outs,
        name="disturbance_to_e_q",
    )
    e_rows = [outs.index(f"e[{i}]") for i in range(3)]
    q_rows = [outs.index(f"q[{i}]") for i in range(nt)]
    shape = _paper_shape(loop.robot)
    gains = []
    for w in frequencies:
        w = check_number(
            "frequency", w, 0.0, math.pi / dt if dt else None, lo_open=True, unit="rad/s"
        )
        h = mimo.evaluate(dist, w)
        gains.append(
            {
                "omega_rad_s": w,
                "max_gain_e_mm_per_mm_s": float(np.linalg.svd(h[e_rows], compute_uv=False)[0]),
                "max_gain_q_mm_per_mm_s": float(np.linalg.svd(h[q_rows], compute_uv=False)[0]),
                "paper_shape_e_mm": float(np.linalg.norm(h[e_rows] @ shape)),
                "paper_shape_q_mm": float(np.linalg.norm(h[q_rows] @ shape)),
            }
        )
    omega = mimo.frequency_grid(dist.poles(), dt)
    cm = _common_mode(dist, q_rows, loop.robot, frequencies, dt)
    return DisturbanceResponse(dt, c, dist, gains, cm, omega)


def _common_mode(dist, q_rows, robot, frequencies, dt) -> dict:
    m = robot.tendons_per_segment
    v = np.zeros(robot.n_tendons)
    v[:m] = 1.0
    rows = []
    for w in frequencies:
        h = mimo.evaluate(dist, w)[q_rows] @ v
        # Distance on the unit circle (discrete) or from 0 (continuous) per rad/s.
        scale = abs(np.exp(1j * w * dt) - 1.0) / dt if dt else w
        rows.append(
            {
                "omega_rad_s": float(w),
                "q_gain_times_omega": float(np.linalg.norm(h) / np.linalg.norm(v) * scale),
            }
        )
    poles = dist.poles()
    s_poles = np.log(poles.astype(complex)) / dt if dt else poles
    return {
        "per_frequency": rows,
        # Poles at s = 0 (z = 1) up to the differences' noise, 1/s.
        "integrator_poles": int(np.sum(np.abs(s_poles) < 1e-6)),
        "text": "a uniform disturbance on a segment's tendons is integrated into its "
        "tendon lengths: |q| = (1 - c) |delta| / omega, unbounded for a constant delta",
    }


@dataclass
class FrequencyAnalysis:
    """The frequency-domain analysis at the cuts asked for.

    Attributes
    ----------
    cuts : dict
        Cut name to :class:`CutMargins` or :class:`DisturbanceResponse`.
    kp : float
        Kp, 1/s.
    dt : float
        Sample time, s (0 = continuous).
    """

    cuts: dict
    kp: float
    dt: float

    def to_dict(self) -> dict:
        """JSON-ready: one entry per cut."""
        return {
            "dt": self.dt,
            "kp": self.kp,
            "cuts": {k: v.to_dict() for k, v in self.cuts.items()},
        }

    def report(self) -> str:
        """The text of :func:`tdcr_sys.stability.frequency_report.format_frequency`."""
        from tdcr_sys.stability.frequency_report import format_frequency

        return format_frequency(self)

    def plot(self, folder, dpi: int | None = None) -> list:
        """Bode, Nyquist and singular-value plots of each cut as PNGs in ``folder``.

        Parameters
        ----------
        folder : str or Path
            An existing folder.
        dpi : int, optional
            Resolution, dots per inch (None: the house default).
        """
        from tdcr_sys.plotting.frequency import plot_frequency

        return plot_frequency(self, folder, dpi=dpi)


def frequency_analysis(
    eq: Equilibrium,
    cuts=CUTS,
    dt: float = 0.0,
    compensation: float = 0.0,
    eps: float = 1e-4,
) -> FrequencyAnalysis:
    """Loop transfers, margins and the disturbance response at the cuts asked for.

    Parameters
    ----------
    eq : Equilibrium
        The operating point.
    cuts : sequence of str, optional
        Some of ``"v_cmd"``, ``"motor"``, ``"disturbance"``.
    dt : float, optional
        0 for the continuous loop, else the sample time, s.
    compensation : float, optional
        c of the disturbance cut, in [0, 1].
    eps : float, optional
        Difference step of the linearizations, mm.
    """
    out = {}
    for cut in cuts:
        cut = check_choice("cut", cut, CUTS)
        if cut == "disturbance":
            out[cut] = disturbance_response(eq, dt, compensation, eps=eps)
        else:
            out[cut] = cut_margins(loop_transfer(eq, cut, dt, eps))
    return FrequencyAnalysis(out, float(eq.kp), float(dt))
