"""The command line's results, files and figures are those of the recorded set.

``tests/data/golden_outputs.json`` holds the hashes (and the printed text)
of :data:`support.golden.COMMANDS` as the code gave them when they were
recorded; a refactoring keeps every one.  A deliberate change re-records
the file in the commit that makes it (``python tests/support/golden.py
--write``).
"""

import json

import matplotlib
import pytest
from support import golden

pytestmark = pytest.mark.xdist_group("golden")


@pytest.fixture(scope="module")
def recorded():
    return json.loads(golden.DATA.read_text())


@pytest.fixture(scope="module")
def today(tmp_path_factory):
    return golden.record(tmp_path_factory.mktemp("golden"))


def test_the_record_covers_every_command(recorded):
    assert set(recorded["outputs"]) == set(golden.COMMANDS) | set(golden.FOLLOW_UPS)


@pytest.mark.parametrize("name", sorted(set(golden.COMMANDS) | set(golden.FOLLOW_UPS)))
def test_outputs_are_the_recorded_ones(recorded, today, name):
    want, got = recorded["outputs"][name], today["outputs"][name]
    assert got["exit"] == want["exit"]
    assert got["stderr_lines"] == want["stderr_lines"]
    if name in golden.NOISY:
        assert golden.same_text(want["stdout"], got["stdout"]) == []
    else:
        assert got["stdout"] == want["stdout"]
    figures = (".png", ".pdf", ".svg")
    same_renderer = recorded["matplotlib"] == matplotlib.__version__
    assert sorted(got["files"]) == sorted(want["files"])
    for key, digest in want["files"].items():
        if key.endswith(figures) and not same_renderer:
            continue  # another Matplotlib draws other bytes; the data files still count
        assert got["files"][key] == digest, key


def test_noisy_text_is_compared_beyond_round_off():
    a = ["  1  0.97-2.03671e-11j   0.970000  task", "|e| = 6.5e-14 mm"]
    assert (
        golden.same_text(a, ["  1  0.97                0.970000  task", "|e| = 6.9e-14 mm"]) == []
    )
    assert golden.same_text(a, [a[0], "|e| = 6.5e-3 mm"]) != []
    assert golden.same_text(a, ["  1  0.98   0.970000  task", a[1]]) != []
    # round-off of an exact 0 at any size below 1e-6; a real number still counts
    assert golden.same_text(["coupling 4.6e-08"], ["coupling 3.7e-08"]) == []
    assert golden.same_text(["drift 4.775 mm"], ["drift 4.776 mm"]) != []
