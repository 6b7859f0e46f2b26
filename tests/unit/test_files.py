"""The atomic writer, the folder lock, stale temporaries and held signals (tdcr_sys.files)."""

import errno
import os
import subprocess
import sys
import threading
import time

import pytest

from tdcr_sys import files
from tdcr_sys.errors import BusyError
from tdcr_sys.files import FolderLock, atomic_write, remove_stale, scratch_folder, signals_held


def _dead_pid() -> int:
    """The id of a process that has exited (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_full_disk_names_the_file(tmp_path, monkeypatch):
    """ENOSPC comes from a write, which names no file: the error names the one being written."""

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "write", full)
    target = tmp_path / "summary.json"
    with pytest.raises(OSError) as info:
        atomic_write(target, "{}")
    assert info.value.errno == errno.ENOSPC
    assert info.value.filename == str(target)
    assert str(target) in str(info.value)
    assert os.listdir(tmp_path) == []


def test_a_writer_function_that_fails_leaves_nothing(tmp_path):
    target = tmp_path / "figure.png"
    target.write_bytes(b"old")

    def half(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["figure.png"]


def test_temporary_names_carry_the_writer_pid(tmp_path):
    seen = []
    atomic_write(
        tmp_path / "a.txt", lambda tmp: (seen.append(os.path.basename(tmp)), open(tmp, "w").close())
    )
    assert seen[0].startswith(f".a.txt.{os.getpid()}-") and seen[0].endswith(".tmp")
    assert files._STALE_NAMES[0].match(seen[0])


def test_remove_stale_keeps_live_writers_and_foreign_files(tmp_path):
    dead, live = _dead_pid(), os.getpid()
    stale = [f".result.csv.{dead}-abcd1234.tmp", f".summary.json.{dead}.old"]
    kept = [
        f".result.csv.{live}-abcd1234.tmp",  # a writer that runs
        f".summary.json.{live}.old",
        "result.csv",
        ".hidden.tmp",  # not a name of ours
        ".result.csv.abcd1234.tmp",  # old-style name, young
    ]
    old_style = ".figure.png.wxyz5678.tmp"
    for name in stale + kept + [old_style]:
        (tmp_path / name).write_text("x")
    hour_ago = time.time() - files.LEGACY_AGE_S - 60
    os.utime(tmp_path / old_style, (hour_ago, hour_ago))
    removed = sorted(p.name for p in remove_stale(tmp_path))
    assert removed == sorted(stale + [old_style])
    assert sorted(os.listdir(tmp_path)) == sorted(kept)


def test_the_lock_removes_its_file_and_the_stale_temporaries(tmp_path):
    dead = _dead_pid()
    leftover = tmp_path / f".result.csv.{dead}-abcd1234.tmp"
    leftover.write_text("half a run")
    with FolderLock(tmp_path) as lock:
        assert lock.path.exists()
        assert not leftover.exists()
    assert os.listdir(tmp_path) == []


def test_a_second_holder_is_refused(tmp_path):
    with FolderLock(tmp_path, holder="tdcr-sys simulate"):
        with pytest.raises(BusyError, match="another `tdcr-sys`"):
            with FolderLock(tmp_path):
                pass
        assert (tmp_path / ".tdcr-sys.lock").exists()  # the refused one left it alone
    assert os.listdir(tmp_path) == []


def test_a_lock_file_removed_under_a_waiter_is_not_held_twice(tmp_path, monkeypatch):
    """The race the removal opens: B opens the file, A removes it and lets go, B's flock
    succeeds on the removed file. B must notice and lock the new file instead."""
    import fcntl

    path = tmp_path / ".tdcr-sys.lock"
    real_flock = fcntl.flock
    state = {"raced": False}

    def flock(fd, op):
        if not state["raced"] and op & fcntl.LOCK_EX:
            state["raced"] = True
            os.unlink(path)  # the last holder leaves between B's open and B's flock
        return real_flock(fd, op)

    monkeypatch.setattr(fcntl, "flock", flock)
    with FolderLock(tmp_path) as lock:
        held = os.fstat(lock.fh.fileno()).st_ino
        assert path.exists() and os.stat(path).st_ino == held
        monkeypatch.setattr(fcntl, "flock", real_flock)
        with pytest.raises(BusyError):
            with FolderLock(tmp_path):
                pass


def test_scratch_folders_of_killed_processes_are_removed(tmp_path, monkeypatch):
    monkeypatch.setattr(files.tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(files.tempfile, "tempdir", str(tmp_path))
    dead = _dead_pid()
    stale = tmp_path / f"tdcr_fmu_{dead}-abcd1234"
    (stale / "fmu" / "sources").mkdir(parents=True)
    live = tmp_path / f"tdcr_ssp_{os.getpid()}-abcd1234"
    live.mkdir()
    other = tmp_path / "tdcr_fmu_notours"
    other.mkdir()
    with scratch_folder("tdcr_cc_") as tmp:
        assert tmp.is_dir() and tmp.parent == tmp_path
        assert tmp.name.startswith(f"tdcr_cc_{os.getpid()}-")
        assert not stale.exists()
        assert live.exists() and other.exists()
    assert not tmp.exists()


def test_signals_held_delivers_after_the_block(tmp_path):
    """In a process of its own: the main thread is the one Python runs handlers in (a
    pytest-xdist worker may run tests in another)."""
    script = tmp_path / "held.py"
    script.write_text(
        "import os, signal, time\n"
        "from tdcr_sys.files import signals_held\n"
        "got = []\n"
        "signal.signal(signal.SIGTERM, lambda *a: got.append(time.monotonic()))\n"
        "with signals_held():\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    time.sleep(0.05)\n"
        "    inside, during = time.monotonic(), list(got)\n"
        "for _ in range(1000):\n"
        "    if got:\n"
        "        break\n"
        "    time.sleep(0.001)\n"
        "print(during == [], bool(got) and got[0] > inside)\n"
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "True"]


def test_signals_held_is_harmless_off_the_main_thread():
    errors = []

    def work():
        try:
            with signals_held():
                pass
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert errors == []


def test_a_stranded_temporary_file_is_removed(tmp_path):
    """A temporary file whose owner never got it (unwound right after it was made) goes too."""
    import tdcr_sys.files as files

    fd, tmp = files._mkstemp(tmp_path / "x.csv")
    os.close(fd)
    other = tmp_path / "sub"
    other.mkdir()
    fd, tmp_other = files._mkstemp(other / "y.csv")
    os.close(fd)
    assert files.remove_staged(tmp_path) == [tmp]
    assert not os.path.exists(tmp) and os.path.exists(tmp_other)
    assert files.remove_staged() == [tmp_other]
    # a placed file is only forgotten, never removed
    files.atomic_write(tmp_path / "z.txt", "kept")
    assert files.remove_staged() == []
    assert (tmp_path / "z.txt").read_text() == "kept"


def test_sigterm_between_a_stream_file_and_its_owner_leaves_nothing(tmp_path, monkeypatch):
    """The SIGTERM of test_cli_errors, at the worst moment: the stream's file made, not held."""
    import tdcr_sys.recording as recording
    from tdcr_sys.cli.main import Terminated, main

    made = recording.StagedFile

    def made_then_terminated(path):
        made(path)
        raise Terminated()

    monkeypatch.setattr(recording, "StagedFile", made_then_terminated)
    out = tmp_path / "run"
    code = main(["simulate", "--duration", "0.01", "--no-companion", "--out", str(out)])
    assert code == 143
    assert not out.exists() or not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
