"""Every figure the package draws, and the gallery's, checked at its saved size.

One result of every kind (:mod:`support.figure_kinds`) draws its figures
once; :func:`support.figures.check_figure` reads them off the renderer at
50 dpi (the layout is in inches and points, the same at any dpi) in the
style they are written in.  A kind's figures that break a rule fail its
test with every problem listed.  Kinds that share results run on one
worker (``xdist_group``), so each result is made once.  Beside the rules,
the defects no rule can see (a run a panel should show, a level a figure
should draw) have tests of their own here and in ``tests/unit/plotting``.
"""

from __future__ import annotations

import numpy as np
import pytest
from support import figure_kinds as fk
from support.figures import check_figure

from tdcr_sys.plotting.style import style_context

DPI = 50
# Study names the figures show as the user wrote them.
NAMES = (
    "kp_speed_grid",
    "straight_start_montecarlo",
    "kp_speed_small",
    "disturbance_montecarlo",
    "rod_sensitivity_montecarlo",
)
GROUPS = {
    "simulation": ("simulation_circle", "simulation_spiral", "simulation_path"),
    "stability": (
        "stability_point",
        "stability_point_discrete",
        "stability_gains",
        "stability_boundary",
        "stability_path",
        "stability_saturation",
    ),
    "analyses": ("frequency", "disturbance", "robustness", "robustness_discrete", "agreement"),
    "study": ("study_grid", "study_sampled", "study_sensitivity", "study_recorded"),
}
# figure_gallery.py shows the kinds above (built the same way): checked there.
GALLERY = [n for n in fk.gallery_names() if n != "figure_gallery"]


def _kinds():
    for group, kinds in GROUPS.items():
        for kind in kinds:
            yield pytest.param(kind, marks=pytest.mark.xdist_group(f"figures-{group}"), id=kind)


def _problems(figs: dict, context_of) -> str:
    found = {}
    for stem, fig in figs.items():
        fig.set_dpi(DPI)
        problems = check_figure(fig, names=NAMES, context=context_of(fig))
        if problems:
            found[stem] = problems
    return "\n".join(f"{stem}:\n  " + "\n  ".join(p) for stem, p in found.items())


def test_every_kind_is_checked():
    assert {k for kinds in GROUPS.values() for k in kinds} == set(fk.KINDS)


@pytest.mark.parametrize("kind", list(_kinds()))
def test_every_figure_is_fit_for_print(kind):
    figs = fk.figures(kind)
    assert figs, kind
    problems = _problems(figs, lambda fig: style_context)
    assert not problems, problems


@pytest.mark.xdist_group("figures-study")
def test_a_monte_carlo_report_draws_the_sensitivity_figure():
    assert "sensitivity" in fk.figures("study_sensitivity")


@pytest.mark.xdist_group("figures-gallery")
@pytest.mark.parametrize("name", GALLERY)
def test_the_gallery_figures_are_fit_for_print(name):
    # the package's figures are saved in the house style, pyplot's as they are
    problems = _problems(
        fk.gallery_figures(name), lambda fig: style_context if fig.canvas.manager is None else None
    )
    assert not problems, problems


@pytest.mark.xdist_group("figures-gallery")
def test_the_figure_eight_is_drawn_whole():
    """The gallery's figure eight ran 4 s of its 12 s period: no eight was drawn."""
    _, names = fk.gallery_run("custom_trajectory")
    assert names["eight"].time[-1] == pytest.approx(names["PERIOD"])


@pytest.mark.xdist_group("figures-gallery")
def test_the_residual_error_is_drawn_where_it_can_be_seen():
    """A fraction of a mm on a linear +-80 mm axis was invisible: |e| gets a log axis."""
    figs, names = fk.gallery_run("figures_from_python")
    fig = figs["figures_from_python_2"]
    assert any(ax.get_yscale() == "log" for ax in fig.get_axes())
    residual = names["differential"].metrics["max_error_after_5s_mm"]
    log_ax = next(ax for ax in fig.get_axes() if ax.get_yscale() == "log")
    lo, hi = log_ax.get_ylim()
    # at least a tenth of the axis' decades lie below the residual
    assert np.log10(residual / lo) > 0.1 * np.log10(hi / lo)


@pytest.mark.xdist_group("figures-stability")
def test_the_saturation_figure_draws_every_level_the_study_bisected():
    """The text named the 5 % level, the figure drew only 1 %."""
    ss = fk.result("stability_saturation")
    fig = fk.figures("stability_saturation")["stability_saturation"]
    ax = next(a for a in fig.get_axes() if a.get_title() == "where the linear prediction fails")
    flat = {round(float(li.get_ydata()[0]), 6) for li in ax.get_lines() if len(li.get_ydata()) == 2}
    assert {c["level"] for c in ss.crossings} <= flat
