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

__all__ = [
    "PARAMETER_LABELS",
    "METRIC_LABELS",
    "RUN_LABELS",
    "label",
    "unit_of",
    "channel_label",
    "fmt_vec",
]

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
    # the Cosserat rod's options as study parameters
    "plant.youngs_modulus": ("Young's modulus $E$", "GPa"),
    "plant.backbone_radius": ("backbone radius", "mm"),
    "plant.tip_force": ("tip force", "N"),
    "plant.tip_force_time": ("tip force from", "s"),
    "plant.tip_force_magnitude": ("tip force $|F|$", "N"),
    "plant.tip_force_azimuth": ("tip force azimuth", "rad"),
    "plant.tip_force_cos_polar": ("tip force's axial cosine", ""),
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
# Configurations (theta_1, phi_1, ..., phi_n): their elements by name.
_CONFIGURATIONS = ("psi0", "psi_s")
# Vectors with one element per segment.
_PER_SEGMENT = ("dist_amplitude",)


def _element(base: str, text: str, i: int) -> str:
    """The label of element ``i`` (0-based) of a vector parameter or per-tendon metric."""
    if base in _CONFIGURATIONS:
        # psi = (theta_1, phi_1, theta_2, phi_2, ...): segment k's bending angle and plane
        k, which = divmod(i, 2)
        sym = "\\theta" if which == 0 else "\\varphi"
        head = text.split(" $")[0]
        return f"{head} ${sym}_{k + 1}$"
    if base in _PER_SEGMENT:
        return f"{text}, segment {i + 1}"
    # Per-tendon metrics end in "tendon"/"motor": the element completes them.
    if text.endswith(("tendon", "motor")):
        return f"{text} {i + 1}"
    return f"{text}, element {i + 1}"


def unit_of(name: str) -> str:
    """The unit of a parameter or metric name ("" for none).

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"min_tendon_margin_mm"``.

    Returns
    -------
    str
    """
    text = label(name, unit=True)
    m = re.search(r" \[([^\]]+)\]$", text)
    return m.group(1) if m else ""


def channel_label(name: str) -> str:
    """A loop cut's channel as text: ``v[0]`` is ``$v_x$``, ``motor[4]`` is ``motor 5``.

    Parameters
    ----------
    name : str
        A channel of :attr:`tdcr_sys.stability.frequency.LoopTransfer.channels`.

    Returns
    -------
    str
    """
    m = re.fullmatch(r"(.*?)\[(\d+)\]", str(name))
    if m is None:
        return str(name)
    base, i = m.group(1), int(m.group(2))
    if base == "v" and i < 3:
        return f"$v_{'xyz'[i]}$"
    return f"{base.replace('_', ' ')} {i + 1}"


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
        text = _element(base, text, int(index[1:-1]))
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
