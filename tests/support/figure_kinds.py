"""One result of every kind that draws, made once per process, and their figures.

:func:`results` builds each result kind of the package the way its command
does (the CLI's settings where they are cheap, shorter runs and sweeps
where they are not; the compiled engine for the long simulations), so the
figure check (:mod:`support.figures`) sees every figure the package can
produce.  Everything is cached: a test module asks for :func:`figures` and
every figure is drawn once per process.
"""

from __future__ import annotations

import functools
import re
import tempfile
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# the recorded rod Monte Carlo the docs report (docs/data/)
RECORD = Path(__file__).resolve().parents[2] / "docs" / "data" / "rod_sensitivity_montecarlo"

# kind -> the result's figures are checked as {stem: Figure}
KINDS = (
    "simulation_circle",
    "simulation_spiral",
    "simulation_path",
    "stability_point",
    "stability_point_discrete",
    "stability_gains",
    "stability_boundary",
    "stability_path",
    "stability_saturation",
    "frequency",
    "disturbance",
    "robustness",
    "robustness_discrete",
    "agreement",
    "study_grid",
    "study_sampled",
    "study_sensitivity",
    "study_recorded",
)


def _helix_csv(folder: Path) -> Path:
    """The waypoints of the custom-trajectory example: a descending helix (s, mm)."""
    t = np.linspace(0.0, 6.0, 13)
    rows = ["t,x,y,z"] + [
        f"{ti:.3f},{30 * np.cos(ti):.4f},{30 * np.sin(ti):.4f},{110 - 2 * ti:.4f}" for ti in t
    ]
    path = folder / "path.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def _pair(scenario, disturbance, duration, **kw):
    """A run and its companion (the other disturbance setting), as ``tdcr-sys simulate`` does."""
    from tdcr_sys import simulate

    other = "paper" if disturbance == "none" else "none"
    run = simulate(scenario, disturbance, duration=duration, engine="compiled", **kw)
    run.companion = simulate(scenario, other, duration=duration, engine="compiled", **kw)
    return run


@functools.cache
def _equilibrium():
    from tdcr_sys.stability import find_equilibrium

    return find_equilibrium()


@functools.cache
def _folder() -> Path:
    return Path(tempfile.mkdtemp(prefix="tdcr-figures-"))


def _study(name: str):
    """A small study like the examples: a swept grid, sweeps with sampled starts, or a
    Monte Carlo with enough cases for the sensitivity indices."""
    from tdcr_sys import study as st

    out = _folder() / name
    if name == "grid":
        # examples/kp_speed_grid.toml on a shorter circle and a coarser grid
        study = st.Study(
            name="kp_speed_grid",
            base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=2.0),
            sweep={"kp": [2.0, 10.0, 30.0, 100.0], "omega_max": [0.15, 0.5, 1.0]},
            metrics=[
                "settling_time_s",
                "max_error_after_settling_mm",
                "saturation_fraction",
                "max_motor_speed_rad_s",
                "min_tendon_margin_mm",
            ],
        )
    elif name == "sensitivity":
        # examples/disturbance_montecarlo.toml's question on short runs, with the
        # fewest cases the indices take
        from tdcr_sys.study.sensitivity import MIN_CASES

        study = st.Study(
            name="disturbance_montecarlo",
            base=st.Base(scenario="circle", disturbance="paper", dt=1e-3, duration=0.3),
            sample=st.Sample(
                count=MIN_CASES,
                seed=20261225,
                params={
                    "kp": st.Uniform(5.0, 60.0),
                    "dist_amplitude": st.Uniform(0.0, 2.0),
                    "dist_phase": st.Uniform(0.0, 6.0),
                },
            ),
            metrics=["max_error_mm", "final_error_mm", "max_motor_speed_rad_s"],
        )
    else:
        # examples/straight_start_montecarlo.toml with fewer, shorter cases
        pi = float(np.pi)
        study = st.Study(
            name="straight_start_montecarlo",
            base=st.Base(
                scenario="spiral", disturbance="none", dt=1e-3, duration=1.0, psi_s=[0.0] * 6
            ),
            sweep={"saturation": ["clip", "scale"]},
            sample=st.Sample(
                count=14,
                seed=20261214,
                params={
                    "psi_s[0]": st.Uniform(5e-10, 1e-9),
                    "psi_s[1]": st.Uniform(-pi, pi),
                },
            ),
            metrics=["settling_time_s", "max_error_after_5s_mm", "saturation_fraction"],
        )
    st.run_study(study, out, workers=1, engine="compiled")
    if name == "sampled":
        # a heat map over a sampled parameter only when asked for (binned cells)
        return st.report(out, x="saturation", y="psi_s[1]", dpi=50)
    return st.report(out, dpi=50)


def _recorded_study():
    """The report of the recorded rod Monte Carlo: its sensitivity figure, five sampled inputs."""
    import shutil

    from tdcr_sys import study as st

    out = _folder() / RECORD.name
    out.mkdir()
    for name in ("study.json", "results.parquet"):
        shutil.copy2(RECORD / name, out / name)
    return st.report(out, dpi=50)


@functools.cache
def result(kind: str):
    """The result of one kind (see :data:`KINDS`), made once per process."""
    from tdcr_sys import stability as sta
    from tdcr_sys.scenarios import WaypointTrajectory

    if kind == "simulation_circle":
        return _pair("circle", "none", 30.0)
    if kind == "simulation_spiral":
        return _pair("spiral", "paper", 50.0)
    if kind == "simulation_path":
        traj = WaypointTrajectory.from_csv(_helix_csv(_folder()))
        return _pair("circle", "none", 6.0, trajectory=traj)
    eq = _equilibrium()
    if kind == "stability_point":
        return sta.analyze(equilibrium=eq)
    if kind == "stability_point_discrete":
        return sta.analyze(dt=1e-3, equilibrium=eq)
    if kind == "stability_gains":
        return sta.gain_study(eq, 1e-3, n=9)
    if kind == "stability_boundary":
        return result("stability_gains").confirmation
    if kind == "stability_path":
        return sta.PathStudies([sta.path_study(sc, 3) for sc in ("circle", "spiral")])
    if kind == "stability_saturation":
        return sta.saturation_study(eq, 1e-3, factors=(0.5, 1.0, 2.0, 4.0, 8.0), duration=0.5)
    if kind == "frequency":
        return sta.frequency_analysis(eq, dt=1e-3)
    if kind == "disturbance":
        return sta.disturbance_analysis(eq, 1e-3, cases=("circle", "constant"), duration=4.0)
    if kind == "robustness":
        return sta.robustness_study(eq, 0.0, kinds=("hole_angle", "tau"))
    if kind == "robustness_discrete":
        return sta.robustness_study(eq, 1e-3, kinds=("d",))
    if kind == "agreement":
        return sta.agreement_study(eq, 0.0, kinds=("tip", "null"))
    if kind == "study_grid":
        return _study("grid")
    if kind == "study_sampled":
        return _study("sampled")
    if kind == "study_sensitivity":
        return _study("sensitivity")
    if kind == "study_recorded":
        return _recorded_study()
    raise KeyError(kind)


@functools.cache
def figures(kind: str) -> dict:
    """The figures of one result kind, ``{stem: Figure}``, drawn once per process."""
    return result(kind).figures()


def _run_example(path: Path) -> dict:
    """Run one gallery script block by block, as the docs build does: its figures, its names.

    After each block (``# %%``) the new figures are taken: those of pyplot
    and the Figure objects (also inside dicts) among the script's names.
    """
    import os

    import matplotlib

    matplotlib.use("agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    plt.close("all")
    blocks = re.split(r"^# %%.*$", path.read_text(), flags=re.M)
    names = {"__name__": "__main__", "__file__": str(path)}
    found = []
    here = os.getcwd()
    os.chdir(_folder())
    try:
        for block in blocks:
            exec(compile(block, str(path), "exec"), names)
            new = [v for v in names.values() if isinstance(v, Figure)]
            for value in list(names.values()):
                if isinstance(value, dict):
                    new += [f for f in value.values() if isinstance(f, Figure)]
            new += [plt.figure(n) for n in plt.get_fignums()]
            for f in new:
                if all(f is not g for g in found):
                    found.append(f)
    finally:
        os.chdir(here)
    return {f"{path.stem}_{i + 1}": fig for i, fig in enumerate(found)}, names


@functools.cache
def gallery_run(name: str) -> tuple[dict, dict]:
    """One gallery script (``examples/<name>.py``) run once per process: figures, names."""
    return _run_example(EXAMPLES / f"{name}.py")


def gallery_figures(name: str) -> dict:
    """The figures of one gallery script, ``{name: Figure}``."""
    return gallery_run(name)[0]


def gallery_names() -> list[str]:
    """The gallery's scripts (``examples/*.py``), by name."""
    return sorted(p.stem for p in EXAMPLES.glob("*.py"))
