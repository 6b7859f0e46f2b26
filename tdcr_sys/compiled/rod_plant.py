"""The Cosserat-rod plant of the compiled engine: the C rod solver called from the C loop.

``simulate(..., plant={"kind": "cosserat", ...}, engine="compiled")`` runs
the loop of :mod:`tdcr_sys.compiled.engine` with, in place of the CC
plant, ``tdcr_rod_plant_outputs`` of ``fmu/rod.c``: the engine's library
calls it through a pointer (:class:`ExtPlant`), so every step stays in C.
It is :class:`tdcr_sys.plants.cosserat.CosseratPlant`'s ``outputs`` in C:
the statics of ``straight - q`` under the step tip load and gravity,
solved by a :class:`~tdcr_sys.compiled.rod.CompiledRodSolver` that is
warm-started from its last solutions and asked once per time and state
(the Python plant's cache).  Its errors are the Python plant's
(:meth:`CompiledRodPlant.raise_failure`).

A tip load given as a function of time has no C twin (the C plant takes
the step load of :func:`~tdcr_sys.plants.cosserat.step_load`), nor has
the discrete tendon model: both are refused by name.
"""

from __future__ import annotations

import ctypes

import numpy as np

from tdcr_sys.compiled.rod import (
    MAX_TENDONS,
    CompiledRodSolver,
    RodResultStruct,
    rod_library,
)
from tdcr_sys.compiled.rod import _raise as _raise_rod
from tdcr_sys.errors import ConvergenceError, ParameterError, SolverError
from tdcr_sys.rod.statics import in_loop

__all__ = ["ExtPlant", "RodPlantStruct", "CompiledRodPlant"]

_OK, _BAD_ARGS, _NOT_CONVERGED = 0, 3, 6  # TDCR_ROD_* of fmu/rod.h


class RodPlantStruct(ctypes.Structure):
    """``TdcrRodPlant`` of fmu/rod.h."""

    _fields_ = [
        ("solver", ctypes.c_void_p),
        ("straight", ctypes.c_double * MAX_TENDONS),
        ("force", ctypes.c_double * 3),
        ("moment", ctypes.c_double * 3),
        ("gravity", ctypes.c_double * 3),
        ("start", ctypes.c_double),
        ("solves", ctypes.c_long),
        ("iterations", ctypes.c_long),
        ("has_last", ctypes.c_int),
        ("last_t", ctypes.c_double),
        ("last_q", ctypes.c_double * MAX_TENDONS),
        ("last_tip", ctypes.c_double * 3),
        ("last_rot", ctypes.c_double * 9),
        ("last_tension", ctypes.c_double * MAX_TENDONS),
        ("res", RodResultStruct),
    ]


class ExtPlant(ctypes.Structure):
    """``TdcrExtPlant`` of fmu/engine.c: a plant function and its context."""

    _fields_ = [("outputs", ctypes.c_void_p), ("ctx", ctypes.c_void_p)]


class CompiledRodPlant:
    """The C rod plant of one loop: solver, load, the engine's hook and the counts.

    Parameters
    ----------
    plant : CosseratPlant
        The loop's rod plant (its rod, step tip load, gravity and solver
        options).

    Raises
    ------
    ParameterError
        For a tip load of time given as a function, and for the discrete
        tendon model: no C twin (use ``engine="fast"``).
    """

    def __init__(self, plant):
        load = plant.load.describe()
        if not isinstance(load["tip_force_N"], list) or not isinstance(
            load["tip_moment_Nmm"], list
        ):
            raise ParameterError(
                "engine='compiled' runs the rod plant with a constant or stepped tip load "
                "(step_load, --tip-force); a load given as a function of time needs "
                "engine='fast'",
                name="load",
                value=plant.load,
            )
        try:
            self.solver = CompiledRodSolver(
                plant.rod, threads=plant.threads, **plant.solver_options
            )
        except ParameterError as exc:
            raise ParameterError(
                f"engine='compiled' has no C twin of this rod plant: {exc}; use engine='fast'",
                name=exc.name,
                value=exc.value,
            ) from exc
        self.plant = plant
        self.straight = np.asarray(plant.rod.straight_lengths(), dtype=float)
        st = RodPlantStruct()
        st.solver = self.solver._handle
        n = self.straight.size
        st.straight[:n] = self.straight.tolist()
        st.force[:] = [float(v) for v in load["tip_force_N"]]
        st.moment[:] = [float(v) for v in load["tip_moment_Nmm"]]
        st.gravity[:] = [float(v) for v in plant.gravity]
        st.start = float(plant.load.start)
        self.struct = st
        lib = rod_library()
        self.ext = ExtPlant(
            ctypes.cast(lib.tdcr_rod_plant_outputs, ctypes.c_void_p).value,
            ctypes.cast(ctypes.pointer(st), ctypes.c_void_p).value,
        )
        self._counted = (0, 0)

    def pointer(self) -> ctypes.c_void_p:
        """The engine's ``TdcrExtPlant *`` of this plant."""
        return ctypes.cast(ctypes.pointer(self.ext), ctypes.c_void_p)

    def count(self) -> None:
        """Add the C solves and Newton steps since the last call to the plant's ``solver_stats``."""
        st, (solves, iterations) = self.struct, self._counted
        stats = self.plant.solver_stats
        stats["solves"] += st.solves - solves
        stats["iterations"] += st.iterations - iterations
        self._counted = (st.solves, st.iterations)

    def raise_failure(self, t: float, x) -> None:
        """Raise the Python plant's error for the solve that failed at time ``t`` (s), state ``x``.

        Parameters
        ----------
        t : float
            Time of the failed step, s.
        x : array_like
            Its tendon lengths, mm.

        Raises
        ------
        ConvergenceError
            A solve that did not converge, worded as
            :meth:`~tdcr_sys.plants.cosserat.CosseratPlant.outputs_of` words it.
        ParameterError
            Lengths no rod takes (the Python solver's check, its message).
        """
        self.count()
        q = np.asarray(x, dtype=float)
        res = self.struct.res
        ql = q.tolist()
        if res.status == _NOT_CONVERGED:
            raise ConvergenceError(
                f"the rod's statics did not converge at t = {t:.6g} s "
                f"(residual {res.residual:.3g})",
                residual=res.residual,
            )
        if res.status == _BAD_ARGS:
            # the Python solver's own check words it (it refuses these lengths)
            plant = self.plant
            self.solver._loads(
                "displacement",
                self.straight - q,
                plant.load.force(t),
                plant.load.moment(t),
                plant.gravity,
            )
        try:
            _raise_rod(res.status, res)
        except ConvergenceError as exc:
            raise in_loop(exc, t, ql) from exc
        raise SolverError(f"the compiled rod plant failed at t = {t:.6g} s: {res.msg.decode()}")
