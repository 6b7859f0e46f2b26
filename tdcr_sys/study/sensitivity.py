"""How much of each metric's spread each varied parameter explains: first-order Sobol indices.

A study's Monte Carlo draws every sampled parameter independently from its
own random stream (:mod:`tdcr_sys.study.sampling`), so its cases are plain
random samples.  Saltelli's estimator of the Sobol indices needs cases laid
out in its own design (matrices A, B and A with one column of B, N (2D + 2)
runs), which a study's sampling does not make; the first-order index S1 is
estimated instead from the given samples by random balance design FAST
(RBD-FAST, Tarantola et al. 2006, Plischke 2010; SALib's
``SALib.analyze.rbd_fast``): the cases are ordered by one parameter and the
power of the metric's first harmonics along that order, over the whole
variance, is the share of the variance that parameter explains alone.  It
costs a fraction of a second for a thousand cases (SALib's moment-
independent ``delta`` analyzer, which would also work on these samples,
took about a minute).  Total-order indices need Saltelli's design and are
not given.  Spearman's rank correlation gives the sign of each dependence
(a monotone trend) beside its size.

:func:`sensitivity` computes, for each scalar metric of a study's rows, S1
with its bootstrap confidence interval and the rank correlation of each
numeric varied parameter; :func:`first_order` is the estimator on arrays
(held by the unit tests against the Ishigami function's known indices).
The drawing is :func:`tdcr_sys.plotting.sensitivity.sensitivity_figure`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.files import jsonable
from tdcr_sys.protocol import Result
from tdcr_sys.study.storage import has_value
from tdcr_sys.validation import check_integer, is_number

__all__ = ["first_order", "Sensitivity", "MetricSensitivity", "sensitivity", "MIN_CASES"]

# Cases with a value below which no index is computed.  RBD-FAST's bias
# correction divides by 1 - 2M/N, and its bootstrap draws halves of N/2
# cases: with M = 10 harmonics a 40-case study divides by zero in the
# bootstrap and 41-47 cases give intervals of width 0; from 100 cases the
# halves keep 2M/N at 0.4 or less and the intervals mean what they say.
MIN_CASES = 100


def first_order(x, y, harmonics: int = 10, resamples: int = 100, seed: int = 0) -> dict:
    """First-order Sobol indices of ``y`` on each column of ``x`` from plain random samples.

    Parameters
    ----------
    x : array_like (n, d)
        The inputs of n cases (any units; independent inputs).
    y : array_like (n,)
        The output of each case (any unit).
    harmonics : int, optional
        Harmonics M of RBD-FAST's spectrum (SALib's default 10).
    resamples : int, optional
        Bootstrap resamples of the confidence intervals.
    seed : int, optional
        Seed of the bootstrap (the indices do not depend on it).

    Returns
    -------
    dict
        ``S1`` and ``S1_conf`` (half width of the 95 % interval), one per
        column, dimensionless; ``rho``: Spearman's rank correlation of each
        column with ``y``.

    Raises
    ------
    ParameterError
        For fewer than :data:`MIN_CASES` cases, shapes that do not match,
        non-finite values or an output without spread.
    """
    from SALib.analyze import rbd_fast
    from scipy.stats import spearmanr

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 2 or y.shape != (x.shape[0],):
        raise ParameterError(
            f"x must be (n, d) and y (n,), got {x.shape} and {y.shape}", name="x", value=x.shape
        )
    n, d = x.shape
    if n < MIN_CASES:
        raise ParameterError(
            f"{n} cases are too few for the indices, need at least {MIN_CASES}",
            name="x",
            value=n,
            allowed=f">= {MIN_CASES}",
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ParameterError("x and y must be finite", name="y")
    if np.ptp(y) == 0.0:
        raise ParameterError("y has no spread: every case has the same value", name="y")
    harmonics = check_integer("harmonics", harmonics, lo=1)
    resamples = check_integer("resamples", resamples, lo=2)
    # RBD-FAST reads only the number and names of the inputs (no bounds).
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)]}
    with np.errstate(invalid="ignore", divide="ignore"):
        # a bootstrap half without spread gives NaN: the caller sees it
        res = rbd_fast.analyze(problem, x, y, M=harmonics, num_resamples=resamples, seed=seed)
    rho = [float(spearmanr(c, y).statistic) if np.ptp(c) > 0 else 0.0 for c in x.T]
    return {
        "S1": [float(v) for v in res["S1"]],
        "S1_conf": [float(v) for v in res["S1_conf"]],
        "rho": rho,
    }


@dataclass
class MetricSensitivity:
    """The indices of one metric (one entry per parameter of :class:`Sensitivity`).

    Parameters
    ----------
    metric : str
        The metric.
    cases : int
        Cases with a value of the metric (those the indices are of).
    lacking : int
        Cases that ran but have no value (never settled).
    S1, S1_conf : list of float or None
        First-order index of each parameter and the half width of its 95 %
        interval, dimensionless (None: not computed, see ``note``).
    rho : list of float or None
        Spearman's rank correlation of each parameter with the metric.
    note : str
        Why there are no indices ("" when there are).
    """

    metric: str
    cases: int
    lacking: int
    S1: list | None = None
    S1_conf: list | None = None
    rho: list | None = None
    note: str = ""


@dataclass
class Sensitivity(Result):
    """First-order Sobol indices of a study's metrics on its varied parameters.

    Parameters
    ----------
    study : str
        The study's name.
    params : list of str
        The numeric varied parameters (the inputs).
    metrics : list of MetricSensitivity
        One per scalar metric.
    cases : int
        Cases in the rows.
    failed : int
        Cases that failed (no metric of them is used).
    """

    study: str = ""
    params: list = field(default_factory=list)
    metrics: list = field(default_factory=list)
    cases: int = 0
    failed: int = 0

    def computed(self) -> list:
        """The metrics with indices, list of :class:`MetricSensitivity`."""
        return [m for m in self.metrics if m.S1 is not None]

    def figures(self) -> dict:
        """``{"sensitivity": Figure}`` when any metric has indices, else ``{}``.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
        """
        if not self.computed():
            return {}
        from tdcr_sys.plotting.sensitivity import sensitivity_figure

        return {"sensitivity": sensitivity_figure(self)}

    def report(self) -> str:
        """The indices as a Markdown section (see :meth:`to_markdown`)."""
        return self.to_markdown()

    def to_markdown(self) -> str:
        """A Markdown section: one row per parameter, S1 ± interval and rho per metric."""
        from tdcr_sys.plotting.labels import label

        lines = [
            "## Sensitivity",
            "",
            f"First-order Sobol indices S1 (RBD-FAST on the {self.cases - self.failed} cases "
            "that ran; ± the 95 % bootstrap interval) and Spearman's rank correlation rho "
            "of each metric with each parameter; S1 is the share of the metric's variance "
            "the parameter explains alone.",
            "",
        ]
        done = self.computed()
        if done:
            # a bar in a label (|e|) would split the table's cell
            head = ["parameter"] + [label(m.metric, plain=True).replace("|", "\\|") for m in done]
            lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            for i, p in enumerate(self.params):
                cells = [f"{m.S1[i]:.2f} ± {m.S1_conf[i]:.2f} (rho {m.rho[i]:+.2f})" for m in done]
                name = label(p, plain=True).replace("|", "\\|")
                lines.append("| " + " | ".join([name, *cells]) + " |")
            lines += ["", "Cases of each metric: " + ", ".join(_cases_text(m) for m in done)]
            lines.append("")
        for m in self.metrics:
            if m.S1 is None:
                lines += [f"{label(m.metric, plain=True)}: no indices ({m.note}).", ""]
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """JSON form: the parameters, and per metric its cases and indices."""
        return jsonable(
            {
                "study": self.study,
                "params": self.params,
                "cases": self.cases,
                "failed": self.failed,
                "metrics": [m.__dict__ for m in self.metrics],
            }
        )


def _cases_text(m: MetricSensitivity) -> str:
    text = f"{m.metric} {m.cases}"
    return text + (f" ({m.lacking} without a value)" if m.lacking else "")


def _metric_indices(metric: str, ok: list, params: list, seed: int) -> MetricSensitivity:
    have = [r for r in ok if has_value(r.get(metric))]
    entry = MetricSensitivity(metric, len(have), len(ok) - len(have))
    if len(have) < MIN_CASES:
        entry.note = f"{len(have)} cases with a value, fewer than {MIN_CASES}"
        return entry
    x = np.array([[float(r[p]) for p in params] for r in have])
    y = np.array([float(r[metric]) for r in have])
    if np.ptp(y) == 0.0:
        entry.note = "every case has the same value"
        return entry
    res = first_order(x, y, seed=seed)
    if not np.all(np.isfinite(res["S1"] + res["S1_conf"])):
        # a spectrum without power (values at round-off apart): no share to give
        entry.note = "the estimate is not finite"
        return entry
    entry.S1, entry.S1_conf, entry.rho = res["S1"], res["S1_conf"], res["rho"]
    return entry


def sensitivity(
    rows: list, params: list, metrics: list, study: str = "", seed: int = 0
) -> Sensitivity:
    """First-order Sobol indices of each metric of a study's rows on its numeric parameters.

    Parameters
    ----------
    rows : list of dict
        Result rows (:func:`tdcr_sys.study.storage.load_results`); only
        those with status ``ok`` count, each metric over the cases that
        have a value of it.
    params : list of str
        Varied parameters; those whose values are all numbers and not all
        equal are the inputs.
    metrics : list of str
        Scalar metrics.
    study : str, optional
        The study's name.
    seed : int, optional
        Seed of the bootstrap intervals.

    Returns
    -------
    Sensitivity
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    inputs = [
        p
        for p in params
        if ok and all(is_number(r.get(p)) for r in ok) and len({r.get(p) for r in ok}) > 1
    ]
    out = Sensitivity(study=study, params=inputs, cases=len(rows), failed=len(rows) - len(ok))
    for m in metrics:
        if inputs:
            out.metrics.append(_metric_indices(m, ok, inputs, seed))
    return out
