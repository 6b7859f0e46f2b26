"""Fixtures of the FMU unit tests: each FMI version's FMU built once per session
(support.fmu.plant_fmu: once for all xdist workers)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from support.fmu import controller_fmu, plant_fmu, unzip, waypoint_file_fmu

from tdcr_sys import Robot
from tdcr_sys.fmi import FMI_VERSIONS


@pytest.fixture(scope="session")
def built_fmu(tmp_path_factory):
    """``built_fmu(version)``: the default robot's FMU of that FMI version, built on first use."""
    return lambda version: plant_fmu(version, tmp_path_factory)


@pytest.fixture(scope="session", params=FMI_VERSIONS)
def fmi_version(request) -> str:
    return request.param


@pytest.fixture(scope="session")
def fmu_path(built_fmu, fmi_version) -> Path:
    return built_fmu(fmi_version)


@pytest.fixture(scope="session")
def fmu2_path(built_fmu) -> Path:
    return built_fmu("2.0")


@pytest.fixture(scope="session")
def fmu3_path(built_fmu) -> Path:
    return built_fmu("3.0")


@pytest.fixture(scope="session")
def unzipped3(fmu3_path, tmp_path_factory) -> Path:
    return unzip(fmu3_path, tmp_path_factory.mktemp("unzip3"))


# -- the controller FMU's tests (test_controller*.py)


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def version(request) -> str:
    """The FMI version of the controller FMU under test."""
    return request.param


@pytest.fixture(scope="module")
def path(version, tmp_path_factory) -> Path:
    """The default controller FMU of that version (built once per session)."""
    return controller_fmu(version, tmp_path_factory)


@pytest.fixture(scope="module")
def file_path(version, tmp_path_factory) -> Path:
    """The controller FMU whose path is its resources/waypoints.csv, of that version."""
    return waypoint_file_fmu(version, tmp_path_factory)


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot()


def _xml_root(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


@pytest.fixture(scope="session")
def xml2_root(fmu2_path) -> ET.Element:
    return _xml_root(fmu2_path)


@pytest.fixture(scope="session")
def xml3_root(fmu3_path) -> ET.Element:
    return _xml_root(fmu3_path)


@pytest.fixture(scope="session")
def vrs2(xml2_root) -> dict[str, int]:
    """FMI 2 value references by name."""
    return {
        sv.get("name"): int(sv.get("valueReference"))
        for sv in xml2_root.find("ModelVariables").iter("ScalarVariable")
    }


@pytest.fixture(scope="session")
def variables3(xml3_root) -> dict[str, ET.Element]:
    """FMI 3 variable elements by name (``time`` included)."""
    return {v.get("name"): v for v in xml3_root.find("ModelVariables")}


@pytest.fixture(scope="session")
def vrs3(variables3) -> dict[str, int]:
    """FMI 3 value references by name."""
    return {name: int(v.get("valueReference")) for name, v in variables3.items()}
