"""The plant and the controller of Fig. 3 as FMUs (FMI 2.0 or 3.0, ModelExchange + CoSimulation).

The plant integrates the tendon lengths ``q`` (mm) from the tendon rates
``q_dot`` (mm/s) and outputs the tip ``p`` (mm), the configuration ``psi``
(rad) and ``q``.  The package is layered:

* :mod:`~tdcr_sys.fmi.description`: the variable layout, the model
  descriptions and the C parameter header, pure functions of a Robot;
* :mod:`~tdcr_sys.fmi.build`: :func:`build_fmu` compiles the C sources of
  the repository's ``fmu/`` folder with gcc and zips the ``.fmu``;
* :mod:`~tdcr_sys.fmi.check`: :func:`check_fmu` validates and simulates an
  FMU with FMPy against the Python plant;
* :mod:`~tdcr_sys.fmi.plant`: :class:`FmuPlant` steps an FMU in
  CoSimulation, :class:`FmuPlantBlock` puts it into the closed loop;
* the controller FMU (the trajectory, controller, IK, tendon map and motor
  blocks in C, ``fmu/controller.c``): :mod:`~tdcr_sys.fmi.controller_description`
  has its layout and start values, :func:`build_controller_fmu` builds
  it, :mod:`~tdcr_sys.fmi.controller`'s :class:`FmuController` evaluates it
  and :func:`fmu_controller_block` is its python-control block.

The plant names load on first use, so that importing the layout (as the
command line's ``--help`` does) does not import python-control.

.. warning::
   :func:`check_fmu` and :class:`FmuPlant` (``tdcr-sys fmu check`` and
   ``tdcr-sys simulate --plant fmu``) load the binary inside the FMU and run
   its native code in this process, with its rights: an FMU is a program.
   Use only FMUs you trust, such as those :func:`build_fmu` makes.  Before
   anything is extracted, :func:`check_archive` bounds the archive
   (:data:`MAX_FMU_BYTES` unpacked, :data:`MAX_FMU_FILES` members).
"""

from __future__ import annotations

import importlib

from tdcr_sys.fmi.build import (
    DEFAULT_OUT,
    FMU_MODELS,
    build_controller_fmu,
    build_fmu,
    compile_sources,
    write_default_config,
)
from tdcr_sys.fmi.check import (
    MAX_FMU_BYTES,
    MAX_FMU_FILES,
    check_archive,
    check_fmu,
    reference_outputs,
)
from tdcr_sys.fmi.controller_description import (
    CONTROLLER_IDENTIFIER,
    CONTROLLER_INPUT_NAMES,
    CONTROLLER_OUTPUT_NAMES,
    CONTROLLER_PARAMETER_NAMES,
    CONTROLLER_TIME_VALUE_REFERENCE,
)
from tdcr_sys.fmi.description import (
    FMI_VERSIONS,
    INPUT_NAMES,
    MODEL_IDENTIFIER,
    OUTPUT_NAMES,
    PARAMETER_NAMES,
    TIME_VALUE_REFERENCE,
    render_build_description,
    render_config_header,
    render_model_description,
)

_LAZY = {
    "FmuPlant": "tdcr_sys.fmi.plant",
    "FmuPlantBlock": "tdcr_sys.fmi.plant",
    "fmu_plant_block": "tdcr_sys.fmi.plant",
    "FmuController": "tdcr_sys.fmi.controller",
    "FmuControllerBlock": "tdcr_sys.fmi.controller",
    "fmu_controller_block": "tdcr_sys.fmi.controller",
}
_PLANT_NAMES = tuple(_LAZY)

__all__ = [
    "MODEL_IDENTIFIER",
    "FMI_VERSIONS",
    "TIME_VALUE_REFERENCE",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "PARAMETER_NAMES",
    "DEFAULT_OUT",
    "build_fmu",
    "build_controller_fmu",
    "FMU_MODELS",
    "CONTROLLER_IDENTIFIER",
    "CONTROLLER_INPUT_NAMES",
    "CONTROLLER_OUTPUT_NAMES",
    "CONTROLLER_PARAMETER_NAMES",
    "CONTROLLER_TIME_VALUE_REFERENCE",
    "compile_sources",
    "write_default_config",
    "render_model_description",
    "render_build_description",
    "render_config_header",
    "check_fmu",
    "check_archive",
    "MAX_FMU_BYTES",
    "MAX_FMU_FILES",
    "reference_outputs",
    *_PLANT_NAMES,
]


def __getattr__(name: str):
    if name not in _PLANT_NAMES:
        raise AttributeError(f"module 'tdcr_sys.fmi' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_PLANT_NAMES))
