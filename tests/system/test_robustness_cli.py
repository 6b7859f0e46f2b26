"""End to end: ``tdcr-sys stability --robustness`` and ``--linearity``.

The JSON carries what the library computes (ends found by bisection and
confirmed by simulation, the 1 %/5 % offsets), the figures are written,
and a bad name exits with status 2 before any analysis runs.
"""

import io
import json
import math
from contextlib import redirect_stdout

import pytest

from tdcr_sys.cli import main


def call_main(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse syntax errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robustness")
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(
            ["stability", "--robustness", "hole_angle", "--linearity", "null", "--json"]
            + ["--plot", str(folder)]
        )
    return rc, json.loads(buf.getvalue()), folder


def test_json_has_the_ranges_and_the_runs(run):
    rc, data, _ = run
    assert rc == 0
    hole = data["studies"]["robustness"]["ranges"]["hole_angle"]
    assert -math.pi / 2 < hole["lower"] < -1.3 and 1.3 < hole["upper"] < math.pi / 2
    assert hole["confirmed"] is True and len(hole["runs"]) == 4
    assert {r["stable_in_simulation"] for r in hole["runs"]} == {True, False}
    null = data["studies"]["linearity"]["ranges"]["null"]
    assert 0 < null["limits"]["1%"] < null["limits"]["5%"]
    assert null["open"] == {"1%": False, "5%": False}


def test_figures_are_written(run):
    _, data, folder = run
    names = {p.rsplit("/", 1)[-1] for p in data["plots"]}
    for stem in ("robustness_ranges", "robustness_runs", "agreement"):
        assert any(n.startswith(stem + ".") for n in names), names
    for p in data["plots"]:
        assert (folder / p.rsplit("/", 1)[-1]).stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, option",
    [
        (["--robustness", "d,radius"], "--robustness"),
        (["--linearity", "tilt"], "--linearity"),
    ],
)
def test_bad_names_exit_2_naming_the_option(args, option, capsys):
    rc, out, err = call_main(["stability", *args], capsys)
    assert rc == 2 and out == ""
    assert option in err and "must be one of" in err
