"""Study report figures and report.md: labels, the spread band, formats, embedded images."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest
from support.study import grid_study

from tdcr_sys import study as st
from tdcr_sys.plotting import study as fs
from tdcr_sys.plotting.labels import label

SHORT = st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=0.02)


@pytest.fixture(scope="module")
def sampled(tmp_path_factory):
    """kp x omega_max with two samples of the phase each: repeated cases per value."""
    out = tmp_path_factory.mktemp("study") / "grid"
    sample = st.Sample(count=2, seed=5, params={"dist_phase": st.Uniform(0, 6)})
    st.run_study(grid_study(base=SHORT, sample=sample), out, workers=1)
    return out


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """One case per kp value, and a metric without any value (never settles in 0.02 s)."""
    out = tmp_path_factory.mktemp("study") / "sweep"
    study = grid_study(
        base=SHORT, sweep={"kp": [10, 20, 40]}, metrics=["max_error_mm", "settling_time_s"]
    )
    st.run_study(study, out, workers=1)
    return out


def _report(out, **kw):
    return st.report(out, margin_mm=1.0, **kw)


@pytest.fixture(scope="module")
def rep_sampled(sampled):
    return _report(sampled, formats="svg")


@pytest.fixture(scope="module")
def rep_sweep(sweep):
    return _report(sweep, formats="svg")


def _vs(rep, param):
    from tdcr_sys.study.aggregate import vs_data

    return fs.vs_figure(vs_data(rep, param))


def test_band_is_promised_only_with_repeated_cases(rep_sampled, rep_sweep):
    fig = _vs(rep_sampled, "kp")
    assert "band: 16\u201384 % of the cases" in fig._suptitle.get_text()
    fig = _vs(rep_sweep, "kp")
    assert "std" not in fig._suptitle.get_text() and "no spread" in fig._suptitle.get_text()
    assert not any(type(c).__name__ == "FillBetweenPolyCollection" for c in fig.axes[0].collections)


def test_a_metric_without_values_says_so_instead_of_an_empty_frame(rep_sweep):
    fig = _vs(rep_sweep, "kp")
    ax = next(a for a in fig.axes if a.get_title().startswith(label("settling_time_s")))
    assert any("never settled" in t.get_text() for t in ax.texts)


def test_a_metric_every_case_shares_says_its_value_instead_of_flat_ticks(rep_sweep, rep_sampled):
    import dataclasses

    import numpy as np

    from tdcr_sys.study.aggregate import vs_data

    data = vs_data(rep_sweep, "kp")
    first = data.panels[0]
    line = first.lines[0]
    n = len(line.ys)
    level = dataclasses.replace(
        line, ys=[0.5] * n, mean=np.full(len(line.xc), 0.5), low=line.mean, high=line.mean
    )
    flat = dataclasses.replace(first, lines=[level])
    fig = fs.vs_figure(dataclasses.replace(data, panels=[flat, *data.panels[1:]]))
    ax = fig.axes[0]
    assert ax.get_title() == "every case: 0.5"
    assert list(ax.get_yticks()) == []
    # the sweep's 0.02 s runs share their largest error (the start's): said, not ticked
    assert _vs(rep_sweep, "kp").axes[0].get_title().startswith("every case: ")
    # panels whose cases differ keep their ticks
    varied = [p for p in vs_data(rep_sampled, "kp").panels if fs._constant(p) is None]
    fig = _vs(rep_sampled, "kp")
    assert varied and all(fig.axes[i].get_yticks().size > 0 for i in range(len(varied)))


def test_axes_and_legends_show_labels_with_units_not_identifiers(rep_sampled):
    figs = rep_sampled.figures()
    vs = figs["vs_kp"]
    assert vs.axes[0].get_xlabel() == "gain $K_p$ [1/s]"
    from matplotlib.legend import Legend

    (legend,) = vs.findobj(Legend)
    assert legend.get_title().get_text() == label("omega_max")
    heat = figs["heatmap_max_error_mm__kp__omega_max"]
    texts = [heat.axes[0].get_xlabel(), heat.axes[0].get_ylabel(), heat.axes[0].get_title()]
    texts += [heat.axes[1].get_ylabel()]  # the colour bar
    for fig in figs.values():
        texts += [ax.get_title() for ax in fig.axes] + [ax.get_xlabel() for ax in fig.axes]
    raw = [t for t in texts if re.search(r"[a-z]_[a-z]", t.replace("$", " ")) and "$" not in t]
    assert not raw
    assert "[rad/s]" in heat.axes[0].get_ylabel()


def test_report_md_embeds_every_figure(sampled):
    rep = _report(sampled, formats=("png", "svg"), dpi=50)
    pngs = sorted(p.name for p in rep.files if p.suffix == ".png")
    images = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", rep.markdown)
    assert sorted(images) == pngs and pngs
    for name in pngs:
        stem = name[:-4]
        assert f"Also as [{stem}.svg]({stem}.svg)" in rep.markdown
    assert "$" not in "".join(re.findall(r"!\[([^\]]+)\]", rep.markdown))  # plain alt text
    for p in rep.files:
        if p.suffix == ".svg":
            assert ET.parse(p).getroot().tag.endswith("svg")


def test_svg_only_report_shows_the_svg(rep_sweep):
    assert "![metrics vs gain K_p](vs_kp.svg)" in rep_sweep.markdown
    assert {p.suffix for p in rep_sweep.files} == {".svg", ".md"}


def test_study_report_cli_takes_formats_and_dpi(sweep, rep_sweep, cli):
    width_in = rep_sweep.figures()["vs_kp"].get_figwidth()
    proc = cli("study", "report", str(sweep), "--figure-format", "png,pdf", "--dpi", "60")
    assert proc.returncode == 0, proc.stderr
    png = (sweep / "vs_kp.png").read_bytes()
    assert int.from_bytes(png[16:20], "big") == round(60 * width_in)
    assert (sweep / "vs_kp.pdf").read_bytes()[:5] == b"%PDF-"
    proc = cli("study", "report", str(sweep), "--figure-format", "gif")
    assert proc.returncode == 2 and "--figure-format" in proc.stderr
    proc = cli("study", "report", str(sweep), "--dpi", "5000")
    assert proc.returncode == 2 and "--dpi" in proc.stderr


def test_the_band_never_reaches_beyond_the_cases(rep_sampled):
    """A +-1 std band reached below zero for an error metric; the 16-84 % band cannot."""
    from tdcr_sys.study.aggregate import vs_data

    for panel in vs_data(rep_sampled, "kp").panels:
        for line in panel.lines:
            if line.ys:
                assert min(line.low) >= min(line.ys) - 1e-12
                assert max(line.high) <= max(line.ys) + 1e-12


def test_a_sampled_parameter_is_on_a_heat_map_only_when_asked_for(tmp_path):
    """The straight-start study's default heat map was over a random start angle."""
    out = tmp_path / "mc"
    sample = st.Sample(count=2, seed=5, params={"dist_phase": st.Uniform(0, 6)})
    st.run_study(grid_study(base=SHORT, sweep={"kp": [10, 30]}, sample=sample), out, workers=1)
    rep = _report(out, formats="svg")
    assert rep.y is None and not any(p.name.startswith("heatmap") for p in rep.files)
    rep = _report(out, formats="svg", x="kp", y="dist_phase")
    assert any(p.name.startswith("heatmap_") for p in rep.files)


def test_a_panel_tells_failed_cases_from_those_without_a_value(rep_sweep):
    """A failed case is no "never settled" one: the vs panel counts the two apart."""
    import types

    from tdcr_sys.study.aggregate import vs_data

    rows = [dict(r) for r in rep_sweep.rows]
    rows[0].update(status="failed", max_error_mm=None, settling_time_s=None)
    rep = types.SimpleNamespace(
        study=rep_sweep.study, rows=rows, plotted=rep_sweep.plotted, varied=rep_sweep.varied
    )
    data = vs_data(rep, "kp")
    by = {p.metric: p for p in data.panels}
    assert (by["max_error_mm"].missing, by["max_error_mm"].failed) == (0, 1)
    # the sweep never settles in 0.02 s: the two that ran lack it, the third failed
    assert (by["settling_time_s"].missing, by["settling_time_s"].failed) == (2, 1)
    fig = fs.vs_figure(data)
    titles = [a.get_title() for a in fig.axes]
    assert any(t.startswith("failed: 1 of 3 cases") for t in titles)
    ax = next(a for a in fig.axes if a.get_title().startswith(label("settling_time_s")))
    assert any("never settled: 2, failed: 1" in t.get_text() for t in ax.texts)
