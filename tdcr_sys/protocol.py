"""The one protocol every result of tdcr_sys answers: data, text, figures, files.

A simulation, a stability analysis, a frequency or disturbance analysis, a
robustness range, a study report and a statics solution all answer:

* :meth:`Result.to_dict` -- the numbers, JSON-ready (what ``--json`` prints);
* :meth:`Result.report` -- the same as readable text (what the CLI prints);
* :meth:`Result.figures` -- its figures, ``{name: matplotlib Figure}``, in
  the order a reader should see them; the names are the file stems;
* :meth:`Result.save` -- those figures written into a folder, one file per
  figure and format, each through the package's one atomic writer.

A result computes its numbers when it is made; ``figures`` only draws them
(the drawing code in :mod:`tdcr_sys.plotting` takes numbers and computes
nothing), so a result can be saved in several formats, or shown in a
notebook, without running anything again.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["Result"]


class Result:
    """Base of every result type: :meth:`to_dict`, :meth:`report`, :meth:`figures`, :meth:`save`.

    Subclasses implement the first three; :meth:`save` is the same for all.
    """

    def to_dict(self) -> dict:
        """The result's numbers as JSON types (lists, floats, strings, None).

        Returns
        -------
        dict
        """
        raise NotImplementedError(f"{type(self).__name__} does not implement to_dict()")

    def report(self) -> str:
        """The result as text, as the command line prints it.

        Returns
        -------
        str
        """
        raise NotImplementedError(f"{type(self).__name__} does not implement report()")

    def figures(self) -> dict:
        """The result's figures, drawn from its numbers.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            File stem -> figure, in reading order (empty: no figures).
        """
        return {}

    def save(self, folder, formats=("png",), dpi: int | None = None) -> list[Path]:
        """Write :meth:`figures` into ``folder`` as ``<name>.<format>``, atomically.

        Parameters
        ----------
        folder : str or Path
            Output folder (created if missing).
        formats : str or sequence of str, optional
            Figure formats: ``png``, ``pdf``, ``svg`` (``"png,pdf"`` too).
        dpi : int, optional
            Resolution of PNG files, dots per inch (None: the house default).

        Returns
        -------
        list of Path
            The files written, figure by figure, format by format.
        """
        from tdcr_sys.plotting.style import check_dpi, check_formats, save_formats

        formats, dpi = check_formats(formats), check_dpi(dpi)
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        files = []
        for name, fig in self.figures().items():
            files += save_formats(fig, folder / name, formats, dpi)
        return files
