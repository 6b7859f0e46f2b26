"""The robot as a Cosserat rod: statics under tendon, tip and gravity loads.

Layers: :mod:`~tdcr_sys.rod.model` (parameters, material, validation),
:mod:`~tdcr_sys.rod.ode` (the rod equations, integration, poses),
:mod:`~tdcr_sys.rod.shooting` (the multiple-shooting system),
:mod:`~tdcr_sys.rod.continuation` (Newton, load continuation, the unloaded
start), :mod:`~tdcr_sys.rod.sampling` (discs, backbone, base reaction),
:mod:`~tdcr_sys.rod.statics` (the public function, the warm-started solver,
the result) and :mod:`~tdcr_sys.rod.report` (its text).  docs/model_rod.md
has the equations.
"""

from tdcr_sys.rod.model import RodModel
from tdcr_sys.rod.statics import RodSolver, StaticsResult, statics

__all__ = ["RodModel", "RodSolver", "StaticsResult", "statics"]
