"""The protocol every plant of the loop answers.

A plant is what the controller acts on and measures: the tendon rates
``q_dot`` (mm/s) go in, the tip ``p`` (mm), the configuration ``psi``
(rad) and the tendon lengths ``q`` (mm) come out, and for the orientation
tasks also the measured tip rotation ``rot`` (row-major).  The loop
(:func:`tdcr_sys.loop.closed_loop`) asks a :class:`Plant` for its block at
the loop's sample time and wires it by those signal names; everything the
runners, the compiled engine and the results need to know about the plant
is answered here, never read off the block:

* :attr:`Plant.kind` -- its name in :data:`tdcr_sys.plants.PLANTS`;
* :attr:`Plant.coupling` -- how its outputs reach the controller:
  ``"direct"`` (the same step) or ``"jacobi"`` (one step late, as a
  fixed-step co-simulation master passes them on), and the master's
  :attr:`Plant.clock`;
* :meth:`Plant.block`, :meth:`Plant.initial_state`, :meth:`Plant.tip`.
"""

from __future__ import annotations

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot

__all__ = ["Plant", "COUPLINGS", "check_robot_of", "check_timebase", "no_rotation"]

# How a plant's outputs reach the controller: at the same step, or one step
# late as a fixed-step co-simulation master hands them on (Jacobi).
COUPLINGS = ("direct", "jacobi")


def check_robot_of(robot, what: str = "robot") -> Robot:
    """``robot`` if it is a :class:`tdcr_sys.robot.Robot`, else a ParameterError naming ``what``.

    Parameters
    ----------
    robot : object
        The plant's robot.
    what : str, optional
        The argument's name in the message.
    """
    if not isinstance(robot, Robot):
        raise ParameterError(f"{what} must be a tdcr_sys.Robot, got {robot!r}", name=what)
    return robot


def check_timebase(plant_dt, dt: float) -> None:
    """Refuse a plant block whose sample time the loop cannot take.

    python-control would only say "Systems have incompatible timebases".

    Parameters
    ----------
    plant_dt : float, bool or None
        The block's ``dt`` (None or True: any discrete step).
    dt : float
        The loop's sample time, s (0: continuous).

    Raises
    ------
    ParameterError
        Saying which solver or step the plant needs.
    """
    if plant_dt is None or plant_dt == dt or (plant_dt is True and dt > 0):
        return
    if dt == 0:
        raise ParameterError(
            f"a discrete-time plant (dt = {plant_dt} s, e.g. the FMU) needs solver='fixed'; "
            "the adaptive solver integrates the continuous-time loop",
            name="plant",
        )
    if plant_dt == 0:
        raise ParameterError(
            f"a continuous-time plant needs solver='adaptive'; solver='fixed' steps at dt = {dt} s",
            name="plant",
        )
    raise ParameterError(
        f"the plant's sample time dt = {plant_dt} s differs from the loop's dt = {dt} s; "
        "build the plant with the same dt",
        name="plant",
    )


def no_rotation(plant) -> ParameterError:
    """The error of a plant that cannot output the tip rotation the orientation tasks feed back.

    Parameters
    ----------
    plant : Plant
        The plant (its kind names it).
    """
    return ParameterError(
        f"the {plant.kind!r} plant has no tip rotation output (rot[0..8]), which the "
        "orientation tasks (task 'pointing' or 'pose') feed back; use the CC, lagged or "
        "Jacobi plant, or the position task",
        name="plant",
        value=plant.kind,
        allowed=("cc", "lagged", "jacobi"),
    )


class Plant:
    """Base of the loop's plants (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The robot the plant is: its geometry gives the tendon map and the
        measured configuration.

    Attributes
    ----------
    robot : Robot
        The plant's robot.
    """

    #: name in :data:`tdcr_sys.plants.PLANTS` (what summaries and the CLI call it)
    kind = "plant"
    #: how the plant's outputs reach the controller (one of :data:`COUPLINGS`)
    coupling = "direct"
    #: a master's clock (times and step sizes, :class:`tdcr_sys.plants.jacobi.MasterClock`) or None
    clock = None

    def __init__(self, robot: Robot):
        self.robot = check_robot_of(robot)

    def block(self, dt: float, orientation: bool = False):
        """The plant as a python-control system at the loop's sample time.

        Parameters
        ----------
        dt : float
            0 for continuous time, else the sample time, s.
        orientation : bool, optional
            Also output the measured tip rotation ``rot[0..8]`` (row-major),
            which the orientation tasks feed back; a plant that cannot
            raises :func:`no_rotation`'s error.

        Returns
        -------
        control.InputOutputSystem
            Named ``plant``; input ``q_dot`` (mm/s); outputs ``p`` (mm),
            ``psi`` (rad), ``q`` (mm) (and ``rot``); its outputs depend on
            its state only.
        """
        raise NotImplementedError(f"{type(self).__name__} does not implement block()")

    def initial_state(self, q0) -> np.ndarray:
        """The plant's state at the start, from the start tendon lengths (mm).

        Parameters
        ----------
        q0 : array_like
            Tendon lengths, mm.
        """
        return np.asarray(q0, dtype=float)

    def tip(self, states) -> np.ndarray:
        """The plant's own tip (mm) at each column of a run's states.

        Parameters
        ----------
        states : array_like, shape (n_states, N)
            States of a run (tendon lengths first, mm).

        Returns
        -------
        ndarray, shape (3, N)
        """
        from tdcr_sys.blocks import plant_outputs

        outputs = plant_outputs(self.robot)
        q = np.asarray(states)[: self.robot.n_tendons]
        return np.array([outputs(col.tolist())[:3] for col in q.T]).T

    def describe(self) -> str:
        """One word for summaries and headers (the CLI's ``plant = ...``)."""
        return self.kind

    def options(self) -> dict | None:
        """The keyword options that rebuild this plant of the same robot, as JSON types.

        With :attr:`kind` they are the plant's spec (:func:`tdcr_sys.plants.plant_spec`),
        what a second process (the companion run, a study worker) builds it
        from.  ``{}``: the robot alone makes it; None: it cannot be rebuilt
        (it holds a function, a system or an open file).
        """
        return {}

    @classmethod
    def from_options(cls, robot: Robot, **options) -> Plant:
        """The plant of ``robot`` with the keyword ``options`` of :meth:`options`.

        Parameters
        ----------
        robot : Robot
            The loop's robot.
        **options
            As :meth:`options` gives them.
        """
        return cls(robot, **options)

    def metrics(self, labels, engine: str = "fast"):
        """Metrics of this plant's own signals, taken step chunk by step chunk, or None.

        Parameters
        ----------
        labels : sequence of str
            The loop's output labels.
        engine : str
            The run's engine (``"fast"``, ``"control"`` or ``"compiled"``): a
            metric may take its kinematics from it.

        Returns
        -------
        object or None
            With ``add(times, y)`` (as :class:`tdcr_sys.recording.RunningMetrics`)
            and ``result() -> dict``; None: the plant adds none (the CC plant).
        """
        return None

    def record(self) -> dict:
        """What a run's summary records of the plant beyond its kind (empty by default)."""
        return {}
