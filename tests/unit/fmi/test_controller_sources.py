"""The controller FMU's sources/, as the plant's: no standard FMI header, a build
description naming the one unit and the flags, and safe to build as they are (no
-fvisibility=hidden, no -ffp-contract=off, gnu mode, -march=native): only the FMI API
exported and the very same outputs, for FMI 2.0 and FMI 3.0.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.fmu import BINARY_DIRS, check_plain_build, has_fma, rezip, unzip

from tdcr_sys import Robot
from tdcr_sys.fmi.build import FMI_HEADER_DIR

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")
from tdcr_sys.fmi.controller import FmuController  # noqa: E402


def test_sources_and_build_description(path, version, tmp_path):
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    sources = ("controller.c", "controller.h", "blocks.c", "blocks.h", "kinematics.c", "model.h")
    for f in (*sources, "fp_exact.h"):
        assert f"sources/{f}" in names
    assert not [n for n in names if re.fullmatch(r"sources/fmi[23]\w*\.h", n)]
    root = ET.fromstring(zipfile.ZipFile(path).read("sources/buildDescription.xml"))
    (config,) = root.iter("BuildConfiguration")
    assert config.get("modelIdentifier") == "tdcr_controller"
    (file_set,) = root.iter("SourceFileSet")
    assert "-ffp-contract=off" in file_set.get("compilerOptions").split()
    assert [f.get("name") for f in file_set.iter("SourceFile")] == [f"fmi{version[0]}.c"]


def _outputs(fmu: Path) -> np.ndarray:
    robot, rng, rows = Robot(), np.random.default_rng(3), []
    with FmuController(fmu) as c:
        for k in range(30):
            psi = np.empty(6)
            psi[0::2] = rng.uniform(0.0 if k % 5 == 0 else 0.1, 1.2, 3)
            psi[1::2] = rng.uniform(-3.0, 3.0, 3)
            p, q = robot.tip(psi) + rng.normal(0, 1, 3), robot.tendon_lengths(psi)
            rows.append(c.outputs(rng.uniform(0, 30), p, psi, q))
    return np.array(rows)


def test_sources_are_safe_to_build_without_the_flags(path, version, tmp_path):
    """-march=native (FMA where the CPU has it), without the FMU's flags: the same bits."""
    flags = ("-march=native",) if has_fma() else ()
    folder = unzip(path, tmp_path / "x")
    so = folder / BINARY_DIRS[version] / "tdcr_controller.so"
    so.unlink()
    src = folder / "sources"
    cmd = ["gcc", "-O2", "-fPIC", "-shared", *flags, "-I", str(src), "-I", str(FMI_HEADER_DIR)]
    cmd += ["-o", str(so), str(src / f"fmi{version[0]}.c"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    check_plain_build(so, version, native=bool(flags))
    assert np.array_equal(_outputs(rezip(folder, tmp_path / "rebuilt.fmu")), _outputs(path))
