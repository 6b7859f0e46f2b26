"""Text of the frequency analysis (:mod:`tdcr_sys.stability.frequency`): numbers in, lines out."""

from __future__ import annotations

__all__ = ["format_frequency", "format_cut", "format_disturbance_response"]


def _num(value, fmt: str = ".4g", none: str = "infinite") -> str:
    return none if value is None else format(value, fmt)


# A balanced disk margin this close to 2 is 2 (the loop tolerates every gain): the
# computed alpha = 1.99999999987 of the continuous v_cmd cut would print as the range
# "gain x [3.138e-11, 3.187e+10]", digits of round-off, not of the loop.
ALPHA_TWO = 1e-6


def _gains(d: dict) -> str:
    phase = f"phase +-{_num(d['phase_margin_deg'], '.2f')} deg"
    if "alpha" in d and 2.0 - d["alpha"] < ALPHA_TWO:
        return f"every gain > 0 (alpha = 2 to round-off), {phase}"
    hi = "unbounded" if d["gain_max"] is None else f"{d['gain_max']:.4g}"
    return f"gain x [{d['gain_min']:.4g}, {hi}], {phase}"


def _delay(seconds, samples) -> str:
    if seconds is None:
        return "none (no gain crossover)"
    text = f"{seconds * 1e3:.4g} ms"
    return text + (f" = {samples:.4g} samples" if samples is not None else "")


def _channel_line(ch: dict) -> str:
    gm = ch["gain_margin"]
    gm_text = "infinite" if gm is None else f"{gm:.4g} ({ch['gain_margin_db']:.2f} dB)"
    pc = ch["python_control"]
    return (
        f"  {ch['channel']:>9}: gain margin {gm_text}, phase margin "
        f"{_num(ch['phase_margin_deg'], '.2f', 'none')} deg at "
        f"{_num(ch['gain_crossover_rad_s'], '.4g', '-')} rad/s, delay margin "
        f"{_delay(ch['delay_margin_s'], ch['delay_margin_samples'])}; ct.stability_margins: "
        f"gm {_num(pc['gain_margin'])}, pm {_num(pc['phase_margin_deg'], '.2f', 'none')} deg"
    )


def _guarantees(sim: dict) -> list:
    g = sim["guaranteed_from_min_sigma"]
    disk, full = sim["disk_balanced"], sim["disk_balanced_full_block"]
    return [
        f"  min sigma(I + L) = {sim['min_sigma_I_plus_L']:.5g} at "
        f"{sim['min_sigma_at_rad_s']:.4g} rad/s: guarantees "
        f"gain x [{g['gain_min']:.4g}, {_num(g['gain_max'], '.4g', 'unbounded')}], phase "
        f"+-{g['phase_margin_deg']:.2f} deg",
        f"  disk margin, each channel on its own (mu upper bound): alpha = {disk['alpha']:.5g} "
        f"at {disk['at_rad_s']:.4g} rad/s: {_gains(disk)}",
        f"  disk margin, any coupled perturbation (full block): alpha = {full['alpha']:.5g}: "
        f"{_gains(full)}",
    ]


def format_cut(cm) -> str:
    """The margins of one loop cut as text.

    Parameters
    ----------
    cm : tdcr_sys.stability.frequency.CutMargins
        Margins of the ``v_cmd`` or ``motor`` cut.
    """
    d = cm.to_dict()
    sim = d["simultaneous"]
    lines = [
        f"cut {d['cut']}: {d['signal']}",
        " loop-at-a-time (one channel broken, the others closed):",
    ]
    lines += [_channel_line(ch) for ch in d["loop_at_a_time"]]
    lines += [
        " simultaneous (all channels at once):",
        f"  ||S||inf = {sim['S_inf']:.5g} at {sim['S_peak_rad_s']:.4g} rad/s, ||T||inf = "
        f"{sim['T_inf']:.5g} at {sim['T_peak_rad_s']:.4g} rad/s",
    ]
    if sim["closed_loop_unstable_poles"]:
        lines.append(
            f"  the closed loop is NOT stable ({sim['closed_loop_unstable_poles']} unstable "
            f"poles): min sigma(I + L) = {sim['min_sigma_I_plus_L']:.5g} and the disk margins "
            "guarantee nothing"
        )
    else:
        lines += _guarantees(sim)
    lines.append(
        "  one delay in every channel: "
        f"{_delay(sim['delay_margin_s'], sim['delay_margin_samples'])} (crossover "
        f"{_num(sim['delay_crossover_rad_s'], '.4g', '-')} rad/s)"
    )
    a = d["analytic"]
    if a and "gain_crossover_rad_s" in a:
        lines.append(
            f" analytic (L = {a['loop']}): gain margin {_num(a['gain_margin'])}, phase margin "
            f"{a['phase_margin_deg']:.4f} deg at {a['gain_crossover_rad_s']:.6g} rad/s, delay "
            f"margin {a['delay_margin_s'] * 1e3:.5g} ms, ||S||inf = {a['S_inf']:.6g}"
        )
    return "\n".join(lines)


def format_disturbance_response(dr) -> str:
    """The disturbance response as text.

    Parameters
    ----------
    dr : tdcr_sys.stability.frequency.DisturbanceResponse
        The disturbance response.
    """
    d = dr.to_dict()
    lines = [
        f"disturbance: {d['signal']}, compensation c = {d['compensation']:g} "
        f"(the loop sees (1 - c) delta)"
    ]
    for g in d["gains"]:
        lines.append(
            f"  at {g['omega_rad_s']:.4g} rad/s: largest gain to e "
            f"{g['max_gain_e_mm_per_mm_s']:.4g} mm per mm/s, to q "
            f"{g['max_gain_q_mm_per_mm_s']:.4g} mm per mm/s; the paper's "
            f"shape (k mm/s on segment k) gives |e| = {g['paper_shape_e_mm']:.3g} mm, "
            f"|q| = {g['paper_shape_q_mm']:.4g} mm"
        )
    cm = d["common_mode"]
    per = ", ".join(
        f"{r['q_gain_times_omega']:.6g} at {r['omega_rad_s']:.4g} rad/s"
        for r in cm["per_frequency"]
    )
    lines.append(
        f"  common mode: {cm['integrator_poles']} integrators (poles at s = 0, z = 1); "
        f"|q| omega/|delta| = {per}: {cm['text']}"
    )
    return "\n".join(lines)


def format_frequency(fa) -> str:
    """The whole frequency analysis as text.

    Parameters
    ----------
    fa : tdcr_sys.stability.frequency.FrequencyAnalysis
        The analysis.
    """
    where = f"discrete loop, dt = {fa.dt:g} s" if fa.dt else "continuous loop"
    parts = [f"frequency analysis ({where}, Kp = {fa.kp:g} 1/s)"]
    for name, res in fa.cuts.items():
        parts.append(format_disturbance_response(res) if name == "disturbance" else format_cut(res))
    return "\n".join(parts)
