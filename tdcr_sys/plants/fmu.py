"""The plant as an FMU (:mod:`tdcr_sys.fmi`), stepped with ``doStep`` at the loop's sample time.

The FMU is the CC plant compiled from ``fmu/model.c``; in the loop it is a
discrete block (:class:`tdcr_sys.fmi.plant.FmuPlantBlock`) with the CC
plant's signals, so the Python blocks control the FMU as they control
:class:`tdcr_sys.plants.cc.CCPlant`.  Its native code runs in this
process: use only FMUs you trust.
"""

from __future__ import annotations

from tdcr_sys.plants.base import Plant, check_timebase, no_rotation

__all__ = ["FmuFilePlant"]


class FmuFilePlant(Plant):
    """The plant FMU at ``path`` (default: built from the package's C sources).

    Parameters
    ----------
    robot : Robot
        The robot the FMU was built for (its parameters are the FMU's).
    path : str or Path, optional
        The ``.fmu`` file.
    block : tdcr_sys.fmi.plant.FmuPlantBlock, optional
        An FMU block already open (then ``path`` is not used).
    """

    kind = "fmu"

    def __init__(self, robot, path=None, block=None):
        super().__init__(robot)
        self.path = path
        self._block = block

    @classmethod
    def of_block(cls, block) -> FmuFilePlant:
        """The plant of an open :class:`tdcr_sys.fmi.plant.FmuPlantBlock` (run as it is).

        Parameters
        ----------
        block : tdcr_sys.fmi.plant.FmuPlantBlock
            The FMU block.
        """
        return cls(block.fmu.robot, block=block)

    def options(self) -> dict | None:
        """``{"path": file}`` of an FMU given as a file; None of an open block."""
        if self._block is not None:
            return None
        return {"path": None if self.path is None else str(self.path)}

    def block(self, dt: float, orientation: bool = False):
        """The FMU block stepping at ``dt`` (s, > 0: an FMU is stepped in CoSimulation).

        Parameters
        ----------
        dt : float
            Communication step, s.
        orientation : bool, optional
            The tip rotation the orientation tasks feed back: the plant FMU
            has no such output, so True is refused.

        Raises
        ------
        ParameterError
            For ``dt = 0`` (the adaptive solver), a block of another step or
            ``orientation``.
        """
        if orientation:
            raise no_rotation(self)
        if self._block is None:
            check_timebase(True, dt)
            from tdcr_sys.fmi.plant import fmu_plant_block

            self._block = fmu_plant_block(self.path, dt=dt)
        check_timebase(self._block.dt, dt)
        return self._block
