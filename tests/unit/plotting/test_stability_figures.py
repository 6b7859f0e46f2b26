"""Stability figures, checked on the figure objects with hand-made study results.

The analysis itself is tested in tests/unit/stability; here the inputs are
small results with known eigenvalues, so each property of a figure (where
a marker is, which ticks an axis has) has an answer known in advance.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tdcr_sys.plotting import stability as fs
from tdcr_sys.stability.path import PathStudy
from tdcr_sys.stability.studies import GainStudy


def _analysis(dt=1e-3):
    kp, k0 = 30.0, 1.0
    modes = []
    for kind, s_values in (
        ("task", [-kp] * 3),
        ("null", [-1.0, -2.0, -3.0]),
        ("common", [0.0] * 3),
    ):
        for s in s_values:
            z = complex(np.exp(s * dt)) if dt else complex(s)
            modes.append(SimpleNamespace(kind=kind, eigenvalue=z, s=complex(s)))
    cont = [SimpleNamespace(kind=m.kind, eigenvalue=m.s) for m in modes]
    eq = SimpleNamespace(target=np.array([50.0, 0.0, 90.0]), kp=kp, k0=k0)
    return SimpleNamespace(modes=modes, modes_continuous=cont, dt=dt, equilibrium=eq, stable=True)


def _gains(null_moves=False):
    sweep = []
    for kpdt in np.linspace(0.1, 2.5, 7):
        null = [[1 - d * (1 + (kpdt if null_moves else 0)), 0.0] for d in (0.001, 0.002, 0.003)]
        sweep.append(
            {
                "kp": kpdt / 1e-3,
                "kp_dt": kpdt,
                "task": [[1 - kpdt, 0.0]] * 3,
                "null": null,
                "common": [[1.0, 0.0]] * 3,
                "radius": max(1.0, abs(1 - kpdt)),
            }
        )
    return GainStudy(dt=1e-3, kp_sweep=sweep, kp_boundary=2000.0, kp_boundary_dt=2.0)


def _path(missing=(2,)):
    points = []
    for i, t in enumerate(np.linspace(0, 30, 6)):
        if i in missing:
            points.append({"t": t, "equilibrium": False, "reason": "x", "stable": False})
            continue
        points.append(
            {
                "t": t,
                "equilibrium": True,
                "task": [[-30.0, 0.0]] * 3,
                "null_continuous": [[-0.05, 0.0], [-1.0, 0.0], [-3.0, 0.0]],
                "min_theta": 0.3,
                "sigma_min_J": 40.0,
            }
        )
    return PathStudy("circle", 0.0, 30.0, 1.0, points, True, len(points) - len(missing), None)


def _labels(fig):
    from matplotlib.legend import Legend

    return [t.get_text() for lg in fig.findobj(Legend) for t in lg.get_texts()]


def test_point_figure_has_a_zoom_near_z_1_showing_every_slow_mode():
    fig = fs.point_figure(_analysis())
    s_ax, z_ax, zoom = fig.get_axes()
    assert "near z = 1" in zoom.get_title() and zoom.get_xlabel() == "Re z \u2212 1"
    lo, hi = zoom.get_xlim()
    # the zoom shows z - 1: no "+1" offset in the corner
    slow = [np.exp(-d * 1e-3) - 1.0 for d in (1.0, 2.0, 3.0)] + [0.0]
    assert all(lo < z < hi for z in slow)
    # the zoom spreads the slow modes over at least a tenth of its width each
    assert (max(slow) - min(slow)) / (hi - lo) > 0.1
    assert not lo < np.exp(-30e-3) - 1.0 < hi  # the task modes are far outside it


def test_an_eigenvalue_map_of_real_modes_has_no_imaginary_axis():
    """All modes real: the s-plane's Im axis (+-0.04 around 0) used to say nothing."""
    fig = fs.point_figure(_analysis(dt=0.0))
    fig.canvas.draw()
    for ax in fig.get_axes():
        assert list(ax.get_yticks()) == [] and "all real" in ax.get_ylabel()


def test_coinciding_modes_are_drawn_distinguishably_and_counted():
    fig = fs.point_figure(_analysis(dt=0.0))
    ax = fig.get_axes()[0]
    markers = {
        line.get_label(): (line.get_marker(), line.get_markersize()) for line in ax.get_lines()
    }
    kinds = [markers[k] for k in ("task space (3)", "null space (3)", "common mode (3)")]
    assert len({m for m, _ in kinds}) == 3 and len({s for _, s in kinds}) == 3
    counts = [t.get_text() for t in ax.texts]
    assert counts.count("\u00d73") == 2  # three task modes at -30, three common at 0


def test_null_space_fixed_over_kp_is_said_once_and_moving_is_coloured():
    fixed = fs.gains_figure(_gains())
    assert any("any $K_p$" in t for t in _labels(fixed))
    moving = fs.gains_figure(_gains(null_moves=True))
    assert any("null space (colour" in t for t in _labels(moving))
    ax = moving.get_axes()[0]
    # one hollow triangle set per Kp value: distinguishable from the filled task dots
    hollow = [c for c in ax.collections if c.get_facecolor().size == 0]
    assert len(hollow) == 7


def test_gain_figure_without_a_nonlinear_check_says_so():
    fig = fs.gains_figure(_gains())
    texts = [t.get_text() for t in fig.get_axes()[3].texts]
    assert texts == ["no nonlinear check in this study"]


def test_no_clean_equilibrium_is_marked_on_the_top_edge_not_at_zero():
    fig = fs.path_figure([_path()])
    ax = fig.get_axes()[0]
    line = next(li for li in ax.get_lines() if li.get_label().startswith("no clean equilibrium"))
    assert list(line.get_xdata()) == [12.0]
    assert list(line.get_ydata()) == [0.96]  # axes fraction
    assert line.get_transform().contains_branch_seperately(ax.transAxes)[1]


def test_symlog_axis_has_ticks_in_every_decade():
    fig = fs.path_figure([_path()])
    fig.canvas.draw()
    ax = fig.get_axes()[0]
    lo, hi = ax.get_ylim()
    ticks = {float(t) for t in ax.get_yticks() if lo <= t <= hi}
    # from the slow mode (-0.05) to the task modes (-30): every decade
    assert {-10.0, -1.0, -0.1} <= ticks
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert "\u22120.1" in labels  # the slow mode's decade is labelled, with a minus sign
    assert not any("10^" in s or "$" in s for s in labels)


def test_the_spectral_radius_is_drawn_apart_from_the_unit_circle():
    """0.9995 used to sit on the |z| = 1 line: |z| - 1 on a symlog axis keeps them apart."""
    fig = fs.gains_figure(_gains())
    ax = next(a for a in fig.get_axes() if a.get_title().startswith("stability boundary"))
    assert ax.get_yscale() == "symlog"
    null = next(li for li in ax.get_lines() if li.get_label() == "null space")
    assert np.allclose(null.get_ydata(), -0.001)


def test_labels_have_no_raw_identifiers():
    texts = []
    for fig in (fs.gains_figure(_gains()), fs.path_figure([_path()]), fs.point_figure(_analysis())):
        fig.canvas.draw()
        texts += [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    raw = [t for t in texts if "_" in t and "$" not in t]
    assert not raw


_HEADS = {".png": b"\x89PNG\r", ".pdf": b"%PDF-", ".svg": b"<?xml"}


def test_save_writes_every_format_asked_for(tmp_path):
    files = _path().save(tmp_path, ("png", "pdf", "svg"), dpi=60)
    assert [f.name for f in files] == [f"stability_path.{x}" for x in ("png", "pdf", "svg")]
    for f in files:
        assert f.read_bytes()[:5] == _HEADS[f.suffix]


@pytest.mark.parametrize("suffix", [".png", ".pdf", ".svg"])
def test_the_deprecated_plot_writes_the_format_of_the_suffix(tmp_path, suffix):
    out = _path().plot(tmp_path / f"path{suffix}")
    assert out.read_bytes()[:5] == _HEADS[suffix]


def test_stability_cli_refuses_a_bad_figure_format_before_analysing(tmp_path, cli):
    proc = cli("stability", "--plot", str(tmp_path / "p"), "--figure-format", "png,gif")
    assert proc.returncode == 2
    assert "--figure-format" in proc.stderr and "svg" in proc.stderr
    proc = cli("stability", "--plot", str(tmp_path / "p"), "--dpi", "20")
    assert proc.returncode == 2 and "--dpi" in proc.stderr
    assert not (tmp_path / "p").exists()
