"""check_fmu: a failed check is a report, not a crash; the FMU's initial state is checked."""

from __future__ import annotations

import os
import re
import shutil

import pytest
from support.fmu import edited_fmu, replaced_member

from tdcr_sys import fmi as tfmi
from tdcr_sys.errors import FmuError
from tdcr_sys.fmi.plant import FmuPlant

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

fmpy = pytest.importorskip("fmpy")


def test_check_fmu_passes_the_built_fmu(fmu_path):
    report = tfmi.check_fmu(fmu_path)
    assert report["ok"] and report["problems"] == []
    assert set(report["modes"]) == {"ModelExchange", "CoSimulation"}
    # the same floating-point operations as the Python plant stepped the same way: 0, not
    # the 1.5e-11 of a comparison with the exact q0 + t q_dot (the FMU sums its steps)
    assert all(m["max_error"] == 0.0 and m["steps"] == 200 for m in report["modes"].values())


def test_files_that_are_no_plant_fmu_are_clear_errors(fmu_path, tmp_path, capsys):
    from tdcr_sys.cli import main

    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip archive")
    report = tfmi.check_fmu(junk)
    assert not report["ok"] and "zip" in report["problems"][0]
    assert main(["fmu", "check", str(junk)]) == 1  # a failed check, no traceback
    assert "zip" in capsys.readouterr().out
    with pytest.raises(FmuError, match="not a readable FMU"):
        FmuPlant(junk)
    # an FMU without the plant parameter d: the missing name, not KeyError('d')
    foreign = edited_fmu(
        fmu_path, tmp_path / "foreign.fmu", lambda x: x.replace('name="d"', 'name="radius"')
    )
    with pytest.raises(FmuError, match=r"lacks the plant variables \['d'\]"):
        FmuPlant(foreign)
    report = tfmi.check_fmu(foreign)
    assert not report["ok"]
    assert any("lacks the plant parameters ['d']" in p for p in report["problems"])


def test_check_fmu_checks_the_initial_state(fmu_path, tmp_path):
    """An FMU that does not start at the tendon map of its psi_s start values fails."""
    # modelDescription.xml says psi_s[0] = 0.5; the binary still starts straight
    lying = edited_fmu(
        fmu_path,
        tmp_path / "lying.fmu",
        lambda x: re.sub(r'(name="psi_s\[0\]".*?start=")0\.0"', r'\g<1>0.5"', x, flags=re.S),
    )
    md = fmpy.read_model_description(str(lying))
    assert {v.name: v.start for v in md.modelVariables}["psi_s[0]"] == "0.5"
    report = tfmi.check_fmu(lying)
    assert not report["ok"]
    assert all(m["max_error"] > 1.0 for m in report["modes"].values()), report


def test_check_fmu_of_a_missing_file_raises(tmp_path):
    with pytest.raises(FileNotFoundError, match="no FMU file"):
        tfmi.check_fmu(tmp_path / "missing.fmu")


def test_a_failing_check_leaves_no_extracted_copy_and_no_changed_folder(
    fmu_path, tmp_path, monkeypatch
):
    """A broken binary fails both modes with the loader's complaint, not a FileNotFoundError
    for the FMU (FMPy stayed in the binary's folder after the failed load, and the relative
    path then led nowhere), and no extraction folder stays behind."""
    import tempfile
    import zipfile

    with zipfile.ZipFile(fmu_path) as zf:
        binary = next(n for n in zf.namelist() if n.endswith(".so"))
    broken = replaced_member(fmu_path, tmp_path / "broken.fmu", binary, b"\x7fELF not a library")
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    monkeypatch.chdir(tmp_path)
    report = tfmi.check_fmu("broken.fmu")
    assert not report["ok"]
    for mode in ("ModelExchange", "CoSimulation"):
        error = report["modes"][mode]["error"]
        assert "FileNotFoundError" not in error and "shared library" in error, error
    assert os.getcwd() == str(tmp_path)
    assert list(scratch.iterdir()) == []
    assert broken.exists()
