"""The controller FMU's model descriptions (no compiler needed): one layout for FMI 2.0 and
3.0 (names, value references, causalities, start values; FMI 3 adds time), the C header's
CVR_* macros, the model structure, and the start values of a loop's settings.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi import controller_description as cd
from tdcr_sys.fmi.build import FMU_SOURCE_DIR
from tdcr_sys.parameters import BLOCK_PARAMS
from tdcr_sys.scenarios import FunctionTrajectory, Spiral, WaypointTrajectory


def variables(version: str, **settings) -> dict[str, dict]:
    starts, _ = cd.controller_start_values(**settings)
    root = ET.fromstring(cd.render_controller_model_description(starts, fmi_version=version))
    out = {}
    for el in root.find("ModelVariables"):
        sv = el.find("*") if el.tag == "ScalarVariable" else el
        kind = sv.tag if el.tag == "ScalarVariable" else el.tag
        out[el.get("name")] = {
            "vr": int(el.get("valueReference")),
            "causality": el.get("causality"),
            "type": {"Real": "Float64", "Integer": "Int32"}.get(kind, kind),
            "start": sv.get("start"),
        }
    return out


def test_fmi2_and_fmi3_share_one_layout_and_fmi3_adds_time():
    v2, v3 = variables("2.0"), variables("3.0")
    time = v3.pop("time")
    assert time["vr"] == cd.CONTROLLER_TIME_VALUE_REFERENCE == len(v2)
    assert time["causality"] == "independent"
    assert v2 == v3
    assert sorted(v["vr"] for v in v2.values()) == list(range(len(v2)))
    inputs = tuple(n for n, v in v2.items() if v["causality"] == "input")
    assert inputs == cd.CONTROLLER_INPUT_NAMES


def test_the_c_header_has_the_layout(tmp_path):
    cd.check_controller_c_layout(FMU_SOURCE_DIR / "controller.h")
    text = (FMU_SOURCE_DIR / "controller.h").read_text().replace("CVR_E 30", "CVR_E 31")
    (tmp_path / "controller.h").write_text(text)
    with pytest.raises(FmuError, match="edit both together"):
        cd.check_controller_c_layout(tmp_path / "controller.h")


def test_outputs_depend_on_the_inputs_they_read():
    starts, _ = cd.controller_start_values()
    root = ET.fromstring(cd.render_controller_model_description(starts, "3.0"))
    v = {el.get("valueReference"): el.get("name") for el in root.find("ModelVariables")}
    deps = {}
    for el in root.find("ModelStructure").iter("Output"):
        names = [v[d] for d in el.get("dependencies").split()]
        deps[v[el.get("valueReference")]] = names
    assert deps["p_d[0]"] == []  # the path depends on time only
    assert deps["e[1]"] == ["p[1]"]
    assert deps["q_dot[4]"] == [f"p[{i}]" for i in range(3)] + [f"psi[{i}]" for i in range(6)] + [
        "q[4]"
    ]
    assert set(deps) == set(cd.CONTROLLER_OUTPUT_NAMES)


def test_start_values_are_the_loop_settings():
    v = variables("2.0")
    assert v["kp"]["start"] == "30.0" and v["use_kp_matrix"]["start"] == "false"
    assert float(v["omega_max"]["start"]) == BLOCK_PARAMS["motor"]["omega_max"]
    assert float(v["dist_frequency"]["start"]) == 2.0 * math.pi / 30.0  # the circle's
    assert v["trajectory"]["start"] == "0" and v["hold_at_limits"]["start"] == "true"
    assert float(v["q[8]"]["start"]) == 150.0  # the straight robot's outputs
    v = variables("2.0", scenario="spiral", disturbance="differential", kp=np.diag([1, 2, 3]))
    assert v["trajectory"]["start"] == "1" and float(v["z"]["start"]) == Spiral().z0
    assert float(v["dist_frequency"]["start"]) == 1.0
    assert [float(v[f"dist_weights[{i}]"]["start"]) for i in range(3)] == [1.0, 0.0, 0.0]
    assert float(v["compensation"]["start"]) == 0.0
    assert v["use_kp_matrix"]["start"] == "true" and float(v["kp_matrix[8]"]["start"]) == 3.0


def test_waypoints_go_to_parameters_or_the_resource_file():
    t = np.arange(40.0)
    pts = np.c_[t, -t, 100.0 + 0 * t]
    starts, csv = cd.controller_start_values(trajectory=WaypointTrajectory(t[:5], pts[:5]))
    assert csv is None and starts["trajectory"] == 3 and starts["n_waypoints"] == 5
    assert starts["waypoint_y[4]"] == -4.0
    starts, csv = cd.controller_start_values(trajectory=WaypointTrajectory(t, pts, end="hold"))
    assert starts["trajectory"] == 4 and starts["trajectory_end"] == 1
    assert csv.splitlines()[0] == "t,x,y,z" and len(csv.splitlines()) == 41


def test_paths_the_c_code_cannot_run_are_refused():
    with pytest.raises(ParameterError, match="built-in trajectories"):
        cd.controller_start_values(trajectory=FunctionTrajectory(lambda t: (0.0, 0.0, 100.0)))
    n = cd.MAX_FILE_WAYPOINTS + 1
    many = WaypointTrajectory(np.arange(float(n)), np.zeros((n, 3)))
    with pytest.raises(ParameterError, match="at most 4096 waypoints"):
        cd.controller_start_values(trajectory=many)
