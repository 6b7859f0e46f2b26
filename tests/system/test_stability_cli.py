"""End-to-end tests of ``tdcr-sys stability``: JSON, the table, exit statuses, plots.

Exit status 0 = analysed, 1 = no clean equilibrium, 2 = bad input with one
line on stderr.  Expected eigenvalues as in the unit tests (closed form at
FK(psi0), the values measured at the circle's start point).
"""

import json

import numpy as np
import pytest
from support.cli import run_main
from support.stability_reference import CIRCLE_START, NULL_AT_CIRCLE_START, PSI0_A, ROBOT

from tdcr_sys import stability as st


def test_cli_json_has_the_documented_keys(capsys):
    rc, out, err = run_main(["stability", "--json"])
    assert rc == 0, err
    data = json.loads(out)
    for key in ("eigenvalues", "operating_point", "stable"):
        assert key in data
    assert data["stable"] is True
    assert len(data["eigenvalues"]) == 9 and all(len(z) == 2 for z in data["eigenvalues"])
    assert len(data["operating_point"]["psi"]) == 6 and len(data["operating_point"]["p"]) == 3
    assert np.allclose(data["operating_point"]["p"], CIRCLE_START, atol=1e-9)
    re = np.sort([z[0] for z in data["eigenvalues"]])
    assert np.allclose(re, np.sort(np.r_[[-30.0] * 3, NULL_AT_CIRCLE_START, [0.0] * 3]), atol=1e-3)


def test_cli_psi0_sets_the_target_and_dt_gives_discrete_eigenvalues(capsys):
    argv = ["stability", "--psi0", *map(str, PSI0_A), "--kp", "20", "--k0", "2", "--json"]
    rc, out, err = run_main(argv + ["--dt", "0.002"])
    assert rc == 0, err
    data = json.loads(out)
    assert np.allclose(data["operating_point"]["p"], ROBOT.tip(PSI0_A), atol=1e-9)
    assert data["time_domain"] == "discrete"
    z = np.sort([v[0] for v in data["eigenvalues"]])
    assert np.allclose(
        z, np.sort([1 - 20 * 0.002] * 3 + [1 - 2 * 0.002] * 3 + [1.0] * 3), atol=1e-6
    )


def test_cli_table_for_people(capsys):
    rc, out, err = run_main(["stability", "--target", "50", "0", "90"])
    assert rc == 0, err
    for text in ("eigenvalue", "task", "null", "common", "ranks", "margin", "verdict: STABLE"):
        assert text in out


def test_cli_no_clean_equilibrium_says_so(capsys):
    rc, out, err = run_main(["stability", "--target", "30", "0", "135", "--json"])
    assert rc == 1
    data = json.loads(out)
    assert data["equilibrium_found"] is False and data["stable"] is False
    assert data["eigenvalues"] == [] and "theta_3" in data["verdict"]


@pytest.mark.parametrize(
    "args",
    [
        ["--kp", "nan"],
        ["--kp", "-1"],
        ["--k0", "inf"],
        ["--dt", "-0.001"],
        ["--psi0", "0.1", "0.2", "0.3", "0.4", "0.5"],
        ["--psi0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"],
        ["--psi0", "0.1", "nan", "0.3", "0.4", "0.5", "0.6"],
        ["--target", "200", "0", "0"],
        ["--target", "10", "inf", "90"],
        ["--kp", "abc"],
    ],
)
def test_cli_bad_input_exits_2_with_one_line(args, capsys):
    rc, out, err = run_main(["stability", *args, "--json"])
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "error" in lines[0] and "Traceback" not in err


def test_cli_as_a_program(run_cli):
    bad = run_cli("stability", "--kp", "-1")
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "kp" in bad.stderr


def test_cli_studies_write_plots(tmp_path, capsys):
    argv = [
        "stability",
        "--dt",
        "0.001",
        "--study",
        "gains",
        "--sweep-points",
        "5",
        "--plot",
        str(tmp_path / "plots"),
        "--dpi",
        "50",
        "--json",
    ]
    rc, out, err = run_main(argv)
    assert rc == 0, err
    data = json.loads(out)
    assert data["studies"]["gains"]["kp_boundary_dt"] == pytest.approx(2.0, rel=0.01)
    for name in ("stability_point.png", "stability_gains.png"):
        png = tmp_path / "plots" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ss = st.saturation_study(
        st.find_equilibrium(psi0=PSI0_A), 1e-3, factors=(0.5, 2.0), duration=0.2, from_home=False
    )
    (png,) = ss.save(tmp_path / "sat", dpi=50)
    assert png.name == "stability_saturation.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args, says",
    [
        (["--k0", "1e308"], "--k0 must be in [0, 1000] 1/s"),
        (["--kp", "1e308"], "--kp must be in (0, 1e+06] 1/s"),
        (["--sweep-points", "1000000000"], "--sweep-points must be in [3, 1000]"),
        (["--path-points", "1000000000"], "--path-points must be in [1, 1000]"),
        (["--dt", "1e300"], "--dt must be 0 (continuous) or in [1e-05, 1] s"),
        (["--dt", "2"], "--dt must be 0 (continuous) or in [1e-05, 1] s"),
        (["--dt", "1e-9"], "--dt must be 0 (continuous) or in [1e-05, 1] s"),
        (["--target", "1e308", "0", "90"], "is unreachable: it is 1e+308 mm"),
        (["--t-max", "1e300"], "--t-max must be in (0, 6666.67] s"),
        (["--psi0", "1e308", "0", "0", "0", "0", "0"], "--psi0[0] must be in [-6.28319"),
        (["--start", "0", "0", "0", "0", "0", "1e308"], "--start[5] must be in [-6.28319"),
        (["--dt", "1e-5", "--study", "saturation"], "would simulate 2000000 loop steps"),
    ],
)
def test_cli_out_of_range_values_exit_2_with_one_line_before_running(cli, args, says):
    # One stderr line, no numpy warning, no traceback, and refused before
    # the equilibrium search (a few seconds at most).
    res = cli("stability", *args, "--json")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("tdcr-sys: error: ") and says in lines[0]
    assert "Warning" not in res.stderr and "Traceback" not in res.stderr
    assert res.stdout == ""


def test_cli_help_states_every_limit(capsys):
    rc, out, _ = run_main(["stability", "--help"])
    assert rc == 0
    text = " ".join(out.split())
    for limit in (
        "Kp, 1/s, in (0, 1e+06]",
        "k0, 1/s, in [0, 1000]",
        "sample time, s, in [1e-05, 1]",
        "at most 1e+06 Euler steps",
        "up to 6667 s at the default gains",
        "at most 1e+06 simulated steps",
        "--dt >= 2e-05 s",
        "points per gain sweep, 3 to 1000",
        "points per path, 1 to 1000",
        "angles within +-6.283 rad",
        "within the reach (150 mm",
        "lambda, mm (>= 0",
    ):
        assert limit in text, limit
