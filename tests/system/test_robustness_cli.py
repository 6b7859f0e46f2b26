"""End to end: ``tdcr-sys stability --robustness`` and ``--linearity``.

The JSON carries what the library computes (a range and its
confirmation run, the 1 %/5 % offsets), the figures are written,
and a bad name exits with status 2 before any analysis runs.
"""

import json

import pytest
from support import stability_cli
from support.cli import run_main


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robustness")
    argv = ["stability", *stability_cli.START, "--robustness", "tau", "--linearity", "tip"]
    rc, out, err = run_main(argv + ["--json", "--plot", str(folder), "--dpi", "60"])
    assert rc == 0, err
    return rc, json.loads(out), folder


def test_json_has_the_ranges_and_the_runs(run):
    rc, data, _ = run
    assert rc == 0
    tau = data["studies"]["robustness"]["ranges"]["tau"]
    # the continuous loop with a lag, tau s^2 + s + Kp, is stable for every tau: the
    # range is open at the search's end, and the run there decays as predicted
    assert tau["lower"] == 0.0 and tau["upper"] == 10.0 and tau["upper_open"] is True
    assert tau["confirmed"] is True and len(tau["runs"]) == 1
    assert tau["runs"][0]["stable_in_simulation"] is True
    tip = data["studies"]["linearity"]["ranges"]["tip"]
    assert 0.4 < tip["limits"]["1%"] < 0.8 < 1.6 < tip["limits"]["5%"] < 3.2
    assert tip["open"] == {"1%": False, "5%": False}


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
    rc, out, err = run_main(["stability", *args])
    assert rc == 2 and out == ""
    assert option in err and "must be one of" in err
