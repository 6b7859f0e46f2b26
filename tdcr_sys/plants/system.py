"""A python-control system of one's own as the loop's plant.

Any system with the plant's signal names (input ``q_dot``; outputs ``p``,
``psi``, ``q``) can stand in for the plant; this wrapper gives it the
:class:`~tdcr_sys.plants.base.Plant` protocol.  Its sample time must be the
loop's (python-control would only say "Systems have incompatible
timebases").
"""

from __future__ import annotations

import control as ct

from tdcr_sys.errors import ParameterError
from tdcr_sys.plants.base import Plant, check_timebase, no_rotation

__all__ = ["SystemPlant"]


class SystemPlant(Plant):
    """A given python-control system as the plant of ``robot``.

    Parameters
    ----------
    robot : Robot
        The robot the system models (for the measured configuration, the
        limits and the results).
    system : control.InputOutputSystem
        The plant block (same signal names, no direct feedthrough).
    """

    kind = "custom"

    def __init__(self, robot, system):
        super().__init__(robot)
        if not isinstance(system, ct.InputOutputSystem):
            raise ParameterError(
                "plant must be a python-control system with the plant's signals "
                f"(e.g. tdcr_sys.blocks.plant_block or an FMU block), got {system!r}",
                name="plant",
                value=system,
            )
        self.system = system

    def options(self) -> None:
        """None: a python-control system is not rebuilt from options."""
        return None

    def block(self, dt: float, orientation: bool = False):
        """The system itself, once its sample time is known to fit ``dt`` (s).

        Parameters
        ----------
        dt : float
            The loop's sample time, s (0: continuous).
        orientation : bool, optional
            The orientation tasks need the system to output ``rot[0..8]``.

        Raises
        ------
        ParameterError
            When the system's sample time is not the loop's, or the
            rotation is asked for and the system has no ``rot`` outputs.
        """
        check_timebase(self.system.dt, dt)
        if orientation and not all(f"rot[{i}]" in self.system.output_labels for i in range(9)):
            raise no_rotation(self)
        return self.system

    def describe(self) -> str:
        """``python``: a Python system of one's own."""
        return "python"
