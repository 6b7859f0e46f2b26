"""The plant of a study: ``plant.kind`` and the ``plant.<option>`` parameters, checked when read.

A study runs one plant (``base.plant.kind``, one of :data:`STUDY_PLANTS`:
those a spec rebuilds in a worker, :func:`tdcr_sys.plants.plant_spec`);
its options are study parameters like the block parameters, e.g.
``plant.youngs_modulus`` (GPa) or ``plant.tip_force[1]`` (N) of the
Cosserat rod (:attr:`tdcr_sys.plants.cosserat.CosseratPlant.OPTIONS`).
"""

from __future__ import annotations

import re

from tdcr_sys.errors import ParameterError

__all__ = ["STUDY_PLANTS", "check_plant_name", "check_plant_option", "plant_metrics"]

_ELEMENT = re.compile(r"^(plant\.[A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")

STUDY_PLANTS = ("cc", "cosserat")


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
    if option not in allowed:
        raise _error(
            key,
            f"the {kind} plant has no option {option!r}; allowed: {', '.join(allowed)}",
            option,
            allowed,
        )


def plant_metrics() -> tuple:
    """The metrics the study plants add (a run on the CC plant has none of them)."""
    from tdcr_sys.plants import plant_class

    return tuple(m for kind in STUDY_PLANTS for m in getattr(plant_class(kind), "METRICS", ()))
