"""Substitutions of the tool pages (FMU, SSP, compiled engine, timings), from :mod:`measure`."""

from __future__ import annotations

from substitutions import fixed, mm, power, sig, small


def _error(x: float) -> str:
    return "0" if x == 0 else power(x, 2)


def fmu(d: dict) -> dict:
    """fmu.md: what ``fmu check`` prints and the FMPy recipe's last row."""
    out = {}
    for name in ("plant", "controller"):
        errs = [m["max_error"] for m in d[f"check_{name}"].values()]
        out[f"fmu_check_{name}"] = _error(max(errs))
    r = d["fmpy_recipe"]
    out["fmu_recipe_q0"] = f"{sig(r['q[0]'], 4)} mm"
    out["fmu_recipe_x"] = fixed(r["p[0]"])
    out["fmu_recipe_z"] = fixed(r["p[2]"])
    return out


def _delay(dl: dict) -> dict:
    lo, hi = dl["late_mm"]
    return {
        "max": mm(dl["max_mm"], 3),
        "at": f"{fixed(dl['at_s'], 2)} s",
        "late": f"{sig(lo, 3)} to {sig(hi, 3)} mm",
        "ratio": f"{fixed(lo / dl['v_dt_mm'])} to {fixed(hi / dl['v_dt_mm'])}",
        "v_dt": mm(dl["v_dt_mm"], 3),
        "steps": fixed(dl["max_mm"] / dl["largest_step_mm"], 1),
        "largest": mm(dl["largest_step_mm"], 1),
        "later": mm(dl["lagged_mm"]["1"], 1),
        "earlier": mm(dl["lagged_mm"]["-1"], 2),
    }


def _cell(x: float) -> str:
    return "0 (bit for bit)" if x == 0 else f"{small(x, 2)} mm"


def ssp(d: dict) -> dict:
    """ssp.md: the table, the delay, the clock, the disturbance, the run times."""
    out = {
        "ssp_build": f"{fixed(d['build_s'], 1)} s",
        "ssp_steps": f"{d['steps']:,}".replace(",", " "),
    }
    for dist in ("none", "paper"):
        im = d[dist]["importers"]
        pre = f"ssp_{dist}"
        out[f"{pre}_lc_own"] = _cell(im["libcosim/libcosim"]["all"])
        out[f"{pre}_ec_own"] = _cell(im["ecos/ecos"]["all"])
        out[f"{pre}_lc_kdt10"] = _cell(im["libcosim/exact"]["first_10s"])
        out[f"{pre}_ec_kdt10"] = _cell(im["ecos/exact"]["first_10s"])
        out[f"{pre}_kdt"] = (
            f"{small(im['libcosim/exact']['all'])} / {small(im['ecos/exact']['all'])} mm"
        )
        out[f"{pre}_lc_ec"] = _cell(im["libcosim/ecos"]["all"])
        for k, v in _delay(d[dist]["delay"]).items():
            out[f"{pre}_delay_{k}"] = v
        out[f"{pre}_wall"] = (
            f"libcosim {fixed(d[dist]['wall_s']['libcosim'], 1)} s and Ecos "
            f"{fixed(d[dist]['wall_s']['ecos'], 1)} s"
        )
    paper = d["paper"]["importers"]
    first = max(paper["libcosim/exact"]["first_10s"], paper["ecos/exact"]["first_10s"])
    out["ssp_paper_first10"] = f"{power(first, 1)} mm" if first else "0"
    c = d["clock"]
    out["ssp_near_straight"] = power(c["near_straight_rad"], 1) + " rad"
    out["ssp_near_straight_s"] = (
        f"{fixed(c['near_straight_s'][0], 1)} to {fixed(c['near_straight_s'][1], 1)} s"
    )
    out["ssp_theta3_min"] = (
        f"{power(c['theta3_min_rad'], 1)} rad at $t$ = {fixed(c['theta3_min_at_s'], 1)} s"
    )
    out["ssp_parted"] = f"{fixed(c['parted_s'], 1)} s"
    out["ssp_nudge"] = (
        f"{power(c['start_nudge_moves_mm'], 1)} mm for a {power(c['start_nudge_rad'], 1)} rad"
    )
    return out


def _ms(x: float) -> str:
    return f"{sig(1000 * x, 2)} ms"


def _s(x: float) -> str:
    return f"{sig(x, 2)} s"


def speed(d: dict) -> dict:
    """Timings measured while the docs were built (compiled.md, ssp.md, simulate.md, README)."""
    c30 = d["circle_30s"]
    c1 = d["circle_1s"]
    sp = d["spiral_adaptive_3s"]
    jb = d["jacobi_3s"]
    return {
        "speed_cpus": str(d["cpus"]),
        "speed_circle_fast": _s(c30["fast"]),
        "speed_circle_compiled": _ms(c30["compiled"]),
        "speed_circle_ratio": f"{round(c30['fast'] / c30['compiled']):d}×",
        "speed_fast_us_step": f"{round(1e6 * c30['fast'] / c30['steps']):d} µs",
        "speed_compiled_us_step": f"{sig(1e6 * c30['compiled'] / c30['steps'], 2)} µs",
        "speed_control_ratio": f"{round(c1['control'] / c1['fast']):d}",
        "speed_control_1s": _s(c1["control"]),
        "speed_fast_1s": _s(c1["fast"]),
        "speed_adaptive_fast": _s(sp["fast"]),
        "speed_adaptive_compiled": _s(sp["compiled"]),
        "speed_jacobi_fast": _s(jb["fast"]),
        "speed_jacobi_compiled": _ms(jb["compiled"]),
    }
