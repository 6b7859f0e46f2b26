"""Fixtures of the C-block tests: the tdcr_blocks library (built once per session)."""

import shutil

import pytest

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the C blocks cannot be built", allow_module_level=True)


@pytest.fixture(scope="session")
def clib():
    """The tdcr_blocks library (tdcr_sys.compiled.blocks.blocks_library()), built on first use."""
    from tdcr_sys.compiled import blocks

    return blocks.blocks_library()
