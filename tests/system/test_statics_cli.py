"""``tdcr-sys statics`` end to end, and against the public reference's Cosserat model.

The two-segment robot of the reference's example (SvenLilge/tdcr-modeling,
``main.cpp``: 200 mm segments, E = 54 GPa, Poisson 0.3, backbone radius
0.7 mm, hole radius 10 mm, holes at 90, -30 and 210 degrees in both
segments, 10 discs each) is solved by the command line; the expected tips
come from ``tests/support/rod_reference.py``: the reference's equations,
as read from its ``cosseratrodmodel.cpp``, written tendon by tendon and
solved with scipy's solve_bvp (loads ramped up from the straight rod).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.cli import run_main
from support.rod_cases import RESULT_KEYS
from support.rod_reference import ReferenceRod, solve_continued

REFERENCE_ROBOT = [
    "--segment-lengths", "200", "200",
    "--youngs-modulus", "54",
    "--poisson", "0.3",
    "--backbone-radius", "0.7",
    "--hole-radius", "10",
    "--hole-angles-deg", "90", "-30", "210",
    "--discs", "10",
]  # fmt: skip
LENGTH = 400.0

# tensions 0-3 N per tendon, tip forces up to 0.5 N, tip moments (N*mm)
CASES = [
    ([4.0, 0.0, 0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),  # the example's main()
    ([3.0, 0.0, 0.0, 0.0, 0.0, 3.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.0, 1.5, 0.0, 0.0, 0.0, 2.5], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([1.0, 2.0, 3.0, 0.5, 1.0, 0.0], [0.0, -0.3, 0.3], [0.0, 0.0, 0.0]),
    ([2.0, 0.0, 1.0, 0.0, 3.0, 0.0], [0.0, 0.0, -0.5], [0.0, 5.0, 0.0]),
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [10.0, -10.0, 5.0]),
    ([2.5, 0.5, 0.0, 1.5, 0.0, 2.0], [0.1, 0.2, 0.0], [-8.0, 0.0, -6.0]),
    ([1.25, 2.32, 2.88, 2.67, 1.86, 0.48], [0.092, -0.098, -0.042], [0.1, -0.01, -0.24]),
]


def _reference_rod():
    routing = 10.0 * np.array([[np.cos(a), np.sin(a), 0.0] for a in np.radians([90, -30, 210])] * 2)
    return ReferenceRod([200.0, 200.0], routing, [0, 0, 0, 1, 1, 1], 54.0, 0.3, 0.7)


def _cli(*args):
    rc, out, err = run_main(["statics", *args])
    assert rc == 0, err
    return out


# The reference ramps its loads in these fractions (each solve starts from the last).  Case
# 4 has two equilibria: from the straight rod at half the load solve_bvp lands on one
# that the loads, raised in small steps from zero, never reach (the tip 607 mm away);
# statics follows the loads from zero, so the reference does here too.
RAMPS = {4: tuple(float(x) for x in np.linspace(0.1, 1.0, 10))}


@pytest.mark.parametrize("case", range(len(CASES)))
def test_reference_robot_matches_the_reference_cosserat_model(case):
    tau, force, moment = CASES[case]
    numbers = lambda v: [repr(float(x)) for x in v]  # noqa: E731
    out = _cli(
        *REFERENCE_ROBOT,
        "--tensions",
        *numbers(tau),
        "--tip-force",
        *numbers(force),
        "--tip-moment",
        *numbers(moment),
        "--json",
    )
    d = json.loads(out)
    expected, rot, _ = solve_continued(
        _reference_rod(),
        tau,
        force,
        moment,
        joint="reference",
        ramps=RAMPS.get(case, (0.5, 1.0)),
        tol=1e-8,
    )
    assert d["converged"]
    assert np.linalg.norm(np.array(d["tip_mm"]) - expected) < 1e-3 * LENGTH  # 0.1 % of L
    # in fact the same equations agree far closer
    assert np.linalg.norm(np.array(d["tip_mm"]) - expected) < 1e-6 * LENGTH
    assert np.max(np.abs(np.array(d["tip_rotation"]) - rot)) < 1e-5


def test_the_two_joints_differ_by_about_a_tenth_of_a_percent_on_the_reference_robot():
    """docs/model_rod.md: the joints differ with tip loads, up to about 0.1 % of L here."""
    tau, force, moment = CASES[-1]
    numbers = [repr(float(x)) for x in [*tau]]
    args = [
        *REFERENCE_ROBOT,
        "--tensions",
        *numbers,
        "--tip-force",
        *[repr(float(x)) for x in force],
        "--tip-moment",
        *[repr(float(x)) for x in moment],
        "--json",
    ]
    rw = np.array(json.loads(_cli(*args))["tip_mm"])
    cons = np.array(json.loads(_cli(*args, "--joints", "consistent"))["tip_mm"])
    assert 5e-4 * LENGTH < np.linalg.norm(rw - cons) < 2e-3 * LENGTH
    # without tip loads the kinks vanish and the joints agree
    free = [*REFERENCE_ROBOT, "--tensions", *numbers, "--json"]
    a = np.array(json.loads(_cli(*free))["tip_mm"])
    b = np.array(json.loads(_cli(*free, "--joints", "consistent"))["tip_mm"])
    assert np.linalg.norm(a - b) < 1e-9 * LENGTH


def test_json_has_the_promised_numbers():
    d = json.loads(_cli("--tensions", "2", "0", "0", "0", "1", "0", "0", "0", "0", "--json"))
    for key in RESULT_KEYS:
        assert key in d
    assert np.shape(d["discs_mm"]) == (31, 3)
    assert d["tensions_N"][:2] == [2.0, 0.0]


def test_text_output_names_tip_frame_tensions_and_displacements():
    out = _cli("--displacements", "0.5", "0", "0", "0", "0.3", "0", "0", "0", "0.2")
    for words in (
        "tip position [mm]",
        "tip frame",
        "tension [N]",
        "displacement [mm]",
        "converged",
    ):
        assert words in out


def test_negative_numbers_with_exponents_are_values():
    out = json.loads(
        _cli(
            "--tensions",
            *["0"] * 9,
            "--tip-force",
            "-1e-3",
            "0",
            "-2.5E-2",
            "--tip-moment",
            "-.5",
            "0",
            "0",
            "--json",
        )
    )
    assert out["tip_force_N"] == [-1e-3, 0.0, -2.5e-2]
    assert out["tip_moment_Nmm"] == [-0.5, 0.0, 0.0]


def test_plot_writes_a_figure_and_refuses_to_overwrite_without_force(tmp_path):
    target = tmp_path / "rod.png"
    _cli("--tensions", "1", "0", "0", "0", "0", "0", "0", "0", "0", "--plot", str(target))
    assert target.read_bytes()[:4] == b"\x89PNG"
    rc, _, err = run_main(["statics", "--tensions", *["0"] * 9, "--plot", str(target)])
    assert rc == 2 and "--force" in err and len(err.strip().splitlines()) == 1
    before = target.stat().st_mtime_ns
    _cli("--tensions", *["0"] * 9, "--plot", str(target), "--force")
    assert target.stat().st_mtime_ns >= before
    svg = tmp_path / "rod.svg"
    _cli("--tensions", *["0"] * 9, "--plot", str(svg))
    assert svg.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize(
    "args, words",
    [
        (["--tensions", "-1", *["0"] * 8], "tensions must be >= 0"),
        (["--tensions", "1", "2"], "--tensions takes 3 values per segment"),
        (["--tensions", *["0"] * 9, "--youngs-modulus", "0"], "youngs_modulus"),
        (["--tensions", *["0"] * 9, "--backbone-radius", "-0.5"], "backbone_radius"),
        (["--tensions", *["0"] * 9, "--hole-angles-deg", "0", "10"], "--hole-angles-deg"),
        (["--tensions", *["0"] * 9, "--hole-radius", "5", "--disc-radius", "4"], "d must be"),
        (["--tensions", *["0"] * 9, "--plot", "x.txt"], "--plot"),
        (["--displacements", "60", *["0"] * 8], "displacements"),
        (["--tensions", *["0"] * 9, "--displacements", *["0"] * 9], "not allowed with"),
        ([], "one of the arguments --tensions --displacements is required"),
    ],
)
def test_bad_input_is_one_line_and_exit_status_2(args, words):
    rc, out, err = run_main(["statics", *args])
    assert rc == 2
    assert words in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_no_equilibrium_is_one_line_and_exit_status_2(monkeypatch):
    """A solver that never converges (Newton made to fail) ends in one line, status 2."""
    from tdcr_sys.rod import continuation

    real = continuation.newton

    def failing(*args, **kwargs):
        state, it = real(*args, **{**kwargs, "fresh": True})
        state.converged = False
        return state, it

    monkeypatch.setattr(continuation, "newton", failing)
    rc, _, err = run_main(["statics", "--tensions", *["1"] * 9])
    assert rc == 2 and "did not converge" in err and len(err.strip().splitlines()) == 1


def test_python_function_is_exported_lazily_and_equals_the_command():
    import tdcr_sys

    res = tdcr_sys.statics(tensions=[2.0] + [0.0] * 8, tip_force=(0.0, 0.1, 0.0))
    d = json.loads(_cli("--tensions", "2", *["0"] * 8, "--tip-force", "0", "0.1", "0", "--json"))
    assert np.allclose(res.tip_mm, d["tip_mm"], rtol=0, atol=1e-12)
