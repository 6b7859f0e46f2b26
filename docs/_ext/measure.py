"""The measured numbers of the documentation, computed while the docs are built.

Every number a page states about what the model does (settling times,
eigenvalues, margins, study tables, timings) comes from one of the groups
below: a function that runs the package and returns plain JSON data (no
text).  :mod:`substitutions` turns that data into the MyST substitutions
the pages use as ``{{ name }}``; ``docs/conf.py`` calls both.  The
README, which Sphinx does not build, is held to the same data by
``tests/unit/test_docs.py``.

The groups run in parallel worker processes (:func:`measure`).  Their data
is cached in a folder keyed by a hash of everything that can change a
number (the package, the C sources, the example studies, this file): a
rebuild of unchanged code reads the cache, a change recomputes every group.
Timings (:func:`speed`) run last, alone, so that nothing else competes with
them, and are never cached.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import json
import multiprocessing
import os
import tempfile
import time
import warnings
from pathlib import Path

import measure_cosserat
import measure_rod_study
import measure_stability

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
# what a number depends on: the package, the C sources, the example studies,
# the recorded study of docs/data/ and the measuring code itself
_KEYED = (
    "tdcr_sys/**/*.py",
    "fmu/**/*.c",
    "fmu/**/*.h",
    "examples/*.toml",
    "docs/data/**/*",
    "docs/_ext/measure*.py",
)

SCENARIOS = ("circle", "spiral")
DISTURBANCES = ("none", "paper", "differential")
# |e| below which the spiral's error counts as "reached" (mm)
REACHED_MM = 0.01
# bending angle below which the circle's third segment counts as nearly straight (rad)
NEAR_STRAIGHT_RAD = 1e-4


def _floats(values) -> list:
    return [float(v) for v in values]


def _run_metrics(result) -> dict:
    keep = (
        "settling_time_s",
        "max_error_after_5s_mm",
        "max_error_mm",
        "max_tendon_limit_violation_mm",
        "max_motor_speed_rad_s",
        "saturation_fraction",
        "hold_events",
    )
    return {k: result.metrics[k] for k in keep}


def _spiral_story(result) -> dict:
    """When the spiral's error first vanishes, when segment 3's motors saturate, its peak."""
    import numpy as np

    t = result.time
    e = np.linalg.norm(result.outputs["e"], axis=0)
    omega_max = result.params["omega_max"]
    reached = int(np.argmax(e < REACHED_MM))
    seg3 = (np.abs(result.outputs["omega"][6:9]) >= omega_max * (1 - 1e-12)).any(axis=0)
    after = np.where(seg3 & (np.arange(t.size) > reached))[0]
    block = np.split(after, np.where(np.diff(after) > 1)[0] + 1)[0]
    later = np.arange(t.size) > reached
    return {
        "reached_mm": REACHED_MM,
        "reached_s": float(t[reached]),
        "seg3_saturated_s": [float(t[block[0]]), float(t[block[-1]])],
        "theta3_then_rad": float(abs(result.outputs["psi"][4][block[0]])),
        "peak_after_mm": float(e[later].max()),
    }


def _block_calls_per_step(steps: int = 20) -> float:
    """How often python-control's interconnect evaluates one block per step (engine="control")."""
    from tdcr_sys import blocks, simulate

    calls = {"n": 0}
    original = blocks.Block._out

    def counted(self, *args, **kwargs):
        if self.name == "controller":
            calls["n"] += 1
        return original(self, *args, **kwargs)

    blocks.Block._out = counted
    try:
        simulate("circle", duration=steps * 1e-3, engine="control")
    finally:
        blocks.Block._out = original
    return calls["n"] / (steps + 1)


def _naive_bending() -> dict:
    """What 1 - cos(theta) written literally costs: where it is 0, the tip error of a segment."""
    import math

    import numpy as np

    from tdcr_sys.robot import bending_functions

    theta = np.logspace(-10, -2, 4001)
    naive = np.array([(1.0 - math.cos(x)) / x for x in theta])
    exact = np.array([bending_functions(x)[0] for x in theta])
    err = 50.0 * np.abs(naive - exact)  # mm: the in-plane tip offset of a 50 mm segment
    return {"zero_below_rad": float(theta[naive == 0].max()), "tip_error_mm": float(err.max())}


def _summed_clock() -> dict:
    """The circle with the trajectory read at summed times (t += dt, Ecos's clock) vs k dt."""
    import numpy as np

    from tdcr_sys import simulate
    from tdcr_sys.cosim import ClockTrajectory, master_clock
    from tdcr_sys.scenarios import SCENARIOS as PRESETS

    times, _ = master_clock("ecos", 30_000, 1e-3)
    summed = ClockTrajectory(PRESETS["circle"].trajectory, times, 1e-3)
    exact = simulate("circle")
    other = simulate("circle", trajectory=summed)
    dpsi = np.abs(exact.outputs["psi"] - other.outputs["psi"])
    dp = np.linalg.norm(exact.outputs["p"] - other.outputs["p"], axis=0)
    return {
        "clock_error_s": float(np.abs(times - np.arange(times.size) * 1e-3).max()),
        "tip_mm": float(dp.max()),
        "theta_rad": float(dpsi[[0, 2, 4]].max()),
        "phi12_rad": float(dpsi[[1, 3]].max()),
        "phi3_rad": float(dpsi[5].max()),
        "parted_s": float(exact.time[np.argmax(dpsi.max(axis=0) > 1e-6)]),
    }


def _storage() -> dict:
    """Bytes a step costs: in result.csv, and in the copy simulate() keeps."""
    from tdcr_sys import simulate
    from tdcr_sys.recording import ResultStream
    from tdcr_sys.simulate import write_results

    with tempfile.TemporaryDirectory() as tmp:
        stream = ResultStream(Path(tmp) / "result.csv", "csv")
        res = simulate("circle", duration=10.0, engine="compiled", stream=stream)
        write_results(res, tmp, stream=stream)
        csv = (Path(tmp) / "result.csv").stat().st_size / res.metrics["steps"]
    arrays = {id(v.base if v.base is not None else v): v for v in res.outputs.values()}
    kept = sum((v.base if v.base is not None else v).nbytes for v in arrays.values())
    kept += res.states.nbytes + res.time.nbytes
    return {"csv_bytes_per_step": csv, "kept_bytes_per_step": kept / res.time.size}


def runs() -> dict:
    """The paper's six runs and their variants (compiled engine), and what the figures show."""
    import numpy as np

    from tdcr_sys import Robot, simulate
    from tdcr_sys.scenarios import SCENARIOS as PRESETS

    def sim(sc, dist="none", **kw):
        return simulate(sc, dist, engine="compiled", **kw)

    out = {"paper": {}, "adaptive": {}, "scale": {}, "initial_error_mm": {}, "tendon_shift_mm": {}}
    for sc in SCENARIOS:
        res = {d: sim(sc, d) for d in DISTURBANCES}
        out["paper"][sc] = {d: _run_metrics(r) for d, r in res.items()}
        diff = np.abs(res["paper"].outputs["q"] - res["none"].outputs["q"])
        out["tendon_shift_mm"][sc] = float(diff.max())
        scaled = {d: sim(sc, d, saturation="scale") for d in ("none", "paper")}
        out["scale"][sc] = {d: _run_metrics(r) for d, r in scaled.items()}
        p0 = PRESETS[sc].trajectory.position(0.0)
        out["initial_error_mm"][sc] = float(np.linalg.norm(Robot().tip(np.zeros(6)) - p0))
        if sc == "spiral":
            out["spiral_story"] = _spiral_story(res["none"])
    for d in ("none", "paper"):
        out["adaptive"][d] = _run_metrics(sim("spiral", d, solver="adaptive"))
    variants = {"min_bending": {"objective": "min-bending"}, "k0_half": {"k0": 0.5}}
    variants["omega_075"] = {"omega_max": 0.75}
    out["spiral_variants"] = {k: _run_metrics(sim("spiral", **kw)) for k, kw in variants.items()}
    out["omega_max_rad_s"] = 0.5
    out["control_calls_per_step"] = _block_calls_per_step()
    out["naive_bending"] = _naive_bending()
    out["storage"] = _storage()
    out["summed_clock"] = _summed_clock()
    lo, hi = Robot().tendon_limits()
    out["tendon_limits_mm"] = [[float(lo[3 * k]), float(hi[3 * k])] for k in range(3)]
    circle = simulate("circle", engine="compiled")
    t = circle.time
    near = np.where((t >= 5.0) & (np.abs(circle.outputs["psi"][4]) < NEAR_STRAIGHT_RAD))[0]
    out["circle_theta3_near_straight_s"] = [float(t[near[0]]), float(t[near[-1]])]
    return out


def orientation() -> dict:
    """The orientation tasks: the two scenarios (compiled engine) and their stability analyses."""
    from tdcr_sys import simulate
    from tdcr_sys.stability import analyze

    keys = (
        "settling_time_s",
        "max_error_after_settling_mm",
        "orientation_settling_time_s",
        "max_orientation_error_after_settling_deg",
        "max_orientation_error_deg",
        "max_motor_speed_rad_s",
        "max_tendon_limit_violation_mm",
    )
    out = {"runs": {}, "analyses": {}}
    for task in ("pointing", "pose"):
        res = simulate(f"{task}-circle", task=task, engine="compiled")
        out["runs"][task] = {k: res.metrics[k] for k in keys}
        out["runs"][task]["pointing_target_mm"] = res.params["pointing_target_mm"]
        out["runs"][task]["initial_error_deg"] = float(res.metrics["max_orientation_error_deg"])
    starts = {"pointing": None, "pose": ORIENTATION_POSE_START}
    for task, start in starts.items():
        an = analyze(task=task, ko=ORIENTATION_KO, psi_start=start)
        disc = analyze(equilibrium=an.equilibrium, dt=1e-3)
        entry = {
            kind: [[float(z.real), float(z.imag)] for z in an.eigenvalues_of(kind)]
            for kind in ("task", "orientation", "null", "common")
        }
        entry["stable"] = bool(an.stable and disc.stable)
        entry["gain_limits"] = disc.gain_limits
        entry["worst_orientation_deg"] = an.saturation["worst_orientation_deg"]
        entry["min_singular_value"] = float(an.equilibrium.jacobian_singular_values[-1])
        out["analyses"][task] = entry
    damped = analyze(task="pose", ko=ORIENTATION_KO)
    out["pose_from_straight_min_singular_value"] = float(
        damped.equilibrium.jacobian_singular_values[-1]
    )
    out["pose_from_straight_damped"] = "damping acts" in damped.verdict
    out["ko"] = ORIENTATION_KO
    return out


# the stability guide's orientation examples: Ko unlike Kp, and the pose's start
# (from straight the pose search settles with segment 3 nearly straight)
ORIENTATION_KO = 20.0
ORIENTATION_POSE_START = (1.0, 0.5, 1.0, -1.0, 1.0, 2.0)


def _study_rows(name: str) -> tuple[list, object]:
    from tdcr_sys.study import load_results, load_study, run_study

    study = load_study(EXAMPLES / f"{name}.toml")
    with tempfile.TemporaryDirectory() as tmp:
        run_study(study, Path(tmp) / name, workers=1, engine="compiled")
        rows = load_results(Path(tmp) / name)
    return rows, study


def studies() -> dict:
    """The three example studies of examples/, run with the compiled engine."""
    import numpy as np

    from tdcr_sys.study.storage import at_limit

    out = {}
    rows, study = _study_rows("kp_speed_grid")
    out["kp_speed_grid"] = {
        "cases": study.n_cases,
        "kp": sorted({r["kp"] for r in rows}),
        "omega_max": sorted({r["omega_max"] for r in rows}, reverse=True),
        "settling_s": {f"{r['kp']:g}/{r['omega_max']:g}": r["settling_time_s"] for r in rows},
        "min_margin_mm": min(r["min_tendon_margin_mm"] for r in rows),
        "failed": sum(r["status"] != "ok" for r in rows),
    }
    rows, study = _study_rows("disturbance_montecarlo")
    limit = [r for r in rows if at_limit(r)]
    out["disturbance_montecarlo"] = {
        "cases": study.n_cases,
        "samples": study.n_samples,
        "at_limit": len(limit),
        "min_amplitude_at_limit": min(r["dist_amplitude"] for r in limit) if limit else None,
        "max_amplitude_clear": max(r["dist_amplitude"] for r in rows if not at_limit(r)),
    }
    rows, study = _study_rows("straight_start_montecarlo")
    straight = {"cases": study.n_cases, "samples": study.n_samples}
    for sat in ("clip", "scale"):
        s = [r["settling_time_s"] for r in rows if r["saturation"] == sat]
        finite = [v for v in s if v is not None]
        straight[sat] = {
            "min": min(finite),
            "max": max(finite),
            "median": float(np.median(finite)),
            "never": len(s) - len(finite),
            "after_3s": sum(1 for v in s if v is None or v > 3.0),
            "n": len(s),
        }
    out["straight_start_montecarlo"] = straight
    return out


def _fmpy_recipe(fmu: Path) -> dict:
    """The FMU guide's FMPy run: tendon 1 shortened at 5 mm/s for 1 s, CoSimulation at 1 ms."""
    import fmpy
    import numpy as np

    names = [f"q_dot[{i}]" for i in range(9)]
    signal = np.zeros(2, dtype=[("time", float)] + [(n, float) for n in names])
    signal["time"] = [0.0, 1.0]
    signal["q_dot[0]"] = -5.0
    res = fmpy.simulate_fmu(
        str(fmu),
        fmi_type="CoSimulation",
        stop_time=1.0,
        step_size=1e-3,
        output_interval=1e-3,
        input=signal,
        output=["p[0]", "p[2]", "psi[0]", "q[0]"],
    )
    return {name: float(res[name][-1]) for name in ("p[0]", "p[2]", "psi[0]", "q[0]")}


def fmu() -> dict:
    """The FMU guide: the check's numbers, the FMPy recipe, the Jacobi-coupled controller."""
    from tdcr_sys.fmi import build_controller_fmu, build_fmu, check_fmu

    with tempfile.TemporaryDirectory() as tmp:
        plant = build_fmu(Path(tmp) / "tdcr_plant.fmu")
        controller = build_controller_fmu(Path(tmp) / "tdcr_controller.fmu")
        out = {
            "check_plant": check_fmu(plant)["modes"],
            "check_controller": check_fmu(controller)["modes"],
            "fmpy_recipe": _fmpy_recipe(plant),
        }
    return out


def _tips(importer_run):
    return importer_run.signal("plant", "p")


def _delay(jacobi, python, dt: float) -> dict:
    """How the Jacobi run's tip differs from the all-Python one: by the one-step lead."""
    import numpy as np

    from tdcr_sys.cosim import plant_tip

    tip, ref = plant_tip(jacobi), python.outputs["p"]
    t = python.time
    diff = np.linalg.norm(tip - ref, axis=0)
    late = t >= 2.0
    v_dt = 2.0 * np.pi * 50.0 / 30.0 * dt
    step = np.linalg.norm(np.diff(ref, axis=1), axis=0)
    # the Jacobi tip at t_k against the all-Python tip at t_k+lag
    k = np.where(late)[0][:-2]
    lag = {str(n): float(np.linalg.norm(tip[:, k] - ref[:, k + n], axis=0).max()) for n in (-1, 1)}
    return {
        "max_mm": float(diff.max()),
        "at_s": float(t[diff.argmax()]),
        "late_mm": [float(diff[late].min()), float(diff[late].max())],
        "v_dt_mm": float(v_dt),
        "largest_step_mm": float(step.max()),
        "lagged_mm": lag,
    }


def _importers(ssp: Path, steps: int, dt: float) -> dict:
    from tdcr_sys.cosim import run_ssp

    record = [("plant", [f"p[{i}]" for i in range(3)])]
    return {
        name: run_ssp(ssp, name, steps=steps, dt=dt, record=record) for name in ("libcosim", "ecos")
    }


def _against(runs: dict, jacobi: dict, ten: int) -> dict:
    import numpy as np

    from tdcr_sys.cosim import plant_tip

    out = {}
    for name, co in runs.items():
        got = _tips(co)
        for clock, py in jacobi.items():
            d = np.linalg.norm(got - plant_tip(py)[:, 1:], axis=0)
            out[f"{name}/{clock}"] = {"all": float(d.max()), "first_10s": float(d[:ten].max())}
    both = np.linalg.norm(_tips(runs["libcosim"]) - _tips(runs["ecos"]), axis=0)
    out["libcosim/ecos"] = {"all": float(both.max())}
    return out


def _clock_story(runs, exact, python) -> dict:
    """Where the plain k dt clock parts from the importers, and what the start does there."""
    import numpy as np

    from tdcr_sys import simulate
    from tdcr_sys.cosim import plant_tip

    t = python.time
    theta3 = np.abs(python.outputs["psi"][4])
    # after the approach: where the third segment is nearly straight
    near = np.where((t >= 5.0) & (theta3 < NEAR_STRAIGHT_RAD))[0]
    k = near[np.argmin(theta3[near])]
    d = np.linalg.norm(_tips(runs["libcosim"]) - plant_tip(exact)[:, 1:], axis=0)
    parted = int(np.argmax(d > 1e-9))
    nudged = simulate("circle", engine="compiled", psi_s=[1e-13, 0, 0, 0, 0, 0])
    moved = np.linalg.norm(nudged.outputs["p"] - python.outputs["p"], axis=0)
    return {
        "near_straight_rad": NEAR_STRAIGHT_RAD,
        "near_straight_s": [float(t[near[0]]), float(t[near[-1]])],
        "theta3_min_rad": float(theta3[k]),
        "theta3_min_at_s": float(t[k]),
        "parted_s": float(t[1:][parted]),
        "start_nudge_rad": 1e-13,
        "start_nudge_moves_mm": float(moved.max()),
    }


def ssp() -> dict:
    """The SSP guide's table: libcosim and Ecos against the Python runs of their semantics."""
    from tdcr_sys import simulate
    from tdcr_sys.cosim import simulate_jacobi
    from tdcr_sys.fmi.ssp import build_ssp

    dt, steps = 1e-3, 30_000
    ten = int(round(10.0 / dt))
    out = {"steps": steps}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        package = build_ssp(Path(tmp) / "tdcr_loop.ssp")
        out["build_s"] = time.perf_counter() - start
        paper = build_ssp(Path(tmp) / "paper.ssp", disturbance="paper")
        for dist, path in (("none", package), ("paper", paper)):
            runs = _importers(path, steps, dt)
            jacobi = {
                clock: simulate_jacobi("circle", dist, dt=dt, clock=clock, engine="compiled")
                for clock in ("exact", "libcosim", "ecos")
            }
            python = simulate("circle", dist, dt=dt, engine="compiled")
            out[dist] = {
                "importers": _against(runs, jacobi, ten),
                "delay": _delay(jacobi["exact"], python, dt),
                "wall_s": {name: co.wall_time_s for name, co in runs.items()},
            }
            if dist == "none":
                out["clock"] = _clock_story(runs, jacobi["exact"], python)
    return out


def speed() -> dict:
    """Timings on the machine that builds the docs (best of a few runs each), never cached."""
    from tdcr_sys import simulate
    from tdcr_sys.cosim import simulate_jacobi

    def best(fn, repeat):
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
        return min(times)

    simulate("circle", duration=0.01, engine="compiled")  # the library is built or loaded once
    out = {"cpus": os.cpu_count()}
    out["circle_30s"] = {
        "fast": best(lambda: simulate("circle"), 1),
        "compiled": best(lambda: simulate("circle", engine="compiled"), 5),
        "steps": 30_001,
    }
    out["circle_1s"] = {
        "fast": best(lambda: simulate("circle", duration=1.0), 3),
        "control": best(lambda: simulate("circle", duration=1.0, engine="control"), 1),
        "steps": 1001,
    }
    kw = {"solver": "adaptive", "duration": 3.0}
    out["spiral_adaptive_3s"] = {
        "fast": best(lambda: simulate("spiral", "paper", **kw), 1),
        "compiled": best(lambda: simulate("spiral", "paper", engine="compiled", **kw), 3),
    }
    out["jacobi_3s"] = {
        "fast": best(lambda: simulate_jacobi("circle", duration=3.0), 1),
        "compiled": best(lambda: simulate_jacobi("circle", duration=3.0, engine="compiled"), 3),
    }
    return out


# -- running the groups ----------------------------------------------------------------

GROUPS = {
    "runs": runs,
    "studies": studies,
    "fmu": fmu,
    "ssp": ssp,
    "stability": measure_stability.stability,
    "frequency": measure_stability.frequency,
    "disturbance": measure_stability.disturbance,
    "robustness": measure_stability.robustness,
    "orientation": orientation,
    "cosserat_circle": measure_cosserat.cosserat_circle,
    "cosserat_spiral": measure_cosserat.cosserat_spiral,
    "rod_sensitivity": measure_rod_study.rod_sensitivity,
}
# longest first, so that two workers finish together; speed runs alone, after them
ORDER = (
    "cosserat_spiral",
    "cosserat_circle",
    "stability",
    "disturbance",
    "ssp",
    "robustness",
    "frequency",
    "studies",
    "runs",
    "orientation",
    "fmu",
    "rod_sensitivity",
)
UNCACHED = ("speed",)


def source_key() -> str:
    """A hash of every file that can change a measured number."""
    digest = hashlib.sha256()
    for pattern in _KEYED:
        for path in sorted(p for p in ROOT.glob(pattern) if p.is_file()):
            digest.update(str(path.relative_to(ROOT)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _timed(name: str) -> tuple[dict, float]:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    start = time.perf_counter()
    with warnings.catch_warnings():
        # numerics' warnings are the analyses' business; the numbers are what is kept
        warnings.simplefilter("ignore")
        data = (speed if name == "speed" else GROUPS[name])()
    return json.loads(json.dumps(data)), time.perf_counter() - start


def measure(groups=None, cache: Path | None = None, workers: int = 2, log=print) -> dict:
    """The data of ``groups`` (default all): from the cache when current, else computed.

    Parameters
    ----------
    groups : sequence of str, optional
        Names of :data:`GROUPS`.
    cache : Path, optional
        Folder of the cached data (none: always compute).
    workers : int, optional
        Processes that compute the groups side by side.
    log : callable, optional
        Called with one line per group computed.

    Returns
    -------
    dict
        Group name -> its data (JSON-ready).
    """
    names = [n for n in ORDER + UNCACHED if groups is None or n in groups]
    key = source_key()
    out, todo = {}, []
    for name in names:
        path = cache / f"{name}-{key}.json" if cache else None
        if path is not None and path.exists() and name not in UNCACHED:
            out[name] = json.loads(path.read_text(encoding="utf-8"))
        else:
            todo.append(name)
    pooled = [n for n in todo if n not in UNCACHED]
    if pooled:
        ctx = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(min(workers, len(pooled)), ctx) as pool:
            jobs = {name: pool.submit(_timed, name) for name in pooled}
            for name, job in jobs.items():
                out[name], seconds = job.result()
                log(f"measured {name} in {seconds:.1f} s")
                if cache is not None:
                    cache.mkdir(parents=True, exist_ok=True)
                    (cache / f"{name}-{key}.json").write_text(json.dumps(out[name]), "utf-8")
    for name in (n for n in todo if n in UNCACHED):
        out[name], seconds = _timed(name)
        log(f"measured {name} in {seconds:.1f} s")
    return out
