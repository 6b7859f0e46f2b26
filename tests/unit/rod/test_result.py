"""StaticsResult: the protocol (to_dict, report, figures), discs, samples."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.rod_cases import RESULT_KEYS

from tdcr_sys.errors import ParameterError
from tdcr_sys.protocol import Result
from tdcr_sys.rod import statics


@pytest.fixture(scope="module")
def result():
    return statics(
        tensions=[3.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        tip_force=(0.0, 0.2, 0.0),
        gravity=(0.0, 0.0, -9.81),
    )


def test_to_dict_is_json_with_the_promised_keys(result):
    assert isinstance(result, Result)
    d = json.loads(json.dumps(result.to_dict()))
    for k in RESULT_KEYS:
        assert k in d
    assert np.shape(d["tip_rotation"]) == (3, 3)
    assert np.shape(d["discs_mm"]) == (31, 3)  # the base disc and 10 per segment
    assert d["discs_mm"][0] == [0.0, 0.0, 0.0]
    assert np.allclose(d["discs_mm"][-1], d["tip_mm"], atol=1e-12)
    assert d["converged"] is True and d["residual"] <= 1e-8


def test_discs_sit_on_the_backbone_at_their_arc_lengths(result):
    s = result.model.disc_arc_lengths()
    again = result.sample(s)
    assert np.allclose(again["positions"], result.discs_mm, atol=1e-12)
    rot = result.disc_rotations
    assert np.allclose(rot @ rot.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    assert np.allclose(rot[-1], result.tip_rotation, atol=1e-12)


def test_report_names_the_tip_and_every_tendon(result):
    text = result.report()
    assert "tip position [mm]" in text and "converged" in text
    assert len([ln for ln in text.splitlines() if ln.strip().startswith(tuple("123456789"))]) >= 9
    assert f"{result.tip_mm[0]:.4f}" in text


def test_figure_shows_three_views(result):
    fig = result.figures()["statics"]
    assert len(fig.axes) == 3
    assert fig.get_size_inches()[0] <= 7.2


def test_cc_comparison_uses_the_same_tendon_lengths(result):
    robot = result.model.robot
    q = result.model.straight_lengths() - result.displacements_mm
    assert np.allclose(result.cc["psi"], robot.config_from_tendons(q))
    assert result.cc["tip_distance_mm"] == pytest.approx(
        np.linalg.norm(result.cc["tip_mm"] - result.tip_mm)
    )


def test_samples_outside_the_backbone_are_refused(result):
    with pytest.raises(ParameterError):
        result.sample([-1.0, 10.0])
    with pytest.raises(ParameterError):
        result.sample([151.0])
