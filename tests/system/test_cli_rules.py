"""The command line's common rules: one overwrite rule, no empty output name, negative
numbers as values, and error lines that name what is wrong (found by fuzzing)."""

import os

import pytest


def _one_error_line(proc):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


# ------------------------------------------------------------- empty names

EMPTY_OUT = [
    ("fmu", "build", "--out", ""),
    ("fmu", "build", "--model", "controller", "--out", ""),
    ("fmu", "build-ssp", "--out", ""),
    ("fmu", "build-ssp", "--plant-fmu", ""),
    ("fmu", "check", ""),
    ("diagram", "--out", ""),
    ("stability", "--plot", ""),
    ("study", "run", "study.toml", "--out", ""),
    ("study", "report", ""),
]


@pytest.mark.parametrize("args", EMPTY_OUT, ids=[" ".join(a) for a in EMPTY_OUT])
def test_an_empty_output_name_is_an_error_that_writes_nothing(tmp_path, monkeypatch, cli, args):
    """`fmu build --out ''` wrote ./tdcr_plant.fmu, `diagram --out ''` 12 files into the
    current folder, `stability --plot ''` nothing with exit 0."""
    monkeypatch.chdir(tmp_path)
    line = _one_error_line(cli(*args, timeout=120))
    assert "must be a file or folder name, got ''" in line
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------- negative numbers


@pytest.mark.parametrize(
    "args, says",
    [
        (["simulate", "--kp", "-1e-3"], "--kp: must be >= 0, got '-1e-3'"),
        (["simulate", "--omega-max", "-5E1"], "--omega-max: must be > 0, got '-5E1'"),
        (["simulate", "--kp", "-inf"], "--kp: must be finite"),
        (["stability", "--target", "-5e1", "0", "300"], "(-50, 0, 300) mm is unreachable"),
        (["stability", "--kp", "-1e-3"], "--kp must be in (0, 1e+06]"),
    ],
)
def test_negative_numbers_in_scientific_notation_are_values(cli, args, says):
    """argparse took -1e-3 for an option: "expected one argument"."""
    line = _one_error_line(cli(*args, timeout=120))
    assert says in line and "expected one argument" not in line, line


def test_a_negative_start_angle_in_scientific_notation_runs(cli):
    proc = cli(
        "simulate",
        "--psi-s",
        "0.1",
        "-1e-3",
        "0",
        "0",
        "0",
        "0",
        "--duration",
        "0.002",
        "--no-companion",
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr


# -------------------------------------------------------------- messages


def test_a_point_exactly_200_mm_away_is_200_mm_away(cli):
    line = _one_error_line(cli("stability", "--target", "200", "0", "0", timeout=120))
    assert "it is 200.000 mm from the base" in line and "more than" not in line, line


def test_the_step_limit_counts_every_step(cli):
    """40,000,001 steps were "4e+07" (which reads as the limit itself), and the advice ran
    on without a separator ("at this dt) use ...")."""
    line = _one_error_line(cli("simulate", "--duration", "40000.001", timeout=120))
    assert "= 40,000,001 steps; at most 40,000,000" in line, line
    assert "at this dt): use a larger dt" in line, line


def test_a_study_file_that_is_a_folder_says_so(tmp_path, cli):
    line = _one_error_line(cli("study", "run", str(tmp_path), "--out", str(tmp_path / "o")))
    assert "is not a file (a folder?)" in line and "does not exist" not in line, line


@pytest.mark.parametrize(
    "rows",
    [
        "0,50,0,90\n1e-310,50,1,90\n",  # SciPy's "dydx must contain only finite values"
        "0,50,0,90\n1,1e308,0,90\n2,50,0,90\n",
    ],
)
@pytest.mark.parametrize("command", ["simulate", "fmu build"])
def test_waypoints_too_close_or_too_far_are_one_line(tmp_path, cli, rows, command):
    path = tmp_path / "wp.csv"
    path.write_text("t,x,y,z\n" + rows)
    args = ["simulate", "--no-companion"] if command == "simulate" else ["fmu", "build"]
    if command != "simulate":
        args += ["--model", "controller", "--out", str(tmp_path / "c.fmu")]
    line = _one_error_line(cli(*args, "--trajectory", str(path), timeout=120))
    assert "waypoint rows 1 and 2" in line and "'wp.csv'" in line, line


def test_a_nan_waypoint_names_its_row(tmp_path, cli):
    path = tmp_path / "wp.csv"
    path.write_text("t,x,y,z\n0,50,0,90\n1,50,0,90\n2,nan,0,90\n")
    line = _one_error_line(cli("simulate", "--trajectory", str(path), timeout=120))
    assert "waypoint row 3 is not finite" in line and "(nan, 0.0, 90.0)" in line, line


@pytest.mark.parametrize("damping", ["1e-200", "1e-308", "1e-160"])
def test_a_damping_that_underflows_is_refused(cli, damping):
    """1e-200 gave a ZeroDivisionError traceback, 1e-160 a misleading "non-finite value"."""
    line = _one_error_line(cli("simulate", "--damping", damping, "--duration", "0.01"))
    assert "damping must be 0 (no damping) or >= 1e-100 mm" in line, line


def test_robots_too_large_for_a_float_are_refused():
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.simulate import simulate

    with pytest.raises(ParameterError, match="segment_lengths"):
        simulate("circle", duration=0.01, segment_lengths=[1e300] * 3)


# --------------------------------------------------------- overwrite rule


def test_stability_plot_refuses_old_figures_without_force(tmp_path, cli):
    out = tmp_path / "plots"
    out.mkdir()
    (out / "stability_point.png").write_bytes(b"mine")
    (out / "notes.png").write_bytes(b"not ours")
    line = _one_error_line(cli("stability", "--plot", str(out), "--dpi", "50", timeout=300))
    assert "stability_point.png" in line and "--force" in line and "notes.png" not in line
    assert (out / "stability_point.png").read_bytes() == b"mine"
    # another format is no overwrite
    assert cli("stability", "--plot", str(out), "--figure-format", "svg").returncode == 0
    proc = cli("stability", "--plot", str(out), "--dpi", "50", "--force", timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "stability_point.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "notes.png").read_bytes() == b"not ours"


def test_every_stability_figure_name_is_under_the_rule(tmp_path, cli):
    """The up-front check knows the names' beginnings only: every analysis's figures
    must begin so (else an old one would be overwritten without --force)."""
    from tdcr_sys.cli.stability import FIGURE_PREFIXES

    out = tmp_path / "plots"
    args = ["stability", "--dt", "0.001", "--plot", str(out), "--dpi", "50", "--study", "gains"]
    args += ["--sweep-points", "3", "--frequency", "--disturbance", "--dist-cases", "constant"]
    args += ["--dist-duration", "1", "--robustness", "tau", "--linearity", "tip"]
    proc = cli(*args, timeout=600)
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert len(names) > 8
    assert [n for n in names if not n.startswith(FIGURE_PREFIXES)] == []


def test_diagram_refuses_to_change_files_without_force(tmp_path, cli):
    out = tmp_path / "d"
    assert cli("diagram", "--out", str(out)).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # the same bytes again are no overwrite
    assert cli("diagram", "--out", str(out)).returncode == 0
    (out / "plant.dot").write_text("// edited by hand\n")
    line = _one_error_line(cli("diagram", "--out", str(out)))
    assert "plant.dot" in line and "--force" in line
    assert (out / "plant.dot").read_text() == "// edited by hand\n"
    assert cli("diagram", "--out", str(out), "--force").returncode == 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # and --check still reads the folder only
    assert cli("diagram", "--out", str(out), "--check").returncode == 0


@pytest.mark.parametrize(
    "args, name",
    [
        (["fmu", "build"], "p.fmu"),
        (["fmu", "build", "--model", "controller"], "c.fmu"),
        (["fmu", "build-ssp"], "loop.ssp"),
    ],
)
def test_fmu_builds_refuse_an_existing_file_without_force(tmp_path, cli, args, name):
    target = tmp_path / name
    target.write_bytes(b"mine")
    line = _one_error_line(cli(*args, "--out", str(target), timeout=300))
    assert str(target) in line and "--force" in line
    assert target.read_bytes() == b"mine"
    proc = cli(*args, "--out", str(target), "--force", timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert target.read_bytes()[:2] == b"PK"


def test_the_default_fmu_build_refuses_too(tmp_path, monkeypatch, cli):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "tdcr_plant.fmu").write_bytes(b"mine")
    line = _one_error_line(cli("fmu", "build"))
    assert "tdcr_plant.fmu" in line and "--force" in line
