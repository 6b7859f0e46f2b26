"""End-to-end tests of ``tdcr-sys stability --frequency``: JSON, text, plots, bad options.

The numbers are checked against the closed forms of the ``v_cmd`` cut of
the 1 ms loop (``L = Kp dt/(z - 1) I``): gain margin ``2/(Kp dt)`` at the
Nyquist frequency and ``||S||inf = 2/(2 - Kp dt)``.
"""

import math

import pytest
from support import stability_cli
from support.cli import run_main

from tdcr_sys.cli.stability_frequency import CUT_NAMES
from tdcr_sys.stability.frequency import CUTS

# the module shares one stability run with the other of --frequency/--disturbance
# (support.stability_cli, made once per worker): both modules on one worker
pytestmark = pytest.mark.xdist_group(stability_cli.SHARED_GROUP)

KP, DT = 30.0, stability_cli.FREQUENCY_DT


def test_help_names_the_library_cuts():
    assert CUT_NAMES == CUTS


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    return stability_cli.frequency_and_disturbance_run(tmp_path_factory)


def test_json_plots_and_text(shared):
    rc, data, folder, err = shared
    assert rc == 0, err
    fa = data["studies"]["frequency"]
    assert sorted(fa["cuts"]) == ["disturbance", "v_cmd"]
    v = fa["cuts"]["v_cmd"]
    a = KP * DT
    for ch in v["loop_at_a_time"]:
        assert ch["gain_margin"] == pytest.approx(2 / a, rel=1e-6)
        assert ch["phase_crossover_rad_s"] == pytest.approx(math.pi / DT, rel=1e-9)
    assert v["simultaneous"]["S_inf"] == pytest.approx(2 / (2 - a), rel=1e-6)
    assert v["simultaneous"]["delay_margin_samples"] == pytest.approx(51.858, abs=1e-2)
    dist = fa["cuts"]["disturbance"]
    assert dist["common_mode"]["integrator_poles"] == 3
    # the cut's common mode is the disturbance model's: 1 - c per segment, c = 0 here
    for row in dist["common_mode"]["per_frequency"]:
        assert row["per_segment"] == pytest.approx([1.0] * 3, rel=1e-6)
    names = {p.split("/")[-1] for p in data["plots"]}
    # every plot in each format of --figure-format png,svg
    for stem in (
        "frequency_v_cmd_sigma",
        "frequency_v_cmd_bode",
        "frequency_v_cmd_nyquist",
        "frequency_disturbance",
    ):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
        assert (folder / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (folder / f"{stem}.svg").read_bytes()[:1000]


def test_text_says_what_each_number_is(capsys):
    argv = ["stability", *stability_cli.START, "--frequency", "--cut", "v_cmd"]
    rc, out, err = run_main(argv)
    assert rc == 0, err
    for text in (
        "frequency analysis (continuous loop",
        "loop-at-a-time",
        "||S||inf",
        "min sigma(I + L)",
        "disk margin",
        "one delay in every channel",
        "analytic (L = Kp/s I)",
    ):
        assert text in out


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--cut", "plant"], "--cut"),
        (["--frequency", "--frequency-compensation", "1.5"], "--frequency-compensation"),
        (["--cut", "motor", "--frequency-compensation", "0.5"], "--frequency-compensation"),
        (["--frequency-compensation", "0.5"], "--frequency-compensation"),
    ],
)
def test_bad_options_exit_2_before_running(args, says, capsys):
    rc, out, err = run_main(["stability", *args])
    assert rc == 2
    assert says in err and len(err.strip().splitlines()) == 1
    assert out == ""
