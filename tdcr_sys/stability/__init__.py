"""Linearized stability analysis of the real interconnected closed loop.

Everything starts from :func:`tdcr_sys.loop.closed_loop` with a fixed
target, i.e. the same six blocks the simulator runs, and linearizes that
interconnect with ``ct.linearize``; no matrix is written by hand.

Layers:

* :mod:`~tdcr_sys.stability.equilibrium`: the operating point, reached by
  simulation and refined by ``ct.find_operating_point``.
* :mod:`~tdcr_sys.stability.linear`: central-difference linearization,
  invariant subspaces, modes, ranks, margins, the linear region.
* :mod:`~tdcr_sys.stability.analysis`: :func:`analyze` and its verdict.
* :mod:`~tdcr_sys.stability.studies`, :mod:`~tdcr_sys.stability.path`,
  :mod:`~tdcr_sys.stability.saturation`: gain, path and saturation
  studies, each a :class:`tdcr_sys.protocol.Result` (``to_dict()``,
  ``report()``, ``figures()``, ``save(folder, formats, dpi)``), as every
  result of this package.
* :mod:`~tdcr_sys.stability.mimo`, :mod:`~tdcr_sys.stability.frequency`:
  loop transfers L, S, T at the v_cmd, motor and disturbance cuts, and
  their margins; text in :mod:`~tdcr_sys.stability.frequency_report`.
* :mod:`~tdcr_sys.stability.disturbance_linear`,
  :mod:`~tdcr_sys.stability.disturbance_runs`,
  :mod:`~tdcr_sys.stability.disturbance`: the disturbance as an input, its
  gains, the common-mode drift and the time to a tendon limit.
* :mod:`~tdcr_sys.stability.robustness`, :mod:`~tdcr_sys.stability.agreement`:
  stable ranges of model errors and a motor lag; where the linearization
  agrees with the nonlinear loop; text in
  :mod:`~tdcr_sys.stability.robustness_report`.
* :mod:`~tdcr_sys.stability.report`: the text of the others.
* :mod:`~tdcr_sys.stability.limits`: the allowed ranges of gains, sample
  time, search time, point and step counts, checked before anything runs.
"""

from tdcr_sys.errors import NoEquilibriumError
from tdcr_sys.redundancy import nullspace_term
from tdcr_sys.stability.agreement import AgreementStudy, agreement_study
from tdcr_sys.stability.analysis import StabilityAnalysis, analyze
from tdcr_sys.stability.disturbance import DisturbanceAnalysis, disturbance_analysis
from tdcr_sys.stability.equilibrium import DEFAULT_TARGET, Equilibrium, find_equilibrium
from tdcr_sys.stability.frequency import (
    FrequencyAnalysis,
    cut_margins,
    frequency_analysis,
    loop_transfer,
)
from tdcr_sys.stability.linear import (
    Mode,
    actuated_plant,
    classify_modes,
    linearize_system,
    loop_margins,
    saturation_error,
)
from tdcr_sys.stability.path import PathStudies, PathStudy, path_study
from tdcr_sys.stability.report import (
    format_disturbance,
    format_gain_study,
    format_path_study,
    format_report,
    format_saturation_study,
)
from tdcr_sys.stability.robustness import RobustnessStudy, robustness_study
from tdcr_sys.stability.saturation import SaturationStudy, saturation_study
from tdcr_sys.stability.studies import (
    BoundaryConfirmation,
    GainStudy,
    confirm_boundary,
    find_kp_boundary,
    gain_study,
)

__all__ = [
    "DEFAULT_TARGET",
    "NoEquilibriumError",
    "Equilibrium",
    "Mode",
    "StabilityAnalysis",
    "GainStudy",
    "BoundaryConfirmation",
    "PathStudy",
    "PathStudies",
    "SaturationStudy",
    "find_equilibrium",
    "nullspace_term",
    "linearize_system",
    "classify_modes",
    "actuated_plant",
    "loop_margins",
    "saturation_error",
    "analyze",
    "gain_study",
    "find_kp_boundary",
    "confirm_boundary",
    "path_study",
    "saturation_study",
    "format_report",
    "format_gain_study",
    "format_path_study",
    "format_saturation_study",
    "FrequencyAnalysis",
    "frequency_analysis",
    "loop_transfer",
    "cut_margins",
    "DisturbanceAnalysis",
    "disturbance_analysis",
    "format_disturbance",
    "RobustnessStudy",
    "robustness_study",
    "AgreementStudy",
    "agreement_study",
]
