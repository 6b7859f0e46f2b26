"""Tests of the disturbance analysis (``tdcr_sys.stability.disturbance``).

The expected values come from outside the package: the integrator in
closed form ((1 - c) a / omega; the Euler plant's sum of (1 - c) delta dt),
the tendon limits of eq. 16 with the equilibrium's lengths (time until a
tendon reaches its limit under a constant disturbance), and the nonlinear
simulator for the linear model's gain (a sinusoid fitted to the simulated
tip error).
"""

import math

import numpy as np
import pytest
from support.stability_reference import ROBOT

from tdcr_sys.errors import ParameterError
from tdcr_sys.stability import disturbance as dist
from tdcr_sys.stability import disturbance_linear as dl
from tdcr_sys.stability import disturbance_runs as dr
from tdcr_sys.stability import mimo
from tdcr_sys.stability.linear import output_rows
from tdcr_sys.stability.report import format_disturbance

DT = 0.02  # Kp dt = 0.6: the discrete loop is well inside its boundary (2), and runs are short
PAPER = np.repeat([1.0, 2.0, 3.0], 3)  # a_k = k mm/s on each tendon of segment k


@pytest.fixture(scope="module")
def da(eq_circle):
    return dist.disturbance_analysis(
        eq_circle, DT, compensations=(0.0, 0.5), cases=("spiral", "constant"), duration=12.0
    )


def _run(da, case, c):
    return next(r for r in da.runs if r.case == case and r.compensation == c)


def test_gains_are_the_common_mode_integrator_and_nothing_reaches_e(da):
    assert da.uniform and np.array_equal(da.shape_mm_s, PAPER)
    for g in da.gains:
        c, w = g.compensation, g.omega_rad_s
        # continuous: |(1 - c) a / (j w)|; discrete: |(1 - c) a dt / (e^{j w dt} - 1)|
        scale = DT / abs(np.exp(1j * w * DT) - 1.0) if g.time_domain == "discrete" else 1.0 / w
        expect = (1.0 - c) * np.array([1.0, 2.0, 3.0]) * scale
        assert np.allclose(g.common_mode_amplitude_mm, expect, rtol=1e-6)
        assert np.allclose(g.q_amplitude_mm, np.repeat(expect, 3), rtol=1e-6)
        assert max(g.e_amplitude_mm) < 1e-6 * max(expect)
    assert {g.omega_rad_s for g in da.gains} == {2 * math.pi / 30, 1.0}


def test_integrator_scaled_gain_is_one_minus_c_and_three_integrator_poles(da):
    for cm in da.integrator:
        assert np.allclose(cm["scaled_gain"], 1.0 - cm["compensation"], rtol=1e-6)
        assert cm["coupling"] < 1e-6 and cm["to_e_mm_per_mm_s"] < 1e-6
        assert cm["poles_at_integrator"] == 3


def test_exact_compensation_cancels_the_disturbance(eq_circle):
    lin, _ = dl.disturbance_model(eq_circle, 0.0, 1.0)
    g = dl.disturbance_gains(lin, ROBOT, PAPER, 1.0, dl.PAPER_FREQUENCIES)
    assert all(max(x.q_amplitude_mm) < 1e-12 for x in g)
    r = dr.disturbance_run(eq_circle, "constant", 1.0, DT, 2.0, PAPER)
    assert max(r.peak_drift_sim_mm) < 1e-9 and r.time_to_limit_sim_s is None


def test_simulated_drift_is_the_euler_sum_of_the_uncompensated_disturbance(da):
    for c in (0.0, 0.5):
        r = _run(da, "spiral", c)
        t = r.time
        # q_{i+1} = q_i - (1 - c) delta(t_i) dt: the drift at t_i sums delta up to t_{i-1}
        prof = np.concatenate([[0.0], np.cumsum(np.sin(t[:-1]))]) * DT
        expect = -(1.0 - c) * np.array([1.0, 2.0, 3.0])[:, None] * prof
        assert np.max(np.abs(r.drift_sim_mm - expect)) < 1e-9
        assert np.max(np.abs(r.drift_lin_mm - expect)) < 1e-6  # the linear model agrees
        assert r.max_error_sim_mm < 1e-9  # the uniform disturbance never reaches the tip
        assert r.time_to_limit_sim_s is None and r.hold_fraction == 0.0


def test_constant_disturbance_reaches_the_limit_when_the_margin_says(da, eq_circle):
    lo, _ = ROBOT.tendon_limits()
    q0 = eq_circle.discrete(DT)[1]
    for c in (0.0, 0.5):
        r = _run(da, "constant", c)
        rate = (1.0 - c) * PAPER  # every tendon shortens at this rate
        steps = np.ceil((q0 - lo) / (rate * DT) - 1e-9)  # steps until q <= L_min
        first = int(np.argmin(steps))
        t_expect = steps[first] * DT
        if t_expect > r.duration_s:
            assert r.time_to_limit_sim_s is None
            continue
        assert r.time_to_limit_sim_s == pytest.approx(t_expect, abs=1e-9)
        assert r.time_to_limit_lin_s == pytest.approx(t_expect, abs=1e-9)
        assert r.limit_tendon_sim == first == r.limit_tendon_lin
        assert np.allclose(r.drift_rate_sim_mm_s, rate[::3], rtol=1e-9)
        # the motor then holds the tendon within one step of its limit
        assert r.hold_fraction > 0 and r.min_margin_sim_mm > -DT * rate.max()
        assert r.max_error_before_limit_sim_mm < 1e-9
    assert _run(da, "constant", 0.0).time_to_limit_sim_s is not None


def test_linear_gain_and_phase_match_a_sinusoid_fitted_to_the_simulated_tip_error(eq_circle):
    # A differential disturbance (1, 0, 0) bends the robot: the loop must reject it,
    # and the linearized gain must be what the nonlinear loop does.
    shape = dl.disturbance_shape(ROBOT, weights=(1.0, 0.0, 0.0))
    lin, x = dl.disturbance_model(eq_circle, DT, 0.0)
    (g,) = dl.disturbance_gains(lin, ROBOT, shape, 0.0, [1.0])
    n = int(round(4 * math.pi / DT))
    e, _, _ = dr._simulate(
        eq_circle,
        DT,
        n,
        x,
        {
            "dist_amplitude": [1.0] * 3,
            "dist_weights": shape.reshape(3, 3).tolist(),
            "dist_frequency": 1.0,
            "dist_phase": 0.0,
            "compensation": 0.0,
        },
    )
    t = np.arange(n + 1) * DT
    late = t > 2 * math.pi  # after the transient (task modes: 1/Kp = 0.03 s)
    basis = np.column_stack([np.sin(t[late]), np.cos(t[late]), np.ones(late.sum())])
    h = mimo.response(lin, [1.0])[0][output_rows(lin, "e", 3)] @ shape
    for axis in range(3):
        coef, *_ = np.linalg.lstsq(basis, e[axis, late], rcond=None)
        # A sin(t + phi) = A cos(phi) sin(t) + A sin(phi) cos(t)
        amp, phase = math.hypot(coef[0], coef[1]), math.atan2(coef[1], coef[0])
        assert amp == pytest.approx(g.e_amplitude_mm[axis], rel=2e-3, abs=1e-6)
        assert abs(h[axis]) == pytest.approx(g.e_amplitude_mm[axis])
        assert abs(np.angle(np.exp(1j * (phase - np.angle(h[axis]))))) < 5e-3
    assert max(g.e_amplitude_mm) > 0.1  # a real signal, not noise


def test_text_says_what_the_runs_show(da):
    text = format_disturbance(da)
    verdict = " ".join(text.split("verdict:", 1)[1].split())  # a wrapped paragraph
    assert "not bounded-input stable from the disturbance to q" in verdict
    r = _run(da, "constant", 0.0)
    t = f"{r.time_to_limit_sim_s:.3f} s"
    assert f"first tendon at a limit: {t} | {t}" in text
    assert "first tendon at a limit: never in the run | never in the run" in text  # spiral
    assert "only the common modes" in verdict
    d = da.to_dict()
    assert d["bibo_stable_to_q"] is False and len(d["runs"]) == 4


def test_plots_are_written(da, tmp_path):
    files = da.save(tmp_path, dpi=60)
    assert [f.name for f in files] == [
        "stability_disturbance_gains.png",
        "stability_disturbance_runs.png",
    ]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"compensations": (1.5,)}, "compensations"),
        ({"compensations": ()}, "compensations"),
        ({"cases": ("sawtooth",)}, "cases"),
        ({"cases": ()}, "cases"),
        ({"dt": 0.0}, "dt"),
        ({"dt": 1e-5, "cases": ("circle",)}, "loop steps"),
        ({"scenario": "square"}, "scenario"),
        ({"amplitude": (1.0, 2.0)}, "amplitude"),
        ({"duration": -1.0}, "duration"),
    ],
)
def test_bad_input_is_refused_before_anything_runs(eq_circle, kwargs, match, monkeypatch):
    def _ran(*a, **k):
        raise AssertionError("ran before checking")

    monkeypatch.setattr(dist, "disturbance_model", _ran)
    monkeypatch.setattr(dist, "disturbance_run", _ran)
    with pytest.raises(ParameterError, match=match):
        dist.disturbance_analysis(eq_circle, **{"dt": DT, **kwargs})
