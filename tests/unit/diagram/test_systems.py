"""The interconnects drawn: the loop with the FMU stand-in has the loop's own wiring."""

from __future__ import annotations

import numpy as np
import pytest
from support.diagram import DIAGRAMS

from tdcr_sys import diagram
from tdcr_sys.errors import FmuError


def test_fmu_variant_is_the_loop_with_the_fmu_plant(systems):
    loop, fmu_loop = systems["fig3_loop"], systems["fig3_loop_fmu"]
    plant = next(s for s in loop.syslist if s.name == "plant")
    standin = next(s for s in fmu_loop.syslist if s.name == "plant")
    assert standin is not plant
    for attr in ("input_labels", "output_labels", "state_labels"):
        assert list(getattr(standin, attr)) == list(getattr(plant, attr))
    np.testing.assert_array_equal(fmu_loop.connect_map, loop.connect_map)
    np.testing.assert_array_equal(fmu_loop.output_map, loop.output_map)
    dot = (DIAGRAMS / "fig3_loop_fmu.dot").read_text(encoding="utf-8")
    # the caption is wrapped into lines of the box: read it as one text
    caption = dot.replace('</font><br/><font point-size="10">', " ")
    assert "tdcr_plant.fmu, FMI 2.0 CoSimulation" in caption
    with pytest.raises(FmuError, match="stand-in"):
        standin._out(0.0, np.zeros(standin.nstates), np.zeros(standin.ninputs))


def test_fmu_standin_matches_the_fmu_variables():
    fmi = pytest.importorskip("tdcr_sys.fmi")
    if not all(hasattr(fmi, a) for a in ("MODEL_IDENTIFIER", "INPUT_NAMES", "OUTPUT_NAMES")):
        pytest.skip("tdcr_sys.fmi does not describe its variables")
    assert diagram.FMU_FILE == f"{fmi.MODEL_IDENTIFIER}.fmu"
    plant = next(s for s in diagram.loop_system().syslist if s.name == "plant")
    standin = diagram.fmu_plant_standin(plant)
    assert tuple(standin.input_labels) == tuple(fmi.INPUT_NAMES)
    assert tuple(standin.output_labels) == tuple(fmi.OUTPUT_NAMES)
