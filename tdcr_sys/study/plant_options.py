"""The plant of a study: ``plant.kind`` and the ``plant.<option>`` parameters, checked when read.

A study runs one plant (``base.plant.kind``, one of :data:`STUDY_PLANTS`:
those a spec rebuilds in a worker, :func:`tdcr_sys.plants.plant_spec`);
its options are study parameters like the block parameters, e.g.
``plant.youngs_modulus`` (GPa) or ``plant.tip_force[1]`` (N) of the
Cosserat rod (:attr:`tdcr_sys.plants.cosserat.CosseratPlant.OPTIONS`).

A study may also give the rod's tip force by magnitude and direction
(:data:`TIP_FORCE_POLAR`: ``plant.tip_force_magnitude`` in N,
``plant.tip_force_azimuth`` in rad about the base z axis from x, and
``plant.tip_force_cos_polar``, the cosine of the angle from the base z
axis), so that a Monte Carlo draws the direction uniformly on the sphere
(azimuth uniform on [0, 2 pi), cosine uniform on [-1, 1]) with every input
independent, as a sensitivity analysis wants; :func:`plant_kwargs` turns
them into the plant's ``tip_force`` vector.
"""

from __future__ import annotations

import math
import re

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import check_number

__all__ = [
    "STUDY_PLANTS",
    "TIP_FORCE_POLAR",
    "check_plant_name",
    "check_plant_option",
    "plant_kwargs",
    "plant_metrics",
]

_ELEMENT = re.compile(r"^(plant\.[A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")

STUDY_PLANTS = ("cc", "cosserat")

# The tip force by magnitude (N) and direction (rad, and a cosine): study
# options of the rod plant that :func:`plant_kwargs` turns into tip_force.
TIP_FORCE_POLAR = ("tip_force_magnitude", "tip_force_azimuth", "tip_force_cos_polar")


def _error(key: str, message: str, value=None, allowed=None) -> ParameterError:
    """The error of study key ``key``: ``"<key>: <message>"``."""
    return ParameterError(f"{key}: {message}", name=key, value=value, allowed=allowed)


def check_plant_name(key: str, name: str, base_params: dict) -> None:
    """``plant.<option>`` or an element ``plant.<option>[i]`` of a vector given in ``[base]``.

    Parameters
    ----------
    key : str
        Where the name is (``sweep.plant.tip_force[1]``).
    name : str
        The parameter.
    base_params : dict
        The study's ``[base]`` parameters.
    """
    m = _ELEMENT.match(name)
    check_plant_option(key, m.group(1) if m else name, base_params)
    if m is None:
        return
    vec, index = m.group(1), int(m.group(2))
    base = base_params.get(vec)
    if not isinstance(base, (list, tuple)):
        raise _error(key, f"give base.{vec} as a full vector to vary one of its elements")
    if index >= len(base):
        raise _error(key, f"index out of range, {vec} has {len(base)} elements", index)


def check_plant_option(key: str, name: str, base_params: dict) -> None:
    """``plant.kind`` (one of :data:`STUDY_PLANTS`) or an option of ``base.plant.kind``'s plant.

    Parameters
    ----------
    key : str
        Where the name is (``base.plant.kind``, ``sweep.plant.youngs_modulus``).
    name : str
        The parameter, ``plant.<option>`` (without an element index).
    base_params : dict
        The study's ``[base]`` parameters (their ``plant.kind``).

    Raises
    ------
    ParameterError
        Naming the plant or option and what is allowed.
    """
    from tdcr_sys.plants import plant_class

    kind = base_params.get("plant.kind")
    if kind is not None and kind not in STUDY_PLANTS:
        raise _error(
            "base.plant.kind",
            f"unknown plant {kind!r}; allowed: {', '.join(STUDY_PLANTS)}",
            kind,
            STUDY_PLANTS,
        )
    option = name.split(".", 1)[1]
    if option == "kind":
        if not key.startswith("base."):
            raise _error(key, "set plant.kind in [base] (a study runs one plant)")
        return
    if kind is None or kind == "cc":
        raise _error(key, f'{name} is an option of a plant: set base.plant.kind = "cosserat"')
    allowed = plant_class(kind).OPTIONS
    if "tip_force" in allowed:
        # the polar form of the same force (plant_kwargs turns it into tip_force)
        allowed = (*allowed, *TIP_FORCE_POLAR)
    if option not in allowed:
        raise _error(
            key,
            f"the {kind} plant has no option {option!r}; allowed: {', '.join(allowed)}",
            option,
            allowed,
        )


def plant_kwargs(plant_kw: dict) -> dict:
    """A case's plant options, the polar tip force (:data:`TIP_FORCE_POLAR`) as ``tip_force``.

    The force ``magnitude * (sin a cos phi, sin a sin phi, cos a)`` (``cos a``
    = ``tip_force_cos_polar``, default 0: normal to the base axis;
    ``phi`` = ``tip_force_azimuth``, default 0) is added to ``tip_force``
    (default zero), so a base force and a sampled one may be combined.

    Parameters
    ----------
    plant_kw : dict
        ``plant.*`` parameters of the case without the prefix (``kind``,
        options of the plant, the polar force's three).

    Returns
    -------
    dict
        The same without the polar force's keys, ``tip_force`` (N) set when
        any of them was given.

    Raises
    ------
    ParameterError
        For a negative magnitude or a cosine outside [-1, 1].
    """
    out = {k: v for k, v in plant_kw.items() if k not in TIP_FORCE_POLAR}
    if not any(k in plant_kw for k in TIP_FORCE_POLAR):
        return out
    get = plant_kw.get
    mag = check_number("plant.tip_force_magnitude", get("tip_force_magnitude", 0.0), 0.0, unit="N")
    phi = check_number("plant.tip_force_azimuth", get("tip_force_azimuth", 0.0), unit="rad")
    c = check_number("plant.tip_force_cos_polar", get("tip_force_cos_polar", 0.0), -1.0, 1.0)
    s = math.sqrt(max(0.0, 1.0 - c * c))
    base = [float(v) for v in out.get("tip_force", (0.0, 0.0, 0.0))]
    add = (mag * s * math.cos(phi), mag * s * math.sin(phi), mag * c)
    out["tip_force"] = [b + a for b, a in zip(base, add)]
    return out


def plant_metrics() -> tuple:
    """The metrics the study plants add (a run on the CC plant has none of them)."""
    from tdcr_sys.plants import plant_class

    return tuple(m for kind in STUDY_PLANTS for m in getattr(plant_class(kind), "METRICS", ()))
