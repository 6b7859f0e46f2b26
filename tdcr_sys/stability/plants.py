"""The loop linearized through another plant beside the CC loop: equilibria, eigenvalues, margins.

The paper's loop controls the model it inverts; every margin of
:func:`tdcr_sys.stability.analyze` is about that perfect-model loop.  Here
the same controller closes the loop around another plant (the Cosserat
rod, :mod:`tdcr_sys.plants.cosserat`, with or without a load): each
loop's equilibrium at the fixed target puts *its* plant's tip there
(:func:`tdcr_sys.stability.equilibrium.find_equilibrium` with ``plant=``),
the loop is linearized by central differences about it, and the loop
transfer at the motor cut gives the margins
(:func:`tdcr_sys.stability.frequency.loop_transfer`).  The modes are not
classified as the CC loop's are (task, null, common: that classification
rests on the CC model's structure); they are listed by their decay.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.protocol import Result
from tdcr_sys.robot import Robot
from tdcr_sys.stability.equilibrium import Equilibrium, find_equilibrium
from tdcr_sys.stability.frequency import cut_margins, loop_transfer
from tdcr_sys.stability.limits import check_dt, check_eps
from tdcr_sys.stability.linear import linearize_system
from tdcr_sys.stability.report import plant_label

__all__ = ["PlantLoop", "PlantComparison", "compare_plants", "plant_label", "ZERO_TOL"]

# An eigenvalue with |s| below this (1/s) is counted as zero: a pure
# integrator of the loop (the central differences leave ~1e-8 of noise).
ZERO_TOL = 1e-6


@dataclass
class PlantLoop:
    """One plant's loop about its equilibrium.

    Attributes
    ----------
    label : str
        The plant (:func:`plant_label`).
    equilibrium : Equilibrium
        The operating point (its ``p`` is this plant's tip).
    eigenvalues : ndarray (complex)
        Of the linearized loop, 1/s (continuous) or multipliers z
        (discrete), in increasing real part.
    margins : CutMargins
        At the motor cut (:func:`tdcr_sys.stability.frequency.cut_margins`).
    dt : float
        0 for the continuous loop, else the sample time, s.
    """

    label: str
    equilibrium: Equilibrium = field(repr=False)
    eigenvalues: np.ndarray
    margins: object = field(repr=False)
    dt: float = 0.0

    @property
    def growth(self) -> np.ndarray:
        """The growth rates, 1/s: the real parts (continuous) or ``log|z| / dt``."""
        if self.dt:
            return np.log(np.maximum(np.abs(self.eigenvalues), 1e-300)) / self.dt
        return self.eigenvalues.real

    @property
    def zero(self) -> np.ndarray:
        """Which eigenvalues are integrators: ``|s| < ZERO_TOL``, or ``|z - 1| < ZERO_TOL dt``."""
        if self.dt:
            return np.abs(self.eigenvalues - 1.0) < ZERO_TOL * self.dt
        return np.abs(self.eigenvalues) < ZERO_TOL

    def summary(self) -> dict:
        """The loop's numbers as JSON types (what :meth:`PlantComparison.to_dict` lists)."""
        rate = self.growth
        zero = self.zero
        decaying = rate[~zero & (rate < 0)]
        channels = self.margins.channels
        pm = [c["phase_margin_deg"] for c in channels if c["phase_margin_deg"] is not None]
        gm = [c["gain_margin"] for c in channels if c["gain_margin"] is not None]
        dm = [c["delay_margin_s"] for c in channels if c["delay_margin_s"] is not None]
        eq = self.equilibrium
        return {
            "plant": self.label,
            "q_mm": eq.q.tolist(),
            "p_mm": eq.p.tolist(),
            "error_mm": eq.error_mm,
            "rate_residual_mm_s": eq.rate_residual,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "zero_eigenvalues": int(np.sum(zero)),
            "unstable_eigenvalues": int(np.sum(~zero & (rate > 0))),
            "slowest_decay_1_s": None if decaying.size == 0 else float(decaying.max()),
            "fastest_decay_1_s": None if decaying.size == 0 else float(decaying.min()),
            "motor_cut": {
                "min_phase_margin_deg": min(pm) if pm else None,
                "min_gain_margin": min(gm) if gm else None,
                "min_delay_margin_s": min(dm) if dm else None,
                "S_inf": self.margins.mimo.get("S_inf"),
                "min_sigma_I_plus_L": self.margins.mimo.get("min_sigma_I_plus_L"),
            },
        }


class PlantComparison(Result):
    """The CC loop and the loops through other plants at one target (a :class:`Result`).

    Parameters
    ----------
    loops : list of PlantLoop
        The CC loop first.
    """

    def __init__(self, loops: list):
        self.loops = list(loops)

    def to_dict(self) -> dict:
        """``target_mm``, ``dt`` and per loop :meth:`PlantLoop.summary`."""
        first = self.loops[0]
        return {
            "target_mm": first.equilibrium.target.tolist(),
            "kp": first.equilibrium.kp,
            "k0": first.equilibrium.k0,
            "dt": first.dt,
            "loops": [lp.summary() for lp in self.loops],
        }

    def report(self) -> str:
        """The loops side by side: equilibrium, eigenvalues, margins at the motor cut."""
        from tdcr_sys.stability.plants_report import comparison_text

        return comparison_text(self.to_dict())

    def figures(self) -> dict:
        """``{"plant_eigenvalues": Figure}`` (:mod:`tdcr_sys.plotting.plants`)."""
        from tdcr_sys.plotting.plants import eigenvalue_figure

        d = self.to_dict()
        return {
            "plant_eigenvalues": eigenvalue_figure(
                [lp["plant"] for lp in d["loops"]],
                [np.array([complex(*z) for z in lp["eigenvalues"]]) for lp in d["loops"]],
                d["dt"],
            )
        }


def _loop(plant, eq: Equilibrium, dt: float, eps: float) -> PlantLoop:
    if dt:
        sys, x = eq.discrete(dt)
    else:
        sys, x = eq.loop(0), np.asarray(eq.q, dtype=float)
    lin = linearize_system(sys, x, np.zeros(0), eps=eps)
    ev = np.linalg.eigvals(lin.A)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    margins = cut_margins(loop_transfer(eq, "motor", dt, eps))
    return PlantLoop(plant_label(plant), eq, ev, margins, dt)


def compare_plants(
    plants=({"kind": "cosserat"},),
    target=None,
    psi0=None,
    kp: float = 30.0,
    k0: float = 1.0,
    dt: float = 0.0,
    eps: float = 1e-4,
    robot: Robot | None = None,
    psi_start=None,
    t_max: float = 200.0,
    **params,
) -> PlantComparison:
    """The CC loop and the same controller around each of ``plants``, linearized at a fixed target.

    Parameters
    ----------
    plants : sequence of Plant, dict or str, optional
        The other plants (:func:`tdcr_sys.plants.as_plant`; default the
        unloaded Cosserat rod), e.g. ``[{"kind": "cosserat"}, {"kind":
        "cosserat", "tip_force": [0, 0.5, 0]}]``.
    target : array_like (3,), optional
        Fixed target, mm (default (50, 0, 90)).
    psi0 : array_like (6,), optional
        Null-space target, rad (default straight).
    kp, k0 : float, optional
        Gains, 1/s.
    dt : float, optional
        0: the continuous loop; else the discrete loop's sample time, s.
    eps : float, optional
        Difference step of the linearization, mm.
    robot : Robot, optional
        Robot (default the paper's).
    psi_start : array_like (6,), optional
        Start of the equilibrium searches, rad (default straight).
    t_max : float, optional
        Longest simulated search, s.
    **params
        Further loop parameters (``damping``, ``objective``, ``omega_max``, ...).

    Returns
    -------
    PlantComparison
    """
    if isinstance(plants, (str, dict)):
        plants = [plants]
    plants = list(plants)
    if not plants:
        raise ParameterError(
            "plants must name at least one plant besides the CC loop", name="plants"
        )
    dt = check_dt(dt)
    eps = check_eps(eps)
    robot = Robot() if robot is None else robot
    loops = []
    for plant in [None, *plants]:
        eq = find_equilibrium(target, psi0, kp, k0, robot, psi_start, t_max, plant=plant, **params)
        loops.append(_loop(plant, eq, dt, eps))
    return PlantComparison(loops)
