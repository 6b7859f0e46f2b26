"""The direction-workspace figure (tdcr_sys.plotting.workspace): drawn from given numbers,
legible at print size, nothing cut or overlapping, the cells where the numbers put them."""

from __future__ import annotations

import numpy as np
import pytest

from tdcr_sys.plotting.style import MIN_FONT_PT
from tdcr_sys.plotting.workspace import direction_figure


@pytest.fixture(scope="module")
def figure():
    polar = np.arange(5.0, 180.0, 10.0)
    azimuth = np.arange(-175.0, 180.0, 10.0)
    reach = (polar[:, None] < 100.0) & (np.abs(azimuth[None, :]) < 150.0)
    fig = direction_figure(polar, azimuth, reach, (50.0, 0.0, 90.0), [("target", 180.0, 17.4)])
    fig.canvas.draw()
    return fig, reach


def _texts(fig):
    from matplotlib.text import Text

    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def test_size_and_text(figure):
    fig, _ = figure
    assert fig.get_size_inches()[0] <= 7.2
    for t in _texts(fig):
        assert t.get_fontsize() >= MIN_FONT_PT, t.get_text()


def test_nothing_is_cut_or_overlapping(figure):
    fig, _ = figure
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    boxes = []
    for t in _texts(fig):
        box = t.get_window_extent(renderer)
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1, t.get_text()
        assert page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1, t.get_text()
        boxes.append((t.get_text(), box))
    legend = fig.legends[0].get_window_extent(renderer)
    ax = fig.axes[0].get_window_extent(renderer)
    assert not legend.overlaps(ax)  # the legend is not over the data
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1 :]:
            assert not ba.overlaps(bb), (a, b)


def test_cells_are_the_numbers(figure):
    fig, reach = figure
    mesh = fig.axes[0].collections[0]
    assert np.array_equal(np.asarray(mesh.get_array()).reshape(reach.shape), reach.astype(float))
    labels = [h.get_label() for h in fig.legends[0].legend_handles]
    assert labels == ["reachable", "not reached", "target"]
