"""The interconnects the diagrams are drawn from: the loop, the loop with the FMU, the plant.

``fig3_loop``
    :func:`tdcr_sys.loop.closed_loop` as built by default (dt = 1 ms).
``fig3_loop_fmu``
    The same interconnect with the plant replaced through ``closed_loop``'s
    ``plant=`` argument by a stand-in (:func:`fmu_plant_standin`) that has
    the plant's own input, output and state names and is labelled as the
    FMU ``tdcr_plant.fmu`` (FMI 2.0 CoSimulation).  A stand-in, not the
    FMU: the diagram then needs neither a compiler nor a built FMU, and it
    still goes through the same ``plant=`` hook and name-based wiring that
    a real FMU block uses.
``plant``
    The loop's plant alone, as a one-block interconnect that exposes its
    inputs and outputs, with its states.
"""

from __future__ import annotations

import control as ct

from tdcr_sys import blocks
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.loop import closed_loop

__all__ = [
    "FMU_FILE",
    "FMU_CAPTION",
    "loop_system",
    "fmu_loop_system",
    "plant_system",
    "fmu_plant_standin",
]

# The file name of the plant's FMU (its FMI model identifier plus ".fmu").
FMU_FILE = "tdcr_plant.fmu"
FMU_CAPTION = f"{FMU_FILE}, FMI 2.0 CoSimulation"


def loop_system(dt: float = 1e-3, task: str = "position") -> ct.InterconnectedSystem:
    """The closed loop of Fig. 3 as :func:`tdcr_sys.loop.closed_loop` builds it.

    Parameters
    ----------
    dt : float, optional
        Sample time, s (0: continuous time; the wiring is the same).
    task : {"position", "pointing", "pose"}, optional
        What the loop controls; an orientation task's loop runs its
        scenario (``pointing-circle``, ``pose-circle``).
    """
    if task == "position":
        return closed_loop(dt=dt)
    return closed_loop(f"{task}-circle", dt=dt, task=task)


def _plant_of(sys) -> ct.InputOutputSystem:
    for s in sys.syslist:
        if s.name == "plant":
            return s
    raise ParameterError(f"{sys.name!r} has no block named 'plant'", name="sys", value=sys.name)


def fmu_plant_standin(plant) -> blocks.Block:
    """A stand-in for the FMU plant with the given plant's signal names.

    It has the same name, dt, input, output and state labels as ``plant``
    and no direct feedthrough, so :func:`tdcr_sys.loop.closed_loop` wires
    it exactly as it wires the plant it replaces; its ``caption`` names
    the FMU.  It is for diagrams only: evaluating it raises
    :class:`tdcr_sys.errors.FmuError`.

    Parameters
    ----------
    plant : control.InputOutputSystem
        The plant whose interface the FMU reproduces.
    """

    def not_simulable(t, x, u, params):
        raise FmuError(f"the {FMU_FILE} stand-in draws diagrams; it cannot be simulated")

    return blocks.Block(
        not_simulable,
        not_simulable,
        inputs=list(plant.input_labels),
        outputs=list(plant.output_labels),
        states=list(plant.state_labels),
        name=plant.name,
        dt=plant.dt,
        feedthrough=False,
        caption=FMU_CAPTION,
    )


def fmu_loop_system(dt: float = 1e-3) -> ct.InterconnectedSystem:
    """The closed loop with its plant replaced by the FMU stand-in.

    Parameters
    ----------
    dt : float, optional
        Sample time, s; the FMU is stepped at it in co-simulation.
    """
    standin = fmu_plant_standin(_plant_of(loop_system(dt)))
    return closed_loop(dt=dt, plant=standin, name="tdcr_fmu")


def plant_system(dt: float = 1e-3) -> ct.InterconnectedSystem:
    """The loop's own plant block as a one-block interconnect exposing its signals.

    Parameters
    ----------
    dt : float, optional
        Sample time of the loop the plant is taken from, s.
    """
    plant = _plant_of(loop_system(dt))
    return ct.interconnect(
        [plant],
        inplist=list(plant.input_labels),
        inputs=list(plant.input_labels),
        outlist=list(plant.output_labels),
        outputs=list(plant.output_labels),
        name="plant",
        dt=plant.dt,
    )
