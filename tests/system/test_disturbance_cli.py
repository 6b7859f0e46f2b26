"""End-to-end tests of ``tdcr-sys stability --disturbance``: JSON, text, plots, bad input.

The expected drift comes from the integrator in closed form: with c = 0 a
constant disturbance of k mm/s on segment k's tendons shortens them at
k mm/s (the Euler plant, exactly).
"""

import numpy as np
import pytest
from support import stability_cli
from support.cli import run_main

from tdcr_sys.cli import stability_disturbance as ext
from tdcr_sys.stability import disturbance as dist

# the module shares one stability run with the other of --frequency/--disturbance
# (support.stability_cli, made once per worker): both modules on one worker
pytestmark = pytest.mark.xdist_group(stability_cli.SHARED_GROUP)


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    return stability_cli.frequency_and_disturbance_run(tmp_path_factory)


def test_disturbance_json_text_and_plots(shared):
    # --disturbance --dist-dt 0.01 --dist-compensation 0 --dist-cases constant
    # --dist-duration 3 --figure-format png,svg, beside --frequency in one run
    rc, data, tmp_path, err = shared
    assert rc == 0, err
    d = data["studies"]["disturbance"]
    assert d["bibo_stable_to_q"] is False and d["compensations"] == [0.0]
    (run,) = d["runs"]
    assert run["case"] == "constant" and run["duration_s"] == pytest.approx(3.0)
    assert np.allclose(run["drift_rate_sim_mm_s"], [1.0, 2.0, 3.0], rtol=1e-9)
    assert np.allclose(run["peak_drift_sim_mm"], [3.0, 6.0, 9.0], rtol=1e-9)
    for name in ("stability_disturbance_gains", "stability_disturbance_runs"):
        png, svg = tmp_path / f"{name}.png", tmp_path / f"{name}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in svg.read_bytes()[:1000]
        assert {str(png), str(svg)} <= set(data["plots"])


@pytest.mark.parametrize(
    "args, says",
    [
        (["--dist-compensation", "1.5"], "--dist-compensation must be in [0, 1]"),
        (["--dist-dt", "0"], "--dist-dt must be > 0"),
        (["--dist-dt", "2"], "--dist-dt must be in [1e-05, 1] s"),
        (["--dist-dt", "1e-5"], "loop steps"),
        (["--dist-duration", "-1"], "--dist-duration must be in"),
    ],
)
def test_bad_disturbance_options_exit_2_with_one_line_before_running(
    args, says, capsys, monkeypatch
):
    def _ran(*a, **k):
        raise AssertionError("the analysis ran before the options were checked")

    monkeypatch.setattr("tdcr_sys.stability.analyze", _ran)
    rc, out, err = run_main(["stability", "--disturbance", *args, "--json"])
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], err
    assert out == ""


def test_help_names_the_options_and_the_cases_match_the_library(capsys):
    rc, out, _ = run_main(["stability", "--help"])
    assert rc == 0
    for opt in ("--disturbance", "--dist-compensation", "--dist-scenario", "--dist-dt"):
        assert opt in out
    assert ext.CASES == tuple(dist.CASES)
