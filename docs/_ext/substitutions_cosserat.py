"""The text of the Cosserat-loop page's numbers (:mod:`measure_cosserat`): formatting only."""

from __future__ import annotations

from substitutions import mm, seconds, sig

LOAD_NAMES = ("none", "gravity", "step")


def _n(x, unit: str, n: int = 3) -> str:
    return "none" if x is None else f"{sig(x, n)} {unit}".strip()


def _wrap(t) -> str:
    """The clause of the first phi crossing +-pi."""
    return "no `phi` crosses ±pi" if t is None else f"a `phi` crosses ±pi at {seconds(t)}"


def _run(prefix: str, r: dict) -> dict:
    w = r["windows"]
    out = {
        f"{prefix}_settling": seconds(r["settling_time_s"]),
        f"{prefix}_after_settling": "never settles"
        if r["max_error_after_settling_mm"] is None
        else mm(r["max_error_after_settling_mm"], 3),
        f"{prefix}_5_10": mm(w["5-10"], 3),
        f"{prefix}_10_15": mm(w["10-15"], 3),
        f"{prefix}_15_end": mm(w["15-end"], 3),
        f"{prefix}_tension": _n(r["max_tension_N"], "N"),
        f"{prefix}_gap": mm(r["max_cc_gap_mm"], 3),
        f"{prefix}_gap_time": seconds(r["max_cc_gap_time_s"]),
        f"{prefix}_phi_wrap": _wrap(r["phi_wrap_s"]),
        f"{prefix}_saturation": f"{sig(100 * r['saturation_fraction'], 2)} %",
    }
    if "peak_after_step_mm" in r:
        out[f"{prefix}_step_peak"] = mm(r["peak_after_step_mm"], 3)
        back = r["back_below_bound_s"]
        if not r["returned"]:
            out[f"{prefix}_step_back"] = "not within the run"
        else:
            out[f"{prefix}_step_back"] = "at once" if back is None else f"{sig(back, 2)} s"
    return out


def _scenario(name: str, d: dict) -> dict:
    out = {}
    for load in LOAD_NAMES:
        out.update(_run(f"rod_{name}_{load}", d[load]))
    out[f"rod_{name}_cc_settling"] = seconds(d["cc"]["settling_time_s"])
    out[f"rod_{name}_cc_phi_wrap"] = _wrap(d["cc"]["phi_wrap_s"])
    return out


def cosserat_circle(d: dict) -> dict:
    """Substitutions ``rod_circle_<load>_<what>`` and ``rod_circle_mb_<what>``."""
    out = _scenario("circle", d)
    out.update(_run("rod_circle_mb", d["step_min_bending"]))
    return out


def _linear(d: dict) -> dict:
    out = {}
    names = ("cc", "rod", "rod_loaded")
    for name, lp in zip(names, d["loops"]):
        mc = lp["motor_cut"]
        ev = [complex(*z) for z in lp["eigenvalues"]]
        out[f"lin_{name}_slowest"] = _n(lp["slowest_decay_1_s"], "1/s")
        out[f"lin_{name}_fastest"] = _n(lp["fastest_decay_1_s"], "1/s")
        out[f"lin_{name}_zero"] = str(lp["zero_eigenvalues"])
        out[f"lin_{name}_unstable"] = str(lp["unstable_eigenvalues"])
        out[f"lin_{name}_pm"] = _n(mc["min_phase_margin_deg"], "deg")
        out[f"lin_{name}_dm"] = _n(mc["min_delay_margin_s"], "s")
        out[f"lin_{name}_sinf"] = _n(mc["S_inf"], "")
        out[f"lin_{name}_complex"] = str(sum(1 for z in ev if z.imag > 1e-9))
    return out


def cosserat_spiral(d: dict) -> dict:
    """Substitutions ``rod_spiral_<load>_<what>`` and ``lin_<loop>_<what>``."""
    out = _scenario("spiral", d)
    out.update(_linear(d["linear"]))
    return out
