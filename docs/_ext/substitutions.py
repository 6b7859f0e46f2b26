"""The measured numbers of :mod:`measure` as the text the pages show (MyST substitutions).

:func:`substitutions` maps the data of every group to ``{name: Markdown}``;
a page writes ``{{ name }}``.  Only formatting happens here: every number
comes from the data, every sentence that depends on a result (a count, "no
tendon", "every start") is chosen by that result.
"""

from __future__ import annotations

import math

SCENARIOS = ("circle", "spiral")
DISTURBANCES = ("none", "paper", "differential")


# -- formats ------------------------------------------------------------------------------


def fixed(x: float, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals (a negative zero printed as 0)."""
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def sig(x: float, n: int = 3) -> str:
    """``x`` to ``n`` significant digits, never in exponent notation (use :func:`power`)."""
    if x == 0:
        return "0"
    digits = max(0, n - 1 - int(math.floor(math.log10(abs(x)))))
    return fixed(x, digits)


def power(x: float, n: int = 2) -> str:
    """``x`` as inline math ``$a \\cdot 10^{b}$`` to ``n`` significant digits."""
    if x == 0:
        return "0"
    exp = int(math.floor(math.log10(abs(x))))
    mant = x / 10**exp
    if round(abs(mant), n - 1) >= 10:
        mant, exp = mant / 10, exp + 1
    text = f"{mant:.{n - 1}f}"
    return f"$10^{{{exp}}}$" if text in ("1", "1.0") else f"${text} \\cdot 10^{{{exp}}}$"


def small(x: float, n: int = 2) -> str:
    """A small magnitude: plain decimals from 1e-3 up, :func:`power` below."""
    return sig(x, n) if abs(x) >= 1e-3 or x == 0 else power(x, n)


def seconds(x, digits: int = 2) -> str:
    """A settling time: ``1.08 s``, or ``never``."""
    return "never" if x is None else f"{fixed(x, digits)} s"


def mm(x: float, n: int = 2) -> str:
    """A length in mm, to ``n`` significant digits."""
    return f"{small(x, n)} mm"


def span(lo: float, hi: float, fmt=sig, unit: str = "") -> str:
    """``lo-hi`` with a unit once (one number where both print alike)."""
    a, b = fmt(lo), fmt(hi)
    return (a if a == b else f"{a}-{b}") + (f" {unit}" if unit else "")


def count(n: int, word: str) -> str:
    """``n`` with ``word`` in the singular or plural (``1 case``, ``13 cases``)."""
    return f"{n} {word}" + ("" if n == 1 else "s")


# -- the paper's runs and the example studies --------------------------------------------------


def _runs(d: dict) -> dict:
    out = {}
    for sc in SCENARIOS:
        for dist in DISTURBANCES:
            m = d["paper"][sc][dist]
            out[f"{sc}_{dist}_settling"] = seconds(m["settling_time_s"])
            out[f"{sc}_{dist}_e5"] = mm(m["max_error_after_5s_mm"])
        for dist in ("none", "paper"):
            m = d["scale"][sc][dist]
            out[f"{sc}_{dist}_scale_settling"] = seconds(m["settling_time_s"])
            out[f"{sc}_{dist}_scale_e5"] = mm(m["max_error_after_5s_mm"])
        out[f"{sc}_initial_error"] = f"{sig(d['initial_error_mm'][sc])} mm"
        out[f"{sc}_tendon_shift"] = mm(d["tendon_shift_mm"][sc])
    for dist in ("none", "paper"):
        out[f"spiral_{dist}_adaptive_settling"] = seconds(d["adaptive"][dist]["settling_time_s"])
    for name, m in d["spiral_variants"].items():
        out[f"spiral_{name}_settling"] = seconds(m["settling_time_s"])
    every = [m for sc in d["paper"].values() for m in sc.values()]
    every += [m for sc in d["scale"].values() for m in sc.values()]
    worst = max(m["max_tendon_limit_violation_mm"] for m in every)
    fastest = max(m["max_motor_speed_rad_s"] for m in every)
    limit = d["omega_max_rad_s"]
    out["runs_limits"] = (
        "No tendon leaves its limits"
        if worst == 0
        else f"Tendons leave their limits by up to {mm(worst)}"
    )
    out["runs_motors"] = (
        f"no motor exceeds {limit:g} rad/s"
        if fastest <= limit
        else f"motors reach {fastest:.3g} rad/s, above the limit of {limit:g} rad/s"
    )
    out["runs_limits_short"] = "no violation" if worst == 0 else f"up to {mm(worst)}"
    out["runs_motors_short"] = (
        f"none above {limit:g} rad/s" if fastest <= limit else f"up to {fastest:.3g} rad/s"
    )
    story = d["spiral_story"]
    out["spiral_reached"] = f"{mm(story['reached_mm'])} at {fixed(story['reached_s'])} s"
    lo, hi = story["seg3_saturated_s"]
    out["spiral_seg3_saturated"] = f"between {fixed(lo, 1)} and {fixed(hi, 1)} s"
    out["spiral_theta3"] = f"{fixed(story['theta3_then_rad'], 1)} rad"
    out["spiral_peak"] = mm(story["peak_after_mm"], 3)
    late = d["paper"]["spiral"]["none"]["settling_time_s"] - 3.0
    out["spiral_after_3s"] = f"{round(1000 * late):d} ms {'after' if late >= 0 else 'before'}"
    out["control_calls"] = f"{round(d['control_calls_per_step']):d}"
    st = d["storage"]
    out["csv_per_step"] = f"{sig(st['csv_bytes_per_step'] / 1000, 2)} kB"
    out["csv_per_hour"] = f"{sig(st['csv_bytes_per_step'] * 3.6e6 / 1e9, 2)} GB"
    out["kept_per_step"] = f"{round(st['kept_bytes_per_step']):d} B"
    nb = d["naive_bending"]
    out["naive_zero"] = power(nb["zero_below_rad"], 2)
    out["naive_tip"] = f"{power(nb['tip_error_mm'], 2)} mm"
    sc = d["summed_clock"]
    out["summed_clock_error"] = f"{power(sc['clock_error_s'], 1)} s"
    out["summed_clock_tip"] = f"{power(sc['tip_mm'], 1)} mm"
    out["summed_clock_theta"] = f"{small(sc['theta_rad'], 1)} rad"
    out["summed_clock_phi3"] = f"{fixed(sc['phi3_rad'], 1)} rad"
    out["summed_clock_parted"] = f"{fixed(sc['parted_s'], 1)} s"
    lo, hi = d["circle_theta3_near_straight_s"]
    out["circle_theta3_near"] = f"{fixed(lo, 0)} to {fixed(hi, 0)} s"
    out["tendon_limits"] = (
        ", ".join(f"[{fixed(a, 3)}, {fixed(b, 3)}]" for a, b in d["tendon_limits_mm"][:2])
        + f" and [{fixed(d['tendon_limits_mm'][2][0], 3)}, {fixed(d['tendon_limits_mm'][2][1], 3)}]"
    )
    return out


def _kp_table(grid: dict) -> str:
    """The settling table of examples/kp_speed_grid.toml, omega_max down, Kp across."""
    head = "| omega_max \\ Kp | " + " | ".join(f"{k:g}" for k in grid["kp"]) + " |"
    rows = [head, "|---" * (len(grid["kp"]) + 1) + "|"]
    for w in grid["omega_max"]:
        cells = []
        for k in grid["kp"]:
            s = grid["settling_s"][f"{k:g}/{w:g}"]
            cells.append("never" if s is None else sig(s, 3))
        rows.append(f"| {w:g} rad/s | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def _studies(d: dict) -> dict:
    out = {}
    grid = d["kp_speed_grid"]
    out["kp_grid_cases"] = str(grid["cases"])
    out["kp_grid_table"] = _kp_table(grid)
    out["kp_grid_margin"] = mm(grid["min_margin_mm"], 3)
    mc = d["disturbance_montecarlo"]
    out["dist_mc_cases"] = str(mc["cases"])
    out["dist_mc_samples"] = str(mc["samples"])
    n = mc["at_limit"]
    out["dist_mc_at_limit"] = (
        f"{n} of {mc['cases']} cases reach the limits, all with amplitudes of "
        f"{sig(mc['min_amplitude_at_limit'], 2)} mm/s or more (the largest that does not: "
        f"{sig(mc['max_amplitude_clear'], 2)} mm/s)"
        if n
        else f"none of the {mc['cases']} cases reaches the limits"
    )
    st = d["straight_start_montecarlo"]
    out["straight_cases"] = str(st["cases"])
    out["straight_samples"] = str(st["samples"])
    for sat in ("clip", "scale"):
        s = st[sat]
        out[f"straight_{sat}_range"] = span(s["min"], s["max"], lambda v: fixed(v), "s")
        out[f"straight_{sat}_median"] = seconds(s["median"])
        late = s["after_3s"]
        out[f"straight_{sat}_late"] = (
            "none after 3.0 s" if late == 0 else f"{late} of {s['n']} after 3.0 s"
        )
    late = st["scale"]["after_3s"]
    out["straight_scale_every"] = (
        f"settles by 3.0 s from every one of those starts ({out['straight_scale_range']})"
        if late == 0
        else f"settles after 3.0 s from {late} of those starts ({out['straight_scale_range']})"
    )
    return out


def _eig_group(values) -> str:
    """Real eigenvalues as the guides write them: ``-30 (x3)``, ``-2.048``, ``0`` (round-off)."""
    scale = max(1.0, max(abs(v[0]) for v in values))
    texts = ["0" if abs(v[0]) < 1e-9 * scale else f"{v[0]:.4g}" for v in values]
    out = []
    for t in texts:
        if out and out[-1][0] == t:
            out[-1][1] += 1
        else:
            out.append([t, 1])
    return ", ".join(t if n == 1 else f"{t} (x{n})" for t, n in out)


def _orientation(d: dict) -> dict:
    out = {}
    for task, m in d["runs"].items():
        out[f"{task}_settling"] = seconds(m["settling_time_s"])
        out[f"{task}_orientation_settling"] = seconds(m["orientation_settling_time_s"])
        # below the bound by definition: three digits, so that 0.997 does not read as 1.00
        out[f"{task}_after_settling"] = mm(m["max_error_after_settling_mm"], 3)
        deg = m["max_orientation_error_after_settling_deg"]
        out[f"{task}_orientation_after_settling"] = f"{sig(deg, 3)}°"
        out[f"{task}_initial_deg"] = f"{sig(m['initial_error_deg'], 3)}°"
        out[f"{task}_target"] = "(" + ", ".join(f"{x:g}" for x in m["pointing_target_mm"]) + ")"
        out[f"{task}_limits"] = (
            "no tendon leaves its limits"
            if m["max_tendon_limit_violation_mm"] == 0
            else f"tendons leave their limits by up to {mm(m['max_tendon_limit_violation_mm'])}"
        )
    for task, a in d["analyses"].items():
        for kind in ("task", "orientation", "null", "common"):
            out[f"{task}_{kind}_modes"] = _eig_group(a[kind]) if a[kind] else "none"
        g = a["gain_limits"]
        out[f"{task}_kp_limit"] = f"{fixed(g['kp_dt'], 6)}"
        out[f"{task}_ko_limit"] = f"{fixed(g['ko_dt'], 6)}"
        out[f"{task}_worst_deg"] = f"{sig(a['worst_orientation_deg'], 3)}°"
        out[f"{task}_verdict"] = "stable" if a["stable"] else "not stable"
    out["pose_straight_sv"] = f"{sig(d['pose_from_straight_min_singular_value'], 3)} mm/rad"
    out["pose_straight_damped"] = (
        "the IK's adaptive damping acts there"
        if d["pose_from_straight_damped"]
        else "the IK's damping does not act there"
    )
    out["orientation_ko"] = f"{d['ko']:g}"
    return out


# -- entry point --------------------------------------------------------------------------------


def substitutions(data: dict) -> dict:
    """Every substitution of the pages, from the data of :func:`measure.measure`.

    Parameters
    ----------
    data : dict
        Group name -> its data.

    Returns
    -------
    dict
        Substitution name -> Markdown text.
    """
    import substitutions_cosserat as rod
    import substitutions_rod_study as rod_study
    import substitutions_stability as stab
    import substitutions_tools as tools

    makers = {
        "runs": _runs,
        "studies": _studies,
        "orientation": _orientation,
        "stability": stab.stability,
        "frequency": stab.frequency,
        "disturbance": stab.disturbance,
        "robustness": stab.robustness,
        "fmu": tools.fmu,
        "ssp": tools.ssp,
        "speed": tools.speed,
        "cosserat_circle": rod.cosserat_circle,
        "cosserat_spiral": rod.cosserat_spiral,
        "rod_sensitivity": rod_study.rod_sensitivity,
    }
    out = {}
    for group, make in makers.items():
        if group in data:
            new = make(data[group])
            clash = set(new) & set(out)
            if clash:
                raise ValueError(f"substitutions defined twice: {sorted(clash)}")
            out.update(new)
    return out
