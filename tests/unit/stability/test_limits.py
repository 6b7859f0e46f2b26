"""The ranges of the stability analysis and its studies, refused before anything runs.

Each public entry point (``find_equilibrium``, ``analyze``, ``gain_study``,
``confirm_boundary``, ``path_study``, ``saturation_study``,
``config_with_tip``) refuses a value out of range with a
``ParameterError`` that names the range.  The fixture ``no_work``
replaces the searches, linearizations and simulations by a function that
fails the test, so each refusal is shown to come before any work (and
before any allocation that a huge count would ask for).
"""

import numpy as np
import pytest

from tdcr_sys import stability as st
from tdcr_sys.errors import ParameterError, UnreachableError
from tdcr_sys.stability import analysis, equilibrium, path, saturation, studies


def _ran(*args, **kwargs):
    raise AssertionError("work started before the input was checked")


@pytest.fixture
def no_work(monkeypatch):
    """Every search, linearization and simulation of the stability package fails the test."""
    monkeypatch.setattr(equilibrium, "_euler_search", _ran)
    monkeypatch.setattr(equilibrium, "LoopEvaluator", _ran)
    monkeypatch.setattr(equilibrium, "fixed_target_loop", _ran)
    monkeypatch.setattr(analysis, "linearize_system", _ran)
    monkeypatch.setattr(path, "find_equilibrium", _ran)
    monkeypatch.setattr(path, "_path_equilibria", _ran)
    monkeypatch.setattr(studies, "spectrum", _ran)
    monkeypatch.setattr(studies, "simulate_error", _ran)
    monkeypatch.setattr(studies, "linearize_system", _ran)
    monkeypatch.setattr(saturation, "simulate_error", _ran)
    monkeypatch.setattr(saturation, "config_with_tip", _ran)
    monkeypatch.setattr(st.Equilibrium, "discrete", _ran)
    monkeypatch.setattr(st.Equilibrium, "loop", _ran)
    monkeypatch.setattr(np, "linspace", _ran)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"k0": 1e308}, r"k0 must be in \[0, 1000\] 1/s"),
        ({"k0": 1001.0}, r"k0 must be in \[0, 1000\]"),
        ({"kp": 1e308}, r"kp must be in \(0, 1e\+06\] 1/s"),
        ({"dt": 1e300}, r"dt must be 0 \(continuous\) or in \[1e-05, 1\] s"),
        ({"dt": 2.0}, r"dt must be 0 \(continuous\) or in \[1e-05, 1\] s"),
        ({"dt": 1e-9}, r"dt must be 0 \(continuous\) or in \[1e-05, 1\] s"),
        ({"t_max": 1e300}, r"t_max must be in \(0, 6666.67\] s.*at most 1000000"),
        ({"t_max": 1e300, "k0": 1000.0}, r"t_max must be in \(0, 200\] s"),
        ({"eps": 1e300}, r"eps must be in \[1e-07, 1\] mm"),
        ({"eps": 1e-300}, r"eps must be in \[1e-07, 1\] mm"),
        ({"psi0": [1e308, 0, 0, 0, 0, 0]}, r"psi0\[0\] must be in \[-6.28319, 6.28319\] rad"),
        ({"psi_start": [0, 0, 0, 0, 0, -50.0]}, r"psi_start\[5\] must be in"),
    ],
)
def test_analyze_refuses_out_of_range_values_before_the_search(no_work, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        st.analyze(**kwargs)


@pytest.mark.parametrize("target", [(1e308, 0.0, 90.0), (1e308, 1e308, 1e308), (-1e200, 0, 0)])
def test_a_huge_target_is_refused_by_value_without_overflow(no_work, target):
    # The norm of (1e308, 0, 90) overflows; math.hypot's does not.
    with np.errstate(all="raise"):
        with pytest.raises(UnreachableError, match=r"it is \S+ mm from the base") as info:
            st.find_equilibrium(target=target)
    assert "inf" not in str(info.value) and "150.000 mm" in str(info.value)


def test_limits_accept_their_own_bounds():
    assert st.limits.check_kp(1e6) == 1e6
    assert st.limits.check_k0(0) == 0.0 and st.limits.check_k0(1000) == 1000.0
    assert st.limits.check_dt(0) == 0.0
    assert st.limits.check_dt(1e-5) == 1e-5 and st.limits.check_dt(1.0) == 1.0
    assert st.limits.check_eps(1e-7) == 1e-7 and st.limits.check_eps(1.0) == 1.0
    h = equilibrium.search_step(30.0, 1.0)
    assert h == pytest.approx(0.2 / 30.0)
    assert equilibrium.check_search_time(1e6 * h, 30.0, 1.0) == pytest.approx(1e6 * h)
    assert equilibrium.search_step(30.0, 1000.0) == pytest.approx(2e-4)
    assert equilibrium.check_search_time(200.0, 30.0, 1000.0) == 200.0


def test_a_discrete_only_dt_is_refused_as_not_positive_then_by_range():
    with pytest.raises(ParameterError, match="dt must be > 0"):
        st.limits.check_dt(0.0, continuous=False)
    with pytest.raises(ParameterError, match=r"dt must be in \[1e-05, 1\] s"):
        st.limits.check_dt(5.0, continuous=False)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n": 1_000_000_000}, r"n must be in \[3, 1000\]"),
        ({"n": 2}, r"n must be in \[3, 1000\]"),
        ({"n": 41.0}, "n must be an integer"),
        ({"dt": 1e300}, r"dt must be in \[1e-05, 1\] s"),
        ({"dt": 0.0}, "dt must be > 0"),
        ({"kp_values": np.full(1001, 10.0)}, r"len\(kp_values\) must be in \[1, 1000\]"),
        ({"kp_values": [10.0, 1e308]}, r"kp_values\[1\] must be in \(0, 1e\+06\] 1/s"),
        ({"kp_values": [[10.0]]}, "one-dimensional"),
        ({"k0_values": [-1.0]}, r"k0_values\[0\] must be in \(0, 1e\+06\]"),
        ({"confirm": 1}, "confirm must be True or False"),
        ({"eps": 0.0}, r"eps must be in \[1e-07, 1\] mm"),
    ],
)
def test_gain_study_refuses_out_of_range_values_before_sweeping(eq_circle, no_work, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        st.gain_study(eq_circle, **kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"steps": 1_000_000_000}, "would simulate 7000000000 loop steps; allowed: at most"),
        ({"dt": 1e300}, r"dt must be in \[1e-05, 1\] s"),
        ({"kp_boundary": 1e308}, r"kp_boundary must be in \(0, 990099\] 1/s"),
        ({"offset": 1.5}, r"offset must be in \(0, 1\)"),
        ({"e0": 1e308}, r"e0 must be in \(0, 150\] mm"),
        ({"omega_max": 0.0}, "omega_max must be > 0"),
    ],
)
def test_confirm_boundary_refuses_out_of_range_values_before_running(
    eq_circle, no_work, kwargs, match
):
    args = {"dt": 1e-3, "kp_boundary": 2000.0, **kwargs}
    with pytest.raises(ParameterError, match=match):
        st.confirm_boundary(eq_circle, **args)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 1e-5}, "would simulate 2000000 loop steps; allowed: at most 1000000"),
        ({"dt": 1e300}, r"dt must be in \[1e-05, 1\] s"),
        ({"duration": 1e308}, r"duration must be in \[0.001, 1000\] s"),
        ({"duration": 0.0}, r"duration must be in \[0.001, 1000\] s"),
        ({"factors": [0.5] * 1000, "duration": 1.5}, "would simulate 1508000 loop steps"),
        ({"factors": [0.5, np.nan]}, "factors must be finite"),
        ({"factors": [0.5, -1.0]}, r"factors\[1\] must be > 0"),
        ({"factors": []}, "factors must be a non-empty sequence"),
        ({"from_home": "yes"}, "from_home must be True or False"),
    ],
)
def test_saturation_study_counts_its_steps_before_running(eq_circle, no_work, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        st.saturation_study(eq_circle, **kwargs)


def test_saturation_study_at_the_shortest_allowed_step_is_counted_as_allowed():
    # 8 runs of 1.5 s and one of 8 s: 20 s of loop time in steps of 2e-5 s.
    assert saturation.saturation_steps(2e-5) == 1_000_000
    assert saturation.saturation_steps(1e-3) == 20_000


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_points": 1_000_000_000}, r"n_points must be in \[1, 1000\]"),
        ({"n_points": 0}, r"n_points must be in \[1, 1000\]"),
        ({"n_points": 12.0}, "n_points must be an integer"),
        ({"k0": 1e308}, r"k0 must be in \[0, 1000\] 1/s"),
        ({"kp": 1e308}, r"kp must be in \(0, 1e\+06\] 1/s"),
        ({"dt": 1e300}, r"dt must be 0 \(continuous\) or in \[1e-05, 1\] s"),
        ({"t_max": 1e300}, r"t_max must be in \(0, 6666.67\] s"),
        ({"psi0": [0, 0, 0, 0, 0, 1e308]}, r"psi0\[5\] must be in"),
        ({"dampng": 1.0}, "unknown or unsupported"),
    ],
)
def test_path_study_refuses_out_of_range_values_before_any_search(no_work, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        st.path_study("circle", **kwargs)


def test_config_with_tip_refuses_a_tip_beyond_the_reach_before_stepping(eq_circle):
    # Stepping 0.25 mm at a time towards 1e308 mm would never end (or overflow).
    with np.errstate(all="raise"):
        with pytest.raises(UnreachableError, match="tip .* is unreachable"):
            studies.config_with_tip(eq_circle.robot, eq_circle.psi, (1e308, 0.0, 0.0))


def test_the_help_texts_state_the_limits():
    # The parser is built without importing the analysis, so --help spells
    # the ranges out; they must be the constants.
    from tdcr_sys.cli import stability as cli

    lim = st.limits
    assert cli._KP == f"in (0, {lim.KP_MAX:g}]"
    assert cli._K0 == f"in [0, {lim.K0_MAX:g}]"
    assert cli._DT == f"in [{lim.DT_MIN:g}, {lim.DT_MAX:g}]"
    assert cli._SEARCH_STEPS == f"{lim.SEARCH_STEPS_MAX:g}"
    assert cli._SIM_STEPS == f"{lim.SIM_STEPS_MAX:g}"
    assert cli._SWEEP == f"{lim.SWEEP_POINTS_MIN} to {lim.SWEEP_POINTS_MAX}"
    assert cli._PATH == f"1 to {lim.PATH_POINTS_MAX}"
    assert cli._ANGLES == f"angles within +-{lim.ANGLE_MAX:.4g} rad (2 pi)"
    h = equilibrium.search_step(30.0, 1.0)
    assert f"{lim.SEARCH_STEPS_MAX * h:.0f}" == "6667"
    # shortest dt of the saturation study: 20 s of loop time in SIM_STEPS_MAX steps
    assert f"{20.0 / lim.SIM_STEPS_MAX:g}" == "2e-05"
