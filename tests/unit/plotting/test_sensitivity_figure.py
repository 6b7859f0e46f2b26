"""The sensitivity figure: fit for print, one panel per metric with indices, coloured by sign."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.figures import check_figure

from tdcr_sys.errors import ParameterError
from tdcr_sys.plotting.sensitivity import sensitivity_figure
from tdcr_sys.plotting.style import style_context
from tdcr_sys.study.sensitivity import MIN_CASES, sensitivity

PARAMS = [
    "plant.youngs_modulus",
    "plant.backbone_radius",
    "plant.tip_force_magnitude",
    "plant.tip_force_azimuth",
    "plant.tip_force_cos_polar",
]


def study_rows(n: int = 200, seed: int = 2) -> list:
    """Rows like the rod Monte Carlo's: the load's magnitude and the stiffness matter."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        e, r = rng.uniform(43.2, 64.8), rng.uniform(0.475, 0.525)
        f, phi, c = rng.uniform(0, 1), rng.uniform(0, 2 * math.pi), rng.uniform(-1, 1)
        k = e * r**4
        settle = 5.0 + 3.0 * f / k * (1.0 - 0.5 * c) + rng.normal(0, 0.1)
        rows.append(
            {
                "status": "ok",
                **dict(zip(PARAMS, (e, r, f, phi, c))),
                "settling_time_s": settle if settle < 9.5 else None,
                "rms_error_after_settling_mm": 0.2 + 0.1 * f + rng.normal(0, 0.01),
                "max_error_mm": 80.0 + 5 * f * math.cos(phi),
            }
        )
    return rows


def test_the_sensitivity_figure_is_fit_for_print():
    metrics = ["settling_time_s", "rms_error_after_settling_mm", "max_error_mm"]
    res = sensitivity(study_rows(), PARAMS, metrics, "rodsensitivity")
    figs = res.figures()
    assert list(figs) == ["sensitivity"]
    fig = figs["sensitivity"]
    fig.set_dpi(50)
    problems = check_figure(fig, names=("rodsensitivity",), context=style_context)
    assert not problems, problems
    axes = [ax for ax in fig.axes if ax.patches]
    assert len(axes) == 3
    # the magnitude leads the error after settling, and the metric rises with it
    bars = axes[1].patches
    widths = [b.get_width() for b in bars]
    assert int(np.argmax(widths)) == PARAMS.index("plant.tip_force_magnitude")
    # a falling trend is drawn in the other colour (the modulus stiffens the rod)
    first = axes[0].patches
    assert first[0].get_facecolor() != first[2].get_facecolor()


def test_a_single_metric_draws_one_panel_and_names_the_parameters():
    res = sensitivity(study_rows(MIN_CASES), PARAMS, ["max_error_mm"], "rodsensitivity")
    fig = sensitivity_figure(res)
    panels = [ax for ax in fig.axes if ax.patches]
    assert len(panels) == 1
    ticks = [t.get_text() for t in panels[0].get_yticklabels()]
    assert ticks[0].startswith("Young") and all("plant." not in t for t in ticks)


def test_indices_of_no_metric_are_refused_by_name():
    res = sensitivity(study_rows(MIN_CASES - 1), PARAMS, ["max_error_mm"], "few")
    assert res.figures() == {}
    with pytest.raises(ParameterError, match="no metric has sensitivity indices"):
        sensitivity_figure(res)
