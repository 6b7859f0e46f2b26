"""The text reports say what was measured: no round-off digits, readable lines, honest words."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdcr_sys import stability as st
from tdcr_sys.stability.frequency import cut_margins, loop_transfer
from tdcr_sys.stability.frequency_report import format_cut
from tdcr_sys.stability.report import WIDTH, fmt_eig, format_report, group_summary, wrap
from tdcr_sys.stability.robustness import ConfirmationRun
from tdcr_sys.stability.robustness_report import describe_run


@pytest.mark.parametrize(
    "z, text",
    [
        (complex(-30.0, -1.69e-10), "-30"),  # the bent target's task modes
        (complex(0.97, -2.0367e-11), "0.97"),  # the 1 ms loop's task modes
        (complex(1.0, 3.13e-11), "1"),
        (complex(-3.3e-15, 0.0), "0"),
        (complex(-1.0, 2.0), "-1+2j"),  # a real oscillation keeps its imaginary part
        (complex(-0.05, 1e-6), "-0.05+1e-06j"),
        (complex(-2.7892779, 0.0), "-2.7892779"),
    ],
)
def test_eigenvalues_print_without_round_off(z, text):
    assert fmt_eig(z, 8) == text


def test_discrete_eigenvalues_of_the_analysis_print_as_real(an_circle_dt):
    """The 1 ms loop's table printed 0.97-2.03671e-11j for real task modes."""
    text = format_report(an_circle_dt)
    table = text.split("eigenvalues of A", 1)[1].split("(continuous loop", 1)[0]
    rows = [ln.split()[1] for ln in table.splitlines() if ln[:4].strip().isdigit()]
    assert rows == ["0.97"] * 3 + ["0.99721072", "0.99828755", "0.99947607"] + ["1"] * 3
    assert group_summary(an_circle_dt.modes, "task") == "0.97 (x3)"


def test_the_verdict_is_a_wrapped_paragraph(an_circle):
    text = format_report(an_circle)
    verdict = text.split("verdict: ", 1)[1]
    assert all(len(line) <= WIDTH for line in verdict.splitlines())
    assert " ".join(verdict.split()) == " ".join(an_circle.verdict.split())
    assert len(verdict.splitlines()) > 3  # it was one line of ~860 characters


def test_wrap_keeps_words_and_indents():
    text = "x " * 150
    lines = wrap("verdict:", text, "  ").splitlines()
    assert lines[0].startswith("  verdict: x") and all(ln.startswith("    ") for ln in lines[1:])
    assert all(len(ln) <= WIDTH for ln in lines)
    assert " ".join(" ".join(lines).split()[1:]) == " ".join(text.split())


def test_a_disk_margin_of_two_is_every_gain(eq_circle):
    """The continuous v_cmd cut: alpha = 2 printed as gain x [3.138e-11, 3.187e+10]."""
    cm = cut_margins(loop_transfer(eq_circle, "v_cmd", 0.0))
    alpha = cm.mimo["disk_balanced"]["alpha"]
    assert 2.0 - 1e-6 < alpha <= 2.0  # 2 to round-off
    text = format_cut(cm)
    assert "every gain > 0 (alpha = 2 to round-off)" in text
    assert "e-11" not in text and "e+10" not in text, text


def test_a_disk_margin_below_two_keeps_its_range(motor_cut_1ms):
    text = format_cut(cut_margins(motor_cut_1ms))
    assert text.count("gain x [") == 3 and "every gain" not in text


def _run(nonlinear, linear, stable=True):
    t = np.linspace(0.0, 1.0, 3)
    return ConfirmationRun(
        kind="d",
        value=1024.0,
        expected_stable=stable,
        measure=-1.0 if stable else 1.0,
        duration_s=0.5,
        linear_ratio=linear,
        nonlinear_ratio=nonlinear,
        peak_rad=2e-4,
        time=t,
        deviation=t,
        linear_deviation=t,
    )


def test_a_run_agrees_with_its_linearization_only_by_about_as_much():
    """d = 1024 decayed x2.39e-11 against x2.94e-25: 14 orders, not "as predicted"."""
    text = describe_run(_run(2.39e-11, 2.94e-25))
    assert "as the linearization predicts" not in text
    assert "stable as the linearization says" in text and "8.1e+13 times" in text
    assert "as the linearization predicts" in describe_run(_run(9.16, 8.89, stable=False))
    assert "1/3 of" in describe_run(_run(0.1, 0.3))
    assert "UNLIKE" in describe_run(_run(0.5, 3.0, stable=False))


def test_robustness_text_of_the_discrete_d_range(eq_circle):
    """The run outside the 1 ms loop's d range: grows, but far less than its linearization."""
    r = st.robustness.stable_range(eq_circle, 1e-3, "d")
    outside = [run for run in r.runs if not run.expected_stable]
    assert outside and outside[0].linear_ratio > 1e6 * outside[0].nonlinear_ratio
    text = describe_run(outside[0])
    assert "unstable as the linearization says, but its factor is 1/" in text
    assert math.isfinite(outside[0].nonlinear_ratio)
