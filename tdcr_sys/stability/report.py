"""Text of the stability analysis: the report of one operating point and of each study.

Every table and summary line the ``tdcr-sys stability`` command prints is
written here; the analysis and study modules compute, this module formats.
"""

from __future__ import annotations

import textwrap

from tdcr_sys.plants import plant_spec
from tdcr_sys.plotting.labels import fmt_vec

__all__ = [
    "eigenvalue_key",
    "fmt_vec",
    "fmt_eig",
    "group_summary",
    "no_equilibrium_verdict",
    "wrap",
    "format_report",
    "format_gain_study",
    "format_boundary",
    "format_path_study",
    "format_saturation_study",
    "format_disturbance",
    "plant_label",
]


# the steady loads a plant spec may carry: option, what, unit
_LOADS = (
    ("tip_force", "tip force", "N"),
    ("tip_moment", "tip moment", "N mm"),
    ("gravity", "gravity", "m/s^2"),
)


def plant_label(plant) -> str:
    """A short name of a plant or plant spec for reports and legends.

    Parameters
    ----------
    plant : Plant, dict, str or None
        None is the CC plant.
    """
    if plant is None:
        return "cc"
    if isinstance(plant, str):
        return plant
    spec = plant if isinstance(plant, dict) else plant_spec(plant)
    if spec is None:
        return getattr(plant, "kind", str(plant))
    extra = [
        f"{what} {fmt_vec(spec[key], 3)} {unit}"
        for key, what, unit in _LOADS
        if spec.get(key) is not None and any(float(v) != 0.0 for v in spec[key])
    ]
    return spec["kind"] + (f" ({', '.join(extra)})" if extra else "")


def eigenvalue_key(z) -> tuple:
    """Sort key of eigenvalues: real part (rounded to 1e-9, so round-off does not reorder), imag.

    Parameters
    ----------
    z : complex
        The eigenvalue.
    """
    return (round(complex(z).real, 9), complex(z).imag)


# Relative accuracy of an eigenvalue of the central-difference linearization (its
# step is 1e-4 mm): a part smaller than this times |z| is round-off of the
# differences, e.g. the imaginary parts of 2e-11 of the discrete task modes
# z = 0.97 or of 1.7e-10 of s = -30, which would print as "-30-1.69e-10j".
EIG_ROUND_OFF = 1e-8
# Width of the wrapped verdict paragraphs in the text reports.
WIDTH = 100


def fmt_eig(z: complex, digits: int = 6) -> str:
    """An eigenvalue as ``re`` or ``re+imj``; a part that is round-off prints as 0.

    A part is round-off when it is below ``10**-(digits + 3)`` or below
    :data:`EIG_ROUND_OFF` times ``|z|`` (the linearization's accuracy).

    Parameters
    ----------
    z : complex
        The eigenvalue (1/s, or z of a discrete loop).
    digits : int, optional
        Significant digits.
    """
    z = complex(z)
    tol = max(10 ** -(digits + 3), EIG_ROUND_OFF * abs(z))
    re = 0.0 if abs(z.real) < tol else z.real
    if abs(z.imag) < tol:
        return f"{re:.{digits}g}"
    return f"{re:.{digits}g}{z.imag:+.{digits}g}j"


def wrap(label: str, text: str, indent: str = "") -> str:
    """``label text`` as a paragraph of lines of at most :data:`WIDTH` characters.

    Parameters
    ----------
    label : str
        The start of the first line (e.g. ``"verdict:"``).
    text : str
        The paragraph.
    indent : str, optional
        Put before every line; the lines after the first get two spaces more.
    """
    return textwrap.fill(
        f"{label} {text}",
        width=WIDTH,
        initial_indent=indent,
        subsequent_indent=indent + "  ",
        break_on_hyphens=False,
        break_long_words=False,
    )


def group_summary(modes, kind: str) -> str:
    """The eigenvalues of one kind of mode, sorted, repeated values as ``v (xN)``.

    Parameters
    ----------
    modes : list of Mode
        Modes of a linearized loop.
    kind : str
        ``"task"``, ``"null"`` or ``"common"``.
    """
    vals = sorted((m.eigenvalue for m in modes if m.kind == kind), key=eigenvalue_key)
    out = []
    for v in vals:
        text = fmt_eig(v, 4)
        if out and out[-1][0] == text:
            out[-1][1] += 1
        else:
            out.append([text, 1])
    return ", ".join(t if n == 1 else f"{t} (x{n})" for t, n in out)


def no_equilibrium_verdict(exc) -> str:
    """The verdict where there is no clean equilibrium to linearize about.

    Parameters
    ----------
    exc : NoEquilibriumError
        The search's error (its message says why).
    """
    return f"NO CLEAN EQUILIBRIUM: {exc}"


def _num(v, fmt="{:.4g}", none="-"):
    return none if v is None else fmt.format(v)


def _operating_point_lines(an) -> list[str]:
    eq = an.equilibrium
    dom = f"discrete loop, dt = {an.dt:g} s" if an.dt else "continuous loop"
    srch = eq.search
    return [
        f"Linearized stability of the closed loop ({dom})",
        f"  Kp = {eq.kp:g} 1/s, k0 = {eq.k0:g} 1/s, psi0 = {fmt_vec(eq.psi0, 4)} rad"
        + (f", {', '.join(f'{k} = {v}' for k, v in eq.params.items())}" if eq.params else ""),
        "",
        "operating point (reached by simulation, refined by ct.find_operating_point)",
        f"  target p_d    {fmt_vec(eq.target, 6)} mm",
        f"  tip p         {fmt_vec(eq.p, 6)} mm   |e| = {eq.error_mm:.1e} mm",
        f"  psi           {fmt_vec(eq.psi, 5)} rad",
        f"  null-space    |(I - J#J)(psi0 - psi)| = {eq.nullspace_residual:.1e} rad, "
        f"|q_dot| = {eq.rate_residual:.1e} mm/s",
        f"  search        from psi_s = {fmt_vec(srch['start_psi'], 3)}, "
        f"{srch['t_simulated_s']:.1f} s of loop time (Euler h = {srch['euler_step_s']:.3g} s, "
        f"Kp = {srch['search_kp']:g})",
        f"  conditioning  min theta = {eq.min_theta:.4f} rad, singular values of "
        f"{'J' if eq.task == 'position' else 'the task Jacobian'} = "
        f"{fmt_vec(eq.jacobian_singular_values, 4)} mm/rad, tendon margin "
        f"{eq.tendon_margin_mm:.2f} mm",
    ] + _task_lines(an)


def _task_lines(an) -> list[str]:
    """An orientation task's desired orientation and the error at the equilibrium."""
    eq = an.equilibrium
    if eq.task == "position":
        return []
    what = "tip direction" if eq.task == "pointing" else "tip frame (z axis, no roll)"
    ko = eq.loop(0).params["ko"]
    return [
        f"  task          {eq.task} (Ko = {ko:g} 1/s): {what} towards "
        f"{fmt_vec(eq.pointing_target, 6)} mm, orientation error "
        f"{eq.orientation_error_deg:.1e} deg",
    ]


def _eigenvalue_lines(an) -> list[str]:
    head = "eigenvalue z" if an.dt else "eigenvalue s [1/s]"
    lines = ["eigenvalues of A (states: the 9 tendon lengths)"]
    cols = f"  {'#':>2}  {head:<24} {'|z|':>8}  " if an.dt else f"  {'#':>2}  {head:<24} "
    width = max([7] + [len(m.kind) for m in an.modes])
    lines.append(cols + f"{'kind':<{width}} {'damping':>8} {'tau [s]':>9}  meaning")
    for i, m in enumerate(an.modes, 1):
        row = f"  {i:>2}  {fmt_eig(m.eigenvalue, 8):<24} "
        if an.dt:
            row += f"{abs(m.eigenvalue):>8.6f}  "
        row += (
            f"{m.kind:<{width}} {_num(m.damping, '{:.3f}'):>8} "
            f"{_num(m.time_constant, '{:.4g}', 'inf'):>9}  {m.meaning}"
        )
        lines.append(row)
    if an.dt:
        lines.append(
            "  (continuous loop: "
            + "; ".join(
                f"{k} {group_summary(an.modes_continuous, k)}"
                for k in ("task", "orientation", "null", "common")
                if k != "orientation" or an.equilibrium.task != "position"
            )
            + f"; discrete = 1 + dt*lambda to {an.checks['discrete_vs_1_plus_dt_lambda']:.1e})"
        )
    return lines


def _rank_lines(an) -> list[str]:
    lines = ["controllability / observability ranks (of 9 states)"]
    lines.append(f"  {'system':<36} {'ctrb':>5} {'obsv p':>7} {'obsv psi':>9} {'obsv p,psi':>11}")
    names = {
        "plant": "FK plant block (input q_dot)",
        "actuated_plant": "actuated plant (loop cut at v_cmd)",
        "closed_loop": "closed loop",
    }
    for key, label in names.items():
        r = an.ranks[key]
        lines.append(
            f"  {label:<36} {str(r.get('controllability', '-')):>5} {r['observability_p']:>7} "
            f"{r['observability_psi']:>9} {r['observability_p_psi']:>11}"
        )
    return lines


def _margin_lines(an) -> list[str]:
    mg = an.margins
    lines = ["stability margins, loop cut at v_cmd (loop-at-a-time, per task axis)"]
    for i, ch in enumerate(mg["channels"]):
        gm = (
            "inf"
            if ch["gain_margin"] is None
            else f"{ch['gain_margin']:.4g} ({ch['gain_margin_db']:.2f} dB)"
        )
        wpc = (
            ""
            if ch["phase_crossover_rad_s"] is None
            else f" at {ch['phase_crossover_rad_s']:.5g} rad/s"
        )
        pm = "-" if ch["phase_margin_deg"] is None else f"{ch['phase_margin_deg']:.3f} deg"
        wgc = (
            ""
            if ch["gain_crossover_rad_s"] is None
            else f" at {ch['gain_crossover_rad_s']:.5g} rad/s"
        )
        lines.append(f"  axis {'xyz'[i]}: gain margin {gm}{wpc}; phase margin {pm}{wgc}")
    lines.append(
        f"  coupling max|L_ij|/|L_ii| = {mg['coupling']:.1e}; "
        f"min sigma(I + L) = {mg['min_sigma_I_plus_L']:.4f}"
    )
    return lines


def format_report(an) -> str:
    """The readable table of one analysis.

    Parameters
    ----------
    an : StabilityAnalysis
        From :func:`tdcr_sys.stability.analyze`.
    """
    sat = an.saturation
    lines = _operating_point_lines(an) + [""] + _eigenvalue_lines(an) + [""]
    lines += _rank_lines(an) + [""] + _margin_lines(an) + [""]
    lines.append(
        f"linear region: motors saturate (r omega_max = {sat['rate_limit_mm_s']:g} mm/s) from "
        f"|e| = {sat['worst_direction_mm']:.3g} mm (worst direction) to "
        f"{sat['best_direction_mm']:.3g} mm (best direction)"
        + (
            f", or from an orientation error of {sat['worst_orientation_deg']:.3g} deg "
            "(worst direction)"
            if "worst_orientation_deg" in sat
            else ""
        )
    )
    if an.gain_limits:
        g = an.gain_limits
        lines.append(
            f"discrete gain limits (spectral radius 1, the other gain kept): Kp = {g['kp']:.6g} "
            f"1/s (Kp dt = {g['kp_dt']:.6f}), Ko = {g['ko']:.6g} 1/s (Ko dt = {g['ko_dt']:.6f})"
        )
    lines.append("")
    lines.append(wrap("verdict:", an.verdict))
    return "\n".join(lines)


def _confirmation_lines(conf) -> list[str]:
    lines = ["  nonlinear check (simulator, small initial error):"]
    for name, r in conf.runs.items():
        lines.append(
            f"    {name:<22} Kp dt = {r.kp_dt:.4f}, omega_max = {r.omega_max:g}: "
            f"per-step error factor {r.measured_factor:.5f} (linear "
            f"{r.predicted_factor:.5f}), |e| {r.initial_error_mm:.1e} -> "
            f"{r.final_error_mm:.2e} mm in {r.steps} steps: {r.behaviour}"
            + (", alternating sign" if r.alternating else "")
            + (f", saturated {100 * r.saturation_fraction:.0f} %" if r.saturation_fraction else "")
        )
    return lines


def format_boundary(conf) -> str:
    """Text of the nonlinear check of the Kp boundary (as in :func:`format_gain_study`).

    Parameters
    ----------
    conf : BoundaryConfirmation
        From :func:`tdcr_sys.stability.confirm_boundary`.

    Returns
    -------
    str
    """
    return "\n".join(_confirmation_lines(conf))


def format_gain_study(g) -> str:
    """Text summary of a gain study.

    Parameters
    ----------
    g : GainStudy
        From :func:`tdcr_sys.stability.gain_study`.
    """
    dt = g.dt
    lines = [f"gain study, discrete loop dt = {dt:g} s"]
    lines.append(
        f"  {'Kp dt':>7} {'Kp':>9}  {'task z':>12} {'null z (min..max)':>24} {'radius':>9}"
    )
    rows = g.kp_sweep
    step = max(1, len(rows) // 10)
    for r in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        tz = r["task"][0][0]
        nz = [z[0] for z in r["null"]]
        lines.append(
            f"  {r['kp_dt']:>7.3f} {r['kp']:>9.2f}  {tz:>12.6f} "
            f"{min(nz):>11.6f}..{max(nz):<11.6f} {r['radius']:>9.6f}"
        )
    if g.kp_boundary is not None:
        lines.append(
            f"  stability boundary (spectral radius = 1): Kp = {g.kp_boundary:.6g} 1/s, "
            f"Kp dt = {g.kp_boundary_dt:.6f}"
        )
    if g.k0_boundary is not None:
        lines.append(
            f"  k0 boundary: k0 = {g.k0_boundary:.6g} 1/s (k0 dt = {g.k0_boundary * dt:.4f}; "
            f"predicted from the continuous null-space modes {g.k0_boundary_predicted:.6g})"
        )
    if g.confirmation:
        lines += _confirmation_lines(g.confirmation)
    return "\n".join(lines)


def format_path_study(ps) -> str:
    """Text summary of a path study.

    Parameters
    ----------
    ps : PathStudy
        From :func:`tdcr_sys.stability.path_study`.
    """
    lines = [f"path study: {ps.scenario} ({len(ps.points)} frozen targets)"]
    lines.append(
        f"  {'t [s]':>6}  {'target [mm]':<24} {'start':<12} {'min theta':>9}  "
        f"{'null-space eigenvalues [1/s]':<30} stable"
    )
    for p in ps.points:
        tgt = fmt_vec(p["target"], 4)
        if not p["equilibrium"]:
            # "from <start>: no clean equilibrium for <target>: <why>" -> <why>
            why = p["reason"].split(" | ")[0].split(" rad: ", 1)[-1]
            lines.append(f"  {p['t']:>6.2f}  {tgt:<24} no clean equilibrium ({why[:70]}...)")
            continue
        null = ", ".join(f"{z[0]:.4f}" for z in p["null_continuous"])
        start = {"continuation": "cont.", "straight": "straight"}.get(p["start"], "backward")
        lines.append(
            f"  {p['t']:>6.2f}  {tgt:<24} {start:<12} {p['min_theta']:>9.4f}  {null:<30} "
            f"{'yes' if p['stable'] else 'NO'}"
        )
    lines.append(
        f"  {ps.equilibria_found} of {len(ps.points)} points have a clean equilibrium; "
        f"all of those stable: {'yes' if ps.all_stable else 'no'}"
    )
    return "\n".join(lines)


def _crossing_line(c) -> str:
    """One bisected crossing of the saturation study."""
    pct = f"{100 * c['level']:g} %"
    if c["e0_mm"] is None:
        return f"  deviation {pct}: not bracketed by the grid's initial errors"
    lo, hi = c["bracket_mm"]
    how = (
        f"bisected {c['bisection_runs']} times between the grid's "
        f"{c['grid_bracket_mm'][0]:.4g} and {c['grid_bracket_mm'][1]:.4g} mm"
        if c["bisection_runs"]
        else "between two grid points, not bisected (no steps left in the budget)"
    )
    return (
        f"  deviation {pct} crossed at e0 = {c['e0_mm']:.4g} mm (+-{(hi - lo) / 2:.1g} mm; {how})"
    )


def format_saturation_study(ss) -> str:
    """Text summary of a saturation study.

    Parameters
    ----------
    ss : SaturationStudy
        From :func:`tdcr_sys.stability.saturation_study`.
    """
    lines = [
        f"saturation study (discrete loop dt = {ss.dt:g} s): predicted saturation at "
        f"|e| = {ss.e_sat_mm:.3g} mm (worst direction)"
    ]
    lines.append(
        f"  {'e0 [mm]':>9} {'e0/e_sat':>8} {'saturated':>9} {'max |e - e_lin|/e0':>19} "
        f"{'t95 sim [s]':>11} {'t95 lin [s]':>11}"
    )
    for r in ss.runs:
        lines.append(
            f"  {r.e0_mm:>9.4g} {r.factor:>8.3g} {'yes' if r.saturated else 'no':>9} "
            f"{r.max_deviation:>19.2e} {_num(r.t_95_sim_s, '{:.3f}'):>11} "
            f"{_num(r.t_95_lin_s, '{:.3f}'):>11}"
        )
    lines += [_crossing_line(c) for c in ss.crossings]
    h = ss.from_home
    if h:
        lines.append(
            f"  from the straight pose (|e0| = {h['initial_error_mm']:.1f} mm): |e| < 1 mm after "
            f"{_num(h['t_below_1mm_sim_s'], '{:.3f}')} s simulated vs "
            f"{h['t_below_1mm_lin_s']:.3f} s linear (motors saturated "
            f"{100 * h['saturation_fraction']:.0f} % of the steps)"
        )
    return "\n".join(lines)


def _time(t) -> str:
    return "never in the run" if t is None else f"{t:.3f} s"


def _gain_lines(da) -> list[str]:
    lines = ["  linear gains at the paper's frequencies (steady-state amplitudes):"]
    for g in da.gains:
        means = fmt_vec(g.common_mode_amplitude_mm)
        integ = fmt_vec(g.integrator_mm)
        lines.append(
            f"    {g.time_domain:<10} c = {g.compensation:<4g} omega = {g.omega_rad_s:.4g} rad/s: "
            f"|e| {max(g.e_amplitude_mm):.2g} mm, segment means {means} mm (integrator "
            f"(1 - c) a / omega: {integ} mm), largest gain to e {g.max_gain_e:.3g}, to q "
            f"{g.max_gain_q:.4g} mm per mm/s"
        )
    return lines


def _integrator_lines(da) -> list[str]:
    lines = ["  common-mode integrator (uniform delta on one segment -> its mean tendon length):"]
    for cm in da.integrator:
        gains = sorted({round(v, 6) for row in cm["scaled_gain"] for v in row})
        lines.append(
            f"    {cm['time_domain']:<10} c = {cm['compensation']:<4g} "
            f"omega |H| = {', '.join(f'{v:g}' for v in gains)} at every frequency "
            f"(pure integrator: 1 - c = {1 - cm['compensation']:g}); into other segments "
            f"{cm['coupling']:.1g}, into e {cm['to_e_mm_per_mm_s']:.1g} mm per mm/s; "
            f"{cm['poles_at_integrator']} poles at the integrator"
        )
    return lines


def _run_lines(da) -> list[str]:
    lines = [
        "  fixed-target runs from the equilibrium (simulated | linear model; the linear model "
        "has no length limits, so after the first one only the simulation holds):"
    ]
    for r in da.runs:
        what = f"omega = {r.omega_rad_s:.4g} rad/s" if r.omega_rad_s else "constant delta"
        lines.append(
            f"    {r.case:<8} c = {r.compensation:<4g} ({what}, {r.duration_s:g} s): peak drift "
            f"{fmt_vec(r.peak_drift_sim_mm)} | {fmt_vec(r.peak_drift_lin_mm)} mm, rate "
            f"{fmt_vec(r.drift_rate_sim_mm_s)} | {fmt_vec(r.drift_rate_lin_mm_s)} mm/s; first "
            f"tendon at a limit: {_time(r.time_to_limit_sim_s)} | {_time(r.time_to_limit_lin_s)}; "
            f"held {100 * r.hold_fraction:.1f} % of the steps; max |e| "
            f"{r.max_error_before_limit_sim_mm:.2g} mm before the limit, "
            f"{r.max_error_sim_mm:.3g} mm in all"
        )
    for s in da.scenario:
        sim = fmt_vec(s["common_mode_range_sim_mm"])
        integ = fmt_vec(s["common_mode_range_integrator_mm"])
        lines.append(
            f"    paper's {s['scenario']} run, c = {s['compensation']:g} ({s['duration_s']:g} s "
            f"from the straight pose): segment means move over {sim} mm (integrator alone "
            f"{integ} mm); a tendon held {100 * s['hold_fraction']:.1f} % of the steps; "
            f"smallest tendon margin {s['min_tendon_margin_mm']:.2f} mm"
        )
    return lines


def format_disturbance(da) -> str:
    """Text summary of a disturbance analysis.

    Parameters
    ----------
    da : DisturbanceAnalysis
        From :func:`tdcr_sys.stability.disturbance.disturbance_analysis`.
    """
    lines = [
        f"disturbance analysis at target {fmt_vec(da.target)} mm: delta per tendon "
        f"{fmt_vec(da.shape_mm_s)} mm/s times sin(omega t + phase), compensation c in "
        f"{fmt_vec(da.compensations)}, runs at dt = {da.dt:g} s; tendon margin "
        f"{da.tendon_margin_mm:.2f} mm"
        + ("" if da.plant is None else f"; the loop through the plant {da.plant}")
    ]
    lines += _gain_lines(da) + _integrator_lines(da) + _run_lines(da)
    spread = (
        "uniform on each segment's tendons, so it reaches only the common modes"
        if da.uniform
        else "not uniform: its common part drifts the tendons, the rest bends the robot "
        "and the loop rejects it"
    )
    verdict = (
        f"the disturbance is {spread}. From the disturbance the common modes are "
        "pure integrators of (1 - c) delta, unobservable from p and psi: the loop does not "
        "react to them. It is therefore "
        + ("" if da.bibo_stable_to_q else "not ")
        + "bounded-input stable from the disturbance to q"
        + ("" if da.bibo_stable_to_q else " for c < 1 (a constant delta drifts q without bound")
        + (
            ""
            if da.bibo_stable_to_q
            else ", until a tendon reaches a length limit and its motor holds)"
        )
        + "."
    )
    lines.append(wrap("verdict:", verdict, "  "))
    return "\n".join(lines)
