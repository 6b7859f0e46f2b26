"""The report of a study folder: figures and a markdown table of the best and worst cases.

:func:`report` reads a study folder (see :mod:`tdcr_sys.study.storage`),
writes figures (PNG, PDF or SVG: metrics vs each parameter with the spread
over the others, heat maps over two parameters with the cases at the
tendon limits hatched; their numbers from :mod:`tdcr_sys.study.aggregate`,
drawn by :mod:`tdcr_sys.plotting.study`; for a study with sampled
parameters, the first-order Sobol indices of each metric on each varied
parameter, :mod:`tdcr_sys.study.sensitivity`) and ``report.md``, which
shows the figures (Markdown images), and returns a :class:`Report`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import atomic_write, jsonable
from tdcr_sys.protocol import Result
from tdcr_sys.study.spec import HIGHER_IS_BETTER, LIST_METRICS, Study
from tdcr_sys.study.storage import at_limit, has_value, load_results, load_study_folder
from tdcr_sys.validation import check_integer, check_number

__all__ = ["Report", "report", "REPORT_MD"]

REPORT_MD = "report.md"


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _md_table(columns, rows) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c)).replace("|", "/") for c in columns) + " |")
    return "\n".join(lines)


def _ranked(rows, metric):
    """OK rows best first; rows without a value (e.g. never settled) last."""
    sign = -1.0 if metric.split("[")[0] in HIGHER_IS_BETTER else 1.0
    ok = [r for r in rows if r.get("status") == "ok"]
    have = sorted((r for r in ok if has_value(r.get(metric))), key=lambda r: sign * r[metric])
    none = [r for r in ok if not has_value(r.get(metric))]
    return have + none


def _scalar_metric_columns(study: Study, rows: list[dict], requested: bool = False) -> list[str]:
    names = study.metrics if requested else study.metric_names()
    cols = [m for m in names if m not in LIST_METRICS]
    return [c for c in cols if any(c in r for r in rows)]


@dataclass
class Report(Result):
    """The report of a study folder (what :func:`report` found and wrote).

    Parameters
    ----------
    files : list of Path
        Figures (each in every format asked for) and ``report.md`` written.
    markdown : str
        The report text (best/worst table, failures, the figures as images).
    study : Study
        The study last run in the folder.
    rows : list of dict
        The result rows (one per finished case).
    out_dir : Path
        The study folder.
    metrics : list of str
        Scalar metric columns of the tables.
    plotted : list of str
        Metrics drawn in the figures (the requested ones).
    varied : list of str
        Varied parameters that take more than one value in the rows.
    rank : str
        Metric of the best/worst table.
    top : int
        Rows in the best and in the worst table.
    margin_mm : float
        Tendon margin below which a case counts as at the limits, mm.
    x, y : str or None
        Parameters of the heat maps (None: no heat maps).
    bins : int or None
        Bins per sampled heat-map axis (None: about 4 cases per cell).
    sensitivity : tdcr_sys.study.sensitivity.Sensitivity or None
        Indices of the plotted metrics (None: the study samples nothing).
    """

    files: list = field(default_factory=list)
    markdown: str = ""
    study: Study | None = None
    rows: list = field(default_factory=list)
    out_dir: Path | None = None
    metrics: list = field(default_factory=list)
    plotted: list = field(default_factory=list)
    varied: list = field(default_factory=list)
    rank: str | None = None
    top: int = 5
    margin_mm: float = 1.0
    x: str | None = None
    y: str | None = None
    bins: int | None = None
    sensitivity: object = None

    def figures(self) -> dict:
        """The report's figures: ``vs_<param>`` per varied parameter, then the heat maps.

        ``heatmap_<metric>__<x>__<y>`` for each plotted metric, when the
        report has two heat-map parameters.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            File stem -> figure (see :mod:`tdcr_sys.plotting.study`).
        """
        from tdcr_sys.plotting.study import heatmap_figure, vs_figure
        from tdcr_sys.study import aggregate

        out = {}
        for p in self.varied:
            out[f"vs_{aggregate.file_part(p)}"] = vs_figure(aggregate.vs_data(self, p))
        if self.sensitivity is not None:
            out.update(self.sensitivity.figures())
        x, y = self.x, self.y
        if x is None or y is None or x == y:
            return out
        axes = aggregate.heatmap_axes(self)
        for m in self.plotted:
            name = f"heatmap_{aggregate.file_part(m)}__{aggregate.file_part(x)}__"
            name += aggregate.file_part(y)
            out[name] = heatmap_figure(aggregate.heatmap_data(self, m, axes))
        return out

    def report(self) -> str:
        """The markdown report (see :meth:`to_markdown`), as ``tdcr-sys study report`` prints it.

        Returns
        -------
        str
        """
        return self.markdown or self.to_markdown()

    def plot(self) -> dict:
        """Deprecated (use :meth:`figures`): file name with ``.png`` -> matplotlib Figure.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
        """
        return {f"{stem}.png": fig for stem, fig in self.figures().items()}

    def to_markdown(self) -> str:
        """The markdown report: counts, best/worst tables, failed cases, the figures as images."""
        return _report_markdown(self)

    def to_dict(self) -> dict:
        """JSON form: the settings, the case counts and the files written."""
        ok = [r for r in self.rows if r.get("status") == "ok"]
        return jsonable(
            {
                "study": self.study.name if self.study is not None else None,
                "out_dir": self.out_dir,
                "cases": len(self.rows),
                "ok": len(ok),
                "failed": len(self.rows) - len(ok),
                "at_limit": sum(1 for r in ok if at_limit(r, self.margin_mm)),
                "metrics": self.metrics,
                "rank": self.rank,
                "top": self.top,
                "margin_mm": self.margin_mm,
                "x": self.x,
                "y": self.y,
                "bins": self.bins,
                "files": self.files,
                "sensitivity": self.sensitivity.to_dict() if self.sensitivity else None,
            }
        )


def _report_markdown(rep: Report) -> str:
    study, rows, rank, top, margin_mm = rep.study, rep.rows, rep.rank, rep.top, rep.margin_mm
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    limits = [r for r in ok if at_limit(r, margin_mm)]
    ranked = _ranked(rows, rank)
    cols = ["case"] + study.varied + [rank] + [m for m in rep.metrics if m != rank]
    better = "higher" if rank.split("[")[0] in HIGHER_IS_BETTER else "lower"
    lines = [
        f"# Study {study.name}",
        "",
        f"{len(rows)} cases: {len(ok)} ok, {len(failed)} failed; {len(limits)} at the tendon "
        f"limits (hold, violation or margin < {margin_mm:g} mm).",
        "",
        f"## Best {min(top, len(ranked))} by {rank} ({better} is better)",
        "",
        _md_table(cols, ranked[:top]),
        "",
        f"## Worst {min(top, len(ranked))} by {rank}",
        "",
        _md_table(cols, list(reversed(ranked))[:top]),
        "",
        "– = no value (settling_time_s and the errors after settling: never settled "
        "within the run).",
        "",
    ]
    if failed:
        lines += [f"## Failed cases ({len(failed)})", ""]
        lines += [_md_table(["case"] + study.varied + ["error"], failed[: 2 * top]), ""]
    if rep.sensitivity is not None:
        lines.append(rep.sensitivity.to_markdown())
    lines += _figure_markdown(rep)
    return "\n".join(lines) + "\n"


# Formats a Markdown viewer shows inline, in the order they are preferred.
_INLINE = (".png", ".svg")


def _figure_caption(stem: str) -> str:
    """Alt text of a report figure from its file name (``vs_kp``, ``heatmap_m__x__y``)."""
    from tdcr_sys.plotting.labels import label

    if stem == "sensitivity":
        return "first-order Sobol indices of the metrics"
    if stem.startswith("vs_"):
        return f"metrics vs {label(stem[3:], unit=False, plain=True)}"
    parts = stem[len("heatmap_") :].split("__")
    if stem.startswith("heatmap_") and len(parts) == 3:
        m, x, y = (label(p, unit=False, plain=True) for p in parts)
        return f"{m} over {x} and {y}"
    return stem


def _figure_markdown(rep: Report) -> list[str]:
    """The figures as Markdown images (PNG, else SVG), the other formats as links."""
    stems: dict[str, list[Path]] = {}
    for f in rep.files:
        f = Path(f)
        if f.name != REPORT_MD:
            stems.setdefault(f.stem, []).append(f)
    if not stems:
        return []
    lines = ["## Figures", ""]
    for stem, files in stems.items():
        names = {f.suffix: f.relative_to(rep.out_dir).as_posix() for f in files}
        shown = next((names[s] for s in _INLINE if s in names), None)
        caption = _figure_caption(stem)
        if shown is not None:
            lines += [f"![{caption}]({shown})", ""]
        others = [f"[{n}]({n})" for s, n in names.items() if n != shown]
        lines += (
            [(f"{caption}: " if shown is None else "Also as ") + ", ".join(others), ""]
            if others
            else []
        )
    return lines


def _check_axes(study: Study, x, y) -> None:
    for key, name in (("x", x), ("y", y)):
        if name is not None and name not in study.varied:
            raise ParameterError(
                f"--{key}: {name!r} is not a varied parameter; varied: {study.varied}",
                name=key,
                value=name,
                allowed=study.varied,
            )
    if x is not None and x == y:
        # A heat map needs two parameters.
        raise ParameterError(
            f"--x and --y: give two different parameters, got {x!r} twice", name="y", value=y
        )


def _heatmap_parameters(study: Study, varied: list[str], x, y) -> tuple:
    """x and y of the heat maps: as given, else the first multi-valued swept parameters.

    A sampled parameter is on a heat map only when asked for: a Monte
    Carlo's samples (a random start, a phase) are the spread the ``vs_``
    figures show, and a map over one of them is a map over noise.
    """
    sweep_multi = [p for p in study.sweep if p in varied]
    order = [p for p in sweep_multi if p not in (x, y)]
    x = x or (order.pop(0) if order else None)
    y = y or (order.pop(0) if order else None)
    return x, y


def _prepare(out: Path, x, y, rank, top, margin_mm, bins) -> Report:
    """The report's settings from the folder and the options, checked."""
    study = load_study_folder(out)
    rows = load_results(out)
    if not rows:
        raise ParameterError(f"{str(out)!r} holds no finished case yet", name="out_dir", value=out)
    top = check_integer("top", top, lo=1)
    margin_mm = check_number("margin_mm", margin_mm)
    metrics = _scalar_metric_columns(study, rows)
    plotted = _scalar_metric_columns(study, rows, requested=True) or metrics
    varied = [p for p in study.varied if len({r.get(p) for r in rows}) > 1]
    _check_axes(study, x, y)
    rank = rank or plotted[0]
    if rank not in metrics:
        raise ParameterError(
            f"--rank: {rank!r} is not a scalar metric of the study; metrics: {metrics}",
            name="rank",
            value=rank,
            allowed=metrics,
        )
    x, y = _heatmap_parameters(study, varied, x, y)
    sens = None
    if study.sampled:
        from tdcr_sys.study.sensitivity import sensitivity

        # A Monte Carlo's question is which input moves a metric: indices
        # of the plotted metrics on every numeric varied parameter.
        sens = sensitivity(rows, varied, plotted, study.name)
    return Report(
        study=study,
        rows=rows,
        out_dir=out,
        metrics=metrics,
        plotted=plotted,
        varied=varied,
        rank=rank,
        top=top,
        margin_mm=margin_mm,
        x=x,
        y=y,
        bins=bins,
        sensitivity=sens,
    )


def report(
    out_dir,
    x: str | None = None,
    y: str | None = None,
    rank: str | None = None,
    top: int = 5,
    margin_mm: float = 1.0,
    bins: int | None = None,
    formats=("png",),
    dpi: int | None = None,
) -> Report:
    """Plots and a best/worst table of a study folder.

    Writes ``vs_<param>.png`` (each metric vs one parameter: points, mean
    and, where cases repeat a value, a +-1 std band over the other
    parameters and samples, one line per value of another swept
    parameter), ``heatmap_<metric>__<x>__<y>.png`` (mean of each metric
    over two parameters; sampled parameters are binned; cells with a case
    at the tendon limits are hatched, see :func:`at_limit`),
    ``sensitivity.png`` for a study with sampled parameters (first-order
    Sobol indices of each metric, :mod:`tdcr_sys.study.sensitivity`; from
    100 cases with a value on), each also as PDF or SVG if asked, and
    ``report.md``, which shows the figures and the indices' table.

    Parameters
    ----------
    out_dir : str or Path
        Study folder.
    x, y : str, optional
        Parameters of the heat maps (default: the first two swept
        parameters with more than one value; a sampled parameter only when
        given here).
    rank : str, optional
        Metric of the best/worst table (default: the study's first metric).
    top : int, optional
        Rows in the best and in the worst table.
    margin_mm : float, optional
        Tendon margin below which a case counts as at the limits, mm.
    bins : int, optional
        Bins per continuous heat-map axis (default: about 4 cases per cell).
    formats : str or sequence of str, optional
        Figure formats: any of ``"png"``, ``"pdf"``, ``"svg"``.
    dpi : int, optional
        Resolution of PNG figures, dots per inch (default 300).

    Returns
    -------
    Report

    Raises
    ------
    FileNotFoundError
        If the folder holds no study.
    ParameterError
        For a folder without finished cases or options that do not fit the study.
    """
    from tdcr_sys.plotting.style import check_dpi, check_formats

    formats, dpi = check_formats(formats), check_dpi(dpi)
    out = Path(out_dir)
    rep = _prepare(out, x, y, rank, top, margin_mm, bins)
    rep.files = rep.save(out, formats, dpi)
    rep.markdown = rep.to_markdown()
    rep.files.append(atomic_write(out / REPORT_MD, rep.markdown))
    return rep
