"""Text of a simulation (:mod:`tdcr_sys.simulate`): numbers in, lines out.

The header line names the run, its disturbance, scenario, solver and step;
the metrics follow as aligned ``name  value`` lines.  ``tdcr-sys simulate``
prints exactly this, and :meth:`tdcr_sys.simulate.SimulationResult.report`
returns it.
"""

from __future__ import annotations

__all__ = ["format_metrics", "format_run"]


def format_metrics(metrics: dict) -> str:
    """The metrics as aligned ``name  value`` lines (lists to 3 decimals; None: never / n/a).

    Parameters
    ----------
    metrics : dict
        Metrics of a run (see :func:`tdcr_sys.simulate.compute_metrics`).

    Returns
    -------
    str
    """
    rows = []
    for key, val in metrics.items():
        if isinstance(val, list):
            val = "[" + ", ".join(f"{v:.3f}" for v in val) + "]"
        elif isinstance(val, float):
            val = f"{val:.6g}"
        elif val is None:
            # only a settling time can be "never"; the others are undefined then
            val = "never" if key.endswith("settling_time_s") else "n/a"
        rows.append((key, str(val)))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def format_run(result, plant: str | None = None, prefix: str = "") -> str:
    """A run's header line and its metrics.

    Parameters
    ----------
    result : tdcr_sys.simulate.SimulationResult
        The run.
    plant : str, optional
        What the plant was (``"python"``, ``"fmu"``), said in the header
        when given.
    prefix : str, optional
        Text before the header (e.g. ``"companion: "``).

    Returns
    -------
    str
    """
    p = result.params
    engine = p.get("engine", "fast")
    head = (
        f"{prefix}{result.name} / {p['disturbance']} (scenario {p['scenario']}, "
        f"{p['solver']}, dt = {p['dt']} s"
        + ("" if plant is None else f", plant = {plant}")
        + ("" if engine == "fast" else f", engine {engine}")
        + (f", task {p['task']}" if p.get("task", "position") != "position" else "")
        + ")"
    )
    return head + "\n" + format_metrics(result.metrics)
