"""Shared operating points of the stability tests.

Each search runs the loop for tens of seconds of loop time, so the
equilibria are found once per session and shared by the test files here,
and so is the 1 ms loop's motor cut (a linearization of the rewired loop),
which the frequency tests read from two files.
"""

import pytest
from support.stability_reference import PSI0_A

from tdcr_sys import stability as st
from tdcr_sys.stability import frequency as fq


@pytest.fixture(scope="session")
def eq_circle():
    return st.find_equilibrium()


@pytest.fixture(scope="session")
def an_circle(eq_circle):
    return st.analyze(equilibrium=eq_circle)


@pytest.fixture(scope="session")
def an_circle_dt(eq_circle):
    return st.analyze(equilibrium=eq_circle, dt=1e-3)


@pytest.fixture(scope="session")
def eq_psi0():
    return st.find_equilibrium(psi0=PSI0_A)


@pytest.fixture(scope="session")
def motor_cut_1ms(eq_circle):
    return fq.loop_transfer(eq_circle, "motor", 1e-3)
