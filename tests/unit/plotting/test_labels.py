"""Labels with units: vector elements by name, channels, units of metrics."""

from __future__ import annotations

import pytest

from tdcr_sys.plotting.labels import channel_label, label, unit_of


@pytest.mark.parametrize(
    ("name", "text"),
    [
        # psi = (theta_1, phi_1, theta_2, ...): "[1]" read as a unit before
        ("psi_s[0]", "start configuration $\\theta_1$ [rad]"),
        ("psi_s[3]", "start configuration $\\varphi_2$ [rad]"),
        ("psi0[4]", "null-space target $\\theta_3$ [rad]"),
        ("dist_amplitude[1]", "disturbance amplitude $a_k$, segment 2 [mm/s]"),
        ("tendon_min_mm[3]", "shortest length, tendon 4 [mm]"),
        ("some_vector[2]", "some vector, element 3"),
    ],
)
def test_elements_of_vectors_are_named_not_bracketed(name, text):
    assert label(name) == text
    assert "[1]" not in label(name) and "[2]" not in label(name)


def test_units_and_channels():
    assert unit_of("min_tendon_margin_mm") == "mm" and unit_of("saturation_fraction") == ""
    assert [channel_label(f"v[{i}]") for i in range(3)] == ["$v_x$", "$v_y$", "$v_z$"]
    assert channel_label("motor[8]") == "motor 9"
