"""simulate() and its result files: bad values, NaN reporting, atomic writes, timebases."""

import importlib
import math

import numpy as np
import pytest

from tdcr_sys.errors import NonFiniteError
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import WaypointTrajectory
from tdcr_sys.simulate import simulate, write_results


class LateNaN:
    """A trajectory object that turns NaN after 0.02 s (no checks of its own)."""

    def position(self, t):
        return (40.0, 0.0, 110.0 if t < 0.02 else math.nan)

    def velocity(self, t):
        return (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": -1e-3}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"duration": 0.0}, "duration"),
        ({"duration": float("inf")}, "duration"),
        ({"duration": 1.0005}, "multiple of dt"),
        ({"solver": "rk4"}, "solver"),
        ({"engine": "fast!"}, "engine"),
        ({"kp": float("inf")}, "kp"),
        ({"kp": [1, 2]}, "kp"),
        ({"k0": -1.0}, "k0"),
        ({"damping": -0.1}, "damping"),
        ({"compensation": 2.0}, "compensation"),
        ({"dist_amplitude": [1, 2]}, "dist_amplitude"),
        ({"dist_weights": [[1, 2]]}, "dist_weights"),
        ({"hold": "yes"}, "hold"),
        ({"psi_s": [0, 0, 0]}, "psi_s"),
        ({"psi_s": [4.0, 0, 0, 0, 0, 0]}, "theta_max"),
        ({"d": 6.0}, "d must be"),
        ({"theta_max": 4.0}, "theta_max"),
        ({"bogus": 1}, "unknown parameter"),
    ],
)
def test_simulate_rejects_bad_values_with_a_clear_message(kwargs, needle):
    kwargs = {"duration": 0.01, **kwargs}
    with pytest.raises(ValueError, match=needle):
        simulate("circle", **kwargs)


def test_nan_from_a_trajectory_names_the_block_not_an_algebraic_loop():
    from tdcr_sys.loop import LoopEvaluator, closed_loop, initial_state

    # the up-front check reports it before the run
    with pytest.raises(ValueError, match=r"t = 0\.02 s is not 3 finite"):
        simulate("circle", trajectory=LateNaN(), duration=0.05)
    # and inside the loop the block itself names it, in both engines
    sys_ = closed_loop(trajectory=LateNaN())
    x0 = initial_state(sys_)
    with pytest.raises(NonFiniteError, match=r"'trajectory'.*'p_d\[2\]'.*t = 0\.03"):
        LoopEvaluator(sys_).output(0.03, x0)
    with pytest.raises(NonFiniteError, match=r"'trajectory'.*'p_d\[2\]'.*t = 0\.03"):
        sys_._out(0.03, x0, np.zeros(0))


def test_results_are_written_atomically(tmp_path, monkeypatch):
    res = simulate("circle", duration=0.05)
    out = tmp_path / "run"
    write_results(res, out)
    before = (out / "result.csv").read_text()

    # every result file goes through the one atomic writer
    files = importlib.import_module("tdcr_sys.files")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(files.os, "replace", boom)
    res2 = simulate("circle", duration=0.1)
    with pytest.raises(KeyboardInterrupt):
        write_results(res2, out, force=True)
    # the old complete file is untouched and no temporary file is left behind
    assert (out / "result.csv").read_text() == before
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "summary.json"]


def test_default_duration_from_waypoints_off_the_dt_grid_says_where_it_came_from():
    traj = WaypointTrajectory([0.0, 0.0105], [[40, 0, 120], [40, 1, 120]])
    with pytest.raises(ValueError, match="multiple of dt.*last waypoint time.*give a duration"):
        simulate("circle", trajectory=traj)


def test_numpy_scalars_are_numbers_for_dt_and_duration(tmp_path):
    res = simulate("circle", dt=np.float64(1e-3), duration=np.int64(1) / 100)
    assert res.metrics["steps"] == 10
    res = simulate("circle", duration=np.int64(1), dt=np.float32(0.25))
    assert res.metrics["steps"] == 4
    write_results(res, tmp_path / "run")


def test_summary_json_with_numpy_scalar_parameters(tmp_path):
    """``hold=np.bool_(True)`` is accepted by the loop, so the summary must write it."""
    import json

    res = simulate("circle", duration=0.01, hold=np.bool_(True))
    write_results(res, tmp_path / "run")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["params"]["hold"] is True


def test_discrete_plant_needs_the_fixed_solver():
    """A plant stepped at dt (e.g. the FMU) cannot sit in the continuous loop."""
    from tdcr_sys.blocks import plant_block

    plant = plant_block(Robot(), 1e-3)
    with pytest.raises(ValueError, match="discrete-time plant.*fixed"):
        simulate("circle", duration=0.01, solver="adaptive", plant=plant)
    with pytest.raises(ValueError, match=r"plant.*dt = 0\.001 s.*dt = 0\.002 s"):
        simulate("circle", duration=0.01, dt=2e-3, plant=plant)


def test_engine_control_is_not_silently_ignored_by_the_adaptive_solver():
    with pytest.raises(ValueError, match="engine='control'.*solver='fixed'"):
        simulate("circle", duration=0.01, solver="adaptive", engine="control")


def test_result_files_get_the_permissions_of_any_new_file(tmp_path):
    """Atomic writes go through a temporary file, yet the result is not private (umask 022)."""
    import os

    old = os.umask(0o022)
    try:
        paths = write_results(simulate("circle", duration=0.01), tmp_path / "run")
    finally:
        os.umask(old)
    for path in paths.values():
        assert (path.stat().st_mode & 0o777) == 0o644


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: simulate(5), "unknown scenario 5"),
        (lambda: simulate(None), "unknown scenario None"),
        (lambda: simulate("circle", plant="abc", duration=0.01), "plant must be a python-control"),
        (lambda: simulate("circle", robot="abc", duration=0.01), "robot must be a tdcr_sys.Robot"),
    ],
)
def test_wrong_argument_types_are_named_errors(call, needle):
    """Not an AttributeError from deep inside: the argument and what is allowed."""
    with pytest.raises(ValueError, match=needle):
        call()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": 1e12},
        {"dt": 1e-20, "duration": 0.01},
        {"duration": 1e308},
        {"dt": 5e-324, "duration": 1.0},
    ],
)
def test_huge_step_counts_are_refused_before_allocating(kwargs):
    """A clear limit (not a MemoryError or OverflowError), checked before any allocation."""
    from tdcr_sys.simulate import MAX_STEPS, MAX_STEPS_IN_MEMORY

    with pytest.raises(ValueError, match=rf"at most {MAX_STEPS_IN_MEMORY:,} steps.*in memory"):
        simulate("circle", **kwargs)
    with pytest.raises(ValueError, match=rf"at most {MAX_STEPS:,} steps"):
        simulate("circle", max_points=1000, **kwargs)


def test_a_bounded_copy_lifts_the_in_memory_step_limit_only():
    """Between the two limits a run needs a bounded copy (checked before the run starts)."""
    from tdcr_sys.simulate import MAX_STEPS, MAX_STEPS_IN_MEMORY

    assert MAX_STEPS > MAX_STEPS_IN_MEMORY
    duration = (MAX_STEPS_IN_MEMORY + 1) * 1e-3
    with pytest.raises(ValueError, match="in memory"):
        simulate("circle", duration=duration)
    # the adaptive solver holds its whole run, bounded copy or not
    with pytest.raises(ValueError, match="in memory"):
        simulate("circle", duration=duration, solver="adaptive", max_points=1000)


@pytest.mark.parametrize("failing_rename, left", [(2, "old pair"), (3, "new csv alone")])
def test_an_interrupted_pair_never_mixes_two_runs(tmp_path, monkeypatch, failing_rename, left):
    """Interrupted at any rename: the old pair, or a new result.csv without a seal; never a mix.

    Renames: 1 old summary.json aside, 2 result.csv into place, 3 summary.json into place.
    """
    files = importlib.import_module("tdcr_sys.files")
    out = tmp_path / "run"
    write_results(simulate("circle", duration=0.05), out)
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    real_replace = files.os.replace
    calls = []

    def rename(src, dst):
        calls.append(dst)
        if len(calls) == failing_rename:
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(files.os, "replace", rename)
    with pytest.raises(KeyboardInterrupt):
        write_results(simulate("circle", duration=0.1), out, force=True)
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    if left == "old pair":
        assert now == old
    else:
        assert sorted(now) == ["result.csv"]
        assert len(now["result.csv"].decode().splitlines()) == 1 + 101


def test_summary_json_seals_its_result_csv(tmp_path):
    import hashlib
    import json

    paths = write_results(simulate("circle", duration=0.05), tmp_path / "run")
    seal = json.loads(paths["json"].read_text())["result_file"]
    raw = paths["csv"].read_bytes()
    assert seal["sha256"] == hashlib.sha256(raw).hexdigest() and seal["bytes"] == len(raw)
    assert seal["file"] == "result.csv" and seal["rows"] == 51 == len(raw.splitlines()) - 1


def test_a_callable_trajectory_is_named_custom_not_after_the_scenario():
    res = simulate("spiral", trajectory=lambda t: (40.0, 0.0, 110.0), duration=0.01)
    assert res.name == "custom" == res.params["trajectory"]
    assert res.params["scenario"] == "spiral" and res.params["name"] == "custom"
    assert simulate("spiral", duration=0.01).name == "spiral"
    assert simulate("circle", trajectory=(40.0, 0.0, 110.0), duration=0.01).name == "point"


def test_summary_holds_each_metric_once_and_the_companion_metrics(tmp_path):
    import json

    res = simulate("circle", duration=0.05)
    comp = simulate("circle", "paper", duration=0.05)
    paths = write_results(res, tmp_path / "run", companion=comp)
    summary = json.loads(paths["json"].read_text())
    assert "metrics" not in summary
    assert {k: summary[k] for k in res.metrics} == json.loads(json.dumps(res.metrics))
    assert summary["companion"]["disturbance"] == "paper"
    assert summary["companion"]["metrics"] == json.loads(json.dumps(comp.metrics))
    assert summary["name"] == "circle" and summary["result_file"]["file"] == "result.csv"
    paths = write_results(res, tmp_path / "alone")
    assert json.loads(paths["json"].read_text())["companion"] is None


def test_results_in_another_format_replace_the_old_file(tmp_path):
    import pyarrow.parquet as pq

    res = simulate("circle", duration=0.05)
    out = tmp_path / "run"
    write_results(res, out)
    from tdcr_sys.errors import ResultsExistError

    with pytest.raises(ResultsExistError, match="already holds results"):
        write_results(res, out, fmt="parquet")
    paths = write_results(res, out, force=True, fmt="parquet", record_every=10)
    assert sorted(p.name for p in out.iterdir()) == ["result.parquet", "summary.json"]
    table = pq.read_table(paths["parquet"])
    assert np.array_equal(table.column("q[2]").to_numpy(), res.outputs["q[2]"][::10])


def test_a_thinned_result_is_not_written_as_if_it_were_every_step(tmp_path):
    res = simulate("circle", duration=0.05, max_points=10)
    assert res.stride > 1
    with pytest.raises(ValueError, match="every 6-th step only"):
        write_results(res, tmp_path / "run")
    assert not list((tmp_path / "run").glob("*"))
