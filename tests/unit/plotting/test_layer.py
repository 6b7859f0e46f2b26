"""The plotting package is a leaf over the numerics; every result answers the Result protocol.

The import rule is read from the sources (every ``import`` statement, at
module level or inside a function), so a figure that starts computing (a
python-control response, a kinematics call through ``tdcr_sys.robot``)
fails here before it is drawn anywhere.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import tdcr_sys
from tdcr_sys.protocol import Result

PLOTTING = Path(tdcr_sys.__file__).parent / "plotting"
# What tdcr_sys.plotting may import (tdcr_sys/plotting/__init__.py states the rule).
ALLOWED_TOP = {"numpy", "matplotlib", "mpl_toolkits"}
# errors, validation and the atomic writer (files): the layers below plotting
ALLOWED_OWN = ("tdcr_sys.plotting", "tdcr_sys.errors", "tdcr_sys.validation", "tdcr_sys.files")


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.append(node.module)
    return names


def _allowed(name: str) -> bool:
    import sys

    top = name.split(".")[0]
    if top in sys.stdlib_module_names or top == "__future__" or top in ALLOWED_TOP:
        return True
    return any(name == own or name.startswith(own + ".") for own in ALLOWED_OWN)


@pytest.mark.parametrize("path", sorted(PLOTTING.glob("*.py")), ids=lambda p: p.name)
def test_plotting_imports_nothing_that_computes(path):
    bad = [name for name in _imports(path) if not _allowed(name)]
    assert not bad, f"{path.name} imports {bad}"


def test_the_layer_check_sees_a_computing_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    import control as ct\n    from tdcr_sys.robot import Robot\n")
    assert [n for n in _imports(bad) if not _allowed(n)] == ["control", "tdcr_sys.robot"]


def _result_types():
    from tdcr_sys.simulate import SimulationResult
    from tdcr_sys.stability import (
        AgreementStudy,
        BoundaryConfirmation,
        DisturbanceAnalysis,
        FrequencyAnalysis,
        GainStudy,
        PathStudies,
        PathStudy,
        RobustnessStudy,
        SaturationStudy,
        StabilityAnalysis,
    )
    from tdcr_sys.study import Report

    return [
        SimulationResult,
        StabilityAnalysis,
        GainStudy,
        BoundaryConfirmation,
        PathStudy,
        PathStudies,
        SaturationStudy,
        FrequencyAnalysis,
        DisturbanceAnalysis,
        RobustnessStudy,
        AgreementStudy,
        Report,
    ]


@pytest.mark.parametrize("cls", _result_types(), ids=lambda c: c.__name__)
def test_every_result_type_answers_the_protocol(cls):
    assert issubclass(cls, Result)
    for name in ("to_dict", "report", "figures"):
        assert getattr(cls, name) is not getattr(Result, name), name
    assert cls.save is Result.save  # one writer for all
