"""The README's numbers are the run's: Sphinx does not build the README, so a test holds them.

The pages under docs/ take their measured numbers from the docs build
(docs/_ext/measure.py, MyST substitutions); the README is read as it is
committed, so each number in its prose is either checked here against the
shared 30 s circle or listed in :data:`NOT_MEASURED` with what it is.  A
new number in the README fails :func:`test_every_number_in_the_readme_is_accounted_for`
until it gets a check or a reason.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from support.runs import run, shares

README = Path(__file__).resolve().parents[2] / "README.md"

# numbers of the README's prose that are not measurements, and what they are
NOT_MEASURED = {
    "3.6 s": "the paper's settling time",
    "1 mm": "the settling threshold",
    "5 s": "the start of max |e| after 5 s",
    "30 s": "the circle's duration",
    "1 ms": "the paper's step",
    "2.0": "FMI 2.0",
    "3.0": "FMI 3.0",
    "3.10": "the Python version required",
    "3": "Fig. 3",
}
# what the circle's run is checked for
CHECKED = ("settling", "after 5 s", "limits")


def _prose(text: str) -> str:
    """The README without code blocks, inline code, links' targets and images."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    text = re.sub(r"`[^`\n]*`", "", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return text


def _numbers(text: str) -> list[str]:
    """Every number of the prose, with its unit where one follows (``1.08 s``, ``0.0002 mm``)."""
    number = r"(?<![\w.])\d+(?:\.\d+)?(?:\s?(?:mm|ms|s|x|%)(?![\w-]))?"
    return [m.group(0) for m in re.finditer(number, _prose(text))]


@shares("circle")
def test_the_readme_states_the_circle_run():
    text = " ".join(README.read_text(encoding="utf-8").split())
    m = run("circle").metrics
    claim = re.search(
        r"below 1 mm for good after \*\*([\d.]+) s\*\* \(the paper: 3\.6 s\) and stays below "
        r"([\d.]+) mm after 5 s; no tendon leaves its limits",
        text,
    )
    assert claim, "the README's sentence about the circle's run changed: update this test"
    settling, bound = claim.group(1), float(claim.group(2))
    assert settling == f"{m['settling_time_s']:.2f}", (settling, m["settling_time_s"])
    # a bound that says something: above the measured value, and within a factor 10 of it
    assert m["max_error_after_5s_mm"] < bound < 10 * m["max_error_after_5s_mm"]
    assert m["max_tendon_limit_violation_mm"] == 0.0


def test_every_number_in_the_readme_is_accounted_for():
    text = README.read_text(encoding="utf-8")
    checked = re.search(r"after \*\*([\d.]+) s\*\*.*?below ([\d.]+) mm", text, flags=re.S)
    known = set(NOT_MEASURED) | {f"{checked.group(1)} s", f"{checked.group(2)} mm"}
    unknown = [n for n in _numbers(text) if n not in known]
    assert not unknown, (
        f"numbers in the README that no test checks: {unknown}; check each against what "
        "computes it here, or list it in NOT_MEASURED with what it is"
    )


@pytest.mark.parametrize(
    "text, numbers",
    [
        ("takes about 12 s on a 2-core machine", ["12 s", "2"]),
        ("`--dt 0.001` and [x](a/1.md) ![y](b2.png)", []),
        ("~120x faster (a 30 s circle in ~45 ms)", ["120x", "30 s", "45 ms"]),
    ],
)
def test_the_number_scan_finds_typed_numbers(text, numbers):
    assert _numbers(text) == numbers
