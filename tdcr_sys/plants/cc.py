"""The constant-curvature (CC) plant: the kinematics the controller inverts.

Its state is the tendon lengths ``q`` (mm); they integrate the rates
``q_dot`` (mm/s); the configuration is the exact inverse of the tendon map
and the tip its forward kinematics (:func:`tdcr_sys.blocks.plant_block`).
A loop on it tests the controller against its own model.
"""

from __future__ import annotations

from tdcr_sys.blocks import plant_block
from tdcr_sys.plants.base import Plant

__all__ = ["CCPlant"]


class CCPlant(Plant):
    """The CC plant of a robot (the loop's default).

    Parameters
    ----------
    robot : Robot
        The plant's robot.
    """

    kind = "cc"

    def block(self, dt: float, orientation: bool = False):
        """The FK plant block :func:`tdcr_sys.blocks.plant_block` at ``dt`` (s, 0: continuous).

        Parameters
        ----------
        dt : float
            0 for continuous time, else the sample time, s.
        orientation : bool, optional
            Also output the tip rotation ``rot[0..8]``.
        """
        return plant_block(self.robot, dt, orientation=orientation)

    def describe(self) -> str:
        """``python``: the plant the CLI calls ``--plant python``."""
        return "python"
