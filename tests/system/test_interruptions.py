"""Signals and kills while files are written: exit 130/143, no traceback, nothing half-written.

Each run is a real ``tdcr-sys`` process; where the moment of the signal
matters, a small launcher patches the one call at which a signal must
arrive (the tests do not depend on strace).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

# A launcher of `tdcr-sys ARGS`: a write() into the figure file sends the
# process SIGNAL from inside Matplotlib's PDF writer, as a signal delivered
# to a process blocked in that write(2) is handled on its return.  WHEN is
# the count of the write, or the name of the Matplotlib function whose first
# write it is: unwound in a stream's _flush, the old writer failed again in
# its clean-up with "zlib.error: ... inconsistent stream state", in a
# stream's _writeHeader with "'Stream' object has no attribute 'pos'" (exit
# 1 and a traceback, not 143).
_SIGNAL_IN_PDF_WRITE = """
import os, signal, sys
import matplotlib.cbook as cbook

WHEN, SIGNAL = sys.argv[1], getattr(signal, sys.argv[2])
_to_filehandle = cbook.to_filehandle
calls = [0]


class Interrupted:
    def __init__(self, fh):
        self._fh = fh

    def write(self, data):
        global WHEN
        calls[0] += 1
        if WHEN in (str(calls[0]), sys._getframe(1).f_code.co_name):
            WHEN = None  # once
            os.kill(os.getpid(), SIGNAL)
        return self._fh.write(data)

    def __getattr__(self, name):
        return getattr(self._fh, name)


def to_filehandle(fname, flag="r", *args, **kwargs):
    out = _to_filehandle(fname, flag, *args, **kwargs)
    if "w" not in flag:
        return out
    if isinstance(out, tuple):
        return (Interrupted(out[0]),) + tuple(out[1:])
    return Interrupted(out)


cbook.to_filehandle = to_filehandle
from tdcr_sys.cli import main

sys.exit(main(sys.argv[3:]))
"""


def _launcher(tmp_path, text, name="launch.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _figure_run(out):
    return [
        "simulate",
        "--duration",
        "0.01",
        "--no-companion",
        "--figure-format",
        "pdf",
        "--dpi",
        "50",
        "--out",
        str(out),
    ]


@pytest.mark.parametrize("when", ["2", "_flush", "_writeHeader"])
@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_signal_inside_the_pdf_writer_stops_cleanly(tmp_path, when, sig, code):
    """SIGTERM or SIGINT raised inside Matplotlib's PDF writer: exit 143 or 130, one line on
    stderr, and no figure under its final name (nor a temporary file)."""
    launcher = _launcher(tmp_path, _SIGNAL_IN_PDF_WRITE)
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, str(launcher), when, sig, *_figure_run(out)],
        capture_output=True,
        text=True,
        timeout=300,
        # a suite started in the background ignores SIGINT, and so would its children
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler),
    )
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("tdcr-sys: ")
    left = sorted(p.name for p in out.iterdir())
    assert not [n for n in left if n.endswith(".pdf")], left
    assert not [n for n in left if n.endswith(".tmp")], left
    assert "summary.json" in left  # the results were sealed before the figures


def test_a_killed_figure_write_keeps_the_old_figure_and_the_next_run_tidies(tmp_path):
    """SIGKILL while --force rewrites a figure: the old figure is whole under its name (the
    new one was going to a temporary file), and the next run that locks the folder removes
    that temporary file; a finished run leaves no lock file."""
    launcher = _launcher(tmp_path, _SIGNAL_IN_PDF_WRITE)
    out = tmp_path / "run"
    first = subprocess.run(
        [sys.executable, "-m", "tdcr_sys", *_figure_run(out)], capture_output=True, timeout=300
    )
    assert first.returncode == 0, first.stderr
    figure = out / "circle_figure.pdf"
    before = figure.read_bytes()
    killed = subprocess.run(
        [sys.executable, str(launcher), "_flush", "SIGKILL", *_figure_run(out), "--force"],
        capture_output=True,
        timeout=300,
    )
    assert killed.returncode == -signal.SIGKILL
    assert figure.read_bytes() == before
    left = [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
    assert len(left) == 1 and left[0].startswith(".circle_figure.pdf."), left
    again = subprocess.run(
        [sys.executable, "-m", "tdcr_sys", *_figure_run(out), "--force"],
        capture_output=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr
    names = sorted(p.name for p in out.iterdir())
    assert [n for n in names if n.startswith(".")] == [], names


def _catch_in_flight(proc, ready, timeout=240):
    """Poll until ``ready()``; False if the process ended first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if ready():
            return True
        time.sleep(0.002)
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_compile_leaves_nothing_in_tmpdir(tmp_path, sig, code):
    """SIGTERM or SIGINT to the tdcr-sys process alone (not its group) while gcc compiles
    the FMU: gcc's cc*.s / cc*.o and the build's staging folder are gone afterwards."""
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir))
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdcr_sys", "fmu", "build", "--out", str(tmp_path / "p.fmu")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.default_int_handler),
    )
    if not _catch_in_flight(proc, lambda: any(tmpdir.rglob("cc*"))):
        proc.communicate(timeout=60)
        pytest.skip("the compile was not caught in flight")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert b"Traceback" not in err
    assert sorted(str(p.relative_to(tmpdir)) for p in tmpdir.rglob("*")) == []
    assert not (tmp_path / "p.fmu").exists()


def test_the_next_run_removes_what_a_killed_run_left(tmp_path):
    """SIGKILL while the results stream to their temporary file (.result.csv.<pid>-*.tmp,
    megabytes) leaves it; the next run that locks the folder removes it."""
    out = tmp_path / "run"
    run = [sys.executable, "-m", "tdcr_sys", "simulate", "--no-companion", "--no-figures"]
    proc = subprocess.Popen(
        run + ["--duration", "60", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    if not _catch_in_flight(proc, lambda: out.exists() and any(out.glob(".result.csv.*.tmp"))):
        proc.communicate(timeout=60)
        pytest.skip("the result stream was not caught in flight")
    proc.kill()
    proc.wait(timeout=60)
    assert any(out.glob(".result.csv.*.tmp"))  # SIGKILL: nobody could remove it
    again = subprocess.run(
        run + ["--duration", "0.01", "--out", str(out)], capture_output=True, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "summary.json"]


def test_the_next_build_removes_what_a_killed_build_left(tmp_path):
    """SIGKILL during the compile leaves $TMPDIR/tdcr_fmu_<pid>-* (the staged FMU) and
    tdcr_cc_<pid>-* (gcc's files); the next build removes both."""
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir))
    build = [sys.executable, "-m", "tdcr_sys", "fmu", "build"]
    proc = subprocess.Popen(
        build + ["--out", str(tmp_path / "a.fmu")],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    if not _catch_in_flight(proc, lambda: any(tmpdir.rglob("cc*"))):
        proc.communicate(timeout=60)
        pytest.skip("the compile was not caught in flight")
    proc.kill()
    proc.wait(timeout=60)
    left = sorted(p.name.split("_")[1] for p in tmpdir.iterdir())
    assert left == ["cc", "fmu"], left
    again = subprocess.run(
        build + ["--out", str(tmp_path / "b.fmu")], capture_output=True, timeout=300, env=env
    )
    assert again.returncode == 0, again.stderr
    assert list(tmpdir.iterdir()) == []
