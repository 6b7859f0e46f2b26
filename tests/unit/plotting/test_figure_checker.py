"""The figure check itself, on figures made bad on purpose (and their good twins).

Each rule of :mod:`support.figures` gets a figure that breaks it and one
that does not, so a rule that stops seeing its defect, or starts seeing
defects everywhere, fails here and not in a pile of real figures.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.figures import RULES, check_figure, check_svg_diagram, rules_of, wording_problems

from tdcr_sys.plotting.style import new_figure


def _fig(w=3.5, h=2.6, layout="constrained"):
    fig = new_figure(w, h, layout=layout)
    fig.set_dpi(50)
    return fig


def _good():
    fig = _fig()
    ax = fig.subplots()
    t = np.linspace(0, 10, 200)
    ax.plot(t, np.sin(t), label="sine")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("height [mm]")
    ax.set_ylim(-1.2, 2.4)
    ax.legend(loc="upper right")
    return fig


def test_a_clean_figure_passes():
    assert check_figure(_good()) == []


def test_every_rule_has_a_name_and_problems_name_their_rule():
    assert len(set(RULES)) == len(RULES)
    assert rules_of(["ticks: a", "cut: b"]) == {"ticks", "cut"}


def test_width_and_small_text():
    fig = _fig(w=8.4)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("x [mm]", fontsize=5)
    ax.set_ylabel("y [mm]")
    assert {"width", "font"} <= rules_of(check_figure(fig))


def test_overlapping_tick_labels():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([0, 1e6], [0, 1])
    ax.set_xticks(np.linspace(0, 1e6, 12), [f"{v:.0f}" for v in np.linspace(0, 1e6, 12)])
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    assert "ticks" in rules_of(check_figure(fig))


def test_text_cut_by_the_edge_and_texts_over_texts():
    fig = _fig(layout=None)
    ax = fig.add_axes((0.2, 0.2, 0.7, 0.6))
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    fig.text(0.98, 0.5, "a note that runs off the page")
    fig.text(0.3, 0.9, "one title")
    fig.text(0.32, 0.9, "another title")
    found = rules_of(check_figure(fig))
    assert {"cut", "overlap"} <= found


def test_a_legend_over_the_data():
    fig = _fig()
    ax = fig.subplots()
    t = np.linspace(0, 10, 200)
    ax.plot(t, np.ones_like(t), label="flat")
    ax.axvline(5.0, color="k", ls="-.", label="event")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("height [mm]")
    ax.legend(loc="center")
    assert "legend" in rules_of(check_figure(fig))


def test_text_over_data_markers():
    fig = _fig()
    ax = fig.subplots()
    ax.scatter([0.5, 0.52], [0.5, 0.5], label="cases")
    ax.text(0.5, 0.5, "0.795", ha="center", va="center")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    assert "text-data" in rules_of(check_figure(fig))


def test_axis_offset_text():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([1.0, 1.0002], [0.0, 1.0])
    ax.ticklabel_format(axis="x", useOffset=1.0)
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    assert "offset" in rules_of(check_figure(fig))


def test_a_title_naming_a_run_that_is_not_all_that_is_drawn():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([0, 1], [1, 0], label="no disturbance", gid="run:no disturbance")
    ax.plot([0, 1], [0, 1], label="paper disturbance", gid="run:paper disturbance")
    ax.set_title("error, no disturbance")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|e| [mm]")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.4))
    assert "runs" in rules_of(check_figure(fig))
    ax.set_title("error, no disturbance and paper disturbance")
    assert "runs" not in rules_of(check_figure(fig))


def test_faint_lines():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], color="0.8")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    assert "faint" in rules_of(check_figure(fig))


def test_lines_of_one_colour_on_top_of_each_other_and_data_on_a_reference_line():
    fig = _fig()
    ax = fig.subplots()
    t = np.linspace(0, 1, 100)
    ax.plot(t, t, "-", color="C0", label="nonlinear")
    ax.plot(t, t, "--", color="C0", label="linearized")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    assert "hidden" in rules_of(check_figure(fig))
    fig = _fig()
    ax = fig.subplots()
    ax.plot(t, np.full_like(t, 0.9995), "b.-", label="spectral radius")
    ax.axhline(1.0, color="k", lw=0.8, label="|z| = 1")
    ax.set_xlabel("gain [1/s]")
    ax.set_ylabel("max |z|")
    assert "hidden" in rules_of(check_figure(fig))


def test_unexplained_dashed_reference_line():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([0, 10], [0, 1], label="data")
    ax.axvline(5.0, color="k", ls="--")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("gain")
    ax.legend(loc="upper left")
    assert "reference" in rules_of(check_figure(fig))
    ax.text(5.1, 0.1, "Nyquist frequency")
    assert "reference" not in rules_of(check_figure(fig))


def test_markers_on_the_edge_and_a_flat_axis():
    fig = _fig()
    ax = fig.subplots()
    ax.plot([-30.0, -2.0, 0.0], [0.0, 0.0, 0.0], "o", ms=6)
    ax.set_xlim(-30.2, 0.5)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [1/s]")
    assert {"edge", "flat-axis"} <= rules_of(check_figure(fig))


def test_missing_labels_unit_only_labels_and_sparse_log_ticks():
    fig = _fig()
    ax = fig.subplots()
    ax.loglog([10, 100], [1, 2])
    ax.set_ylabel("mm")
    found = check_figure(fig)
    assert {"no-label", "log-ticks"} <= rules_of(found)
    assert any("only 'mm'" in p for p in found) and any("x axis" in p for p in found)


def test_an_empty_panel_a_band_below_zero_and_a_long_title():
    fig = _fig()
    a, b = fig.subplots(1, 2)
    b.set_visible(False)
    x = np.arange(3.0)
    a.plot(x, [0.1, 0.2, 0.1])
    a.fill_between(x, [-0.1, 0.0, -0.1], [0.3, 0.4, 0.3])
    a.set_title("one\ntwo\nthree")
    a.set_xlabel("case")
    a.set_ylabel("error [mm]")
    assert {"empty", "band", "title"} <= rules_of(check_figure(fig))


def test_a_narrow_3d_box_and_a_legend_over_it():
    fig = _fig()
    ax = fig.add_subplot(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 100], label="tall")
    ax.set_box_aspect((1, 1, 8))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    assert "box3d" in rules_of(check_figure(fig))


@pytest.mark.parametrize(
    ("text", "bad"),
    [
        ("Im s [1/s] (linear within +-1)", True),
        ("||S||inf = 1.2", True),
        ("singular values of (I + L)^-1", True),
        ("Re l(j omega)", True),
        ("hole_angle = -1.334", True),
        ("$K_p$ = 30 1/s", True),
        ("start configuration $\\psi_s$ [1] [rad]", True),
        ("Singular Values", True),
        ("settling time [s] (6 n/a)", True),
        ("$\\|S\\|_\\infty$ = 1.2, $K_p$ = 30 s$^{-1}$", False),
        ("tendon length [mm]", False),
        ("gain $K_p$ [1/s]", False),
    ],
)
def test_wording(text, bad):
    assert bool(wording_problems(text)) is bad, wording_problems(text)


def test_a_wide_diagram_has_tiny_text_at_page_width():
    wide = (
        '<svg xmlns="http://www.w3.org/2000/svg" width="1700pt" height="380pt">'
        '<text font-size="10.00">block</text></svg>'
    )
    narrow = wide.replace("1700pt", "500pt")
    assert rules_of(check_svg_diagram(wide)) == {"font"}
    assert check_svg_diagram(narrow) == []
