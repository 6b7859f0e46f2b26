"""Recording a run in chunks: exact sums, streaming metrics, result files, the kept copy.

The references are independent: :func:`math.fsum` for the exact sum, the
whole-array :func:`tdcr_sys.simulate.compute_metrics` for the streamed
metrics, the CSV text formatted row by row as before streaming, pyarrow
reading the Parquet file back, hashlib on the finished files.
"""

import hashlib
import math
import sys

import numpy as np
import pytest

from tdcr_sys.recording import (
    CHUNK_STEPS,
    ExactSum,
    Keeper,
    ResultStream,
    RunningMetrics,
    kept_indices,
)
from tdcr_sys.robot import Robot
from tdcr_sys.simulate import Signals, compute_metrics, simulate


@pytest.fixture(scope="module")
def circle():
    """6 s of the circle (it settles well before 5 s; the 5 s metric has a tail)."""
    return simulate("circle", duration=6.0)


@pytest.fixture(scope="module")
def spiral():
    return simulate("spiral", "paper", duration=6.0)


@pytest.fixture(scope="module")
def short():
    return simulate("circle", duration=1.0)


def _old_csv(result) -> bytes:
    """result.csv as it was written before streaming: one f-string per value."""
    labels = list(result.outputs.keys())
    data = np.vstack([result.time] + [result.outputs[k] for k in labels]).T
    lines = [",".join(["time"] + labels)]
    lines += [",".join(f"{v:.12g}" for v in row) for row in data]
    return ("\n".join(lines) + "\n").encode("utf-8")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_sum_is_fsum_however_the_values_are_chunked(seed):
    rng = np.random.default_rng(seed)
    values = np.concatenate(
        [
            rng.random(5000) ** 2,
            10.0 ** rng.uniform(-300, 300, 2000),
            [0.0, 5e-324, 2.2250738585072014e-308, 1e308, 1e-16, 1.0],
        ]
    )
    rng.shuffle(values)
    acc = ExactSum()
    cuts = np.sort(rng.integers(0, values.size, 7))
    for part in np.split(values, cuts):
        acc.add(part)
    assert acc.count == values.size
    assert acc.value() == math.fsum(values)
    acc.reset()
    acc.add(np.full(10, 0.1))
    assert acc.value() == math.fsum([0.1] * 10) != sum([0.1] * 10)


def _synthetic(n, rng):
    """Outputs with error excursions, tendon limit crossings, saturation and holds."""
    robot = Robot()
    lo, hi = robot.tendon_limits()
    t = np.arange(n) * 1e-3
    e = np.vstack([rng.normal(0, 0.3, n) for _ in range(3)])
    e[:, rng.integers(0, n, 5)] = 3.0  # excursions beyond 1 mm
    e[:, n // 2] = 0.999
    q = (lo + hi)[:, None] / 2 + (hi - lo)[:, None] * rng.normal(0, 0.3, (9, n))
    omega = np.clip(rng.normal(0, 0.4, (9, n)), -0.5, 0.5)
    hold = (rng.random((9, n)) < 0.1).astype(float)
    hold[:, CHUNK_STEPS - 1 : CHUNK_STEPS + 3] = 1.0  # a hold across a chunk boundary
    labels, rows = [], []
    for name, arr in (("e", e), ("q", q), ("omega", omega), ("hold", hold)):
        for i, row in enumerate(arr):
            labels.append(f"{name}[{i}]")
            rows.append(row)
    return robot, t, labels, np.array(rows)


@pytest.mark.parametrize("chunk", [13, 1000, CHUNK_STEPS, 10_000])
def test_running_metrics_equal_the_whole_array_metrics(chunk):
    rng = np.random.default_rng(chunk)
    robot, t, labels, y = _synthetic(2 * CHUNK_STEPS + 17, rng)
    params = {"omega_max": 0.5}
    ref = compute_metrics(t, Signals(zip(labels, y)), robot, params)
    run = RunningMetrics(labels, robot, params)
    for a in range(0, t.size, chunk):
        run.add(t[a : a + chunk], y[:, a : a + chunk])
    got = run.result(1e-3)
    assert got == ref
    assert list(got) == list(ref)
    assert ref["hold_events"] > 0 and ref["settling_time_s"] is not None


def test_running_metrics_when_the_run_never_settles():
    rng = np.random.default_rng(5)
    robot, t, labels, y = _synthetic(500, rng)
    y[labels.index("e[0]"), -1] = 4.0  # above the bound at the last step
    ref = compute_metrics(t, Signals(zip(labels, y)), robot, {"omega_max": 0.5})
    run = RunningMetrics(labels, robot, {"omega_max": 0.5})
    for a in range(0, 500, 64):
        run.add(t[a : a + 64], y[:, a : a + 64])
    assert run.result(1e-3) == ref
    assert ref["settling_time_s"] is None and ref["max_error_after_5s_mm"] is None


@pytest.mark.parametrize("which", ["circle", "spiral"])
def test_simulate_metrics_equal_the_metrics_of_the_whole_run(which, request):
    res = request.getfixturevalue(which)
    ref = compute_metrics(res.time, res.outputs, res.system.robot, res.system.params)
    got = {k: v for k, v in res.metrics.items() if k not in ("wall_time_s", "steps")}
    assert got == ref
    # both regimes occur: a settling tail and errors after 5 s
    assert 0 < res.metrics["settling_time_s"] < 5.0 and ref["max_error_after_5s_mm"] is not None


def test_a_thinned_copy_keeps_the_metrics_of_every_step(circle, tmp_path):
    """One run thinned in memory (max_points) and in its file (every=3)."""
    stream = ResultStream(tmp_path / "result.csv", every=3)
    thin = simulate("circle", duration=6.0, max_points=101, stream=stream)
    assert thin.stride == 60 and thin.time.size == 101
    assert np.array_equal(thin.time, circle.time[::60])
    assert np.array_equal(thin.outputs["q"], circle.outputs["q"][:, ::60])
    assert np.array_equal(thin.states, circle.states[:, ::60])
    drop = ("wall_time_s",)
    assert {k: v for k, v in thin.metrics.items() if k not in drop} == {
        k: v for k, v in circle.metrics.items() if k not in drop
    }
    lines = open(stream.staged.tmp, "rb").read().splitlines(keepends=True)
    full = _old_csv(circle).splitlines(keepends=True)
    assert lines == [full[0]] + full[1::3]
    assert stream.info["rows"] == len(range(0, 6001, 3)) == thin.result_file["rows"]
    stream.discard()


def test_the_result_holds_one_copy_of_its_outputs(short):
    base = short.outputs["p[0]"].base
    assert base is not None and base.shape == (short.system.noutputs, short.time.size)
    for key in short.outputs:
        assert short.outputs[key].base is base
    assert not np.shares_memory(base, short.states)
    # the python-control response is built on demand, not stored beside it
    assert "response" not in vars(short)
    assert np.array_equal(short.response.outputs, base)


@pytest.mark.parametrize("n, max_points", [(10, None), (10, 10), (11, 10), (7001, 101), (3601, 7)])
def test_kept_indices_are_evenly_spaced_bounded_and_end_at_the_last_step(n, max_points):
    stride, count = kept_indices(n, max_points)
    keeper = Keeper(n, 1, 1, max_points)
    for a in range(0, n, 3):
        b = min(n, a + 3)
        keeper.add(a, np.arange(a, b)[None, :] * 1.0, np.zeros((1, b - a)))
    idx = keeper.index
    assert keeper.filled == count == idx.size
    assert idx[0] == 0 and idx[-1] == n - 1
    assert np.array_equal(keeper.y[0], idx)
    if max_points is not None:
        assert count <= max_points
    assert set(np.diff(idx[:-1])) <= {stride}


def test_streamed_csv_is_byte_identical_to_the_whole_run_csv(tmp_path, short):
    stream = ResultStream(tmp_path / "result.csv")
    res = simulate("circle", duration=1.0, stream=stream)
    info = res.result_file
    raw = open(stream.staged.tmp, "rb").read()
    assert raw == _old_csv(short)
    assert info["sha256"] == hashlib.sha256(raw).hexdigest() and info["bytes"] == len(raw)
    assert info["rows"] == 1001 and not (tmp_path / "result.csv").exists()
    stream.discard()
    assert list(tmp_path.iterdir()) == []


def test_parquet_holds_the_same_numbers(tmp_path, short):
    import pyarrow.parquet as pq

    stream = ResultStream(tmp_path / "result.parquet", "parquet", every=2)
    simulate("circle", duration=1.0, stream=stream, max_points=50)
    table = pq.read_table(stream.staged.tmp)
    assert table.column_names == ["time"] + list(short.outputs.keys())
    assert np.array_equal(table.column("time").to_numpy(), short.time[::2])
    for key in ("p[0]", "q[8]", "hold[3]"):
        assert np.array_equal(table.column(key).to_numpy(), short.outputs[key][::2])
    raw = open(stream.staged.tmp, "rb").read()
    assert stream.info["sha256"] == hashlib.sha256(raw).hexdigest()
    stream.discard()


def test_a_failed_run_leaves_no_staged_file(tmp_path, monkeypatch):
    import tdcr_sys.recording as recording

    calls = []
    real = recording.RunningMetrics.add

    def fail_on_second_chunk(self, times, y):
        calls.append(times.size)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(self, times, y)

    monkeypatch.setattr(recording.RunningMetrics, "add", fail_on_second_chunk)
    # the module, not the function the package exports under the same name
    monkeypatch.setattr(sys.modules["tdcr_sys.loop.runner"], "CHUNK_STEPS", 100)
    stream = ResultStream(tmp_path / "result.csv")
    with pytest.raises(KeyboardInterrupt):
        simulate("circle", duration=0.5, stream=stream)
    assert calls == [100, 100]
    assert list(tmp_path.iterdir()) == []


def test_stream_options_are_checked(tmp_path):
    with pytest.raises(ValueError, match="format"):
        ResultStream(tmp_path / "r.txt", "txt")
    with pytest.raises(ValueError, match="record_every"):
        ResultStream(tmp_path / "r.csv", every=0)
    with pytest.raises(ValueError, match="max_points"):
        simulate("circle", duration=0.01, max_points=1)
    assert list(tmp_path.iterdir()) == []


def test_a_run_refused_before_its_first_step_removes_its_staged_file(tmp_path):
    stream = ResultStream(tmp_path / "result.csv")
    assert len(list(tmp_path.iterdir())) == 1  # the staged file
    with pytest.raises(ValueError, match="kp"):
        simulate("circle", duration=0.01, kp=-1.0, stream=stream)
    assert list(tmp_path.iterdir()) == []
