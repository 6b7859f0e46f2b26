"""Calls of ``tdcr-sys stability`` for the CLI tests, and one run they share.

The tests run the command in-process (``support.cli.run_main``).  A run that
finds an equilibrium, analyses it and draws every figure is most of a CLI
test's cost, so the tests of ``--frequency`` and ``--disturbance`` read one
run with both options (:func:`frequency_and_disturbance_run`, made once
per session).  Runs that analyse the circle's start point begin the
equilibrium search at its equilibrium's configuration (:data:`START`), so
the search settles at once: what it does from the straight pose is the
subject of ``test_stability_cli.py``.
"""

from __future__ import annotations

import json

import numpy as np

from support.cli import run_main

# The equilibrium at the circle's start (50, 0, 90) found from the straight
# pose (Kp = 30, k0 = 1, psi0 = 0), to 5 decimals, rad.
PSI_AT_CIRCLE_START = np.array([0.75696, 1.71971, 1.34934, -0.66270, 1.40331, -0.59425])
START = ["--start", *(f"{v:.5f}" for v in PSI_AT_CIRCLE_START)]
FREQUENCY_DT = 1e-3
# --frequency at the 1 ms loop (the v_cmd cut's closed forms) and --disturbance
# with a constant 3 s run at 0.01 s, figures in PNG and SVG at a low resolution
# (cheap to draw; every file is still written and checked).
FREQUENCY_AND_DISTURBANCE = [
    "stability",
    *START,
    "--dt",
    str(FREQUENCY_DT),
    "--cut",
    "v_cmd",
    "--cut",
    "disturbance",
    "--disturbance",
    "--dist-dt",
    "0.01",
    "--dist-compensation",
    "0",
    "--dist-cases",
    "constant",
    "--dist-duration",
    "3",
    "--json",
    "--figure-format",
    "png,svg",
    "--dpi",
    "60",
]

_RUNS: dict = {}

# xdist group of the modules that read the shared run (made once per worker)
SHARED_GROUP = "stability-frequency-and-disturbance"


def frequency_and_disturbance_run(tmp_path_factory) -> tuple[int, dict, object, str]:
    """The shared run: exit status, its JSON, its plot folder and stderr (once per session)."""
    if "fd" not in _RUNS:
        folder = tmp_path_factory.mktemp("stability_cli")
        rc, out, err = run_main([*FREQUENCY_AND_DISTURBANCE, "--plot", str(folder)])
        _RUNS["fd"] = (rc, json.loads(out) if rc == 0 else {}, folder, err)
    return _RUNS["fd"]
