"""Shared helpers of the study tests: small studies, result tables without timing, journals."""

from __future__ import annotations

import json
import textwrap

from tdcr_sys import study as st

# Short runs: 0.2-0.5 s of the circle at 1 ms (0.04-0.1 s of compute each).
METRICS = ["max_error_mm", "final_error_mm", "saturation_fraction", "tendon_margin_mm"]


def grid_study(**kw) -> st.Study:
    """2 x 2 grid over kp and omega_max on a 0.3 s circle with the paper disturbance."""
    args = dict(
        name="grid",
        base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=0.3),
        sweep={"kp": [10, 30], "omega_max": [0.3, 0.5]},
        metrics=METRICS,
    )
    args.update(kw)
    return st.Study(**args)


def mc_study(count=6, seed=3) -> st.Study:
    """Monte Carlo over the differential disturbance's amplitude and phase (0.2 s circle)."""
    return st.Study(
        name="mc",
        base=st.Base(scenario="circle", disturbance="differential", dt=1e-3, duration=0.2),
        sample=st.Sample(
            count=count,
            seed=seed,
            params={
                "dist_amplitude": st.Uniform(0.0, 8.0),
                "dist_phase": {"distribution": "uniform", "low": 0.0, "high": 6.283},
            },
        ),
        metrics=["max_error_mm", "saturation_fraction"],
    )


def table(out_dir) -> list[dict]:
    """Result rows without the timing columns (which differ between runs)."""
    return [
        {k: v for k, v in row.items() if k not in st.TIMING_COLUMNS}
        for row in st.load_results(out_dir)
    ]


def journal_keys(out_dir) -> list[str]:
    """Case keys of the journal's valid records, in order (duplicates kept)."""
    keys = []
    for raw in (out_dir / st.JOURNAL).read_bytes().splitlines():
        try:
            rec = json.loads(raw.decode("utf-8"))
        except ValueError:
            continue
        if isinstance(rec, dict) and isinstance(rec.get("key"), str):
            keys.append(rec["key"])
    return keys


def write(tmp_path, text: str, name="study.toml"):
    """Write a dedented study file into ``tmp_path``; return its path."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# Cases that misbehave: module-level, so that worker processes unpickle them by name.
KILLER_KP = 13


def crashing_run_case(payload):
    """``run_case``, except that the case with ``kp = 13`` kills its own worker (SIGKILL)."""
    import os
    import signal

    if payload["spec"]["params"].get("kp") == KILLER_KP:
        os.kill(os.getpid(), signal.SIGKILL)
    return st.run_case(payload)


def hanging_run_case(payload):
    """``run_case``, except that the case with ``kp = 13`` sleeps for ten minutes."""
    import time

    if payload["spec"]["params"].get("kp") == KILLER_KP:
        time.sleep(600)
    return st.run_case(payload)


def echo_case(payload):
    """A record for ``payload`` without simulating (its ``metrics`` is the payload's ``x``)."""
    return {
        "key": payload["key"],
        "status": "ok",
        "error": None,
        "metrics": {"x": payload["x"]},
        "elapsed_s": 0.0,
    }
