"""The FMU's sources/: no standard FMI header (the importer supplies them), a build
description with the flags, and safe to build as they are: only the FMI API exported and
the very same numbers without -fvisibility=hidden or -ffp-contract=off, also with
-march=native (fused multiply-add), for FMI 2.0 and FMI 3.0.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from support.fmu import BINARY_DIRS, check_plain_build, has_fma, plant_rows, rezip, unzip

from tdcr_sys import fmi as tfmi
from tdcr_sys.fmi.build import FMI_HEADER_DIR

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")


def _build_description(folder: Path) -> ET.Element:
    return ET.parse(folder / "sources" / "buildDescription.xml").getroot()


def _listed_sources(folder: Path) -> list[str]:
    files = _build_description(folder).iter("SourceFile")
    return [f.get("name") for f in files]


def test_sources_hold_no_standard_header(fmu_path):
    """FMI 2.0.5, 2.3 and FMI 3.0.2, 2.5.1.5: the importer supplies fmi*Functions.h & co."""
    import zipfile

    with zipfile.ZipFile(fmu_path) as zf:
        names = zf.namelist()
    assert "sources/model.c" in names and "sources/tdcr_config.h" in names
    assert not [n for n in names if re.fullmatch(r"sources/fmi[23]\w*\.h", n)]


def test_build_description_lists_the_unit_and_the_flags(fmu_path, fmi_version, tmp_path):
    folder = unzip(fmu_path, tmp_path / "x")
    root = _build_description(folder)
    assert root.get("fmiVersion") == "3.0"  # the FMI 3 format, which FMI 2.0.4+ ships too
    (file_set,) = root.iter("SourceFileSet")
    options = file_set.get("compilerOptions").split()
    assert {"-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-fvisibility=hidden"} <= set(options)
    unit = f"fmi{fmi_version[0]}.c"
    assert _listed_sources(folder) == [unit]
    # FMPy reads FMI 2's <SourceFiles> (the same file) and FMI 3's buildDescription.xml
    md = fmpy.read_model_description(str(fmu_path))
    assert [c.sourceFileSets[0].sourceFiles for c in md.buildConfigurations] == [[unit]]


def _plain_build(folder: Path, version: str, *flags: str) -> Path:
    """The binary rebuilt from sources/ with plain flags and the importer's FMI headers."""
    so = folder / BINARY_DIRS[version] / f"{tfmi.MODEL_IDENTIFIER}.so"
    so.unlink()
    src = folder / "sources"
    cmd = ["gcc", "-O2", "-fPIC", "-shared", *flags, "-I", str(src), "-I", str(FMI_HEADER_DIR)]
    cmd += ["-o", str(so)] + [str(src / f) for f in _listed_sources(folder)] + ["-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return so


@pytest.mark.parametrize("flags", [(), ("-march=native",)], ids=["plain", "native"])
def test_sources_are_safe_to_build_without_the_flags(fmu_path, fmi_version, tmp_path, flags):
    """No -fvisibility=hidden, no -ffp-contract=off, gnu mode: the same API, the same numbers."""
    if flags and not has_fma():
        pytest.skip("this CPU has no fused multiply-add: -march=native would prove nothing")
    folder = unzip(fmu_path, tmp_path / "x")
    so = _plain_build(folder, fmi_version, *flags)
    check_plain_build(so, fmi_version, native=bool(flags))
    rebuilt = rezip(folder, tmp_path / "rebuilt.fmu")
    assert np.array_equal(plant_rows(rebuilt), plant_rows(fmu_path))
