"""Measured numbers of the page on the loop around the Cosserat rod (docs/guide/cosserat.md).

Groups of :mod:`measure` (same contract: a function returning JSON-ready
data, no text).  The paper's controller, with its defaults, runs the circle
and the spiral on the rod plant with no load, with gravity across the robot
and with a 0.5 N tip force from 10 s; the circle once more with the
min-bending objective; and the linearized loops at the circle's start beside
the CC loop's (:func:`tdcr_sys.stability.plants.compare_plants`).
"""

from __future__ import annotations

FORCE = (0.0, 0.5, 0.0)  # N, base frame (across the robot)
FORCE_TIME = 10.0  # s
GRAVITY = (9.81, 0.0, 0.0)  # m/s^2, across the robot
LOADS = {
    "none": {},
    "gravity": {"gravity": list(GRAVITY)},
    "step": {"tip_force": list(FORCE), "tip_force_time": FORCE_TIME},
}
# the windows of the tip error the page quotes (s)
WINDOWS = ((5.0, 10.0), (10.0, 15.0), (15.0, None))
BOUND_MM = 1.0  # the settling bound


def _windows(t, e) -> dict:
    import numpy as np

    out = {}
    for lo, hi in WINDOWS:
        m = (t >= lo) & (t < (np.inf if hi is None else hi))
        out[f"{lo:g}-{'end' if hi is None else f'{hi:g}'}"] = float(e[m].max())
    return out


def _phi_wrap(t, psi) -> float | None:
    """The first time a rotation angle phi jumps across +-pi (s), or None."""
    import numpy as np

    jumps = np.abs(np.diff(psi[1::2], axis=1)) > np.pi
    k = np.where(jumps.any(axis=0))[0]
    return None if k.size == 0 else float(t[k[0] + 1])


def _step_story(t, e) -> dict:
    """The error's peak after the load step and when it is back below the bound for good."""
    import numpy as np

    after = t >= FORCE_TIME
    peak = float(e[after].max())
    above = np.where(after & (e >= BOUND_MM))[0]
    returned = above.size == 0 or above[-1] + 1 < t.size
    back = None if above.size == 0 or not returned else float(t[above[-1] + 1] - FORCE_TIME)
    return {"peak_after_step_mm": peak, "back_below_bound_s": back, "returned": bool(returned)}


def _run(scenario: str, load: str, **params) -> dict:
    import numpy as np

    from tdcr_sys import simulate

    res = simulate(scenario, plant={"kind": "cosserat", **LOADS[load]}, **params)
    t = res.time
    e = np.linalg.norm(res.outputs["e"], axis=0)
    m = res.metrics
    out = {
        k: m[k]
        for k in (
            "settling_time_s",
            "max_error_after_settling_mm",
            "max_tension_N",
            "max_cc_gap_mm",
            "max_cc_gap_time_s",
            "saturation_fraction",
        )
    }
    out["windows"] = _windows(t, e)
    out["phi_wrap_s"] = _phi_wrap(t, res.outputs["psi"])
    if load == "step":
        out.update(_step_story(t, e))
    return out


def _cc_run(scenario: str) -> dict:
    from tdcr_sys import simulate

    res = simulate(scenario)
    return {
        "settling_time_s": res.metrics["settling_time_s"],
        "phi_wrap_s": _phi_wrap(res.time, res.outputs["psi"]),
    }


def cosserat_circle() -> dict:
    """The circle on the rod: three loads, the step with the min-bending objective, CC beside."""
    out = {load: _run("circle", load) for load in LOADS}
    out["step_min_bending"] = _run("circle", "step", objective="min-bending")
    out["cc"] = _cc_run("circle")
    return out


def cosserat_spiral() -> dict:
    """The spiral on the rod (three loads) and the linearized loops at the circle's start."""
    from tdcr_sys.stability.plants import compare_plants

    out = {load: _run("spiral", load) for load in LOADS}
    out["cc"] = _cc_run("spiral")
    cmp = compare_plants([{"kind": "cosserat"}, {"kind": "cosserat", "tip_force": list(FORCE)}])
    out["linear"] = cmp.to_dict()
    return out
