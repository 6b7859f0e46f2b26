"""The motor cut's S and T against a finite-difference frequency response of the nonlinear loop.

A small sinusoidal tendon-rate disturbance (the motor block's own
``delta``, uncompensated) is injected on one tendon of the discrete 1 ms
loop at its equilibrium.  A least-squares sine fit of every tendon rate
``q_dot`` (the plant input) gives the measured column of
``S = (I + L)^-1`` (the disturbance enters as ``w = -delta``, and
``q_dot = S w``), and of the commanded rates ``q_dot_cmd = -T w``.  The
linearized cut (python-control ``StateSpace`` objects from the rewired
interconnect) must agree in gain and phase.

The run starts on the linear model's periodic solution so that the
start-up transient (slowest mode 1.9 s) is small.  That choice cannot make
a wrong model pass: a start off the nonlinear loop's own periodic solution
only adds a transient, which the fit would see as a mismatch.
"""

import math

import numpy as np
import pytest

from tdcr_sys.loop import LoopEvaluator, closed_loop
from tdcr_sys.stability import frequency as fq
from tdcr_sys.stability import mimo

DT = 1e-3
AMPLITUDE = 0.01  # mm/s: far below the 5 mm/s motor limit, linear to ~1e-5
SETTLE_S = 0.5
FIT_S = 2.1  # one period at the lowest frequency tested


@pytest.fixture(scope="module")
def motor_cut(motor_cut_1ms):
    assert motor_cut_1ms.dt == DT
    return motor_cut_1ms


@pytest.fixture(scope="module")
def disturbed(eq_circle):
    _, x_d = eq_circle.discrete(DT)
    return x_d, fq.disturbance_response(eq_circle, DT, 0.0).system


@pytest.fixture(scope="module")
def measured(eq_circle, disturbed):
    """The fit of each (tendon, omega) run, each run once per module."""
    x_d, dist = disturbed
    cache = {}

    def get(tendon, omega):
        if (tendon, omega) not in cache:
            x0 = _periodic_start(x_d, dist, tendon, omega)
            cache[tendon, omega] = _measure(eq_circle, x0, tendon, omega)
        return cache[tendon, omega]

    return get


def _periodic_start(x_d, dist, tendon, omega):
    """State of the linear model's periodic response to AMPLITUDE sin(omega t) on one tendon."""
    z = np.exp(1j * omega * DT)
    n = dist.nstates
    x_amp = np.linalg.solve(z * np.eye(n) - dist.A, dist.B[:, tendon] * AMPLITUDE)
    return x_d + x_amp.imag


def _measure(eq, x0, tendon: int, omega: float):
    """Fitted complex amplitudes of q_dot and q_dot_cmd per unit delta on one tendon."""
    robot = eq.robot
    m = robot.tendons_per_segment
    weights = np.zeros((robot.n_segments, m))
    weights[tendon // m, tendon % m] = 1.0
    sys = closed_loop(
        "circle",
        "none",
        dt=DT,
        robot=robot,
        trajectory=tuple(eq.target.tolist()),
        kp=eq.kp,
        k0=eq.k0,
        psi0=eq.psi0.tolist(),
        dist_amplitude=[AMPLITUDE] * robot.n_segments,
        dist_weights=weights.tolist(),
        dist_frequency=omega,
        dist_phase=0.0,
        compensation=0.0,
        **eq.params,
    )
    ev = LoopEvaluator(sys)
    labels = sys.output_labels
    rows_u = [labels.index(f"q_dot[{i}]") for i in range(robot.n_tendons)]
    rows_c = [labels.index(f"q_dot_cmd[{i}]") for i in range(robot.n_tendons)]
    n_settle, n_fit = round(SETTLE_S / DT), round(FIT_S / DT)
    x = np.array(x0, dtype=float)
    u, c = [], []
    for i in range(n_settle + n_fit):
        y, x = ev.step(i * DT, x)
        if i >= n_settle:
            u.append(y[rows_u])
            c.append(y[rows_c])
    t = np.arange(n_settle, n_settle + n_fit) * DT
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    out = []
    for sig in (np.array(u), np.array(c)):
        coef, *_ = np.linalg.lstsq(basis, sig, rcond=None)
        # a sin(w t) -> Im(H e^{jwt}) = Re H sin + Im H cos, per unit amplitude
        out.append((coef[0] + 1j * coef[1]) / AMPLITUDE)
    return out


@pytest.mark.parametrize(("tendon", "omega"), [(0, 3.0), (4, 13.0), (8, 100.0)])
def test_sensitivity_column_matches_the_nonlinear_loop(motor_cut, measured, tendon, omega):
    h_u, h_cmd = measured(tendon, omega)
    s_col = mimo.evaluate(motor_cut.S, omega)[:, tendon]
    t_col = mimo.evaluate(motor_cut.T, omega)[:, tendon]
    # delta enters as w = -delta at the plant input: q_dot = S w, q_dot_cmd = q_dot - w = -T w
    measured_s = -h_u
    measured_t = h_cmd
    assert np.max(np.abs(measured_s - s_col)) < 1e-4 * np.linalg.norm(s_col)
    assert np.max(np.abs(measured_t - t_col)) < 1e-4 * np.linalg.norm(t_col)
    # gain and phase of the injected channel itself
    k = tendon
    assert abs(abs(measured_s[k]) / abs(s_col[k]) - 1) < 1e-4
    assert abs(math.remainder(np.angle(measured_s[k]) - np.angle(s_col[k]), 2 * math.pi)) < 1e-4


def test_a_wrong_model_would_fail(motor_cut, measured):
    """The measurement separates neighbouring frequencies: S at 13 rad/s is not S at 12."""
    h_u, _ = measured(4, 13.0)
    s_near = mimo.evaluate(motor_cut.S, 12.0)[:, 4]
    assert np.max(np.abs(-h_u - s_near)) > 1e-2 * np.linalg.norm(s_near)
