"""``tdcr-sys fmu build`` and ``tdcr-sys fmu check`` end to end, FMI 2.0 and FMI 3.0."""

from __future__ import annotations

import json
import shutil
import zipfile

import pytest

from tdcr_sys.cli import main

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the FMU")

TOL = 1e-9  # mm (and rad for psi): FMU vs Python to round-off


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_cli_build_and_check(tmp_path, capsys, version):
    out = tmp_path / "cli" / "plant.fmu"
    assert main(["fmu", "build", "--out", str(out), "--fmi-version", version]) == 0
    assert out.is_file() and str(out) in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert f'fmiVersion="{version}"' in zf.read("modelDescription.xml").decode()
    assert main(["fmu", "check", str(out)]) == 0
    text = capsys.readouterr().out
    assert "OK" in text and "ModelExchange: ok" in text and "CoSimulation: ok" in text
    assert main(["fmu", "check", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["problems"] == []
    assert set(report["modes"]) == {"ModelExchange", "CoSimulation"}
    assert all(m["max_error"] <= TOL for m in report["modes"].values())


def test_cli_build_default_version_is_fmi2(tmp_path, capsys):
    out = tmp_path / "plant.fmu"
    assert main(["fmu", "build", "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert 'fmiVersion="2.0"' in zf.read("modelDescription.xml").decode()


def test_cli_errors(tmp_path, capsys):
    assert main(["fmu", "check", str(tmp_path / "missing.fmu")]) == 2
    assert main(["fmu", "build", "--out", str(tmp_path / "x.txt")]) == 2
    assert "error" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:  # argparse: a choice outside 2.0, 3.0
        main(["fmu", "build", "--out", str(tmp_path / "x.fmu"), "--fmi-version", "1.0"])
    assert info.value.code == 2 and "--fmi-version" in capsys.readouterr().err
    assert not (tmp_path / "x.fmu").exists()


def test_cli_broken_fmu_binary_is_one_line_exit_2(tmp_path, capsys):
    """simulate --plant fmu with an FMU whose binary is not loadable: exit 2, one stderr line."""
    from support.fmu import replaced_member

    from tdcr_sys.fmi import build_fmu

    fmu = build_fmu(tmp_path / "plant.fmu")
    broken = replaced_member(fmu, tmp_path / "broken.fmu", "binaries/linux64/tdcr_plant.so", b"x")
    args = ["simulate", "--duration", "0.1", "--no-companion", "--out", str(tmp_path / "run")]
    assert main(args + ["--plant", "fmu", "--fmu", str(broken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot load the FMU's binary" in err[0], err
    assert "Traceback" not in err[0]


def test_cli_check_refuses_an_archive_too_large_to_unpack(tmp_path, capsys):
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("resources/zeros.bin", "w", force_zip64=True) as f:
            for _ in range(65):
                f.write(bytes(2**20))
    assert main(["fmu", "check", str(bomb)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "limited to 67108864 bytes" in err[0], err


def test_cli_fmu_help_warns_that_fmus_run_native_code(capsys):
    for argv in (["fmu", "--help"], ["fmu", "check", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        text = " ".join(capsys.readouterr().out.split())
        assert "run its native code" in text and "FMUs you trust" in text
