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
* ``disturbance``: not a cut but the closed loop with the disturbance
  ``delta`` (mm/s per tendon) as input of the motor block's own output
  function (saturation, compensation ``c`` and hold are the motor's:
  :func:`tdcr_sys.stability.disturbance_linear.disturbance_model`), to the
  tip error ``e`` (mm) and the tendon lengths ``q`` (mm).  The common mode
  is a pure integrator from ``delta`` to ``q``: ``|q| = (1 - c) |delta| / omega``
  (:func:`tdcr_sys.stability.disturbance_linear.common_mode_integrator`).

``L``, ``S = (I + L)^-1`` and ``T = L (I + L)^-1`` are python-control
``StateSpace`` objects (``ct.feedback``); margins are loop-at-a-time (one
channel broken, the others closed) and simultaneous (:mod:`tdcr_sys.stability.mimo`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import control as ct
import numpy as np

from tdcr_sys import blocks
from tdcr_sys.protocol import Result
from tdcr_sys.stability import mimo
from tdcr_sys.stability.disturbance_linear import (
    PAPER_FREQUENCIES,
    common_mode_integrator,
    disturbance_model,
    disturbance_shape,
)
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.linear import actuated_plant, linearize_system, output_rows
from tdcr_sys.validation import check_choice, check_number

__all__ = [
    "CUTS",
    "PAPER_FREQUENCIES",
    "motor_cut_plant",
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
# Channels drawn in the Bode and Nyquist plots of a cut (the motor cut has nine).
_CHANNEL_LIMIT = 9
_CUT_TEXT = {
    "v_cmd": "controller output v_cmd (mm/s), 3 task axes",
    "motor": "plant input q_dot (mm/s), the 9 motor-driven tendon rates",
}


def motor_cut_plant(loop):
    """The closed loop's own blocks, cut at the plant input ``q_dot``.

    Input ``u_in`` (mm/s, 9) drives the plant; output ``u_fb`` is the
    motors' ``q_dot`` that would have driven it, so the loop transfer is
    ``L = -d u_fb / d u_in``.  Also outputs ``p`` (mm) and ``q`` (mm).

    Parameters
    ----------
    loop : ClosedLoop
        From :func:`tdcr_sys.loop.closed_loop`.

    Returns
    -------
    ClosedLoop
        The cut loop, with the loop's context.
    """
    nt = loop.robot.n_tendons
    return loop.cut(
        {f"plant.q_dot[{i}]": f"u_in[{i}]" for i in range(nt)},
        [(f"motor.q_dot[{i}]", f"u_fb[{i}]") for i in range(nt)]
        + blocks.signal("plant.p", 3)
        + blocks.signal("plant.q", nt),
        "motor_cut",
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
    rows = output_rows(lin, ret, n)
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

    @cached_property
    def curves(self) -> dict:
        """The curves of this cut's figures, computed on first use and kept.

        Returns
        -------
        dict
            ``omega`` (rad/s); ``sigma``: L, S and T -> their singular values
            over ``omega``, shape (n, n_omega); ``sigma_ylim``: their range
            without the exact zeros (factors); ``zero_singular_values``: how
            many singular values of L are 0 (the common mode, not drawn);
            ``channel_names``; per channel (at most nine), the loop with the
            other channels closed: ``bode`` (``magnitude_db``, ``phase_deg``
            over ``omega``, the phase unwrapped) and ``nyquist`` (its value
            along python-control's Nyquist contour, the positive frequencies;
            the mirror image is the conjugate); ``nyquist_frequency``: pi/dt
            (rad/s, None for the continuous loop).
        """
        lt, omega = self.transfer, self.omega
        n = min(lt.L.ninputs, _CHANNEL_LIMIT)
        with warnings.catch_warnings():
            # python-control warns about the encirclement count of integrators
            # at s = 0 (or z = 1); it does not change the curve.
            warnings.simplefilter("ignore")
            systems = [mimo.minimal_siso(mimo.loop_at_a_time(lt.L, i)) for i in range(n)]
            nyquist = ct.nyquist_response(
                systems, omega=omega, warn_encirclements=False, warn_nyquist=False
            )
        sigma = {
            k: np.linalg.svd(mimo.response(getattr(lt, k), omega), compute_uv=False).T
            for k in "LST"
        }
        # The exact zeros (central-difference noise, ~1e-12) stay off the axis.
        sv = np.concatenate([v.ravel() for v in sigma.values()])
        floor = 1e-8 * float(sv.max())
        shown = sv[sv > floor]
        mid = float(omega[len(omega) // 2])
        n_zero = int(np.sum(np.linalg.svd(mimo.evaluate(lt.L, mid), compute_uv=False) <= floor))
        bode = []
        for sys in systems:
            h = mimo.response(sys, omega)[:, 0, 0]
            phase = np.degrees(np.unwrap(np.angle(h)))
            # the branch whose low-frequency phase lies in (-270, 90] deg
            phase -= 360.0 * np.ceil((phase[0] - 90.0) / 360.0)
            bode.append({"magnitude_db": 20.0 * np.log10(np.abs(h)), "phase_deg": phase})
        return {
            "omega": omega,
            "sigma": sigma,
            "sigma_ylim": (0.3 * float(shown.min()), 3.0 * float(shown.max())),
            "zero_singular_values": n_zero,
            "channel_names": lt.channels[:n],
            "bode": bode,
            "nyquist": [np.asarray(r.response) for r in nyquist],
            "nyquist_frequency": math.pi / lt.dt if lt.dt else None,
        }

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
        ``delta`` (mm/s, 9) to ``e`` (mm, 3) and ``q`` (mm, 9): the rows
        ``e`` and ``q`` of :func:`tdcr_sys.stability.disturbance_linear.disturbance_model`.
    gains : list of dict
        At each frequency (rad/s): the largest gain to ``e`` and to ``q``
        (mm per mm/s, any direction of ``delta``), and the amplitudes of
        ``e`` and ``q`` under the paper's disturbance shape (segment ``k``:
        ``k`` mm/s on each of its tendons).
    common_mode : dict
        The common-mode integrator
        (:func:`tdcr_sys.stability.disturbance_linear.common_mode_integrator`):
        per frequency ``q_gain_times_omega``, the scaled gain ``omega |H|``
        (discrete ``|z - 1| |H| / dt``) from a uniform ``delta`` on segment
        1 to its mean tendon length (``1 - c`` for a pure integrator), and
        ``per_segment``, the same for each segment; ``coupling`` (largest
        scaled gain into another segment), ``to_e_mm_per_mm_s`` and
        ``integrator_poles`` (poles within 1e-6 of 0, or of 1 when discrete).
    omega : ndarray
        Grid of the plots, rad/s.
    """

    dt: float
    compensation: float
    system: ct.StateSpace = field(repr=False)
    gains: list
    common_mode: dict
    omega: np.ndarray = field(repr=False)

    @cached_property
    def curves(self) -> dict:
        """The curves of this response's figure, computed on first use and kept.

        Returns
        -------
        dict
            ``omega`` (rad/s); ``e`` and ``q``: the singular values of the
            maps from ``delta`` to ``e`` and to ``q`` over ``omega`` (mm per
            mm/s, shape (n, n_omega)); ``integrator``: ``(1 - c) / omega``,
            the common mode's gain; ``nyquist_frequency``: pi/dt (rad/s,
            None for the continuous loop).
        """
        sys = self.system
        out = {"omega": self.omega}
        h = mimo.response(sys, self.omega)
        for key, n in (("e", 3), ("q", sys.ninputs)):
            rows = output_rows(sys, key, n)
            out[key] = np.linalg.svd(h[:, rows, :], compute_uv=False).T
        out["integrator"] = (1 - self.compensation) / self.omega
        out["nyquist_frequency"] = math.pi / self.dt if self.dt else None
        return out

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
    top = math.pi / dt if dt else None
    freqs = [
        check_number("frequency", w, 0.0, top, lo_open=True, unit="rad/s") for w in frequencies
    ]
    lin, _ = disturbance_model(eq, dt, c, eps)
    robot = eq.robot
    rows = output_rows(lin, "e", 3) + output_rows(lin, "q", robot.n_tendons)
    dist = ct.ss(
        lin.A,
        lin.B,
        lin.C[rows],
        lin.D[rows],
        lin.dt,
        inputs=list(lin.input_labels),
        outputs=[lin.output_labels[i] for i in rows],
        name="disturbance_to_e_q",
    )
    e_rows, q_rows = list(range(3)), list(range(3, len(rows)))
    shape = disturbance_shape(robot)
    gains = []
    for w, h in zip(freqs, mimo.response(dist, freqs)):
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
    return DisturbanceResponse(dt, c, dist, gains, _common_mode(lin, robot, freqs), omega)


def _common_mode(lin, robot, frequencies) -> dict:
    """The keys of the disturbance cut's ``common_mode`` from :func:`common_mode_integrator`."""
    cm = common_mode_integrator(lin, robot, frequencies)
    rows = [
        {"omega_rad_s": w, "q_gain_times_omega": seg[0], "per_segment": seg}
        for w, seg in zip(cm["frequencies"], cm["scaled_gain"])
    ]
    return {
        "per_frequency": rows,
        "integrator_poles": cm["poles_at_integrator"],
        "coupling": cm["coupling"],
        "to_e_mm_per_mm_s": cm["to_e_mm_per_mm_s"],
        "text": "a uniform disturbance on a segment's tendons is integrated into its "
        "tendon lengths: |q| = (1 - c) |delta| / omega, unbounded for a constant delta",
    }


@dataclass
class FrequencyAnalysis(Result):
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

    def figures(self) -> dict:
        """Singular values, Bode and Nyquist plots of each cut, the disturbance response.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            Per loop cut ``frequency_<cut>_sigma``, ``_bode`` and
            ``_nyquist``; for the disturbance ``frequency_disturbance``
            (see :mod:`tdcr_sys.plotting.frequency`).
        """
        from tdcr_sys.plotting import frequency as fp

        out = {}
        for name, res in self.cuts.items():
            if name == "disturbance":
                out["frequency_disturbance"] = fp.frequency_disturbance_figure(res)
                continue
            out[f"frequency_{name}_sigma"] = fp.sigma_figure(res)
            out[f"frequency_{name}_bode"] = fp.bode_figure(res)
            out[f"frequency_{name}_nyquist"] = fp.nyquist_figure(res)
        return out

    def plot(self, folder, formats=("png",), dpi: int | None = None) -> list:
        """Deprecated: the same as :meth:`save`.

        Parameters
        ----------
        folder : str or Path
            Output folder.
        formats : sequence of str, optional
            Formats to write (``"png"``, ``"pdf"``, ``"svg"``).
        dpi : int, optional
            Resolution of PNG files, dots per inch (None: the house default).

        Returns
        -------
        list of Path
        """
        return self.save(folder, formats, dpi)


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
