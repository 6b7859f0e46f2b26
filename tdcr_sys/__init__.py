"""tdcr_sys: systems model of a tendon-driven continuum robot (TDCR).

Implements the control framework of "Control Framework for Position
Control of Three-Segment Tendon-Driven Continuum Robot" as python-control
blocks, a closed loop, a linearized stability analysis and an FMU of the
plant.  Units: mm, rad, s.

The public names below are loaded on first use, so that ``import tdcr_sys``
(and the command line's ``--help``) does not import python-control.
"""

from __future__ import annotations

import importlib
import sys
import types

__version__ = "0.1.0"

# public name -> module that defines it
_API = {
    "Robot": "tdcr_sys.robot",
    "wrap_angle": "tdcr_sys.robot",
    "closed_loop": "tdcr_sys.loop",
    "simulate": "tdcr_sys.simulate",
    "SimulationResult": "tdcr_sys.simulate",
    "TdcrError": "tdcr_sys.errors",
    "ParameterError": "tdcr_sys.errors",
    "statics": "tdcr_sys.rod.statics",
    "RodModel": "tdcr_sys.rod.model",
    "RodSolver": "tdcr_sys.rod.statics",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'tdcr_sys' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))


class _Package(types.ModuleType):
    """The package object: a public function is not replaced by its module's namesake.

    Importing the submodule ``tdcr_sys.simulate`` binds it as an attribute of
    the package; the public name ``tdcr_sys.simulate`` stays the function (as
    python-control's ``control.timeresp`` module and ``control.step_response``
    function live apart).  The module is always ``sys.modules["tdcr_sys.simulate"]``.
    """

    def __setattr__(self, name, value):
        if (
            name in _API
            and isinstance(value, types.ModuleType)
            and value.__name__ == f"{__name__}.{name}"
        ):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
