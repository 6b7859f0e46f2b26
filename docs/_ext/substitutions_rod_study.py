"""The text of the rod sensitivity page's numbers (:mod:`measure_rod_study`): formatting only."""

from __future__ import annotations

from substitutions import count, fixed, mm, seconds, sig

# the metrics of the page's table, in its column order
TABLE_METRICS = ("settling_time_s", "max_error_after_settling_mm", "max_tension_N")
# where the docs build draws the record's report (docs/conf.py), from docs/guide/
FIGURES = "../gen/rod_sensitivity_montecarlo"


def _name(param: str, unit: bool = True) -> str:
    from tdcr_sys.plotting.labels import label

    return label(param, unit=unit, plain=True)


def _cell(row: dict) -> str:
    return f"{fixed(row['S1'])} ± {fixed(row['conf'])} ({row['rho']:+.2f})"


def _table(d: dict) -> str:
    """S1 ± interval (rho) of each parameter (rows) on each metric (columns)."""
    metrics = [m for m in TABLE_METRICS if m in d["indices"]]
    head = ["parameter"] + [_name(m).replace("|", "\\|") for m in metrics]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    by = {m: {row["param"]: row for row in d["indices"][m]["ranked"]} for m in metrics}
    for p in d["params"]:
        cells = [_cell(by[m][p]) for m in metrics]
        lines.append("| " + " | ".join([_name(p).replace("|", "\\|"), *cells]) + " |")
    return "\n".join(lines) + "\n"


def _apart(first: dict, second: dict) -> str:
    """Whether the run tells the two largest indices apart (their 95 % intervals)."""
    if first["S1"] - first["conf"] > second["S1"] + second["conf"]:
        return "the two intervals are apart"
    return "the two intervals overlap, so the run does not rank these two"


def _lead(d: dict, metric: str) -> dict:
    """The parameters that move ``metric`` most, as the page's sentences name them."""
    entry = d["indices"].get(metric)
    if entry is None:
        return {}
    first, second = entry["ranked"][0], entry["ranked"][1]
    key = {"settling_time_s": "settling", "max_error_after_settling_mm": "after"}.get(
        metric, "tension"
    )
    return {
        f"rs_{key}_top": _name(first["param"], unit=False),
        f"rs_{key}_top_s1": fixed(first["S1"]),
        f"rs_{key}_top_rho": f"{first['rho']:+.2f}",
        f"rs_{key}_second": _name(second["param"], unit=False),
        f"rs_{key}_second_s1": fixed(second["S1"]),
        f"rs_{key}_sum": fixed(entry["sum"]),
        f"rs_{key}_apart": _apart(first, second),
        f"rs_{key}_cases": str(entry["cases"]),
    }


def _figures(d: dict) -> dict:
    """The report's figures as Markdown images (drawn at build: not in the repository)."""
    from tdcr_sys.study.aggregate import file_part

    vs = [
        f"![Each metric against the {_name(p, unit=False)}]({FIGURES}/vs_{file_part(p)}.png)"
        for p in d["params"]
    ]
    return {
        "rs_figure_sensitivity": f"![First-order Sobol indices]({FIGURES}/sensitivity.png)",
        "rs_figures_vs": "\n\n".join(vs) + "\n",
    }


def _slow(d: dict) -> str:
    """How many cases took longer than the slow bound, and the slowest's time."""
    n, bound = d["slow_cases"], seconds(d["slow_after_s"], 0)
    if n == 0:
        return f"none took longer than {bound}"
    return (
        f"{count(n, 'case')} took longer than {bound}, the slowest "
        f"{sig(d['case_s']['max'] / 60.0, 2)} min"
    )


def rod_sensitivity(d: dict) -> dict:
    """The page's substitutions, ``rs_*``."""
    s, a, t = d["settling_s"], d["after_settling_mm"], d["tension_N"]
    out = {
        "rs_cases": str(d["cases"]),
        "rs_duration": seconds(d["duration_s"], 0),
        "rs_failed": "none failed" if d["failed"] == 0 else f"{count(d['failed'], 'case')} failed",
        "rs_never": "every case settled"
        if d["never_settled"] == 0
        else f"{count(d['never_settled'], 'case')} did not settle within the run",
        "rs_settling_median": seconds(s["median"]),
        "rs_settling_p10_p90": f"{fixed(s['p10'])}-{fixed(s['p90'])} s",
        "rs_settling_range": f"{fixed(s['min'])}-{fixed(s['max'])} s",
        "rs_after_max": mm(a["max"], 3),
        "rs_tension_median": f"{sig(t['median'], 3)} N",
        "rs_tension_max": f"{sig(t['max'], 3)} N",
        "rs_case_median": seconds(d["case_s"]["median"], 1),
        "rs_cases_hours": f"{sig(d['cases_total_s'] / 3600.0, 2)} h",
        "rs_slow": _slow(d),
        "rs_table": _table(d),
    }
    for metric in TABLE_METRICS:
        out.update(_lead(d, metric))
    out.update(_figures(d))
    return out
