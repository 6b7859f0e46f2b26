"""The closed loop of Fig. 3: the loop object, its evaluator and its one runner.

* :mod:`~tdcr_sys.loop.closed` -- :func:`closed_loop` and :class:`ClosedLoop`
  (the interconnected system with its context);
* :mod:`~tdcr_sys.loop.evaluator` -- :class:`LoopEvaluator` (one ordered
  pass of the blocks per step);
* :mod:`~tdcr_sys.loop.runner` -- :func:`run`, the one entry of every
  nonlinear run (simulation, equilibrium search, disturbance, robustness,
  agreement, co-simulation, compiled), with one set of solver tolerances.
"""

from tdcr_sys.loop.closed import (
    BLOCK_KINDS,
    LOOP_OUTPUTS,
    TASK_OUTPUTS,
    ClosedLoop,
    LoopContext,
    as_trajectory,
    block_kind,
    closed_loop,
    initial_state,
    interconnect_by_name,
    loop_outputs,
)
from tdcr_sys.loop.evaluator import LoopEvaluator, has_feedthrough
from tdcr_sys.plants.lagged import lagged_plant_block

__all__ = [
    "closed_loop",
    "ClosedLoop",
    "LoopContext",
    "LoopEvaluator",
    "LOOP_OUTPUTS",
    "TASK_OUTPUTS",
    "loop_outputs",
    "BLOCK_KINDS",
    "block_kind",
    "initial_state",
    "has_feedthrough",
    "as_trajectory",
    "interconnect_by_name",
    "lagged_plant_block",
]
