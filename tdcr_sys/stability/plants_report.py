"""The text of :class:`tdcr_sys.stability.plants.PlantComparison` (numbers in, text out)."""

from __future__ import annotations

from tdcr_sys.stability.report import fmt_vec

__all__ = ["comparison_text"]


def _num(x, fmt: str = ".4g", none: str = "inf") -> str:
    return none if x is None else format(x, fmt)


def comparison_text(d: dict) -> str:
    """The comparison's dict (:meth:`PlantComparison.to_dict`) as the CLI prints it.

    Parameters
    ----------
    d : dict
        ``target_mm``, ``kp``, ``k0``, ``dt`` and ``loops``.
    """
    kind = "continuous loop" if not d["dt"] else f"discrete loop, dt = {d['dt']:g} s"
    lines = [
        f"The loop through each plant at the fixed target ({kind})",
        f"  target {fmt_vec(d['target_mm'])} mm, Kp = {d['kp']:g} 1/s, k0 = {d['k0']:g} 1/s",
    ]
    unit = "z" if d["dt"] else "s [1/s]"
    for lp in d["loops"]:
        mc = lp["motor_cut"]
        ev = ", ".join(
            f"{re:.4g}" if abs(im) < 1e-9 else f"{re:.4g}{im:+.4g}j" for re, im in lp["eigenvalues"]
        )
        lines += [
            "",
            f"plant: {lp['plant']}",
            f"  equilibrium   q = {fmt_vec(lp['q_mm'], 3)} mm",
            f"                tip {fmt_vec(lp['p_mm'])} mm, |e| = {lp['error_mm']:.1e} mm, "
            f"|q_dot| = {lp['rate_residual_mm_s']:.1e} mm/s",
            f"  eigenvalues {unit}: {ev}",
            f"  {lp['zero_eigenvalues']} at zero (integrators), {lp['unstable_eigenvalues']} "
            f"growing; decay rates from {_num(lp['fastest_decay_1_s'], '.4g', '-')} to "
            f"{_num(lp['slowest_decay_1_s'], '.4g', '-')} 1/s",
            f"  motor cut: phase margin >= {_num(mc['min_phase_margin_deg'], '.2f')} deg, "
            f"gain margin >= {_num(mc['min_gain_margin'], '.3g')}, delay margin >= "
            f"{_num(mc['min_delay_margin_s'], '.3g')} s (loop-at-a-time, worst channel); "
            f"|S|_inf = {_num(mc['S_inf'], '.3g')}, min sigma(I + L) = "
            f"{_num(mc['min_sigma_I_plus_L'], '.3g')}",
        ]
    return "\n".join(lines)
