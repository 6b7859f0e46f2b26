"""How style.save_figure writes a file: atomically, with the bytes Matplotlib gives."""

import io
import os

import pytest

from tdcr_sys.plotting.style import new_figure, save_figure, save_formats


def _figure():
    fig = new_figure(2.0, 1.5)
    fig.add_subplot().plot([0, 1, 2], [1, 0, 1])
    return fig


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_a_figure_is_the_bytes_savefig_gives(tmp_path, fmt):
    fig = _figure()
    path = save_figure(fig, tmp_path / f"f.{fmt}", dpi=50)
    meta = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}.get(fmt)
    buf = io.BytesIO()
    from tdcr_sys.plotting.style import style_context

    with style_context():
        fig.savefig(buf, format=fmt, dpi=50, **({"metadata": meta} if meta else {}))
    assert path.read_bytes() == buf.getvalue()
    assert os.listdir(tmp_path) == [f"f.{fmt}"]
    assert (os.stat(path).st_mode & 0o777) == 0o666 & ~_umask()


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("stop", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_an_interrupted_write_keeps_the_old_figure(tmp_path, monkeypatch, stop):
    """Half the bytes written, then Ctrl-C (or a full disk): the old file under the final
    name is untouched (--force overwrote it in place before) and no temporary file stays."""
    from matplotlib.figure import Figure

    path = tmp_path / "circle_figure.pdf"
    path.write_bytes(b"the old figure")

    def half(self, fname, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"%PDF-1.4 half")
        raise stop

    monkeypatch.setattr(Figure, "savefig", half)
    with pytest.raises((KeyboardInterrupt, OSError)) as info:
        save_formats(_figure(), tmp_path / "circle_figure", ("pdf",))
    if isinstance(stop, OSError):
        assert str(path) in str(info.value)  # the message names the file
    assert path.read_bytes() == b"the old figure"
    assert os.listdir(tmp_path) == ["circle_figure.pdf"]
