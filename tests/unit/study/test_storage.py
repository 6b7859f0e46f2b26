"""The study folder: invalid journal lines and study files are reported, never tracebacks."""

from __future__ import annotations

import json

import pytest
from support.study import grid_study, journal_keys

from tdcr_sys import study as st
from tdcr_sys.errors import ParameterError
from tdcr_sys.study.storage import Journal

GOOD = {"key": "a" * 64, "status": "ok", "error": None, "metrics": {"m": 1.0}, "elapsed_s": 0.1}


@pytest.mark.parametrize(
    "line, problem",
    [
        (json.dumps({**GOOD, "key": [1]}), "'key' must be text, got [1]"),
        (json.dumps({**GOOD, "metrics": 5}), "'metrics' must be an object, got 5"),
        (json.dumps({**GOOD, "metrics": {"m": "x"}}), "metric 'm' must be a finite number"),
        (json.dumps({**GOOD, "metrics": {"m": float("nan")}}), "metric 'm' must be a finite"),
        (json.dumps({**GOOD, "status": "done"}), "'status' must be 'ok' or 'failed'"),
        (json.dumps({**GOOD, "error": 3}), "'error' must be text or null"),
        (json.dumps({**GOOD, "elapsed_s": "1"}), "'elapsed_s' must be a finite number"),
        (json.dumps({**GOOD, "spec": []}), "'spec' must be an object"),
        (json.dumps([GOOD]), "a record is a JSON object, got list"),
        ('{"key": "b", "status"', "not JSON"),
        (b'{"key": "\xff\xfe"}', "not UTF-8 text (byte 10)"),
    ],
)
def test_an_invalid_journal_line_is_skipped_and_named(tmp_path, line, problem):
    """A key [1] or metrics 5 was a TypeError traceback, bad UTF-8 stopped every resume."""
    line = line if isinstance(line, bytes) else line.encode()
    other = json.dumps({**GOOD, "key": "c" * 64}).encode()
    (tmp_path / st.JOURNAL).write_bytes(json.dumps(GOOD).encode() + b"\n" + line + b"\n" + other)
    warnings = []
    latest = st.read_journal(tmp_path, warn=warnings.append)
    assert sorted(latest) == ["a" * 64, "c" * 64]
    assert len(warnings) == 1
    assert warnings[0].startswith(f"{tmp_path / st.JOURNAL}:2: skipped an invalid journal line")
    assert problem in warnings[0] and warnings[0].endswith("its case runs again")
    assert st.read_journal(tmp_path) == latest  # silent without warn


def test_a_torn_last_line_is_dropped_silently_and_cut_off_before_appending(tmp_path):
    path = tmp_path / st.JOURNAL
    path.write_text(json.dumps(GOOD) + "\n" + '{"key": "b' * 3)
    warnings = []
    assert list(st.read_journal(tmp_path, warn=warnings.append)) == ["a" * 64]
    assert warnings == []
    journal = Journal(path)
    journal.append({**GOOD, "key": "d" * 64})
    journal.close()
    assert [json.loads(x)["key"] for x in path.read_text().splitlines()] == ["a" * 64, "d" * 64]
    # A complete last record without its newline is kept.
    path.write_text(json.dumps(GOOD))
    Journal(path).close()
    assert path.read_text() == json.dumps(GOOD) + "\n"


def test_a_run_skips_bad_lines_warns_once_each_and_reruns_their_cases(tmp_path):
    study = grid_study(base=st.Base(duration=0.02))
    out = tmp_path / "out"
    st.run_study(study, out, workers=1)
    path = out / st.JOURNAL
    lines = path.read_bytes().splitlines()
    bad = json.loads(lines[1])
    bad["metrics"] = 5
    lines[1] = json.dumps(bad).encode()
    lines[2] = lines[2][:20] + b"\xff" + lines[2][21:]
    path.write_bytes(b"\n".join(lines) + b"\n")
    warnings = []
    res = st.run_study(study, out, workers=1, warn=warnings.append)
    assert (res.executed, res.skipped, res.ok) == (2, 2, 4)
    assert [w.split(": skipped")[0] for w in warnings] == [f"{path}:2", f"{path}:3"]
    assert len(st.read_journal(out)) == 4 and len(journal_keys(out)) == 4 + 2 - 1


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"[]", "a study must be a table"),
        (b'{"name": ', "is not a study file (Expecting value"),
        (b'{"name": "\xff"}', "is not a study file ('utf-8' codec can't decode"),
        (b'{"sweep": {"kp": 5}}', "sweep.kp: a swept parameter needs a list"),
    ],
)
def test_a_corrupt_study_json_names_the_file(tmp_path, content, needle):
    (tmp_path / st.STUDY_JSON).write_bytes(content)
    with pytest.raises(ParameterError) as exc:
        st.load_study_folder(tmp_path)
    assert str(tmp_path / st.STUDY_JSON) in str(exc.value) and needle in str(exc.value)


def test_a_corrupt_results_table_is_a_parameter_error(tmp_path):
    (tmp_path / st.RESULTS_PARQUET).write_bytes(b"PAR1 not really")
    with pytest.raises(ParameterError, match="is not a readable Parquet table"):
        st.load_results(tmp_path)


def test_results_csv_writes_numbers_as_result_csv_does():
    """A settling time of 694 steps of 1 ms read 0.6940000000000001 in results.csv."""
    from tdcr_sys.study.storage import _csv_text

    text = _csv_text(
        ["settling_time_s", "kp", "dist_phase", "ok"],
        [{"settling_time_s": 694 * 1e-3, "kp": 30.0, "dist_phase": 2.123456789012345, "ok": True}],
    )
    assert 694 * 1e-3 == 0.6940000000000001
    assert text.splitlines()[1] == "0.694,30,2.12345678901,true"
