"""Building the plant FMU: custom robots, build errors, output paths, the binary's exports,
rebuilds from the shipped sources (gcc, FMPy's CMake), for FMI 2.0 and FMI 3.0.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.fmu import (
    BINARY_DIRS,
    DT,
    TOL,
    configurations,
    exported_symbols,
    fmi_api,
    input_sequence,
    plant_rows,
    reference_plant,
    rezip,
    step_times,
    unzip,
)

from tdcr_sys import Robot
from tdcr_sys import fmi as tfmi
from tdcr_sys.errors import FmuError, ParameterError, ToolNotFoundError
from tdcr_sys.fmi.plant import FmuPlant

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")


def binary_of(folder: Path, version: str) -> Path:
    return folder / BINARY_DIRS[version] / f"{tfmi.MODEL_IDENTIFIER}.so"


@pytest.fixture(scope="module")
def binary(fmu_path, fmi_version, tmp_path_factory) -> Path:
    return binary_of(unzip(fmu_path, tmp_path_factory.mktemp("bin")), fmi_version)


# ------------------------------------------------------------ custom robot


def test_custom_robot_becomes_start_values(fmu_path, fmi_version, tmp_path):
    other = Robot(segment_lengths=(40.0, 55.0, 65.0), d=3.5, theta_max=2.5)
    path = tfmi.build_fmu(tmp_path / "other.fmu", robot=other, fmi_version=fmi_version)
    md = fmpy.read_model_description(str(path))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert [start[f"S[{k}]"] for k in range(3)] == [40.0, 55.0, 65.0]
    assert start["d"] == 3.5 and start["theta_max"] == 2.5
    assert md.guid != fmpy.read_model_description(str(fmu_path)).guid
    psi_s = configurations()[2]
    q_dots = input_sequence(np.random.default_rng(11), n=10)
    times = step_times(10)
    with FmuPlant(path, dt=DT) as plant:
        assert plant.fmi3 == (fmi_version == "3.0")
        got = [plant.reset(psi_s=psi_s)] + [plant.step(u) for u in q_dots]
    assert np.max(np.abs(np.array(got) - reference_plant(other, psi_s, q_dots, times))) <= TOL


# ------------------------------------------------------------ build errors


def test_build_errors_are_clear(tmp_path):
    with pytest.raises(ToolNotFoundError, match="not found"):
        tfmi.build_fmu(tmp_path / "a.fmu", compiler="no-such-cc-here")
    with pytest.raises(ValueError, match="3 segments"):
        tfmi.build_fmu(tmp_path / "b.fmu", robot=Robot(segment_lengths=(50.0, 50.0)))
    with pytest.raises(ValueError, match=r"\.fmu"):
        tfmi.build_fmu(tmp_path / "c.zip")
    broken = tmp_path / "src"
    broken.mkdir()
    (broken / "model.c").write_text("int f(void) { return missing; }\n")
    (broken / "fmi2.c").write_text('#include "model.c"\n')
    with pytest.raises(RuntimeError, match="failed to compile") as info:
        tfmi.compile_sources(broken, tmp_path / "x.so")
    assert isinstance(info.value, FmuError) and info.value.status != 0
    assert not (tmp_path / "a.fmu").exists()


def test_unknown_fmi_version_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="fmi_version"):
        tfmi.build_fmu(tmp_path / "y.fmu", fmi_version=3.0)
    assert not (tmp_path / "y.fmu").exists()


def test_default_and_folder_out_paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tfmi.build_fmu()
    assert path == tmp_path / "build" / "tdcr_plant.fmu" and path.is_file()
    assert tfmi.build_fmu(tmp_path) == tmp_path / "tdcr_plant.fmu"
    assert not list(tmp_path.rglob("*.partial"))
    assert not list(tmp_path.rglob("*.tmp"))  # the atomic writer's temporary files


# ------------------------------------------------------------------ binary


def test_binary_exports_exactly_the_fmi_api(binary, fmi_version):
    if shutil.which("nm") is None:
        pytest.skip("nm (binutils) is not installed")
    assert exported_symbols(binary) == fmi_api(fmi_version)


def test_binary_links_libm_and_loads_now(binary, fmi_version):
    if shutil.which("readelf") is None:
        pytest.skip("readelf (binutils) is not installed")
    dyn = subprocess.run(
        ["readelf", "-d", str(binary)], capture_output=True, text=True, check=True
    ).stdout
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn)
    assert "libm.so.6" in needed
    lib = ctypes.CDLL(str(binary), mode=os.RTLD_NOW)  # every symbol resolved at load
    get_version = getattr(lib, f"fmi{fmi_version[0]}GetVersion")
    get_version.restype = ctypes.c_char_p
    assert get_version() == fmi_version.encode()


# ---------------------------------------------------------------- rebuilds


def test_rebuild_from_the_listed_sources_with_gcc(fmu_path, fmi_version, tmp_path):
    """Only what is inside the FMU: the sources it lists, compiled anew: the same .so."""
    folder = unzip(fmu_path, tmp_path / "x")
    so = binary_of(folder, fmi_version)
    old = so.read_bytes()
    shutil.rmtree(folder / "binaries")
    md = fmpy.read_model_description(str(folder))
    files = tuple(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)
    tfmi.compile_sources(folder / "sources", so, source_files=files)
    assert so.read_bytes() == old  # the same compiler and flags: the same .so
    rebuilt = rezip(folder, tmp_path / "rebuilt.fmu")
    assert np.array_equal(plant_rows(rebuilt), plant_rows(fmu_path))


def test_rebuild_with_fmpy_cmake(fmu_path, fmi_version, tmp_path, monkeypatch):
    """FMPy's own builder (CMake) on the extracted FMU gives the same outputs."""
    from fmpy.build import build_platform_binary

    # the cmake wheel that fmpy depends on installs next to this interpreter
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    if shutil.which("cmake", path=path) is None:
        pytest.skip("cmake is not installed (fmpy's build helper needs it)")
    monkeypatch.setenv("PATH", path)
    folder = unzip(fmu_path, tmp_path / "y")
    shutil.rmtree(folder / "binaries")
    build_dir = tmp_path / "cmake_build"
    build_dir.mkdir()
    build_platform_binary(folder.resolve(), build_dir=build_dir)
    assert binary_of(folder, fmi_version).is_file()
    rebuilt = rezip(folder, tmp_path / "rebuilt_cmake.fmu")
    assert np.array_equal(plant_rows(rebuilt), plant_rows(fmu_path))
