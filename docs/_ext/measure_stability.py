"""Measured numbers of the stability pages: analysis, studies, frequency, disturbance, robustness.

Groups of :mod:`measure` (same contract: a function returning JSON-ready
data, no text).  Each starts from the circle's start (50, 0, 90) mm with the
default gains, the operating point of ``tdcr-sys stability``.
"""

from __future__ import annotations

import math
import warnings

# the null-space target of the guides' bent examples (--psi0 0.6 0.3 0.8 2.0 0.4 -1.0)
PSI0 = (0.6, 0.3, 0.8, 2.0, 0.4, -1.0)
DT = 1e-3


def _pairs(values) -> list:
    return [[float(complex(v).real), float(complex(v).imag)] for v in values]


def _first_at(trace, level: float) -> int:
    """The first index at which ``trace`` reaches ``level``."""
    import numpy as np

    return int(np.argmax(np.asarray(trace) >= level))


def _common_offsets(eq) -> list:
    """Each segment's common-mode offset at the equilibrium: mean of q minus mean of L(psi), mm."""
    import numpy as np

    from tdcr_sys import Robot

    shift = np.asarray(eq.q) - Robot().tendon_lengths(eq.psi)
    return [float(v) for v in shift.reshape(3, 3).mean(axis=1)]


def stability() -> dict:
    """``tdcr-sys stability`` at the circle's start and at FK(psi0), and its three studies."""
    from tdcr_sys.stability import analyze, gain_study, path_study, saturation_study

    an = analyze()
    disc = analyze(dt=DT, equilibrium=an.equilibrium)
    bent = analyze(psi0=PSI0)
    out = {"continuous": an.to_dict(), "discrete": disc.to_dict()}
    out["common_offset_mm"] = _common_offsets(an.equilibrium)
    kinds = {}
    for kind in ("task", "null", "common"):
        kinds[kind] = {
            "continuous": _pairs(an.eigenvalues_of(kind)),
            "discrete": _pairs(disc.eigenvalues_of(kind)),
            "bent": _pairs(bent.eigenvalues_of(kind)),
        }
    out["eigenvalues"] = kinds
    gains = gain_study(an.equilibrium, DT)
    out["gains"] = gains.to_dict()
    paper = gains.confirmation.outside_paper_motors
    tail = paper.tail_amplitude_mm
    out["gains"]["paper_growth_steps"] = _first_at(paper.error_mm, 0.99 * tail)
    out["path"] = [path_study(sc, 12).to_dict() for sc in ("circle", "spiral")]
    out["path_spiral_45"] = path_study("spiral", 45).to_dict()
    out["saturation"] = saturation_study(an.equilibrium, DT).to_dict()
    return out


def _python_control_margins(lt, eq) -> dict:
    """What python-control's own margin and norm functions say about the cuts."""
    import control as ct

    kp = eq.kp
    analytic = ct.tf([kp * DT], [1, -1], DT)
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(analytic)
    out = {
        "analytic": {
            "gain_margin": float(gm),
            "stability_margin": float(sm),
            "at_rad_s": float(wms),
        },
    }
    full = lt.L[0, 0]
    gm, pm, sm, wpc, wgc, wms = ct.stability_margins(full)
    out["full_channel"] = {
        "states": int(full.nstates),
        "gain_margin": float(gm),
        "phase_margin_deg": float(pm),
        "gain_crossover_rad_s": float(wgc),
    }
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        norm = float(ct.norm(lt.S, p="inf"))
    out["norm_S_inf"] = {"value": norm, "warned": bool(caught)}
    return out


def frequency() -> dict:
    """``tdcr-sys stability --frequency`` at 1 ms and continuous, and python-control beside it."""
    import time

    from tdcr_sys.stability import find_equilibrium
    from tdcr_sys.stability.frequency import frequency_analysis, loop_transfer

    eq = find_equilibrium()
    start = time.process_time()
    disc = frequency_analysis(eq, dt=DT)
    cpu = time.process_time() - start
    out = {"discrete": disc.to_dict(), "continuous": frequency_analysis(eq, dt=0.0).to_dict()}
    out["discrete_cpu_s"] = cpu
    out["python_control"] = _python_control_margins(loop_transfer(eq, "v_cmd", DT), eq)
    unstable = frequency_analysis(find_equilibrium(kp=2500.0), ("v_cmd",), dt=DT).to_dict()
    out["kp_2500"] = unstable["cuts"]["v_cmd"]
    return out


def disturbance() -> dict:
    """``tdcr-sys stability --disturbance`` at the circle's start, with the paper's runs."""
    from tdcr_sys.stability import find_equilibrium
    from tdcr_sys.stability.disturbance import disturbance_analysis

    eq = find_equilibrium()
    out = {}
    out["paper"] = disturbance_analysis(
        eq, dt=DT, compensations=(0.0, 0.5, 1.0), scenario="circle"
    ).to_dict()
    out["spiral"] = disturbance_analysis(
        eq, dt=DT, compensations=(0.0,), cases=("spiral",), scenario="spiral"
    ).to_dict()
    out["differential"] = disturbance_analysis(
        eq, dt=DT, compensations=(0.0,), cases=("spiral",), weights=(1.0, 0.0, 0.0)
    ).to_dict()
    return out


def _lag_poles() -> dict:
    """Largest pole modulus of the unit feedback around c2d(Kp / (tau s^2 + s)) over a grid."""
    import control as ct
    import numpy as np

    worst = 0.0
    kp_dts = np.linspace(0.03, 1.9, 12)
    taus = np.logspace(-5, 1, 13)
    for kp_dt in kp_dts:
        for tau in taus:
            loop = ct.c2d(ct.tf([kp_dt / DT], [tau, 1, 0]), DT)
            worst = max(worst, float(np.max(np.abs(ct.feedback(loop).poles()))))
    return {
        "kp_dt": [float(kp_dts[0]), float(kp_dts[-1])],
        "tau_s": [float(taus[0]), float(taus[-1])],
        "max_pole": worst,
    }


def robustness() -> dict:
    """``--robustness`` and ``--linearity`` on both loops, and the cases the guide adds."""
    import time

    from tdcr_sys.stability import find_equilibrium
    from tdcr_sys.stability.agreement import agreement_study
    from tdcr_sys.stability.robustness import robustness_study

    eq = find_equilibrium()
    out = {"cpu_s": {}}
    for name, dt in (("continuous", 0.0), ("discrete", DT)):
        start = time.process_time()
        out[name] = {
            "robustness": robustness_study(eq, dt).to_dict(),
            "linearity": agreement_study(eq, dt).to_dict(),
        }
        out["cpu_s"][name] = time.process_time() - start
    fast = find_equilibrium(kp=1000.0)
    out["kp_1000"] = robustness_study(fast, DT, ("d", "length")).to_dict()
    bent = find_equilibrium(psi0=PSI0, psi_start=PSI0)
    out["bent_hole_angle"] = robustness_study(bent, 0.0, ("hole_angle",), False).to_dict()
    out["lag"] = _lag_poles()
    out["lag"]["oscillatory_tau_s"] = 1.0 / (4.0 * eq.kp)
    out["kp"] = eq.kp
    out["pi"] = math.pi
    return out
