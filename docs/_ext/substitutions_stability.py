"""Substitutions of the stability pages (validation, model, stability, frequency, disturbance,
robustness), from the data of :mod:`measure_stability`."""

from __future__ import annotations

import math

from substitutions import fixed, power, sig, span

TIGHT = 1e-6  # relative spread below which equal eigenvalues are written once with (xN)


def _group(values, fmt) -> str:
    """Eigenvalues as ``a (x3), b, c``: equal ones (to :data:`TIGHT`) counted, not repeated."""
    out, vals = [], [complex(*v) for v in values]
    i = 0
    while i < len(vals):
        j = i
        while j + 1 < len(vals) and abs(vals[j + 1] - vals[i]) <= TIGHT * max(1, abs(vals[i])):
            j += 1
        text = fmt(vals[i].real)
        out.append(f"{text} (×{j - i + 1})" if j > i else text)
        i = j + 1
    return ", ".join(out)


def _zero(x: float) -> str:
    return "0" if abs(x) < 1e-9 else sig(x, 8)


def _one(x: float) -> str:
    return "1" if abs(x - 1) < 1e-9 else sig(x, 5)


def _eigen(d: dict) -> dict:
    e = d["eigenvalues"]
    out = {
        "eig_cont": ", ".join(
            [
                _group(e["task"]["continuous"], lambda x: fixed(x, 0)),
                _group(e["null"]["continuous"], lambda x: f"${sig(x, 8)}$"),
                _group(e["common"]["continuous"], _zero),
            ]
        ),
        "eig_disc": ", ".join(
            [
                _group(e["task"]["discrete"], lambda x: sig(x, 2)),
                _group(e["null"]["discrete"], lambda x: sig(x, 5)),
                _group(e["common"]["discrete"], _one),
            ]
        ),
        "eig_null_short": ", ".join(f"${fixed(v[0], 3)}$" for v in e["null"]["continuous"]),
    }
    kp, k0 = d["continuous"]["params"]["kp"], d["continuous"]["params"]["k0"]
    dev = max(
        [abs(complex(*v) + kp) for v in e["task"]["bent"]]
        + [abs(complex(*v) + k0) for v in e["null"]["bent"]]
        + [abs(complex(*v)) for v in e["common"]["bent"]]
    )
    out["eig_bent_dev"] = power(dev, 1)
    return out


def _ranks_table(ranks: dict) -> str:
    names = {
        "plant": "FK plant block (input q_dot)",
        "actuated_plant": "actuated plant (loop cut at v_cmd)",
        "closed_loop": "closed loop",
    }
    rows = ["| system | ctrb | obsv p | obsv psi | obsv p, psi |", "|---|---|---|---|---|"]
    for key, label in names.items():
        r = ranks[key]
        rows.append(
            f"| {label} | {r.get('controllability', '–')} | {r['observability_p']} | "
            f"{r['observability_psi']} | {r['observability_p_psi']} |"
        )
    return "\n".join(rows) + "\n"


def _gains(g: dict) -> dict:
    c = g["confirmation"]
    inside, outside, paper = c["inside"], c["outside"], c["outside_paper_motors"]
    return {
        "gains_kp_dt": fixed(g["kp_boundary_dt"], 6),
        "gains_kp": f"{sig(g['kp_boundary'], 4)}/s",
        "gains_k0": f"{sig(g['k0_boundary'], 3)}/s",
        "gains_k0_agrees": "="
        if abs(g["k0_boundary"] / g["k0_boundary_predicted"] - 1) < 1e-3
        else "against the predicted",
        "gains_inside": f"at $K_p \\Delta t = {fixed(inside['kp_dt'])}$ the error "
        f"{'shrinks' if inside['measured_factor'] < 1 else 'grows'} by "
        f"{fixed(inside['measured_factor'], 3)} per step",
        "gains_outside": f"at {fixed(outside['kp_dt'])} it "
        f"{'grows' if outside['measured_factor'] > 1 else 'shrinks'} by "
        f"{fixed(outside['measured_factor'], 3)} per step"
        + (", alternating in sign," if outside["alternating"] else ",")
        + f" and {outside['behaviour']} of {outside['steps']} steps",
        "gains_paper": f"{paper['behaviour']}, over {paper['steps']} steps; it reaches 99 % of "
        f"its final size after {g['paper_growth_steps']} steps, with the motors saturated in "
        f"{round(100 * paper['saturation_fraction'])} % of the steps",
    }


def _path(d: dict) -> dict:
    circle, spiral = d["path"]
    fine = d["path_spiral_45"]
    found = [p for p in fine["points"] if p["equilibrium"]]
    top = max(p["target"][2] for p in found)
    coarse_missed = [p for p in spiral["points"] if not p["equilibrium"] and p["target"][2] < top]
    refound = {round(p["t"], 6) for p in found}
    all_found = all(round(p["t"], 6) in refound for p in coarse_missed)
    zs = " and ".join(f"{p['target'][2]:.0f}" for p in coarse_missed)
    n_fine = len(fine["points"])
    out = {
        "path_circle": (
            f"Every one of the {len(circle['points'])} circle points has a stable equilibrium"
            if circle["all_stable"] and circle["equilibria_found"] == len(circle["points"])
            else f"{circle['equilibria_found']} of the {len(circle['points'])} circle points "
            "have a clean equilibrium"
        ),
        "path_spiral_top": f"{top:.1f} mm",
        "path_spiral_points": str(n_fine),
        "path_spiral_missed": (
            f"with the default {len(spiral['points'])} points the search also misses the "
            f"points at $z$ = {zs} mm, which `--path-points {n_fine}` "
            + ("finds" if all_found else "does not all find")
            if coarse_missed
            else f"the default {len(spiral['points'])} points miss no other point"
        ),
    }
    # the start's branch: the points found by continuation from the first one
    branch = [circle["points"][0]["t"]]
    for p in circle["points"][1:]:
        if p.get("start") != "continuation":
            break
        branch.append(p["t"])
    out["path_circle_branch"] = f"{branch[-1]:g} s"
    nulls = circle["null_range_continuous"] + spiral["null_range_continuous"]
    out["path_null"] = f"${sig(max(nulls), 2)}$ to ${sig(min(nulls), 2)}$ 1/s"
    kp = circle["kp"]
    tasks = [
        abs(v[0] + kp)
        for ps in (circle, spiral)
        for p in ps["points"]
        if p["equilibrium"]
        for v in p["task"]
    ]
    out["path_task"] = (
        "The task modes stay at $-K_p$ everywhere" + f" (to {power(max(tasks), 1)} 1/s)"
    )
    return out


def _saturation(s: dict) -> dict:
    lo, hi = s["crossings"][0], s["crossings"][1]
    half = max((c["bracket_mm"][1] - c["bracket_mm"][0]) / 2 for c in (lo, hi))
    home = s["from_home"]
    return {
        "sat_e": f"{fixed(s['e_sat_mm'])} mm",
        "sat_linear": f"{fixed(s['linear_up_to_mm'], 3)} mm",
        "sat_nonlinear": f"{fixed(s['nonlinear_from_mm'], 3)} mm",
        "sat_bisect": f"{lo['bisection_runs']} halvings, ±{fixed(half, 3)} mm",
        "sat_grid": " and ".join(f"{fixed(v, 3)}" for v in lo["grid_bracket_mm"]) + " mm",
        "sat_home_e0": f"{round(home['initial_error_mm']):d} mm",
        "sat_home_sim": f"{fixed(home['t_below_1mm_sim_s'])} s",
        "sat_home_lin": f"{fixed(home['t_below_1mm_lin_s'], 3)} s",
        "sat_e_1pct": f"{fixed(s['linear_up_to_mm'])} mm",
        "sat_e_5pct": f"{fixed(s['nonlinear_from_mm'])} mm",
    }


def stability(d: dict) -> dict:
    """``tdcr-sys stability`` and its studies (validation.md, model.md, the guides)."""
    out = _eigen(d)
    out["ranks_table"] = _ranks_table(d["continuous"]["ranks"])
    out.update(_gains(d["gains"]))
    out.update(_path(d))
    out.update(_saturation(d["saturation"]))
    lo = min(d["common_offset_mm"])
    hi = max(d["common_offset_mm"])
    out["common_offsets"] = span(lo, hi, lambda v: fixed(v, 1), "mm")
    margin = d["continuous"]["operating_point"]
    out["eq_margin"] = (
        f"{fixed(margin['tendon_margin_mm'])} mm" if "tendon_margin_mm" in margin else ""
    )
    return out


# -- frequency -----------------------------------------------------------------------------------


def _deg(x: float, digits: int = 2) -> str:
    return f"{fixed(x, digits)} deg"


def _gain_range(entry: dict) -> str:
    """A disk margin's gain range, or "every gain" where alpha is 2 within round-off."""
    if entry["alpha"] >= 2.0 - 1e-6:
        return "every gain"
    return f"gain × [{sig(entry['gain_min'], 3)}, {sig(entry['gain_max'], 3)}]"


def _cut(cut: dict, dt: float) -> dict:
    ch = cut["loop_at_a_time"]
    mimo = cut["simultaneous"]
    gms = [c["gain_margin"] for c in ch if c["gain_margin"] is not None]
    pms = [c["phase_margin_deg"] for c in ch]
    wgs = [c["gain_crossover_rad_s"] for c in ch]
    dms = [c["delay_margin_s"] for c in ch]
    out = {
        "gm": span(min(gms), max(gms), lambda v: sig(v, 3)) if gms else "infinite",
        "pm": span(min(pms), max(pms), lambda v: fixed(v, 0)) + " deg",
        "wg": span(min(wgs), max(wgs), lambda v: sig(v, 3)) + " rad/s",
        "dm": span(min(dms), max(dms), lambda v: sig(v, 3)) + " s",
        "s_inf": sig(mimo["S_inf"], 5),
        "s_at": f"{sig(mimo['S_peak_rad_s'], 3)} rad/s",
        "t_inf": sig(mimo["T_inf"], 5),
        "t_at": f"{sig(mimo['T_peak_rad_s'], 3)} rad/s",
        "min_sigma": sig(mimo["min_sigma_I_plus_L"], 4),
        "delay": f"{fixed(1000 * mimo['delay_margin_s'])} ms"
        + (f" = {fixed(mimo['delay_margin_samples'])} samples" if dt else ""),
    }
    out["delay_at"] = f"{sig(mimo['delay_crossover_rad_s'], 2)} rad/s"
    if dt:
        out["delay_samples"] = fixed(mimo["delay_margin_samples"])
    g = mimo["guaranteed_from_min_sigma"]
    hi = "∞" if g["gain_max"] is None else sig(g["gain_max"], 3)
    out["guarantee"] = (
        f"gain × [{sig(g['gain_min'], 3)}, {hi}], phase ±{_deg(g['phase_margin_deg'])}"
    )
    for key, name in (("disk_balanced", "disk"), ("disk_balanced_full_block", "disk_full")):
        e = mimo[key]
        out[name] = (
            f"$\\alpha$ = {sig(e['alpha'], 5)}"
            + (f" at {sig(e['at_rad_s'], 3)} rad/s" if e["alpha"] < 2.0 - 1e-6 else "")
            + f": {_gain_range(e)}, phase ±{_deg(e['phase_margin_deg'])}"
        )
    if ch and ch[0].get("gain_margin") is not None and dt:
        c = ch[0]
        out["gm_axis"] = (
            f"{fixed(c['gain_margin'])} = $2/(K_p\\Delta t)$ ({fixed(c['gain_margin_db'])} dB) "
            f"at {sig(c['phase_crossover_rad_s'], 5)} rad/s"
        )
        out["pm_axis"] = (
            f"{_deg(c['phase_margin_deg'])} at {sig(c['gain_crossover_rad_s'], 5)} rad/s"
        )
        out["dm_axis"] = (
            f"{fixed(1000 * c['delay_margin_s'])} ms = {fixed(c['delay_margin_samples'])} samples"
        )
    return out


def frequency(d: dict) -> dict:
    """frequency.md: both loops at the circle's start, and python-control beside them."""
    out = {}
    for loop in ("discrete", "continuous"):
        fa = d[loop]
        dt = fa["dt"]
        short = "d" if loop == "discrete" else "c"
        for cut in ("v_cmd", "motor"):
            for k, v in _cut(fa["cuts"][cut], dt).items():
                out[f"f{short}_{cut}_{k}"] = v
    gains = d["discrete"]["cuts"]["disturbance"]["gains"]
    slow, fast = gains
    out["fd_dist_e"] = f"{sig(slow['max_gain_e_mm_per_mm_s'], 3)} mm per mm/s at $2\\pi/30$ " + (
        "and at 1 rad/s"
        if abs(slow["max_gain_e_mm_per_mm_s"] / fast["max_gain_e_mm_per_mm_s"] - 1) < 5e-3
        else f"and {sig(fast['max_gain_e_mm_per_mm_s'], 3)} at 1 rad/s"
    )
    out["fd_dist_q"] = (
        f"{sig(slow['max_gain_q_mm_per_mm_s'], 3)} mm per mm/s at $2\\pi/30$, "
        f"{fixed(fast['max_gain_q_mm_per_mm_s'])} at 1 rad/s"
    )
    out["fd_dist_paper_e"] = power(max(g["paper_shape_e_mm"] for g in gains), 1) + " mm"
    out["fd_dist_paper_q"] = (
        f"{sig(slow['paper_shape_q_mm'], 3)} mm at $2\\pi/30$, "
        f"{sig(fast['paper_shape_q_mm'], 3)} mm at 1 rad/s"
    )
    v_c = d["continuous"]["cuts"]["v_cmd"]
    m_c = d["continuous"]["cuts"]["motor"]
    m_d = d["discrete"]["cuts"]["motor"]
    out["fc_v_pm"] = _deg(v_c["loop_at_a_time"][0]["phase_margin_deg"])
    out["fc_v_dm"] = f"{fixed(1000 * v_c['simultaneous']['delay_margin_s'])} ms"
    out["fc_v_alpha"] = (
        "$\\alpha = 2$ (every gain, ±90 deg)"
        if v_c["simultaneous"]["disk_balanced"]["alpha"] >= 2 - 1e-6
        else f"$\\alpha$ = {sig(v_c['simultaneous']['disk_balanced']['alpha'], 5)}"
    )
    out["fc_v_s_inf"] = sig(v_c["simultaneous"]["S_inf"], 6)
    out["fc_motor_gm"] = (
        "infinite" if all(c["gain_margin"] is None for c in m_c["loop_at_a_time"]) else "finite"
    )
    rel = max(
        abs(m_c["simultaneous"][k] / m_d["simultaneous"][k] - 1)
        for k in ("S_inf", "min_sigma_I_plus_L")
    )
    out["fc_motor_rel"] = f"{sig(100 * rel, 1)} %"
    kp_dt = d["kp_2500"]
    out["f_unstable_poles"] = str(kp_dt["simultaneous"]["closed_loop_unstable_poles"])
    out["f_unstable_gm"] = sig(kp_dt["loop_at_a_time"][0]["gain_margin"], 2)
    pc = d["python_control"]
    out["pc_analytic_gm"] = (
        "infinite"
        if math.isinf(pc["analytic"]["gain_margin"])
        else sig(pc["analytic"]["gain_margin"], 3)
    )
    out["pc_analytic_sm"] = f"{sig(pc['analytic']['stability_margin'], 3)}"
    out["pc_analytic_at"] = f"{sig(pc['analytic']['at_rad_s'], 4)} rad/s"
    full = pc["full_channel"]
    out["pc_full"] = (
        f"a gain margin of {sig(full['gain_margin'], 2)} and a phase margin of "
        f"{fixed(full['phase_margin_deg'], 0)} deg at {sig(full['gain_crossover_rad_s'], 3)} rad/s"
    )
    out["pc_full_states"] = str(full["states"])
    for loop, name in (("discrete", "pc_channel_gm"), ("continuous", "pc_channel_gm_cont")):
        pcs = [
            c["python_control"]["gain_margin"]
            for c in d[loop]["cuts"]["v_cmd"]["loop_at_a_time"]
            if c["python_control"]["gain_margin"] is not None
        ]
        out[name] = (
            "gain margins of " + span(min(pcs), max(pcs), lambda v: sig(v, 2))
            if pcs
            else "no gain margin (infinite)"
        )
    norm = pc["norm_S_inf"]
    out["pc_norm"] = (
        "returns infinity" + (" (with a warning)" if norm["warned"] else "")
        if math.isinf(norm["value"])
        else f"returns {sig(norm['value'], 4)}"
    )
    out["freq_cpu"] = f"{fixed(d['discrete_cpu_s'], 1)} s"
    return out


# -- disturbance ---------------------------------------------------------------------------------


def _by(items, **keys):
    return [i for i in items if all(i.get(k) == v for k, v in keys.items())]


def _triple(values, n: int = 4) -> str:
    return ", ".join(f"{v:.{n}g}" for v in values) + " mm"


def _dist_table(p: dict) -> str:
    comps = p["compensations"]
    rows = [
        "| | " + " | ".join(f"$c = {c:g}$" for c in comps) + " |",
        "|---" * (len(comps) + 1) + "|",
    ]

    def row(label, cells):
        rows.append(f"| {label} | " + " | ".join(cells) + " |")

    disc = _by(p["gains"], time_domain="discrete")
    cells = []
    for c in comps:
        e = max(max(g["e_amplitude_mm"]) for g in _by(disc, compensation=c))
        cells.append("0" if e == 0 else f"$\\le$ {power(e, 1)} mm")
    row(
        "$\\lvert e\\rvert$ amplitude at $2\\pi/30$ and 1 rad/s (linear; differencing noise)", cells
    )
    for label, omega in (
        ("at $2\\pi/30$ rad/s (linear = $(1-c)a_k/\\omega$)", 0),
        ("at 1 rad/s", 1),
    ):
        cells = []
        for c in comps:
            g = sorted(_by(disc, compensation=c), key=lambda g: g["omega_rad_s"])[omega]
            cm = g["common_mode_amplitude_mm"]
            cells.append("0" if max(cm) == 0 else _triple(cm))
        row(f"segment means {label}", cells)
    cells = []
    for c in comps:
        i = _by(p["integrator"], compensation=c, time_domain="discrete")[0]
        cells.append(f"{max(max(r) for r in i['scaled_gain']):.2g}")
    row("$\\omega\\,\\lvert H\\rvert$ of the integrator, every frequency", cells)
    for case, key, label, unit in (
        ("circle", "peak_drift", "circle case, peak drift", "mm"),
        ("spiral", "peak_drift", "spiral case, peak drift", "mm"),
        ("constant", "drift_rate", "constant case, drift rate", "mm/s"),
    ):
        cells = []
        for c in comps:
            r = _by(p["runs"], case=case, compensation=c)[0]
            sim, lin = (
                r[f"{key}_sim_{'mm' if unit == 'mm' else 'mm_s'}"],
                r[f"{key}_lin_{'mm' if unit == 'mm' else 'mm_s'}"],
            )
            same = all(abs(a - b) <= 1e-3 * max(1.0, abs(b)) for a, b in zip(sim, lin))
            text = "0" if max(sim) == 0 else ", ".join(f"{v:.4g}" for v in sim) + f" {unit}"
            cells.append(text if same or max(sim) == 0 else f"{text} (linear: {_triple(lin)})")
        row(f"{label} (sim = linear)", cells)
    cells = []
    for c in comps:
        r = _by(p["runs"], case="constant", compensation=c)[0]
        t = r["time_to_limit_sim_s"]
        cells.append(
            "never" if t is None else f"{fixed(t, 3)} s (tendon {r['limit_tendon_sim'] + 1})"
        )
    row("constant case, first tendon at its limit (sim = linear)", cells)
    cells = [
        f"{fixed(100 * _by(p['runs'], case='constant', compensation=c)[0]['hold_fraction'], 1)} %"
        for c in comps
    ]
    row("constant case, steps with a held motor", [x if x != "0.0 %" else "0" for x in cells])
    cells = []
    for c in comps:
        r = _by(p["runs"], case="constant", compensation=c)[0]
        before, after = r["max_error_before_limit_sim_mm"], r["max_error_sim_mm"]
        cells.append(
            f"{power(before, 1)} / {sig(after, 3)} mm"
            if r["time_to_limit_sim_s"] is not None
            else f"{power(before, 1)} mm"
        )
    row("constant case, max $\\lvert e\\rvert$ before / after the limit", cells)
    return "\n".join(rows) + "\n"


def disturbance(d: dict) -> dict:
    """disturbance.md and the validation page's disturbance bullet."""
    p = d["paper"]
    out = {"dist_table": _dist_table(p), "dist_eq_margin": f"{fixed(p['tendon_margin_mm'])} mm"}
    const = {c: _by(p["runs"], case="constant", compensation=c)[0] for c in p["compensations"]}
    c0 = const[0.0]
    seg = c0["limit_tendon_sim"] // 3
    rate = c0["drift_rate_lin_mm_s"][seg]
    margin = c0["time_to_limit_lin_s"] * rate
    out["dist_limit_tendon"] = f"tendon {c0['limit_tendon_sim'] + 1}"
    out["dist_limit_margin"] = f"{fixed(margin)} mm"
    out["dist_t0"] = f"{fixed(c0['time_to_limit_sim_s'], 3)} s"
    out["dist_t05"] = f"{fixed(const[0.5]['time_to_limit_sim_s'], 3)} s"
    out["dist_prediction"] = (
        f"${fixed(margin)}/{sig(rate, 3)} = {fixed(margin / rate, 3)}$ s and "
        f"${fixed(margin)}/{sig(rate / 2, 3)} = {fixed(2 * margin / rate, 2)}$ s"
    )
    circle0 = _by(p["runs"], case="circle", compensation=0.0)[0]
    out["dist_circle_drift"] = _triple(circle0["peak_drift_sim_mm"])
    out["dist_circle_short"] = f"{fixed(circle0['min_margin_sim_mm'])} mm"
    out["dist_circle_seg3"] = f"{fixed(circle0['peak_drift_sim_mm'][2])} mm"
    out["dist_after_limit"] = f"{fixed(c0['max_error_sim_mm'])} mm"
    tips = [r["max_error_before_limit_sim_mm"] for r in p["runs"]]
    out["dist_tip_bound"] = power(10 ** math.ceil(math.log10(max(tips))), 1)
    sc = {s["compensation"]: s for s in p["scenario"]}
    out["dist_sc0"] = _triple(sc[0.0]["common_mode_range_sim_mm"], 4)
    out["dist_sc0_int"] = _triple(sc[0.0]["common_mode_range_integrator_mm"], 4)
    out["dist_sc1"] = _triple(sc[1.0]["common_mode_range_sim_mm"], 3)
    out["dist_sc05"] = _triple(sc[0.5]["common_mode_range_sim_mm"], 4)
    held = [s for s in sc.values() if s["hold_fraction"] > 0 or s["first_hold_s"] is not None]
    out["dist_sc_held"] = (
        "No tendon reaches a limit in any of the three (no held step"
        if not held
        else "A tendon reaches a limit with c = "
        + ", ".join(f"{s['compensation']:g}" for s in held)
        + " ("
    )
    out["dist_sc_margins"] = ", ".join(
        f"{fixed(sc[c]['min_tendon_margin_mm'])} mm with {'$c = 0$' if c == 0 else f'{c:g}'}"
        for c in (0.0, 0.5, 1.0)
    )
    sp = d["spiral"]["scenario"][0]
    out["dist_spiral"] = _triple(sp["common_mode_range_sim_mm"], 3)
    out["dist_spiral_int"] = _triple(sp["common_mode_range_integrator_mm"], 2)
    out["dist_spiral_margin"] = f"{fixed(sp['min_tendon_margin_mm'])} mm"
    diff = d["differential"]
    lin = [max(g["e_amplitude_mm"]) for g in diff["gains"] if g["time_domain"] == "discrete"]
    out["dist_diff_e"] = (
        f"{fixed(lin[0])} mm at both frequencies"
        if abs(lin[0] - lin[1]) < 5e-3
        else f"{fixed(lin[0])} and {fixed(lin[1])} mm"
    )
    out["dist_diff_sim"] = f"{fixed(diff['runs'][0]['max_error_sim_mm'])} mm"
    return out


# -- robustness ----------------------------------------------------------------------------------


def _rad_deg(x: float) -> str:
    return f"${x:+.3f}$ rad (${math.degrees(x):+.1f}°$)".replace("+", "+")


def _run_text(run: dict) -> str:
    verb = "decayed" if run["nonlinear_ratio"] < 1 else "grew"
    return f"{verb} ×{sig(run['nonlinear_ratio'], 2)} in {sig(run['duration_s'], 2)} s"


def _range_cell(r: dict) -> str:
    """One cell of the robustness table: the stable range and its confirmation outside."""
    lo, hi = r["lower"], r["upper"]
    factor = r["unit"].startswith("x")
    if r["lower_open"] and r["upper_open"]:
        if factor:
            return f"stable over the whole search, $f$ from {sig(lo, 2)} to {hi:g}"
        return f"stable up to {hi:g} s (the search's end)"
    if not factor:
        return f"{_rad_deg(lo)} to {_rad_deg(hi)}"
    if r["upper_open"]:
        text = f"$f > {sig(lo, 3)}$ ($= K_p\\,dt/2$)"
    else:
        text = f"$f < {sig(hi, 4)}$ ($= 2/(K_p\\,dt)$)"
    outside = [x for x in r["runs"] if not x["expected_stable"]]
    if outside:
        o = outside[0]
        text += f"; {sig(o['value'], 4)}: the deviation {_run_text(o)}"
        if o["linear_ratio"] > 1e3:
            text += (
                f" and stayed within {sig(o['peak_rad'], 2)} rad "
                f"(the linearized loop: ×{power(o['linear_ratio'], 1)})"
            )
    return text


def robustness(d: dict) -> dict:
    """robustness.md: the stable ranges, their confirmation runs, the agreement offsets."""
    out = {}
    rows = ["| error | continuous loop | discrete loop, 1 ms |", "|---|---|---|"]
    for kind in ("d", "length", "hole_angle", "tau"):
        cells = []
        for loop in ("continuous", "discrete"):
            r = d[loop]["robustness"]["ranges"][kind]
            cell = _range_cell(r)
            if kind == "hole_angle":
                runs = r["runs"]
                if loop == "continuous":
                    grow = [x for x in runs if not x["expected_stable"]]
                    decay = [x for x in runs if x["expected_stable"]]
                    cell += (
                        "; at "
                        + " and ".join(f"${x['value']:+.2f}$" for x in grow)
                        + " rad the deviation grew "
                        + " and ".join(f"×{sig(x['nonlinear_ratio'], 3)}" for x in grow)
                        + " in "
                        + " and ".join(sig(x["duration_s"], 2) for x in grow)
                        + " s (linearized: "
                        + ", ".join(f"×{sig(x['linear_ratio'], 3)}" for x in grow)
                        + "), at "
                        + " and ".join(f"${x['value']:+.2f}$" for x in decay)
                        + " rad it decayed "
                        + " and ".join(
                            f"×{sig(x['nonlinear_ratio'], 2)} in {sig(x['duration_s'], 2)} s"
                            for x in decay
                        )
                    )
                else:
                    dev = max(abs(x["nonlinear_ratio"] / x["linear_ratio"] - 1) for x in runs)
                    cell += (
                        f"; the nonlinear runs within {sig(100 * dev, 1)} % of the linearized ones"
                    )
            cells.append(cell)
        rows.append(f"| `{kind}` | " + " | ".join(cells) + " |")
    out["rob_table"] = "\n".join(rows) + "\n"
    confirmed = all(
        r["confirmed"]
        for loop in ("continuous", "discrete")
        for r in d[loop]["robustness"]["ranges"].values()
    )
    out["rob_confirmed"] = (
        'Every confirmation run did what the linearization says (`"confirmed": true` in the JSON)'
        if confirmed
        else 'Not every confirmation run did what the linearization says (see `"confirmed"`)'
    )
    length = d["continuous"]["robustness"]["ranges"]["length"]["scan"]
    slowest = length[0][1]
    flat = [f for f, m in length if abs(m / slowest - 1) < 1e-4]
    out["rob_slowest"] = f"${sig(slowest, 3)}$ 1/s"
    out["rob_length_flat"] = f"$f$ = {sig(flat[0], 1)} to {flat[-1]:g}"
    out["rob_length_end"] = f"${sig(length[-1][1], 3)}$ 1/s at $f = {length[-1][0]:g}$"
    d_disc = d["discrete"]["robustness"]["ranges"]["d"]
    out["rob_d_end"] = sig(d_disc["upper"], 3)
    fast = d["kp_1000"]["ranges"]
    runs = [x for x in fast["d"]["runs"] if x["value"] > 0.5]
    out["rob_kp1000_d"] = f"$f < {fixed(fast['d']['upper'], 3)}$"
    out["rob_kp1000_runs"] = (
        " and ".join(sig(x["value"], 4) for x in runs)
        + " "
        + (
            "decay and grow"
            if [x["stable_in_simulation"] for x in runs] == [True, False]
            else "do not decay and grow as predicted"
        )
    )
    out["rob_kp1000_length"] = fixed(fast["length"]["lower"], 4)
    bent = d["bent_hole_angle"]["ranges"]["hole_angle"]
    out["rob_bent"] = (
        f"${math.degrees(bent['lower']):+.1f}°$ and ${math.degrees(bent['upper']):+.1f}°$"
    )
    lag = d["lag"]
    out["rob_lag"] = (
        ("inside" if lag["max_pole"] < 1 else "not all inside")
        + " the unit circle for $K_p\\,dt$ from "
        + f"{sig(lag['kp_dt'][0], 2)} to {sig(lag['kp_dt'][1], 2)}"
        + f" and $\\tau$ from {power(lag['tau_s'][0], 1)} to {sig(lag['tau_s'][1], 2)} s"
        + f" (largest modulus {fixed(lag['max_pole'], 6)})"
    )
    out["rob_osc_tau"] = f"{fixed(1000 * lag['oscillatory_tau_s'], 1)} ms"
    rows = ["| offset | within 1 % up to | within 5 % up to |", "|---|---|---|"]
    for kind, unit, label in (("tip", "mm", "tip"), ("null", "rad", "null space")):
        for loop, name in (("continuous", "continuous loop"), ("discrete", "1 ms loop")):
            r = d[loop]["linearity"]["ranges"][kind]
            cells = [
                ("beyond " if r["open"][lvl] else "") + f"{sig(r['limits'][lvl], 4)} {unit}"
                for lvl in ("1%", "5%")
            ]
            rows.append(f"| {label}, {name} | " + " | ".join(cells) + " |")
    out["agr_table"] = "\n".join(rows) + "\n"
    scan = d["continuous"]["linearity"]["ranges"]["tip"]["scan"]
    out["agr_small"] = ", ".join(
        f"{sig(100 * dis, 2)} % at {sig(off, 2)} mm" for off, dis in scan[:2]
    )
    slope = scan[0][1] / scan[0][0]
    proportional = [off for off, dis in scan if abs(dis / off / slope - 1) < 0.01]
    out["agr_proportional"] = f"{sig(max(proportional), 2)} mm"
    tip = {
        loop: d[loop]["linearity"]["ranges"]["tip"]["limits"] for loop in ("continuous", "discrete")
    }
    out["agr_tip_disc"] = (
        f"{sig(tip['discrete']['1%'], 2)} mm and {sig(tip['discrete']['5%'], 3)} mm"
    )
    out["rob_cpu"] = (
        f"{fixed(d['cpu_s']['continuous'], 1)} s of CPU time on the continuous loop and "
        f"{fixed(d['cpu_s']['discrete'], 1)} s at 1 ms"
    )
    return out
