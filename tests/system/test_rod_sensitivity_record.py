"""The recorded rod Monte Carlo (docs/data/) is the example's study as today's code runs it.

The rod sensitivity page reports a 1000-case study too long for a docs
build; its folder is recorded instead.  These tests hold the record: its
study is ``examples/rod_sensitivity_montecarlo.toml``, its rows are every
case that study draws with the values it draws, and recorded cases run
again (the compiled engine, as the study runs) give the recorded metrics.
A change to the rod, the loop or the metrics fails here, with the case.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tdcr_sys.study import load_results, load_study
from tdcr_sys.study.runner import run_case
from tdcr_sys.study.storage import load_study_folder

ROOT = Path(__file__).resolve().parents[2]
RECORD = ROOT / "docs" / "data" / "rod_sensitivity_montecarlo"
EXAMPLE = ROOT / "examples" / "rod_sensitivity_montecarlo.toml"
# a rerun's metrics against the record: the same compiled code on the same
# inputs; the tolerance admits another compiler's rounding, not another model
RTOL = 1e-7


@pytest.fixture(scope="module")
def example():
    return load_study(EXAMPLE)


@pytest.fixture(scope="module")
def rows():
    return load_results(RECORD)


def test_the_record_is_the_example_study(example):
    assert load_study_folder(RECORD).to_dict() == example.to_dict()


def test_the_record_holds_every_case_the_example_draws(example, rows):
    cases = {c.key: c for c in example.cases()}
    assert len(rows) == len(cases) == example.n_cases
    assert {r["key"] for r in rows} == set(cases)
    for r in rows:
        for name, value in cases[r["key"]].values.items():
            assert r[name] == value, (r["case"], name)


def _close(recorded, again) -> bool:
    if recorded is None or again is None:
        return recorded is again
    if isinstance(recorded, float) and math.isnan(recorded):
        return False
    return math.isclose(recorded, again, rel_tol=RTOL, abs_tol=1e-12)


# the reruns keep to cases that took at most this long in the record, s: a
# case near a snap-through can take minutes, and the extremes are as well
# found among the quick ones
QUICK_S = 15.0


def _chosen(rows: list) -> list:
    """The first case, the quick ends of settling time and tension, a quick failure."""
    quick = [r for r in rows if r["elapsed_s"] is not None and r["elapsed_s"] <= QUICK_S]
    ok = [r for r in quick if r["status"] == "ok"]
    settled = [r for r in ok if r["settling_time_s"] is not None]
    picks = {
        rows[0]["case"],
        max(settled, key=lambda r: r["settling_time_s"])["case"],
        min(settled, key=lambda r: r["settling_time_s"])["case"],
        max(ok, key=lambda r: r["max_tension_N"])["case"],
    }
    never = [r for r in ok if r["settling_time_s"] is None]
    if never:
        picks.add(never[0]["case"])
    failed = [r for r in quick if r["status"] == "failed"]
    if failed:
        picks.add(min(failed, key=lambda r: r["elapsed_s"])["case"])
    return sorted(picks)


@pytest.mark.slow
def test_recorded_cases_run_again_to_their_metrics(example, rows):
    cases = {c.key: c for c in example.cases()}
    by_case = {r["case"]: r for r in rows}
    names = example.metric_names()
    for index in _chosen(rows):
        row = by_case[index]
        rec = run_case(
            {
                "key": row["key"],
                "spec": cases[row["key"]].spec,
                "metrics": names,
                "engine": "compiled",
            }
        )
        assert rec["status"] == row["status"], (index, rec["error"], row["error"])
        for name, value in rec["metrics"].items():
            assert _close(row[name], value), (index, name, row[name], value)
