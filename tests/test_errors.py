"""Bad input, edge configurations and the guarantees every run keeps (issue: errors and limits)."""

import importlib
import math
import string
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tdcr_sys.cli import main
from tdcr_sys.cli.parser import build_parser
from tdcr_sys.errors import NonFiniteError
from tdcr_sys.robot import Robot
from tdcr_sys.scenarios import Circle, FunctionTrajectory, Spiral, WaypointTrajectory
from tdcr_sys.simulate import simulate, write_results

DT = 1e-3


def assert_guarantees(res, amp=0.0):
    """Finite values, tendons within one step's motion of their limits, motors within limit."""
    assert np.all(np.isfinite(res.response.outputs))
    assert np.all(np.isfinite(res.states))
    lo, hi = res.system.robot.tendon_limits()
    q = res.outputs["q"]
    step = (
        res.params["dt"]
        * (res.system.params["pulley_radius"] * res.system.params["omega_max"] + amp)
        + 1e-12
    )
    assert np.all(q >= lo[:, None] - step) and np.all(q <= hi[:, None] + step)
    wmax = res.system.params["omega_max"]
    assert np.all(np.abs(res.outputs["omega"]) <= wmax * (1 + 1e-12))


# ---------------------------------------------------------------- edge poses
def test_straight_start_is_exact_and_finite():
    res = simulate("circle", duration=0.05)
    assert np.array_equal(res.outputs["psi"][:, 0], np.zeros(6))
    assert np.allclose(res.outputs["p"][:, 0], [0, 0, 150], atol=0)
    assert_guarantees(res)


def test_tendons_hold_at_theta_max():
    """A target near the base needs more bending than theta_max allows: motors hold."""
    res = simulate("circle", trajectory=(20.0, 0.0, -30.0), duration=8.0)
    assert res.metrics["hold_events"] > 0
    assert res.metrics["max_tendon_limit_violation_mm"] <= 5.0 * DT + 1e-12
    assert_guarantees(res)


def test_target_on_the_workspace_boundary_stays_finite():
    res = simulate("circle", trajectory=(149.9, 0.0, 0.0), duration=5.0)
    assert_guarantees(res)
    assert res.metrics["settling_time_s"] is None  # not reachable by constant curvature


@pytest.mark.parametrize("objective", ["paper", "min-bending"])
def test_phi_crossing_pi_keeps_the_loop_finite(objective):
    """Turn the whole robot about z across phi = +-pi: the reported phi wraps by 2 pi."""
    robot = Robot()
    psi_s = np.array([0.8, math.pi - 0.05, 0.5, math.pi - 0.05, 0.3, math.pi - 0.05])
    psi_t = psi_s.copy()
    psi_t[1::2] = -math.pi + 0.25
    res = simulate(
        "circle",
        trajectory=robot.tip(psi_t),
        psi_s=psi_s,
        duration=3.0,
        k0=0.2,
        psi0=list(psi_t),
        objective=objective,
    )
    phi = res.outputs["psi"][1::2]
    assert (np.abs(np.diff(phi, axis=1)) > math.pi).any(), "phi should wrap across +-pi"
    assert_guarantees(res)
    assert res.metrics["final_error_mm"] < 1e-3


def test_theta_passing_through_zero_in_the_circle():
    """Segment 3 bends through straight ~40 times in the circle: phi flips by pi, all finite."""
    res = simulate("circle", duration=30.0)
    phi3 = res.outputs["psi"][5]
    assert (np.abs(np.diff(phi3)) > 1.0).sum() >= 10
    assert_guarantees(res)
    assert res.metrics["max_error_after_settling_mm"] < 1.0


# --------------------------------------------------------------- validation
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


@pytest.mark.parametrize(
    "build, needle",
    [
        (lambda: Circle(radius=0), "radius"),
        (lambda: Circle(period=float("nan")), "period"),
        (lambda: Spiral(z0=float("inf")), "z0"),
        (lambda: FunctionTrajectory(3.0), "callable"),
        (lambda: WaypointTrajectory([0, 1, 1], [[0, 0, 1]] * 3), "strictly increasing"),
        (lambda: WaypointTrajectory([0, 2, 1], [[0, 0, 1]] * 3), "strictly increasing"),
        (lambda: WaypointTrajectory([0], [[0, 0, 1]]), "at least 2"),
        (lambda: WaypointTrajectory([0, 1], [[0, 0]] * 2), "shape"),
    ],
)
def test_trajectories_reject_bad_values(build, needle):
    with pytest.raises(ValueError, match=needle):
        build()


def test_callable_trajectory_is_never_asked_for_a_time_before_zero():
    def path(t):
        if t < 0:
            raise ValueError(f"the path starts at t = 0, asked for t = {t}")
        return (40.0 + 2.0 * t, 3.0 * t * t, 90.0)

    traj = FunctionTrajectory(path)
    for t in (0.0, 0.5e-5, 1e-5, 0.3):
        assert traj.velocity(t) == pytest.approx((2.0, 6.0 * t, 0.0), abs=1e-6)
    r = simulate("circle", trajectory=traj, duration=0.01)
    assert r.metrics["steps"] == 10


def test_callable_trajectory_must_return_three_finite_numbers():
    with pytest.raises(ValueError, match="3 finite numbers"):
        simulate("circle", trajectory=lambda t: (1.0, 2.0), duration=0.01)
    res = simulate("circle", trajectory=lambda t: (40.0, 10.0 * t, 110.0), duration=0.05)
    assert np.allclose(res.outputs["p_d"][1], 10.0 * res.time)


class LateNaN:
    """A trajectory object that turns NaN after 0.02 s (no checks of its own)."""

    def position(self, t):
        return (40.0, 0.0, 110.0 if t < 0.02 else math.nan)

    def velocity(self, t):
        return (0.0, 0.0, 0.0)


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


def test_function_trajectory_reports_non_finite_values():
    traj = FunctionTrajectory(lambda t: (40.0, 0.0, math.nan))
    with pytest.raises(ValueError, match="3 finite numbers"):
        simulate("circle", trajectory=traj, duration=0.05)


# ------------------------------------------------------- atomic results
def test_results_are_written_atomically(tmp_path, monkeypatch):
    res = simulate("circle", duration=0.05)
    out = tmp_path / "run"
    write_results(res, out)
    before = (out / "result.csv").read_text()

    # (the package attribute tdcr_sys.simulate is the function; take the module)
    simmod = importlib.import_module("tdcr_sys.simulate")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(simmod.os, "replace", boom)
    res2 = simulate("circle", duration=0.1)
    with pytest.raises(KeyboardInterrupt):
        write_results(res2, out, force=True)
    # the old complete file is untouched and no temporary file is left behind
    assert (out / "result.csv").read_text() == before
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "summary.json"]


def test_interrupted_cli_run_leaves_no_half_written_files(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdcr_sys.cli", "simulate", "--duration", "30", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    import time

    time.sleep(1.5)
    proc.send_signal(subprocess.signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert not (out / "result.csv").exists() and not (out / "summary.json").exists()


# ------------------------------------------------- property-based runs
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lengths=st.lists(st.floats(30.0, 80.0), min_size=3, max_size=3),
    d=st.floats(2.0, 4.5),
    kp=st.floats(0.5, 150.0),
    k0=st.floats(0.0, 5.0),
    radius_frac=st.floats(0.05, 0.5),
    z_frac=st.floats(0.3, 0.8),
    period=st.floats(5.0, 60.0),
    omega_max=st.floats(0.1, 2.0),
    disturbance=st.sampled_from(["none", "paper", "differential"]),
    objective=st.sampled_from(["paper", "min-bending"]),
)
def test_random_robots_gains_and_trajectories_keep_the_guarantees(
    lengths, d, kp, k0, radius_frac, z_frac, period, omega_max, disturbance, objective
):
    total = sum(lengths)
    traj = Circle(radius=radius_frac * total, period=period, z=z_frac * total)
    res = simulate(
        "circle",
        disturbance,
        trajectory=traj,
        duration=0.3,
        segment_lengths=lengths,
        d=d,
        kp=kp,
        k0=k0,
        omega_max=omega_max,
        objective=objective,
    )
    assert_guarantees(res, amp=3.0 if disturbance != "none" else 0.0)


# ---------------------------------------------------------------- fuzzing
TOKENS = [
    "simulate",
    "scenarios",
    "info",
    "--scenario",
    "circle",
    "spiral",
    "square",
    "--disturbance",
    "none",
    "paper",
    "wind",
    "--kp",
    "--k0",
    "--dt",
    "--duration",
    "--solver",
    "fixed",
    "adaptive",
    "--psi0",
    "--out",
    "--force",
    "nan",
    "inf",
    "-1",
    "0",
    "1e-3",
    "abc",
    "",
    "--trajectory",
    "--plant",
    "fmu",
    "--help-me",
    "3",
]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=8))
def test_fuzz_cli_parser_gives_clean_errors(argv):
    parser = build_parser()
    try:
        parser.parse_args(argv)
    except SystemExit as exc:
        assert exc.code in (0, 2)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    header=st.lists(st.sampled_from(["t", "x", "y", "z", "w", "", " t", "T"]), max_size=5),
    rows=st.lists(
        st.lists(
            st.one_of(
                st.floats(allow_nan=True, allow_infinity=True).map(repr),
                st.text(string.printable, max_size=4),
            ),
            max_size=5,
        ),
        max_size=6,
    ),
    raw=st.binary(max_size=40),
)
def test_fuzz_csv_reader_gives_clean_errors(tmp_path, header, rows, raw):
    path = tmp_path / "fuzz.csv"
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows)
    for content in (text.encode(), raw, text.encode() + raw):
        path.write_bytes(content)
        try:
            traj = WaypointTrajectory.from_csv(path)
        except ValueError as exc:
            assert str(exc)
        else:
            assert np.all(np.isfinite(traj.position(traj.times[0])))


def test_cli_unknown_fmu_path_is_a_clean_error(tmp_path):
    code = main(
        ["simulate", "--duration", "0.01", "--plant", "fmu", "--fmu", str(tmp_path / "missing.fmu")]
    )
    assert code == 2


# ------------------------------------------------ waypoint files and options
def test_csv_with_byte_order_mark_and_windows_line_ends_is_read(tmp_path):
    """Spreadsheet exports start with a UTF-8 BOM; it is not part of the name ``t``."""
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbft,x,y,z\r\n0,40,0,120\r\n1,40,10,118\r\n")
    traj = WaypointTrajectory.from_csv(path)
    assert traj.times == (0.0, 1.0)
    assert traj.points[1] == (40.0, 10.0, 118.0)


def test_csv_with_a_repeated_column_is_rejected(tmp_path):
    """Two ``x`` columns are ambiguous: the reader must not silently take the last one."""
    path = tmp_path / "dup.csv"
    path.write_text("t,x,y,z,x\n0,40,0,120,0\n1,40,10,118,0\n")
    with pytest.raises(ValueError, match=r"more than once.*\['x'\]"):
        WaypointTrajectory.from_csv(path)


def test_csv_error_names_the_file_line_after_blank_lines(tmp_path):
    path = tmp_path / "gap.csv"
    path.write_text("t,x,y,z\n0,40,0,120\n\n1,40,ten,118\n")
    with pytest.raises(ValueError, match="line 4:"):
        WaypointTrajectory.from_csv(path)


def test_csv_path_that_is_a_folder_says_so(tmp_path):
    with pytest.raises(ValueError, match="not a file"):
        WaypointTrajectory.from_csv(tmp_path)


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
