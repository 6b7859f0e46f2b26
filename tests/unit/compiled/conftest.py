"""Fixtures of the C-block tests: the tdcr_blocks library (built once per session), and a
record of the Python blocks' fallbacks to numpy's pinv."""

import shutil

import pytest

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the C blocks cannot be built", allow_module_level=True)


@pytest.fixture(scope="session")
def clib():
    """The tdcr_blocks library (tdcr_sys.compiled.blocks.blocks_library()), built on first use."""
    from tdcr_sys.compiled import blocks

    return blocks.blocks_library()


@pytest.fixture
def pinv_calls(monkeypatch):
    """Record, per Python IK call, whether it fell back to numpy's pinv (numpy.linalg.pinv
    itself is patched, so tdcr_sys.blocks' and tdcr_sys.task_blocks' calls both count)."""
    import numpy as np

    calls = []
    real = np.linalg.pinv

    def recording(*args, **kwargs):
        calls.append(True)
        return real(*args, **kwargs)

    monkeypatch.setattr(np.linalg, "pinv", recording)
    return calls
