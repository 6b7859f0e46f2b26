"""Fixtures of the diagram tests: the generated files and the interconnects drawn."""

from __future__ import annotations

import control as ct
import pytest
from support.diagram import SYSTEMS

from tdcr_sys import diagram


@pytest.fixture(scope="module")
def generated() -> dict[str, bytes]:
    return diagram.generate()


@pytest.fixture(scope="module")
def systems() -> dict[str, ct.InterconnectedSystem]:
    return {name: make() for name, make in SYSTEMS.items()}
