"""Disturbance analysis: what the actuation disturbance does to the tip error and the tendons.

The disturbance of eq. 15 acts through the motors,
``q_dot = sat(q_dot_cmd + c delta) - delta``, so ``(1 - c) delta`` reaches
the tendons while no motor saturates (``docs/model.md``, "Disturbance and
compensation").  The paper's disturbance is uniform on each segment's
tendons (``delta_kj = k sin(omega t)``): it moves only the segment's common
mode, which the loop neither sees (unobservable from ``p`` and ``psi``) nor
corrects.  From the disturbance to ``q`` the common modes are pure
integrators, so the loop is not bounded-input stable from the disturbance
to ``q``: an uncompensated constant ``delta`` drifts a segment's tendons at
``(1 - c) |delta|`` mm/s until one reaches a length limit.

:func:`disturbance_analysis` computes, at an operating point:

* the linear gains from the disturbance to ``e`` and ``q`` at the paper's
  frequencies (2 pi/30 and 1 rad/s), continuous and discrete, from the
  linearized interconnect (:func:`disturbance_model`: the loop's own
  blocks with the motor block's disturbance made an input, differenced by
  ``ct.linearize``; no matrix is written by hand);
* the common-mode integrator: ``omega |H(j omega)|`` from a uniform
  disturbance on one segment to its mean tendon length (``1 - c`` for a
  pure integrator), its coupling into other segments and into ``e``;
* nonlinear runs of the fixed-target loop from the equilibrium (the same
  blocks, disturbance inside the motor block as the simulator runs it)
  beside the linear model's ``ct.forced_response``: common-mode drift,
  drift rate, the time until a tendon reaches its length limit, and the
  steps at which a motor holds a tendon there;
* optionally one of the paper's runs (circle or spiral from the straight
  pose) with the disturbance, beside the integrator's prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.protocol import Result
from tdcr_sys.stability.disturbance_linear import (
    CASES,
    PAPER_FREQUENCIES,
    DisturbanceGain,
    common_mode_integrator,
    disturbance_gains,
    disturbance_model,
    disturbance_shape,
)
from tdcr_sys.stability.disturbance_runs import DisturbanceRun, disturbance_run, scenario_run
from tdcr_sys.stability.equilibrium import Equilibrium
from tdcr_sys.stability.limits import check_dt, check_eps, check_sim_steps
from tdcr_sys.stability.linear import output_rows
from tdcr_sys.stability.mimo import response
from tdcr_sys.stability.report import plant_label
from tdcr_sys.validation import check_array, check_choice, check_number

__all__ = [
    "CASES",
    "PAPER_FREQUENCIES",
    "DEFAULT_COMPENSATIONS",
    "CONSTANT_DURATION",
    "DisturbanceGain",
    "DisturbanceRun",
    "DisturbanceAnalysis",
    "analysis_steps",
    "disturbance_analysis",
]

DEFAULT_COMPENSATIONS = (0.0, 0.5)
# Length of a constant-disturbance run, s (a sinusoid runs one period).
CONSTANT_DURATION = 30.0
# Below this ratio |e| / |q| the tip-error response (to a uniform
# disturbance) is differencing noise of the linearization, not a gain.
E_NOISE = 1e-6
# Frequencies of the gain plot, rad/s: from, to, points.
_GRID = (1e-3, 1e3, 121)


@dataclass
class DisturbanceAnalysis(Result):
    """Result of :func:`disturbance_analysis`.

    Attributes
    ----------
    dt : float
        Step of the runs and of the discrete model, s.
    target : list of float
        The operating point's target, mm.
    shape_mm_s : list of float
        Disturbance amplitude per tendon ``a_k w_kj``, mm/s.
    uniform : bool
        Every segment's three amplitudes are equal (the paper's): the
        disturbance reaches only the common modes.
    compensations : list of float
        The c analysed.
    tendon_margin_mm : float
        The equilibrium's smallest distance to a tendon limit, mm.
    gains : list of DisturbanceGain
        Per c, time domain and frequency (:data:`PAPER_FREQUENCIES`).
    integrator : list of dict
        Per c and time domain: :func:`common_mode_integrator` with
        ``compensation`` and ``time_domain``.
    runs : list of DisturbanceRun
        Per case and c.
    scenario : list of dict
        The paper's run per c when asked for (else empty).
    bode : dict
        ``omega`` (rad/s) and, per c, the continuous model's ``|e|`` and
        largest ``|q|`` amplitude (mm) under the disturbance shape
        (``e_mm``, ``q_mm``), the common-mode integrator's amplitude
        ``(1 - c) a / omega`` (``integrator_mm``) and whether ``|e|`` stays
        below :data:`E_NOISE` ``|q|`` at every frequency (``e_is_noise``:
        differencing noise, numerically 0).
    plant : str or None
        The loop's plant when it is not the CC model
        (:func:`tdcr_sys.stability.report.plant_label`), else None.
    """

    dt: float
    target: list
    shape_mm_s: list
    uniform: bool
    compensations: list
    tendon_margin_mm: float
    gains: list
    integrator: list
    runs: list
    scenario: list = field(default_factory=list)
    bode: dict = field(default_factory=dict, repr=False)
    plant: str | None = None

    @property
    def bibo_stable_to_q(self) -> bool:
        """Bounded-input stable from the disturbance to q: only with exact compensation (c = 1)."""
        return all(c == 1.0 for c in self.compensations)

    def to_dict(self) -> dict:
        """JSON-ready (the traces and the Bode grid left out)."""
        out = {
            "dt": self.dt,
            "target": self.target,
            "shape_mm_s": self.shape_mm_s,
            "uniform": self.uniform,
            "compensations": self.compensations,
            "tendon_margin_mm": self.tendon_margin_mm,
            "bibo_stable_to_q": self.bibo_stable_to_q,
            "gains": [g.to_dict() for g in self.gains],
            "integrator": self.integrator,
            "runs": [r.to_dict() for r in self.runs],
            "scenario": self.scenario,
        }
        if self.plant is not None:
            out["plant"] = self.plant
        return out

    def report(self) -> str:
        """The summary (see :func:`tdcr_sys.stability.report.format_disturbance`).

        Returns
        -------
        str
        """
        from tdcr_sys.stability.report import format_disturbance

        return format_disturbance(self)

    def figures(self) -> dict:
        """Gains over frequency and, with runs, drift and tendon margins over time.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            ``stability_disturbance_gains`` and ``stability_disturbance_runs``
            (see :mod:`tdcr_sys.plotting.disturbance`).
        """
        from tdcr_sys.plotting.disturbance import disturbance_gains_figure, disturbance_runs_figure

        out = {"stability_disturbance_gains": disturbance_gains_figure(self)}
        if self.runs:
            out["stability_disturbance_runs"] = disturbance_runs_figure(self)
        return out

    def plot(self, folder, formats=("png",), dpi: int | None = None) -> list:
        """Deprecated: the same as :meth:`save`.

        Parameters
        ----------
        folder : str or Path
            Output folder.
        formats : sequence of str, optional
            File formats (``png``, ``pdf``, ``svg``).
        dpi : int, optional
            Resolution of PNG files, dots per inch.

        Returns
        -------
        list of Path
        """
        return self.save(folder, formats, dpi)


def _durations(cases, duration) -> dict:
    """Run length per case, s: one period of a sinusoid, CONSTANT_DURATION for a constant."""
    out = {}
    for case in cases:
        omega = CASES[case][0]
        own = 2.0 * math.pi / omega if omega else CONSTANT_DURATION
        out[case] = own if duration is None else min(own, duration)
    return out


def analysis_steps(dt, cases, n_comp: int, duration=None, scenario=None, name: str = "dt") -> int:
    """Loop steps :func:`disturbance_analysis` simulates in all; ``ParameterError`` past the limit.

    Parameters
    ----------
    dt : float
        Step of the runs, s, in [1e-5, 1].
    cases : sequence of str
        Keys of :data:`CASES`.
    n_comp : int
        Number of compensation values.
    duration : float, optional
        Cap on each run's length, s (> 0).
    scenario : str, optional
        ``"circle"`` or ``"spiral"``: one of the paper's runs per c too.
    name : str, optional
        The name of the step in the message (e.g. ``"--dist-dt"``).
    """
    from tdcr_sys.scenarios import get_scenario

    dt = check_dt(dt, name, continuous=False)
    if duration is not None:
        duration = check_number("duration", duration, dt, 1e6 * dt, unit="s")
    per = sum(int(round(d / dt)) for d in _durations(cases, duration).values())
    if scenario is not None:
        per += int(round(get_scenario(scenario).duration / dt))
    what = f"{len(cases)} case(s)" + (f" and the {scenario} run" if scenario else "")
    return check_sim_steps(name, n_comp * per, f"{what} for {n_comp} compensation(s) at {dt:g} s")


def _checked_inputs(cases, compensations, scenario):
    cases = tuple(cases)
    if not cases:
        raise ParameterError("cases must name at least one case", name="cases", allowed=CASES)
    for c in cases:
        check_choice("cases", c, tuple(CASES))
    comps = check_array("compensations", compensations, what="compensation c, 0..1")
    if comps.ndim != 1 or comps.size == 0 or comps.size > 10:
        raise ParameterError(
            f"compensations must be 1 to 10 values in [0, 1], got shape {comps.shape}",
            name="compensations",
            value=compensations,
            allowed="1 to 10 values in [0, 1]",
        )
    comps = [check_number(f"compensations[{i}]", float(c), 0.0, 1.0) for i, c in enumerate(comps)]
    if scenario is not None:
        check_choice("scenario", scenario, ("circle", "spiral"))
    return cases, comps


def _bode(eq, shape, models: dict) -> dict:
    """The continuous models' ``|e|`` and largest ``|q|`` under ``shape``, per c (``models``).

    Also the common-mode integrator's amplitude ``(1 - c) a / omega`` (``a``
    the largest segment mean of ``shape``), the line the figure draws it by.
    """
    omega = np.logspace(math.log10(_GRID[0]), math.log10(_GRID[1]), _GRID[2])
    out = {"omega": omega}
    segment_mean = np.asarray(shape, dtype=float).reshape(-1, eq.robot.tendons_per_segment)
    a = np.max(np.abs(segment_mean.mean(axis=1)))
    for c, lin in models.items():
        h = response(lin, omega) @ shape  # (n_omega, outputs)
        e = np.abs(h[:, output_rows(lin, "e", 3)])
        q = np.abs(h[:, output_rows(lin, "q", eq.robot.n_tendons)])
        e_mm, q_mm = np.linalg.norm(e, axis=1), q.max(axis=1)
        out[c] = {
            "e_mm": e_mm,
            "q_mm": q_mm,
            "integrator_mm": (1 - c) * a / omega,
            # below 1e-6 |q| the tip error is differencing noise of the linearization
            "e_is_noise": bool(np.max(e_mm / np.maximum(q_mm, 1e-300)) <= E_NOISE),
        }
    return out


def disturbance_analysis(
    eq: Equilibrium,
    dt: float = 1e-3,
    compensations=DEFAULT_COMPENSATIONS,
    cases=tuple(CASES),
    amplitude=None,
    weights=None,
    duration: float | None = None,
    scenario: str | None = None,
    eps: float = 1e-4,
) -> DisturbanceAnalysis:
    """What the actuation disturbance does at an operating point: gains, integrator, drift.

    Parameters
    ----------
    eq : Equilibrium
        Operating point (fixed target).
    dt : float, optional
        Step of the runs and of the discrete model, s, in [1e-5, 1].
    compensations : sequence of float, optional
        1 to 10 values of c in [0, 1] (default 0: off, and 0.5: a
        mismatched estimate).
    cases : sequence of str, optional
        Keys of :data:`CASES` to simulate (default all three).
    amplitude : array_like (n,), optional
        ``a_k``, mm/s (default the paper's ``k``).
    weights : array_like (n, m) or (m,), optional
        ``w_kj`` (default 1, the paper's uniform spread).
    duration : float, optional
        Cap on each run's length, s (default one period; 30 s for the
        constant case).
    scenario : {"circle", "spiral"}, optional
        Also run that experiment of the paper from the straight pose with
        the disturbance at each c.
    eps : float, optional
        Linearization step, mm, in [1e-7, 1].

    Returns
    -------
    DisturbanceAnalysis

    Raises
    ------
    ParameterError
        For a value out of range or more than 1e6 simulated steps in all
        (:func:`analysis_steps`), before anything runs.
    """
    dt = check_dt(dt, continuous=False)
    eps = check_eps(eps)
    cases, comps = _checked_inputs(cases, compensations, scenario)
    shape = disturbance_shape(eq.robot, amplitude, weights)
    analysis_steps(dt, cases, len(comps), duration, scenario)
    lens = _durations(cases, duration)
    robot = eq.robot
    gains, integ, runs, scen, continuous = [], [], [], [], {}
    for c in comps:
        for step in (0.0, dt):
            lin, x = disturbance_model(eq, step, c, eps)
            continuous.setdefault(c, lin)
            gains += disturbance_gains(lin, robot, shape, c, PAPER_FREQUENCIES)
            cm = common_mode_integrator(lin, robot, PAPER_FREQUENCIES)
            integ.append({"compensation": c, "time_domain": gains[-1].time_domain, **cm})
        runs += [disturbance_run(eq, k, c, dt, lens[k], shape, lin, x) for k in cases]
        if scenario is not None:
            scen.append(scenario_run(eq, scenario, c, dt, shape))
    per_seg = shape.reshape(robot.n_segments, -1)
    return DisturbanceAnalysis(
        dt=dt,
        target=eq.target.tolist(),
        shape_mm_s=shape.tolist(),
        uniform=bool(np.all(per_seg == per_seg[:, :1])),
        compensations=comps,
        tendon_margin_mm=float(eq.tendon_margin_mm),
        gains=gains,
        integrator=integ,
        runs=runs,
        scenario=scen,
        bode=_bode(eq, shape, continuous),
        plant=None if eq.plant is None else plant_label(eq.plant),
    )
