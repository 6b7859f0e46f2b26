"""The C sources: found by the package, all of them carried by a wheel."""

import ast
import fnmatch
from pathlib import Path

import pytest

from tdcr_sys import csources
from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot

ROOT = Path(__file__).resolve().parents[2]


def _wheel_patterns() -> dict:
    """setup.py's package_data, read without running it."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "package_data":
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no package_data")


def test_a_checkout_finds_its_fmu_folder():
    assert csources.SOURCE_DIR == ROOT / "fmu"
    assert (csources.SOURCE_DIR / "model.c").is_file()


def test_every_c_source_is_carried_by_the_wheel():
    patterns = _wheel_patterns()
    where = {"tdcr_sys._csrc": ROOT / "fmu", "tdcr_sys._csrc.include": ROOT / "fmu" / "include"}
    missing = []
    for path in (ROOT / "fmu").rglob("*"):
        if not path.is_file():
            continue
        folder = "tdcr_sys._csrc.include" if path.parent.name == "include" else "tdcr_sys._csrc"
        rel = str(path.relative_to(where[folder]))
        if not any(fnmatch.fnmatch(rel, pat) for pat in patterns[folder]):
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, f"files of fmu/ a wheel would leave out: {missing}"


def test_a_layout_the_c_code_is_not_sized_for_is_refused_by_name():
    assert csources.check_layout(None) == Robot()
    with pytest.raises(ParameterError, match="3 segments of 3 tendons; this robot has 4 of 3"):
        csources.check_layout(Robot(segment_lengths=[40.0] * 4), needs="the FMU")
    with pytest.raises(ParameterError, match="engine='fast' runs any layout"):
        csources.check_layout(Robot(segment_lengths=[40.0] * 4), needs="engine='compiled'")
