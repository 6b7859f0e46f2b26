"""FMUs that are not what they say: broken binaries are FmuErrors, not tracebacks, and
archives too large to unpack are refused before anything is extracted.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile

import pytest
from support.fmu import replaced_member

from tdcr_sys import fmi as tfmi
from tdcr_sys.errors import FmuError
from tdcr_sys.fmi.plant import FmuPlant, fmu_plant_block

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")

BINARY = {
    "2.0": f"binaries/linux64/{tfmi.MODEL_IDENTIFIER}.so",
    "3.0": f"binaries/x86_64-linux/{tfmi.MODEL_IDENTIFIER}.so",
}


@pytest.fixture(scope="module")
def no_fmi_library(tmp_path_factory) -> bytes:
    """A real shared library without any FMI function."""
    folder = tmp_path_factory.mktemp("lib")
    (folder / "x.c").write_text("int tdcr_nothing(void) { return 0; }\n")
    so = folder / "x.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(so), str(folder / "x.c")], check=True)
    return so.read_bytes()


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """The folder where fmpy.extract unzips (tempfile's default): empty afterwards."""
    folder = tmp_path / "scratch"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.mark.parametrize("kind", ["missing", "not ELF", "no FMI functions"])
def test_a_broken_binary_is_an_fmu_error(fmu_path, fmi_version, tmp_path, scratch, kind, request):
    data = {
        "missing": None,
        "not ELF": b"this is not a shared library\n",
        "no FMI functions": request.getfixturevalue("no_fmi_library"),
    }[kind]
    broken = replaced_member(fmu_path, tmp_path / "broken.fmu", BINARY[fmi_version], data)
    for make in (FmuPlant, fmu_plant_block):
        with pytest.raises(FmuError, match="cannot load the FMU's binary") as info:
            make(broken)
        assert info.value.path == str(broken) and info.value.function == "load"
    assert list(scratch.iterdir()) == []  # the extracted files are gone
    report = tfmi.check_fmu(broken)  # the check reports it, as before
    assert not report["ok"]


def _many_members(path, n: int):
    with zipfile.ZipFile(path, "w") as zf:
        for i in range(n):
            zf.writestr(f"resources/{i}.txt", b"")
    return path


def _big_member(path, size: int):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("resources/zeros.bin", "w", force_zip64=True) as f:
            block = bytes(2**20)
            for _ in range(size // 2**20):
                f.write(block)
    return path


def test_archive_limits_are_checked_before_extraction(tmp_path, scratch):
    assert tfmi.MAX_FMU_FILES == 1000 and tfmi.MAX_FMU_BYTES == 64 * 2**20
    many = _many_members(tmp_path / "many.fmu", tfmi.MAX_FMU_FILES + 1)
    big = _big_member(tmp_path / "big.fmu", tfmi.MAX_FMU_BYTES + 2**20)
    assert big.stat().st_size < 2**20  # a small file that unpacks to 65 MiB
    for path, match in ((many, "1001 members.*limited to 1000"), (big, "unpacks to 68157440")):
        for call in (tfmi.check_archive, tfmi.check_fmu, FmuPlant):
            with pytest.raises(FmuError, match=match) as info:
                call(path)
            assert info.value.function == "extract"
    assert list(scratch.iterdir()) == []
    tfmi.check_archive(_many_members(tmp_path / "ok.fmu", tfmi.MAX_FMU_FILES))  # at the limit
    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip archive")
    tfmi.check_archive(junk)  # no zip: for the reader to report


def test_a_broken_binary_leaves_the_working_directory_alone(fmu2_path, tmp_path, monkeypatch):
    """FMPy changes into the binary's folder and stays there when loading fails."""
    import os

    monkeypatch.chdir(tmp_path)
    bad = replaced_member(fmu2_path, tmp_path / "b.fmu", BINARY["2.0"], b"not ELF")
    with pytest.raises(FmuError):
        FmuPlant(bad)
    assert os.getcwd() == str(tmp_path)
