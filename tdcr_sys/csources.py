"""The package's C sources: where they are, and the robot layout they are sized for.

The C twin of the blocks, the compiled engine and the FMUs are compiled on
the user's machine from one set of sources.  In the repository they are
the folder ``fmu/`` at its top; a built wheel carries the same files inside
the package (``tdcr_sys/_csrc``, see ``setup.py``), so an installed package
builds FMUs and its engine without a checkout.  :data:`SOURCE_DIR` is the
one the running package has.
"""

from __future__ import annotations

from pathlib import Path

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot

__all__ = ["SOURCE_DIR", "LAYOUT", "source_dir", "check_layout"]

# Segments and tendons per segment the C sources are sized for (tdcr_config.h).
LAYOUT = (3, 3)


def source_dir() -> Path:
    """The C sources of this package: installed inside it, else the checkout's ``fmu/``.

    Returns
    -------
    Path
        The folder (it holds ``model.c``).
    """
    here = Path(__file__).resolve().parent
    for folder in (here / "_csrc", here.parent / "fmu"):
        if (folder / "model.c").is_file():
            return folder
    # neither: name where they were looked for (a build then fails with this path)
    return here / "_csrc"


SOURCE_DIR = source_dir()


def check_layout(robot: Robot | None, what: str = "robot", needs: str = "the C code") -> Robot:
    """``robot`` (default ``Robot()``) if the C sources can run it, else ``ParameterError``.

    Parameters
    ----------
    robot : Robot or None
        A robot with :data:`LAYOUT` segments and tendons per segment.
    what : str, optional
        Its role, for the message (``"robot"``, ``"model_robot"``).
    needs : str, optional
        What runs it, for the message (``"the FMU"``,
        ``"engine='compiled'"``); an engine's message says that
        ``engine='fast'`` runs any layout.
    """
    robot = Robot() if robot is None else robot
    if not isinstance(robot, Robot):
        raise ParameterError(
            f"{what} must be a tdcr_sys.Robot, got {type(robot).__name__}",
            name=what,
            value=robot,
            allowed="a tdcr_sys.Robot",
        )
    sizes = (robot.n_segments, robot.tendons_per_segment)
    if sizes != LAYOUT:
        other = ": engine='fast' runs any layout" if "engine" in needs else ""
        raise ParameterError(
            f"{needs} runs the paper's layout of {LAYOUT[0]} segments of {LAYOUT[1]} tendons; "
            f"this {what} has {sizes[0]} of {sizes[1]}{other}",
            name=what,
            value=sizes,
            allowed=LAYOUT,
        )
    return robot
