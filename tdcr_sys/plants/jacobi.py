"""A plant as a fixed-step co-simulation master couples it (Jacobi).

libcosim and Ecos step the plant and the controller FMUs side by side and
pass the outputs on after each step (:mod:`tdcr_sys.cosim`), so the
controller at ``t_k`` sees the plant's outputs of ``t_k-1``: a one-sample
measurement delay.  :class:`JacobiPlant` is that plant for the loop: its
block's outputs are those of the previous state, and a master's clock
(:class:`MasterClock`: the times the controller reads the path at, and the
plant's step sizes, in the master's arithmetic) can go with it, so that a
Python run equals an importer's run bit for bit.  The CC plant is the
default; any other plant (:class:`JacobiPlant` ``plant=``, e.g. the
Cosserat rod of the Cosserat plant FMU's package) is coupled the same way
by :class:`JacobiCoupledBlock`, around that plant's own block.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from tdcr_sys.blocks import Block, plant_outputs, signal
from tdcr_sys.errors import ParameterError
from tdcr_sys.plants.base import Plant, check_robot_of, no_rotation
from tdcr_sys.validation import check_number

__all__ = [
    "MasterClock",
    "ClockTrajectory",
    "JacobiPlant",
    "JacobiPlantBlock",
    "JacobiCoupledBlock",
]

_REMEMBERED = 16  # states a JacobiPlantBlock keeps (a long run must not grow memory)


@dataclass(frozen=True)
class MasterClock:
    """The times and step sizes a fixed-step master hands the FMUs.

    Attributes
    ----------
    times : ndarray, shape (steps + 1,)
        The controller's time of step k (the path is read there), s.
    step_sizes : ndarray, shape (steps,)
        The plant's step size in step k, s.
    """

    times: np.ndarray
    step_sizes: np.ndarray


class ClockTrajectory:
    """A trajectory read at a master's times: ``position(k dt)`` is the path at ``times[k]``.

    Parameters
    ----------
    trajectory : object
        A path with ``position(t)`` and ``velocity(t)`` (mm, mm/s).
    times : array_like
        The master's time of step k, s (:func:`tdcr_sys.cosim.master_clock`).
    dt : float
        The loop's step, s.
    """

    def __init__(self, trajectory, times, dt: float):
        self.trajectory = trajectory
        self.times = np.asarray(times, dtype=float)
        self.dt = float(dt)
        self.name = getattr(trajectory, "name", "custom")

    def _t(self, t):
        k = np.rint(np.asarray(t, dtype=float) / self.dt).astype(np.int64)
        return self.times[k] if k.ndim else float(self.times[int(k)])

    def position(self, t):
        """The path's position at the master's time of ``t``, mm.

        Parameters
        ----------
        t : float or ndarray
            Loop time ``k dt``, s.
        """
        return self.trajectory.position(self._t(t))

    def velocity(self, t):
        """The path's velocity at the master's time of ``t``, mm/s.

        Parameters
        ----------
        t : float or ndarray
            Loop time ``k dt``, s.
        """
        return self.trajectory.velocity(self._t(t))


class JacobiPlant(Plant):
    """A plant with a fixed-step master's one-sample measurement delay (default the CC plant).

    Parameters
    ----------
    robot : Robot
        The plant's robot.
    clock : MasterClock, optional
        The master's times and step sizes (default ``t_k = k dt``, step ``dt``).
    plant : Plant, optional
        The plant the master couples (default the CC plant of ``robot``:
        :class:`JacobiPlantBlock`); any other is wrapped by
        :class:`JacobiCoupledBlock`, and its kind reads ``jacobi-<kind>``
        (the compiled engine has the CC one only).

    Attributes
    ----------
    inner : Plant or None
        The coupled plant; None for the CC plant.
    """

    kind = "jacobi"
    coupling = "jacobi"

    def __init__(self, robot, clock: MasterClock | None = None, plant: Plant | None = None):
        super().__init__(robot)
        self.clock = clock
        self._block = None
        self.inner = None
        if plant is not None and not (isinstance(plant, Plant) and plant.kind == "cc"):
            if not isinstance(plant, Plant) or plant.coupling != "direct":
                raise ParameterError(
                    f"a master couples a plant whose outputs reach the controller at once; got "
                    f"{plant!r}",
                    name="plant",
                )
            if plant.robot != robot:
                raise ParameterError(
                    "the coupled plant's robot differs from the loop's", name="plant"
                )
            self.inner = plant
            # an instance's kind: the compiled engine's "jacobi" twin is the CC plant's
            self.kind = f"jacobi-{plant.kind}"

    @classmethod
    def of_block(cls, block: JacobiPlantBlock) -> JacobiPlant:
        """The plant of a given :class:`JacobiPlantBlock` (the loop then runs that very block).

        Parameters
        ----------
        block : JacobiPlantBlock
            A block built by the user (e.g. :func:`tdcr_sys.cosim.jacobi_plant_block`).
        """
        sizes = block.step_sizes
        plant = cls(block.robot)
        if sizes is not None:
            # the controller reads the path at k dt: only the plant's steps are the master's
            plant.step_sizes = sizes
        plant._block = block
        return plant

    #: the plant's step size of each step (s) when it differs from dt, else None
    step_sizes = None

    def options(self) -> dict | None:
        """``{}`` for the CC plant without a master's clock; else None (objects, not options)."""
        return {} if self.clock is None and self.inner is None else None

    def block(self, dt: float, orientation: bool = False):
        """The coupled block at ``dt`` (s, > 0), stepping by the clock's step sizes.

        Parameters
        ----------
        dt : float
            Sample time, s (> 0: a master steps).
        orientation : bool, optional
            Also output the tip rotation ``rot[0..8]`` (one step late too).

        Returns
        -------
        JacobiPlantBlock or JacobiCoupledBlock
            The CC plant's, or the coupled plant's block one step late.

        Raises
        ------
        ParameterError
            For ``orientation`` with a block given without the rotation.
        """
        if self._block is not None:
            if orientation and not self._block.orientation:
                raise no_rotation(self)
            return self._block
        sizes = self.clock.step_sizes if self.clock is not None else self.step_sizes
        if self.inner is not None:
            return JacobiCoupledBlock(self.inner, dt, step_sizes=sizes, orientation=orientation)
        return JacobiPlantBlock(self.robot, dt, step_sizes=sizes, orientation=orientation)

    def initial_state(self, q0) -> np.ndarray:
        """The coupled plant's initial state of the tendon lengths ``q0`` (mm).

        Parameters
        ----------
        q0 : array_like
            Tendon lengths, mm.
        """
        return super().initial_state(q0) if self.inner is None else self.inner.initial_state(q0)

    def tip(self, states) -> np.ndarray:
        """The coupled plant's own tip (mm) at each column of a run's states.

        Parameters
        ----------
        states : array_like, shape (n_states, N)
            States of a run.
        """
        return super().tip(states) if self.inner is None else self.inner.tip(states)

    def metrics(self, labels, engine: str = "fast"):
        """The coupled plant's metrics (e.g. the rod's tensions), or None.

        Parameters
        ----------
        labels : sequence of str
            The loop's output labels.
        engine : str
            The run's engine (:meth:`Plant.metrics`).
        """
        return None if self.inner is None else self.inner.metrics(labels, engine)

    def record(self) -> dict:
        """What a run's summary records of the coupled plant (nothing for the CC plant)."""
        return {} if self.inner is None else self.inner.record()

    def describe(self) -> str:
        """``python`` (the Python CC plant) or the coupled plant's word."""
        return "python" if self.inner is None else self.inner.describe()


class JacobiPlantBlock(Block):
    """The FK plant as a Jacobi master couples it: its outputs reach the controller one step late.

    States ``q`` (tendon lengths, mm), updated as
    :func:`tdcr_sys.blocks.plant_block`'s (``q_k+1 = q_k + dt q_dot_k``,
    the plant FMU's step); outputs ``p`` (mm), ``psi`` (rad), ``q`` (mm)
    of the *previous* state ``q_k-1`` (the value a fixed-step master read
    after the previous step and hands the controller at ``t_k``), and of
    ``q_0`` itself at the initial state (the master's initial exchange).
    No direct feedthrough.

    The previous state is kept by the block for the last 16 states it
    reached (a state asked for again gets the same outputs); a state it did
    not reach by a step is taken as an initial state.  The true tip of a
    run's states is :meth:`JacobiPlant.tip`.

    Parameters
    ----------
    robot : Robot
        Kinematics (inverse tendon map, forward kinematics).
    dt : float
        Sample time, s (> 0).
    name : str, optional
        Block name.
    step_sizes : array_like, optional
        The step size of each step k (s), as a master hands it to the plant
        FMU (:func:`tdcr_sys.cosim.master_clock`); default ``dt`` for every step.
    orientation : bool, optional
        Also output the tip rotation ``rot[0..8]`` (row-major).

    Attributes
    ----------
    robot : Robot
        The plant's robot.
    step_sizes : ndarray or None
        The step sizes given, s.
    orientation : bool
        Whether the block outputs ``rot``.
    """

    def __init__(
        self, robot, dt: float, name: str = "plant", step_sizes=None, orientation: bool = False
    ):
        robot = check_robot_of(robot)
        step = check_number("dt", dt, 0.0, lo_open=True, unit="s")
        nt = robot.n_tendons
        outputs = plant_outputs(robot, orientation)
        # the last few states reached and where they came from: the evaluators
        # ask for the outputs at the state of the current step only
        self._previous: collections.OrderedDict[bytes, np.ndarray] = collections.OrderedDict()
        sizes = None if step_sizes is None else np.asarray(step_sizes, dtype=float)

        def updfcn(t, x, u, params):
            # the master's step size of step k, as the plant FMU gets it in doStep
            # (past the clock's last step, whose result no run keeps: dt)
            k = round(t / step)
            h = step if sizes is None or k >= sizes.size else float(sizes[k])
            x_new = x + h * u
            self._previous[x_new.tobytes()] = np.array(x, dtype=float)
            if len(self._previous) > _REMEMBERED:
                self._previous.popitem(last=False)
            return x_new

        def outfcn(t, x, u, params):
            seen = self._previous.get(np.asarray(x, dtype=float).tobytes())
            return outputs((x if seen is None else seen).tolist())

        super().__init__(
            updfcn,
            outfcn,
            inputs=signal("q_dot", nt),
            outputs=signal("p", 3)
            + signal("psi", robot.n_config)
            + signal("q", nt)
            + (signal("rot", 9) if orientation else []),
            states=signal("q", nt),
            name=name,
            feedthrough=False,
            dt=step,
        )
        self.robot = robot
        self.step_sizes = sizes
        self.orientation = bool(orientation)

    def forget(self) -> None:
        """Drop the remembered states (before a new run from another start)."""
        self._previous.clear()


class JacobiCoupledBlock(Block):
    """Any plant's block as a Jacobi master couples it: its outputs one step late.

    The plant's own block (:meth:`Plant.block` at ``dt``) makes the states
    and the outputs; this block hands on the outputs of the *previous*
    state and its time (of the initial state itself at the start), as
    :class:`JacobiPlantBlock` does for the CC plant.  A plant whose outputs
    depend on time (the Cosserat rod's tip load) is evaluated at the time
    of that previous state, ``t - dt``.  With ``step_sizes`` the plant
    steps by the master's step size of step k: its own block built at that
    step (one per distinct size), as the plant FMU steps by ``doStep``'s.

    Parameters
    ----------
    plant : Plant
        The plant (direct coupling).
    dt : float
        Sample time, s (> 0).
    name : str, optional
        Block name.
    step_sizes : array_like, optional
        The master's step size of each step k, s (default ``dt``).
    orientation : bool, optional
        Also output the tip rotation ``rot[0..8]`` (the plant's block must have it).

    Attributes
    ----------
    plant : Plant
        The coupled plant.
    step_sizes : ndarray or None
        The step sizes given, s.
    orientation : bool
        Whether the block outputs ``rot``.
    """

    def __init__(
        self, plant, dt: float, name: str = "plant", step_sizes=None, orientation: bool = False
    ):
        step = check_number("dt", dt, 0.0, lo_open=True, unit="s")
        inner = plant.block(step, orientation)
        sizes = None if step_sizes is None else np.asarray(step_sizes, dtype=float)
        updates = {step: inner.updfcn}
        previous: collections.OrderedDict[bytes, tuple] = collections.OrderedDict()

        def updfcn(t, x, u, params):
            k = round(t / step)
            h = step if sizes is None or k >= sizes.size else float(sizes[k])
            if h not in updates:
                # the plant's own step at the master's size (a few distinct sizes a run)
                updates[h] = plant.block(h, orientation).updfcn
            x_new = np.asarray(updates[h](t, x, u, params), dtype=float)
            previous[x_new.tobytes()] = (float(t), np.array(x, dtype=float))
            if len(previous) > _REMEMBERED:
                previous.popitem(last=False)
            return x_new

        def outfcn(t, x, u, params):
            seen = previous.get(np.asarray(x, dtype=float).tobytes())
            t_then, x_then = (t, x) if seen is None else seen
            return inner.outfcn(t_then, x_then, u, params)

        super().__init__(
            updfcn,
            outfcn,
            inputs=list(inner.input_labels),
            outputs=list(inner.output_labels),
            states=list(inner.state_labels),
            name=name,
            feedthrough=False,
            dt=step,
            caption=inner.caption,
        )
        self.plant = plant
        self.step_sizes = sizes
        self.orientation = bool(orientation)
        self._previous = previous

    def forget(self) -> None:
        """Drop the remembered states (before a new run from another start)."""
        self._previous.clear()
