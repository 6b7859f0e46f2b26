"""tdcr-sys simulate and scenarios with the orientation tasks: --task, --ko, the orientation
scenarios, CSV trajectories with direction or quaternion columns, and the errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tdcr_sys.simulate import simulate


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def test_simulate_pointing_circle_writes_results_figures_and_the_target(cli, tmp_path):
    out = tmp_path / "pc"
    res = cli(
        "simulate",
        "--scenario",
        "pointing-circle",
        "--task",
        "pointing",
        "--duration",
        "4",
        "--ko",
        "20",
        "--no-companion",
        "--dpi",
        "50",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    assert "task pointing" in res.stdout and "orientation_settling_time_s" in res.stdout
    summary = _summary(out)
    params = summary["params"]
    assert params["pointing_target_mm"] == [0.0, 0.0, 250.0]
    assert params["task"] == "pointing" and params["ko"] == 20.0
    # the same run through the API (the CLI adds nothing of its own)
    ref = simulate("pointing-circle", task="pointing", duration=4.0, ko=20.0)
    for key in ("settling_time_s", "orientation_settling_time_s", "max_orientation_error_deg"):
        assert summary[key] == ref.metrics[key]
    assert summary["orientation_settling_time_s"] < 3.0
    assert summary["max_orientation_error_after_settling_deg"] < 1.0
    figures = sorted(p.name for p in out.glob("*.png"))
    assert "pointing-circle_figure.png" in figures and len(figures) >= 4


@pytest.mark.parametrize(
    "columns, rows, task",
    [
        ("dx,dy,dz", [(0.0, 0.0, 1.0), (0.1, 0.0, 1.0), (0.1, 0.1, 1.0)], "pointing"),
        ("qw,qx,qy,qz", [(1.0, 0.0, 0.0, 0.0), (1.0, 0.05, 0, 0), (1.0, 0.05, 0.05, 0)], "pose"),
    ],
)
def test_a_csv_trajectory_with_an_orientation(cli, tmp_path, columns, rows, task):
    path = tmp_path / "tilt.csv"
    points = [(0.0, 40.0, 0.0, 120.0), (0.5, 40.0, 10.0, 118.0), (1.0, 35.0, 20.0, 115.0)]
    lines = [f"t,x,y,z,{columns}"] + [",".join(map(str, p + o)) for p, o in zip(points, rows)]
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "run"
    args = ["simulate", "--trajectory", str(path), "--task", task, "--no-companion"]
    res = cli(*args, "--no-figures", "--out", str(out))
    assert res.returncode == 0, res.stderr
    summary = _summary(out)
    assert summary["name"] == "tilt" and summary["params"]["task"] == task
    assert summary["params"]["trajectory_type"] == "OrientedWaypoints"
    assert "pointing_target_mm" not in summary["params"]  # not a scenario's own path
    assert summary["max_orientation_error_deg"] > 0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--ko", "3"], "--ko applies to the orientation tasks"),
        (["--task", "pointing"], "needs a trajectory with a desired"),
        (["--scenario", "pointing-circle", "--task", "pose"], "rotation"),
        (["--scenario", "pose-circle", "--task", "pose", "--plant", "fmu"], "no tip rotation"),
        (["--task", "pointing", "--scenario", "pointing-circle", "--ko", "-1"], "--ko"),
        (["--task", "twist"], "invalid choice"),
    ],
)
def test_bad_task_options_exit_2_with_one_line(cli, args, needle):
    res = cli("simulate", "--duration", "0.1", "--no-companion", *args)
    assert res.returncode == 2
    assert needle in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.stderr


def test_scenarios_lists_the_orientation_scenarios_and_their_targets(cli):
    res = cli("scenarios")
    assert res.returncode == 0
    text = res.stdout
    for name in ("pointing-circle", "pose-circle"):
        assert f"  {name} " in text
    assert text.count("pointing target (0, 0, 250) mm") == 2
    # the paper's list comes first, as it was
    assert text.index("spiral") < text.index("pointing-circle") < text.index("disturbances:")


def test_the_compiled_engine_on_the_command_line_equals_the_fast_one(cli, tmp_path):
    out = {}
    for eng in ("fast", "compiled"):
        folder = tmp_path / eng
        res = cli(
            "simulate",
            "--scenario",
            "pose-circle",
            "--task",
            "pose",
            "--duration",
            "1",
            "--engine",
            eng,
            "--no-companion",
            "--no-figures",
            "--out",
            str(folder),
        )
        assert res.returncode == 0, res.stderr
        out[eng] = np.loadtxt(folder / "result.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(out["compiled"], out["fast"], rtol=0, atol=1e-9)


def test_stability_of_the_pointing_task(cli):
    res = cli("stability", "--task", "pointing", "--ko", "20", "--dt", "0.001", "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["task"] == "pointing" and data["stable"]
    kinds = [m["kind"] for m in data["modes"]]
    assert kinds.count("task") == 3 and kinds.count("orientation") == 2
    assert kinds.count("null") == 1 and kinds.count("common") == 3
    limits = data["discrete_gain_limits"]
    assert limits["ko_dt"] == pytest.approx(2.0, rel=1e-6)
    assert data["operating_point"]["pointing_target_mm"] == [0.0, 0.0, 250.0]
    text = cli("stability", "--task", "pointing").stdout
    assert "orientation modes at s = -30 (x2)" in text.replace("\n  ", " ")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--ko", "3"], "--ko applies to the orientation tasks"),
        (["--pointing-target", "0", "0", "300"], "--pointing-target applies"),
        (["--task", "pointing", "--study", "gains"], "--study analyses the position task"),
        (["--task", "pose", "--plot", "figs"], "--plot draws no orientation modes"),
        (["--task", "pointing", "--ko", "0"], "--ko"),
    ],
)
def test_bad_stability_task_options_exit_2(cli, args, needle):
    res = cli("stability", *args)
    assert res.returncode == 2
    assert needle in res.stderr and len(res.stderr.strip().splitlines()) == 1
