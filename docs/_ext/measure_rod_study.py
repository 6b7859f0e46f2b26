"""The numbers of the rod sensitivity page, from the recorded Monte Carlo of docs/data/.

The 1000 cases of ``examples/rod_sensitivity_montecarlo.toml`` are too
long a run for every docs build: the study's
folder is recorded in ``docs/data/rod_sensitivity_montecarlo/`` (its
``study.json`` and ``results.parquet``, as ``tdcr-sys study run`` wrote
them) and ``tests/system/test_rod_sensitivity_record.py`` holds that
record equal to the example and to the code (the same cases, and cases
run again giving the recorded metrics).  What the page states is computed
here from the record by the package's own report (:func:`report`), the
figures by :func:`tdcr_docs.record_report`.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RECORD = ROOT / "docs" / "data" / "rod_sensitivity_montecarlo"
# what a study folder's report needs of the record
RECORD_FILES = ("study.json", "results.parquet")
# a case slower than this is counted apart, s: the long tail of the run
SLOW_S = 60.0


def copy_record(dest: Path) -> Path:
    """The record's files copied into ``dest`` (created), a study folder to report on."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in RECORD_FILES:
        shutil.copy2(RECORD / name, dest / name)
    return dest


def _spread(values: list) -> dict | None:
    import numpy as np

    if not values:
        return None
    v = np.asarray(values, dtype=float)
    return {
        "min": float(v.min()),
        "p10": float(np.percentile(v, 10)),
        "median": float(np.median(v)),
        "p90": float(np.percentile(v, 90)),
        "max": float(v.max()),
    }


def _ranked(entry: dict, params: list) -> list:
    """Parameters by their S1 on one metric, largest first, with interval and rho."""
    rows = [
        {"param": p, "S1": s, "conf": c, "rho": r}
        for p, s, c, r in zip(params, entry["S1"], entry["S1_conf"], entry["rho"])
    ]
    return sorted(rows, key=lambda row: -row["S1"])


def rod_sensitivity() -> dict:
    """The recorded rod Monte Carlo: its cases, the metrics' spread and their indices."""
    from tdcr_sys.study import report

    with tempfile.TemporaryDirectory() as tmp:
        rep = report(copy_record(Path(tmp) / "study"), dpi=50)
        study, rows = rep.study, rep.rows
        sens = rep.sensitivity.to_dict()
    ok = [r for r in rows if r["status"] == "ok"]
    settled = [r["settling_time_s"] for r in ok if r["settling_time_s"] is not None]
    out = {
        "name": study.name,
        "cases": study.n_cases,
        "recorded": len(rows),
        "ok": len(ok),
        "failed": len(rows) - len(ok),
        "duration_s": study.base.duration,
        "never_settled": len(ok) - len(settled),
        "settling_s": _spread(settled),
        "after_settling_mm": _spread(
            [r["max_error_after_settling_mm"] for r in ok if r["settling_time_s"] is not None]
        ),
        "tension_N": _spread([r["max_tension_N"] for r in ok]),
        # each case's own wall time in its worker, s (the run's machine)
        "case_s": _spread([r["elapsed_s"] for r in rows]),
        "cases_total_s": float(sum(r["elapsed_s"] for r in rows)),
        "slow_after_s": SLOW_S,
        "slow_cases": sum(1 for r in rows if r["elapsed_s"] > SLOW_S),
        "params": sens["params"],
        "indices": {},
    }
    for entry in sens["metrics"]:
        if entry["S1"] is None:
            continue
        out["indices"][entry["metric"]] = {
            "cases": entry["cases"],
            "ranked": _ranked(entry, sens["params"]),
            "sum": float(sum(entry["S1"])),
        }
    return out
