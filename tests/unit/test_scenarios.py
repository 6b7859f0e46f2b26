"""Trajectories and the waypoint CSV reader: bad values, callables, malformed files."""

import math
import string
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tdcr_sys.scenarios import Circle, FunctionTrajectory, Spiral, WaypointTrajectory
from tdcr_sys.simulate import simulate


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


def test_function_trajectory_reports_non_finite_values():
    traj = FunctionTrajectory(lambda t: (40.0, 0.0, math.nan))
    with pytest.raises(ValueError, match="3 finite numbers"):
        simulate("circle", trajectory=traj, duration=0.05)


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


def test_a_huge_trajectory_point_is_unreachable_without_overflow():
    """The reach rule is shared with the stability target check: no norm of a huge value."""
    import warnings

    from tdcr_sys.errors import UnreachableError
    from tdcr_sys.scenarios import StaticPoint, check_reachable

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UnreachableError, match=r"is 1.41421e\+308 mm from the base"):
            check_reachable(StaticPoint((1e308, 1e308, 0.0)), [0.0], 150.0)
        # a distance beyond the float range: the largest coordinate, a lower bound
        with pytest.raises(UnreachableError, match=r"is at least 1.5e\+308 mm from the base"):
            check_reachable(StaticPoint((1.5e308, 1.5e308, 0.0)), [0.0], 150.0)


def test_every_trajectory_has_the_name_its_runs_go_by(tmp_path):
    from tdcr_sys.scenarios import StaticPoint, trajectory_name

    path = tmp_path / "figure8.csv"
    path.write_text("t,x,y,z\n0,40,0,120\n1,40,10,118\n")

    class Plain:
        def position(self, t):
            return (40.0, 0.0, 110.0)

        def velocity(self, t):
            return (0.0, 0.0, 0.0)

    assert trajectory_name(None, "spiral") == "spiral"
    assert trajectory_name(Circle(radius=40), "spiral") == "circle"
    assert trajectory_name(StaticPoint(), "circle") == "point"
    assert trajectory_name(FunctionTrajectory(lambda t: (0, 0, 1)), "circle") == "custom"
    assert trajectory_name(Plain(), "circle") == "custom"
    assert trajectory_name(WaypointTrajectory.from_csv(path), "circle") == "figure8"
    assert WaypointTrajectory([0, 1], [[0, 0, 1]] * 2).name == "custom"
    for bad in ("", "a/b", "..", 5):
        with pytest.raises(ValueError, match="name must be"):
            WaypointTrajectory([0, 1], [[0, 0, 1]] * 2, name=bad)


def test_a_waypoint_path_ends_with_an_error_or_holds_its_last_point():
    pts = [[40, 0, 120], [40, 10, 118], [35, 20, 115]]
    ends = WaypointTrajectory([0, 0.005, 0.009], pts)
    assert ends.end == "error"
    # i * dt passes the last time by a rounding error: still the last point
    assert 9 * 0.001 > 0.009 and ends.covers(9 * 0.001)
    assert ends.position(9 * 0.001) == pytest.approx((35, 20, 115))
    with pytest.raises(ValueError, match=r"ends at t = 0\.009 s.*t = 0\.4 s.*end='hold'"):
        ends.position(0.4)
    with pytest.raises(ValueError, match="ends at"):
        ends.velocity(0.4)
    holds = WaypointTrajectory([0, 0.005, 0.009], pts, end="hold")
    assert holds.covers(1e9)
    assert holds.position(7.0) == (35.0, 20.0, 115.0) and holds.velocity(7.0) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="end"):
        WaypointTrajectory([0, 1], pts[:2], end="loop")


def test_a_run_longer_than_its_path_is_refused_with_both_durations():
    pts = [[40, 0, 120], [40, 10, 118]]
    with pytest.raises(ValueError, match=r"lasts 0\.5 s.*ends at 0\.2 s.*hold"):
        simulate(trajectory=WaypointTrajectory([0, 0.2], pts), duration=0.5)
    res = simulate(trajectory=WaypointTrajectory([0, 0.2], pts, end="hold"), duration=0.3)
    assert np.allclose(res.outputs["p_d"][:, 200:], np.array(pts[-1])[:, None])
    assert res.params["trajectory_end"] == "hold" and res.name == "custom"


@pytest.mark.parametrize(
    "rows, says",
    [
        # times 1e-310 s apart: the slope overflowed inside SciPy ("dydx must contain only
        # finite values", a traceback)
        ([(0.0, 50, 0, 90), (1e-310, 50, 1, 90)], r"rows 1 and 2 \(t = 0.0 s and 1e-310 s\)"),
        ([(0.0, 50, 0, 90), (1.0, 1e308, 0, 90), (2.0, 50, 0, 90)], r"rows 1 and 2"),
        (
            [(0.0, 50, 0, 90), (1.0, 50, 0, 90), (2.0, 50, 0, 1e308), (3.0, 50, 0, 90)],
            r"rows 2 and 3",
        ),
        # a NaN: the message named the whole array, cut at its first line, not the row
        ([(0.0, 50, 0, 90), (1.0, float("nan"), 0, 90), (2.0, 50, 0, 90)], r"row 2 is not finite"),
        ([(0.0, 50, 0, 90), (float("inf"), 50, 0, 90)], r"row 2 is not finite"),
    ],
)
def test_waypoints_a_float_cannot_carry_name_their_rows(tmp_path, rows, says):
    from tdcr_sys.errors import ParameterError
    from tdcr_sys.scenarios import WaypointTrajectory

    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match=says) as info:
            WaypointTrajectory.from_csv(path)
    assert "\n" not in str(info.value) and "'path.csv'" in str(info.value)
