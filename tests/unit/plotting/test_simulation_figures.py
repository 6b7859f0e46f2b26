"""Simulation figures: checked on the figure objects (legends, aspect, overlaps, files).

Short runs (2 s of the circle, with and without the paper's disturbance,
and a figure-eight from a CSV file) are made once per module.
"""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tdcr_sys import simulate
from tdcr_sys.errors import ParameterError
from tdcr_sys.plotting import simulation as ps
from tdcr_sys.plotting.style import MIN_FONT_PT, PAGE_IN

DURATION = 2.0


@pytest.fixture(scope="module")
def clean():
    return simulate("circle", "none", duration=DURATION)


@pytest.fixture(scope="module")
def disturbed():
    return simulate("circle", "paper", duration=DURATION)


@pytest.fixture(scope="module")
def eight(tmp_path_factory):
    """A figure-eight read from a CSV file: a custom trajectory."""
    from tdcr_sys.scenarios import WaypointTrajectory

    t = np.linspace(0.0, 4.0, 41)
    rows = np.c_[t, 40 * np.sin(np.pi * t / 2), 25 * np.sin(np.pi * t), 100 + 0 * t]
    path = tmp_path_factory.mktemp("traj") / "eight.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z", comments="")
    return simulate(
        "circle", "none", duration=DURATION, trajectory=WaypointTrajectory.from_csv(path)
    )


@pytest.fixture(scope="module")
def pair(clean, disturbed):
    """The clean run with the disturbed one as its companion, as the figures draw them."""
    return clean.figure_data(disturbed)


@pytest.fixture(scope="module")
def figure(pair):
    fig = ps.paper_figure(pair)
    fig.canvas.draw()
    return fig


def _texts(fig):
    from matplotlib.text import Text

    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def _legends(fig):
    from matplotlib.legend import Legend

    return [lg for lg in fig.findobj(Legend) if lg.get_visible()]


def _legend_labels(fig) -> list[str]:
    return [t.get_text() for lg in _legends(fig) for t in lg.get_texts()]


def _panel(fig, title_start: str):
    """The subfigure whose title starts with ``title_start``."""
    for sf in fig.subfigs + [s for f in fig.subfigs for s in f.subfigs]:
        if sf._suptitle is not None and sf._suptitle.get_text().startswith(title_start):
            return sf
    raise AssertionError(f"no panel {title_start!r}")


def test_every_text_is_legible_at_print_size(figure):
    assert figure.get_figwidth() <= PAGE_IN + 1e-9
    small = [(t.get_text(), t.get_fontsize()) for t in _texts(figure) if t.get_fontsize() < 7.0]
    assert MIN_FONT_PT >= 7.0 and not small


def test_tendon_limits_and_line_styles_have_legend_entries(figure, clean):
    lo, hi = clean.system.robot.tendon_limits()
    labels = _legend_labels(_panel(figure, "(c)"))
    for k in range(3):
        entry = f"segment {k + 1}, limits {lo[3 * k]:.1f} and {hi[3 * k]:.1f} mm"
        assert entry in labels
    for j in range(3):
        assert f"tendon {j + 1}" in labels
    # the key's style is the one the tendon's lines are drawn with
    ax = _panel(figure, "(c)").axes[0]
    styles = {line.get_linestyle() for line in ax.get_lines()}
    legend = _panel(figure, "(c)").legends[0]
    for text, handle in zip(legend.get_texts(), legend.legend_handles):
        if text.get_text().startswith("tendon"):
            assert handle.get_linestyle() in styles


def test_limit_lines_are_at_the_limits(figure, clean):
    lo, hi = clean.system.robot.tendon_limits()
    ax = _panel(figure, "(c)").axes[0]
    flat = [
        line.get_ydata()[0]
        for line in ax.get_lines()
        if len(set(np.atleast_1d(line.get_ydata()))) == 1 and len(line.get_ydata()) == 2
    ]
    assert sorted(flat) == pytest.approx(sorted(set(lo) | set(hi)))


def test_3d_panel_has_equal_scales_and_marks_the_start_points(figure, clean):
    ax = _panel(figure, "(a)").axes[0]
    ranges = np.array([np.ptp(ax.get_xlim3d()), np.ptp(ax.get_ylim3d()), np.ptp(ax.get_zlim3d())])
    box = np.array(ax.get_box_aspect())
    assert box / box[0] == pytest.approx(ranges / ranges[0], rel=1e-6)
    labels = _legend_labels(_panel(figure, "(a)"))
    assert "$P_s$ (start)" in labels and "$P_d(0)$" in labels
    assert sum(lab.startswith("robot at ") for lab in labels) == 4
    # the desired path is drawn above the actual one
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert not ax.computed_zorder
    assert lines["desired $P_d$"].get_zorder() > lines["actual $P$"].get_zorder()
    assert lines["$P_s$ (start)"].get_data_3d()[2][0] == pytest.approx(clean.outputs["p"][2, 0])


def test_error_panel_shows_both_runs_and_the_settling_time(figure, clean, disturbed):
    b = _panel(figure, "(b)")
    labels = _legend_labels(b)
    assert "no disturbance" in labels and "paper disturbance" in labels
    ts = clean.metrics["settling_time_s"]
    assert f"settled from {ts:.3g} s" in labels
    log_ax = b.axes[1]
    assert log_ax.get_yscale() == "log"


def test_3d_axis_labels_stay_clear_of_the_legend(figure, pair):
    from matplotlib.legend import Legend

    for fig in (figure, ps.panel_figure("a", pair)):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        ax = next(a for a in fig.get_axes() if a.name == "3d")
        legend = next(lg for lg in fig.findobj(Legend) if "$P_d(0)$" in _legend_labels_of(lg))
        box = legend.get_window_extent(renderer)
        for label in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label):
            assert not label.get_window_extent(renderer).overlaps(box), label.get_text()
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1  # not cut at the page edge


def _legend_labels_of(legend) -> list[str]:
    return [t.get_text() for t in legend.get_texts()]


def test_no_legend_or_title_overlaps_another_one(figure):
    renderer = figure.canvas.get_renderer()
    boxes = [lg.get_window_extent(renderer) for lg in _legends(figure)]
    titles = [
        sf._suptitle for sf in figure.subfigs + [s for f in figure.subfigs for s in f.subfigs]
    ]
    boxes += [t.get_window_extent(renderer) for t in titles if t is not None]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), (a, b)
    # an axes' legend lies inside its own axes and outside every other axes
    axes = figure.get_axes()
    for ax in axes:
        if ax.get_legend() is None:
            continue
        box = ax.get_legend().get_window_extent(renderer)
        inner = ax.get_window_extent(renderer)
        assert inner.x0 - 1 <= box.x0 and box.x1 <= inner.x1 + 1
        for other in axes:
            if other is not ax and other.name != "3d":
                assert not box.overlaps(other.get_window_extent(renderer))


def test_disturbance_panel_draws_delta_and_the_difference(figure, clean, disturbed):
    d = _panel(figure, "(d)")
    top, bottom = d.axes
    # delta_k = k sin(2 pi t / 30) on every tendon of segment k (the paper's preset):
    # the three tendons of a segment coincide, so each segment is one line
    assert len(top.get_lines()) == 3
    line = top.get_lines()[1]  # segment 2
    t = line.get_xdata()
    assert line.get_ydata() == pytest.approx(2.0 * np.sin(2 * np.pi * t / 30.0), abs=1e-12)
    dq = (disturbed.outputs["q"] - clean.outputs["q"])[:, :: math.ceil(clean.time.size / 4000)]
    for line in bottom.get_lines():
        # every drawn difference is one tendon's (a segment's, where its tendons coincide)
        assert any(np.allclose(line.get_ydata(), row) for row in dq)
    labels = _legend_labels(d)
    # only the styles drawn are keyed: no tendon styles where the tendons coincide
    assert not any(lab.startswith("tendon") for lab in labels) or len(bottom.get_lines()) > 3


def test_the_disturbance_panel_states_the_compensation_not_a_claim(figure):
    top = _panel(figure, "(d)").axes[0]
    title = top.get_title(loc="left")
    assert "compensation $c$ = 1" in title and "fully compensated" not in title


def test_the_tendon_panel_shows_the_run_that_was_asked_for(clean, disturbed):
    """A disturbed run with a clean companion: panel (c) used to show the companion's tendons."""
    fig = ps.panel_figure("c", disturbed.figure_data(clean))
    gids = {line.get_gid() for line in fig.axes[0].get_lines() if line.get_gid()}
    assert gids == {"run:paper disturbance"}
    assert "paper disturbance" in fig._suptitle.get_text()


def test_the_robot_shapes_are_at_rounded_times(clean):
    """A 2 s run: shapes at 0, 2/3, 4/3 and 2 s, labelled 0.667 s, not truncated to 0.666 s."""
    times = [f"{t:.3g}" for t, _ in clean.traces().shapes]
    assert times == ["0", "0.667", "1.33", "2"]


def test_runs_on_different_grids_are_compared_at_common_times(clean, disturbed):
    import copy

    thin = copy.copy(clean)
    thin.time = clean.time[::7]
    thin.outputs = {k: clean.outputs[k][:, ::7] for k in ("p", "p_d", "e", "q", "psi")}
    t, dq = disturbed.figure_data(thin).difference
    assert t[0] == 0.0 and t[-1] <= thin.time[-1]
    # the thinned run is interpolated linearly between its samples
    expect = disturbed.outputs["q"][:, : t.size] - np.array(
        [np.interp(t, thin.time, row) for row in thin.outputs["q"]]
    )
    assert dq == pytest.approx(expect)


def test_no_axes_is_empty(figure, clean):
    for fig in (figure, ps.paper_figure(clean.figure_data())):
        for ax in fig.get_axes():
            if ax.name != "3d" and not ax.axison:  # a frameless legend holder
                assert ax.get_legend() is not None
                continue
            assert ax.get_lines() or ax.collections, ax.get_title()


def test_without_companion_the_tendon_panel_spans_the_page(clean):
    fig = ps.paper_figure(clean.figure_data())
    fig.canvas.draw()
    c = _panel(fig, "(c)")
    renderer = fig.canvas.get_renderer()
    assert c.axes[0].get_window_extent(renderer).width > 0.6 * fig.bbox.width
    titles = [sf._suptitle.get_text() for sf in fig.subfigs[0].subfigs] + [
        fig.subfigs[1]._suptitle.get_text()
    ]
    assert [s[:3] for s in titles] == ["(a)", "(b)", "(c)"]


def test_panel_files_have_the_titles_of_the_2x2(figure, pair):
    for panel in ps.PANELS:
        own = ps.panel_figure(panel, pair)
        text = own._suptitle.get_text()
        assert _panel(figure, f"({panel})")._suptitle.get_text() == text
        assert text == ps.panel_title(panel, pair)


def test_a_custom_trajectory_is_never_called_circle(eight):
    from tdcr_sys.traces import run_name

    name = run_name(eight)
    assert name != "circle"
    fig = ps.paper_figure(eight.figure_data())
    assert "circle" not in fig._suptitle.get_text()
    assert fig._suptitle.get_text().startswith(name)


@pytest.fixture(scope="module")
def written(tmp_path_factory, clean, disturbed):
    import dataclasses

    out = tmp_path_factory.mktemp("figures")
    run = dataclasses.replace(clean, companion=disturbed)
    return out, run.save(out, formats=("png", "pdf", "svg"), dpi=50)


def test_files_are_written_per_format_and_vector_files_are_valid(written, clean, disturbed):
    out, files = written
    names = [f.name for f in files]
    assert sorted(names) == sorted(ps.figure_names("circle", ("png", "pdf", "svg")))
    assert {p.name for p in out.iterdir()} == set(names)
    for f in files:
        data = f.read_bytes()
        if f.suffix == ".png":
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
            panel = f.stem.split("_")[1]
            size = (PAGE_IN,) if panel == "figure" else ps._PANEL_SIZE[panel]
            assert int.from_bytes(data[16:20], "big") == round(50 * size[0])
        elif f.suffix == ".pdf":
            assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
            # fonts embedded as TrueType, never as type 3 (refused by publishers)
            assert b"/FontFile2" in data and b"/Type3" not in data
        else:
            root = ET.parse(f).getroot()
            assert root.tag == "{http://www.w3.org/2000/svg}svg"
            # text stays text (editable), not glyph paths
            assert any(True for _ in root.iter("{http://www.w3.org/2000/svg}text"))


def test_vector_files_are_reproducible(tmp_path, clean):
    from tdcr_sys.plotting.style import save_formats

    a = save_formats(ps.panel_figure("c", clean.figure_data()), tmp_path / "one", "pdf,svg")
    b = save_formats(
        ps.panel_figure("c", clean.figure_data()), tmp_path / "two", ("PDF", "svg", "pdf")
    )
    assert [f.name for f in a] == ["one.pdf", "one.svg"]
    for x, y in zip(a, b, strict=True):
        assert x.read_bytes() == y.read_bytes(), x.name


def test_a_clean_run_alone_writes_no_disturbance_panel(tmp_path, clean):
    files = clean.save(tmp_path, formats="svg")
    assert [f.name for f in files] == [
        "circle_figure.svg",
        "circle_a_tracking.svg",
        "circle_b_error.svg",
        "circle_c_tendons.svg",
    ]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"formats": ("png", "jpg")}, "figure format"),
        ({"formats": ()}, "at least one"),
        ({"dpi": 10}, "dpi"),
        ({"dpi": 300.5}, "dpi"),
    ],
)
def test_bad_formats_and_dpi_are_refused_before_drawing(tmp_path, clean, kwargs, match):
    out = tmp_path / "out"
    with pytest.raises(ParameterError, match=match):
        clean.save(out, **kwargs)
    assert not out.exists()


def test_a_companion_with_the_same_disturbance_is_refused(clean):
    with pytest.raises(ParameterError, match="other disturbance setting"):
        clean.figure_data(clean)


def test_the_deprecated_entry_points_still_draw_and_write(tmp_path, clean, disturbed, pair):
    """SimulationResult.plot and the 0.1 names of plotting.simulation, kept for one release."""
    from matplotlib.figure import Figure

    fig = clean.plot(companion=disturbed)
    assert isinstance(fig, Figure) and fig._suptitle.get_text().startswith("circle trajectory")
    files = ps.write_figures(clean, tmp_path, disturbed, formats="svg")
    assert [f.name for f in files] == [f"{stem}.svg" for stem in ps.simulation_figures(pair)]
    ax = fig.subplots()
    ps.plot_error(ax, clean, disturbed)
    ps.plot_tendons(ax, clean)
    ps.plot_disturbance(ax, disturbed, clean)


def test_the_style_does_not_leak_into_the_users_rcparams(clean):
    import matplotlib

    before = dict(matplotlib.rcParams)
    ps.paper_figure(clean.figure_data())
    assert dict(matplotlib.rcParams) == before


def test_style_module_imports_without_matplotlib():
    code = (
        "import sys, tdcr_sys.plotting.style as s\n"
        "assert s.FORMATS == ('png', 'pdf', 'svg')\n"
        "print(any(m.startswith('matplotlib') for m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"
