"""Human labels with units for the identifiers shown in figures.

Parameter names, metric names and run names are identifiers in files and
code (``omega_max``, ``max_error_after_settling_mm``); a figure shows
``motor speed limit omega_max [rad/s]`` instead.  Units follow the
parameter table of docs/model.md and the metric keys of
:func:`tdcr_sys.simulate.compute_metrics`.  A name without an entry is
shown with its underscores as spaces and the unit its suffix implies
(``_mm``, ``_s``, ``_rad_s``), so a new metric never shows as a raw
identifier.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["PARAMETER_LABELS", "METRIC_LABELS", "RUN_LABELS", "label", "fmt_vec"]

# Parameters of a run: (text, unit or "" for none).
PARAMETER_LABELS = {
    "kp": ("gain $K_p$", "1/s"),
    "k0": ("null-space gain $k_0$", "1/s"),
    "damping": ("damping $\\lambda$", "mm"),
    "omega_max": ("motor speed limit $\\omega_{max}$", "rad/s"),
    "pulley_radius": ("pulley radius $r$", "mm"),
    "dist_amplitude": ("disturbance amplitude $a_k$", "mm/s"),
    "dist_weights": ("disturbance weights $w_{kj}$", ""),
    "dist_frequency": ("disturbance frequency $\\omega_d$", "rad/s"),
    "dist_phase": ("disturbance phase $\\varphi_d$", "rad"),
    "compensation": ("compensation $c$", ""),
    "hold": ("hold at the limits", ""),
    "saturation": ("saturation rule", ""),
    "objective": ("null-space objective", ""),
    "psi0": ("null-space target $\\psi_0$", "rad"),
    "psi_s": ("start configuration $\\psi_s$", "rad"),
    "dt": ("time step $\\Delta t$", "s"),
    "duration": ("duration", "s"),
    "scenario": ("scenario", ""),
    "disturbance": ("disturbance", ""),
    "solver": ("solver", ""),
    "segment_lengths": ("segment lengths", "mm"),
    "d": ("tendon offset $d$", "mm"),
    "disc_radius": ("disc radius", "mm"),
    "theta_max": ("bending limit $\\theta_{max}$", "rad"),
}

# Metrics of a run (simulate().metrics and the study's derived ones).
METRIC_LABELS = {
    "settling_time_s": ("settling time (|e| < 1 mm)", "s"),
    "max_error_after_settling_mm": ("max |e| after settling", "mm"),
    "rms_error_after_settling_mm": ("RMS |e| after settling", "mm"),
    "max_error_after_5s_mm": ("max |e| after 5 s", "mm"),
    "max_error_mm": ("max |e|", "mm"),
    "final_error_mm": ("final |e|", "mm"),
    "max_tendon_limit_violation_mm": ("max tendon limit violation", "mm"),
    "min_tendon_margin_mm": ("min tendon margin to the limits", "mm"),
    "max_motor_speed_rad_s": ("max motor speed", "rad/s"),
    "saturation_fraction": ("fraction of steps saturated", ""),
    "max_saturation_fraction_per_motor": ("max fraction saturated, per motor", ""),
    "tendon_min_mm": ("shortest length, tendon", "mm"),
    "tendon_max_mm": ("longest length, tendon", "mm"),
    "tendon_margin_mm": ("margin to the limits, tendon", "mm"),
    "saturation_fraction_per_motor": ("fraction of steps saturated, motor", ""),
    "hold_events": ("hold events", ""),
    "hold_steps": ("steps held", ""),
    "wall_time_s": ("wall time", "s"),
    "steps": ("steps", ""),
}

# Runs of the stability studies' boundary check.
RUN_LABELS = {
    "inside": "inside",
    "outside": "outside",
    "outside_paper_motors": "outside, paper's motors",
}

_SUFFIX_UNITS = (("_rad_s", "rad/s"), ("_mm", "mm"), ("_s", "s"), ("_rad", "rad"))


def label(name: str, unit: bool = True, plain: bool = False) -> str:
    """The label of a parameter, metric or run name, with its unit in brackets.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"omega_max"`` or ``"tendon_min_mm[3]"``.
    unit : bool, optional
        Append ``[unit]`` when there is one.
    plain : bool, optional
        Plain text without matplotlib's math markup (for Markdown, logs).

    Returns
    -------
    str
        E.g. ``"motor speed limit $\\omega_{max}$ [rad/s]"``.
    """
    name = str(name)
    base, index = re.fullmatch(r"(.*?)(\[\d+\])?", name).groups()
    if base in RUN_LABELS:
        return RUN_LABELS[base]
    entry = PARAMETER_LABELS.get(base) or METRIC_LABELS.get(base)
    if entry is None:
        text, u = base, ""
        for suffix, su in _SUFFIX_UNITS:
            if base.endswith(suffix):
                text, u = base[: -len(suffix)], su
                break
        entry = (text.replace("_", " "), u)
    text, u = entry
    if index:
        # Per-tendon metrics end in "tendon"/"motor": the element completes them.
        number = int(index[1:-1]) + 1
        text = f"{text} {number}" if text.endswith(("tendon", "motor")) else f"{text} [{number}]"
    if plain:
        text = re.sub(r"[${}]", "", text).replace("\\", "")
    return f"{text} [{u}]" if unit and u else text


def fmt_vec(v, digits: int = 4) -> str:
    """A vector as ``(a, b, c)`` with ``digits`` significant digits; round-off prints as 0.

    Parameters
    ----------
    v : array_like
        The values (any unit).
    digits : int, optional
        Significant digits.

    Returns
    -------
    str
    """
    # |x| < 1e-9 is round-off of an exact 0: it prints as 0, not as 6.4e-14.
    vals = [0.0 if abs(x) < 1e-9 else float(x) for x in np.asarray(v, dtype=float)]
    return "(" + ", ".join(f"{x:.{digits}g}" for x in vals) + ")"
