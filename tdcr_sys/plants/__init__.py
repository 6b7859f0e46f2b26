"""The loop's plants, one module each behind one protocol (:class:`~tdcr_sys.plants.base.Plant`).

============  ============  ======================================================
kind          module        what it is
============  ============  ======================================================
``cc``        ``cc``        the constant-curvature kinematics (default)
``lagged``    ``lagged``    the CC plant behind a first-order motor lag
``jacobi``    ``jacobi``    the CC plant as a co-simulation master couples it
``fmu``       ``fmu``       the plant FMU, stepped with ``doStep``
``cosserat``  ``cosserat``  the robot as a Cosserat rod under load (the mechanics)
``custom``    ``system``    a python-control system of one's own
============  ============  ======================================================

A new plant is one module with a :class:`~tdcr_sys.plants.base.Plant`
subclass and one line in :data:`PLANTS`; :func:`as_plant` turns what
:func:`tdcr_sys.loop.closed_loop` accepts as ``plant`` into one.
"""

from __future__ import annotations

import importlib
import sys

from tdcr_sys.errors import ParameterError
from tdcr_sys.plants.base import COUPLINGS, Plant
from tdcr_sys.validation import check_choice

__all__ = ["PLANTS", "COUPLINGS", "Plant", "plant_class", "as_plant", "plant_spec"]

# kind -> "module:class" of its Plant (loaded on first use: the FMU's needs FMPy)
PLANTS = {
    "cc": "tdcr_sys.plants.cc:CCPlant",
    "lagged": "tdcr_sys.plants.lagged:LaggedPlant",
    "jacobi": "tdcr_sys.plants.jacobi:JacobiPlant",
    "fmu": "tdcr_sys.plants.fmu:FmuFilePlant",
    "cosserat": "tdcr_sys.plants.cosserat:CosseratPlant",
    "custom": "tdcr_sys.plants.system:SystemPlant",
}


def plant_class(kind: str) -> type:
    """The :class:`~tdcr_sys.plants.base.Plant` subclass registered as ``kind``.

    Parameters
    ----------
    kind : str
        A key of :data:`PLANTS`.
    """
    check_choice("plant", kind, tuple(PLANTS))
    module, name = PLANTS[kind].split(":")
    return getattr(importlib.import_module(module), name)


def as_plant(plant, robot) -> Plant:
    """The loop's plant from what :func:`tdcr_sys.loop.closed_loop` accepts as ``plant``.

    Parameters
    ----------
    plant : Plant, str, dict, control.InputOutputSystem or None
        A plant; a kind of :data:`PLANTS` that needs only the robot
        (``"cc"``, ``"jacobi"``, ``"fmu"``: a new FMU, ``"cosserat"``: the
        unloaded rod); a spec ``{"kind": ..., **options}``
        (:func:`plant_spec`, e.g. ``{"kind": "cosserat", "tip_force": [0,
        0.5, 0], "tip_force_time": 10}``); a plant block (an
        FMU block and a Jacobi block are known as such; any other system is
        a ``custom`` plant); or None (the CC plant of ``robot``).
    robot : Robot
        The loop's robot.

    Returns
    -------
    Plant
    """
    if plant is None:
        return plant_class("cc")(robot)
    if isinstance(plant, Plant):
        return plant
    if isinstance(plant, dict):
        options = dict(plant)
        kind = options.pop("kind", None)
        if kind is None:
            raise ParameterError(
                f"a plant spec names its kind ({{'kind': ..., **options}}), got {plant!r}",
                name="plant",
                value=plant,
                allowed=tuple(PLANTS),
            )
        return plant_class(kind).from_options(robot, **options)
    if isinstance(plant, str):
        if plant not in PLANTS:
            raise ParameterError(
                "plant must be a python-control system with the plant's signals, a "
                f"tdcr_sys.plants.Plant or one of {', '.join(PLANTS)}, got {plant!r}",
                name="plant",
                value=plant,
                allowed=tuple(PLANTS),
            )
        if plant in ("lagged", "custom"):
            raise ParameterError(
                f"plant {plant!r} needs more than a robot: give a "
                f"{plant_class(plant).__name__} object",
                name="plant",
                value=plant,
            )
        return plant_class(plant)(robot)
    jacobi = plant_class("jacobi")
    block_type = sys.modules["tdcr_sys.plants.jacobi"].JacobiPlantBlock
    if isinstance(plant, block_type):
        return jacobi.of_block(plant)
    # an FMU block exists only once tdcr_sys.fmi.plant is loaded: no import for other loops
    fmi_plant = sys.modules.get("tdcr_sys.fmi.plant")
    if fmi_plant is not None and isinstance(plant, fmi_plant.FmuPlantBlock):
        return plant_class("fmu").of_block(plant)
    return plant_class("custom")(robot, plant)


def plant_spec(plant) -> dict | None:
    """``{"kind": ..., **options}`` that rebuilds ``plant`` (:func:`as_plant` takes it), or None.

    Parameters
    ----------
    plant : Plant or None
        A plant (None: the CC plant, whose spec is None).

    Returns
    -------
    dict or None
        JSON types only; None for the CC plant and for a plant that cannot
        be rebuilt from options (:meth:`Plant.options` is None).
    """
    if plant is None or plant.kind == "cc":
        return None
    options = plant.options()
    return None if options is None else {"kind": plant.kind, **options}
