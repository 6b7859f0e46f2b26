"""Build-on-first-use of the C code (tdcr_sys.compiled.build): cached and reused, rebuilt
when a source changes, safe when two processes build at once, clear errors without a
compiler or with a broken source; and the ctypes structs laid out as C lays them out.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tdcr_sys.compiled import blocks as cblocks
from tdcr_sys.compiled import build, structs
from tdcr_sys.errors import BuildError, ParameterError, ToolNotFoundError

SOURCE = "blocks_api.c"
NAME = "tdcr_blocks"


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    """An empty cache folder of this test's own."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("TDCR_SYS_CACHE", str(folder))
    return folder


@pytest.fixture
def sources(tmp_path, monkeypatch) -> Path:
    """A copy of fmu/'s C files that the build reads instead of the package's."""
    folder = tmp_path / "fmu"
    folder.mkdir()
    for path in Path(build.SOURCE_DIR).iterdir():
        if path.suffix in (".c", ".h"):
            shutil.copy2(path, folder / path.name)
    monkeypatch.setattr(build, "SOURCE_DIR", folder)
    return folder


def test_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("TDCR_SYS_CACHE", str(tmp_path / "own"))
    assert build.cache_dir() == tmp_path / "own"
    monkeypatch.delenv("TDCR_SYS_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert build.cache_dir() == tmp_path / "xdg" / "tdcr_sys"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert build.cache_dir() == tmp_path / "home" / ".cache" / "tdcr_sys"


def test_built_once_then_reused_and_rebuilt_when_a_source_changes(cache, sources, monkeypatch):
    real = build.fmi_build.compile_sources
    runs = []

    def counting(*args, **kwargs):
        runs.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(build.fmi_build, "compile_sources", counting)
    first = build.build_library(SOURCE, NAME)
    assert first.parent == cache and first.name.startswith(NAME + "-")
    stamp = first.stat().st_mtime_ns
    # unchanged sources: the same file, and the compiler is not run again
    assert build.build_library(SOURCE, NAME) == first
    lib = build.shared_library(SOURCE, NAME)
    assert build.shared_library(SOURCE, NAME) is lib  # loaded once per process
    assert len(runs) == 1 and first.stat().st_mtime_ns == stamp
    # any C file or header of fmu/ is part of the key
    with (sources / "blocks.h").open("a") as fh:
        fh.write("/* changed */\n")
    second = build.build_library(SOURCE, NAME)
    assert len(runs) == 2 and second != first and second.is_file() and first.is_file()
    # no half-written file is left behind
    assert sorted(p.name for p in cache.iterdir()) == sorted([first.name, second.name])


def test_two_processes_building_at_once_both_get_the_library(cache):
    code = (
        "import ctypes, sys\n"
        "from tdcr_sys.compiled import build\n"
        f"path = build.build_library({SOURCE!r}, {NAME!r})\n"
        "lib = ctypes.CDLL(str(path))\n"
        "print(path, lib.tdcr_blocks_api_version())\n"
    )
    env = {**os.environ, "TDCR_SYS_CACHE": str(cache)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1].decode() for o in outs]
    lines = {o[0].decode().strip() for o in outs}
    assert len(lines) == 1 and lines.pop().endswith(f" {cblocks.API_VERSION}")
    assert [p.suffix for p in cache.iterdir()] == [".so"]


def test_missing_compiler_names_it_and_the_cc_variable(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc-tdcr")
    with pytest.raises(ToolNotFoundError, match="'no-such-cc-tdcr'.*CC environment variable"):
        build.shared_library(SOURCE, NAME)
    monkeypatch.delenv("CC")
    monkeypatch.setattr(build, "DEFAULT_COMPILER", "no-such-gcc-tdcr")
    with pytest.raises(ToolNotFoundError, match="'no-such-gcc-tdcr'.*set the CC environment"):
        build.build_library(SOURCE, NAME)
    assert not cache.exists() or not list(cache.iterdir())


def test_cc_is_the_compiler_used(cache, monkeypatch, tmp_path):
    """CC names the compiler: a wrapper that logs its calls and runs gcc."""
    wrapper = tmp_path / "mycc"
    log = tmp_path / "mycc.log"
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec gcc "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    path = build.build_library(SOURCE, NAME)
    assert path.is_file() and SOURCE in log.read_text()


def test_compile_error_is_a_build_error_with_the_compiler_output(cache, sources):
    with (sources / "blocks.c").open("a") as fh:
        fh.write("\nthis is not C;\n")
    with pytest.raises(BuildError, match=r"failed to compile blocks_api.c.*\n.*error") as info:
        build.shared_library(SOURCE, NAME)
    assert info.value.status != 0 and "blocks.c" in str(info.value)
    assert not list(cache.iterdir())  # nothing half-built left in the cache


def test_a_compiler_that_fails_silently_says_so(cache, monkeypatch):
    monkeypatch.setenv("CC", "/bin/false")
    with pytest.raises(BuildError) as info:
        build.build_library(SOURCE, NAME)
    first = str(info.value).splitlines()[0]
    assert "(exit 1) and printed nothing" in first, first
    assert "its first lines" not in str(info.value)
    assert not list(cache.iterdir())


def test_a_compiler_that_writes_nothing_builds_nothing(cache, monkeypatch):
    """CC=/bin/true exits 0 and writes no library: an error, and no empty library cached."""
    monkeypatch.setenv("CC", "/bin/true")
    with pytest.raises(BuildError, match="no library written") as info:
        build.build_library(SOURCE, NAME)
    assert info.value.status == 0
    assert not list(cache.iterdir())


def test_a_killed_build_leaves_nothing_the_next_build_keeps(cache):
    """A build killed outright never renames its .so.part: the next build removes it (its
    writer is gone), and an old-style name once it is older than any build."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    cache.mkdir()
    killed = cache / f".{NAME}-{proc.pid}-abcd1234.so.part"
    legacy = cache / ".tdcr_engine-wxyz5678.so.part"
    running = cache / f".{NAME}-{os.getpid()}-abcd1234.so.part"
    for path in (killed, legacy, running):
        path.write_bytes(b"\x7fELF half")
    old = os.stat(legacy).st_mtime - 2 * 3600
    os.utime(legacy, (old, old))
    path = build.build_library(SOURCE, NAME)
    assert sorted(p.name for p in cache.iterdir()) == sorted([path.name, running.name])


def test_bad_source_names_are_refused(cache):
    with pytest.raises(ParameterError, match="no C source"):
        build.build_library("nothere.c", NAME)
    with pytest.raises(ParameterError, match=r"\.c file"):
        build.build_library("../fmu/blocks.c", NAME)
    with pytest.raises(ParameterError, match="library name"):
        build.build_library(SOURCE, "bad name")


def test_struct_layout_equals_c(clib):
    """sizeof and offsetof of every struct of blocks.h and model.h, from the C compiler."""
    c_layout = cblocks.layout()
    probed = {kind for kind, _ in c_layout}
    assert probed == set(structs.STRUCTS)
    for name, cls in structs.STRUCTS.items():
        fields = {f for kind, f in c_layout if kind == name and f}
        assert fields == {f for f, *_ in cls._fields_}, name  # every field is probed
        assert ctypes.sizeof(cls) == c_layout[(name, "")], name
        for field in fields:
            assert getattr(cls, field).offset == c_layout[(name, field)], (name, field)


def test_same_numbers_with_fused_multiply_add_allowed(clib, cache, monkeypatch):
    """blocks.c, kinematics.c and orientation.c turn contraction off by pragma: built with
    -march=native (FMA on this x86-64), without -ffp-contract=off and in GNU C (-std=c99
    alone turns contraction off), the IKs give the same bits (without the pragmas they do
    not)."""
    import numpy as np

    from tdcr_sys.robot import Robot

    plain = ("-ffp-contract=off", "-std=c99")
    flags = tuple(f for f in build.CFLAGS if f not in plain) + ("-march=native",)
    rng = np.random.default_rng(7)
    psi = rng.uniform(0.0, 2.0, (500, 6))
    v = rng.normal(0.0, 10.0, (500, 3))
    robot = Robot()
    reference = cblocks.CBlocks(robot).ik(v, psi)
    w = rng.normal(0.0, 0.3, (500, 3))
    reference_pose = cblocks.CBlocks(robot, task="pose").task_ik(v, w, psi)
    monkeypatch.setattr(build, "CFLAGS", flags)
    monkeypatch.setattr(build.fmi_build, "CFLAGS", flags)
    monkeypatch.setattr(cblocks, "_LIB", None)
    path = build.build_library(SOURCE, NAME)
    assert path.parent == cache
    native = cblocks.CBlocks(robot)
    assert native.lib._name == str(path)
    assert np.array_equal(native.ik(v, psi), reference)
    # orientation.c too (the orientation tasks' IK)
    assert np.array_equal(cblocks.CBlocks(robot, task="pose").task_ik(v, w, psi), reference_pose)
