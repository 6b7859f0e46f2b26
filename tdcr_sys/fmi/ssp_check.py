"""Checking an SSP package of the loop: the .ssd, each FMU in it, and optionally a run.

:func:`check_package` is what ``tdcr-sys fmu check PACKAGE.ssp`` runs:

* the package itself (:func:`tdcr_sys.fmi.ssp.check_ssp`): the ``.ssd``
  against the SSP 1.0 schema, every component's FMU present, every
  connection joining an existing output to an input of its type, every
  bound parameter a parameter of its FMU;
* every FMU inside, as ``fmu check`` checks one
  (:func:`tdcr_sys.fmi.check.check_fmu`: validated with FMPy, both
  interfaces run against the Python blocks);
* with ``importer`` (``libcosim`` or ``ecos``), the package run in that
  importer for a number of steps of its own step size, compared step by
  step with the Python loop with the master's semantics
  (:func:`tdcr_sys.cosim.simulate_jacobi` on the importer's clock, its
  settings read from the package: the FMUs' start values with the
  ``.ssd``'s parameter sets applied); a package of the Cosserat plant FMU
  against the Python Cosserat plant of its set's rod and load
  (:mod:`tdcr_sys.fmi.ssp_rod`), within
  :data:`tdcr_sys.fmi.ssp_rod.ROD_RUN_TOL_MM` (the two rod solvers'
  round-off through the loop) instead of bit for bit.

.. warning::
   Checking a package runs the native code of its FMUs: check only
   packages you trust.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from tdcr_sys.errors import ParameterError, TdcrError
from tdcr_sys.files import scratch_folder

__all__ = ["is_ssp", "check_package", "rod_twin", "RUN_TOL_MM"]

# The importer's plant tip against the Python Jacobi loop on its clock, mm:
# equal bit for bit when the package is the loop it says (tests/system/test_ssp.py).
RUN_TOL_MM = 1e-9


def is_ssp(path) -> bool:
    """Whether ``path`` is an SSP package: a zip archive, or a folder, holding the ``.ssd``.

    Parameters
    ----------
    path : str or Path
        The file or folder.
    """
    from tdcr_sys.fmi.ssp import SSD_NAME

    path = Path(path)
    if path.is_dir():
        return (path / SSD_NAME).is_file()
    if not path.is_file() or not zipfile.is_zipfile(path):
        return False
    try:
        with zipfile.ZipFile(path) as zf:
            return SSD_NAME in zf.namelist()
    except zipfile.BadZipFile:
        return False


def rod_twin(md, robot):
    """The Python Cosserat plant of a Cosserat plant FMU's start values; None for another FMU.

    What :func:`tdcr_sys.fmi.check.check_fmu` compares the Cosserat plant
    FMU with (``twin=``): the rod and load its start values say.

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The FMU's model description.
    robot : Robot
        The robot of its CC parameters.
    """
    from tdcr_sys.fmi.ssp_rod import is_rod_plant, rod_plant_spec
    from tdcr_sys.plants import as_plant

    return as_plant(rod_plant_spec(md), robot) if is_rod_plant(md) else None


def _experiment(text: str) -> tuple[float | None, float | None]:
    """The package's step (its fixed-step annotation's) and stop time, s; None if absent."""
    root = ET.fromstring(text)
    step = None
    for el in root.iter():
        tag = el.tag.split("}")[-1]
        if tag in ("FixedStepAlgorithm", "FixedStepMaster"):
            raw = el.get("baseStepSize") or el.get("stepSize")
            if raw is not None:
                step = float(raw)
                break
    stop = None
    for el in root.iter():
        if el.tag.split("}")[-1] == "DefaultExperiment" and el.get("stopTime") is not None:
            stop = float(el.get("stopTime"))
    return step, stop


def _with_parameter_set(md, values: dict):
    """``md`` with the start values of the bound parameters replaced (the set's values)."""
    for v in md.modelVariables:
        if v.name in values:
            value = values[v.name]
            v.start = ("true" if value else "false") if isinstance(value, bool) else str(value)
    return md


def _loop_settings(folder: Path, components: list) -> dict:
    """What the Python loop needs to run what the package runs: robot, path, start, params."""
    import fmpy

    from tdcr_sys.fmi.check import controller_settings, robot_from_model_description
    from tdcr_sys.fmi.ssp_rod import is_rod_plant, rod_plant_spec

    by_name = {name: (Path(src), params) for name, src, params in components}
    if set(by_name) != {"plant", "controller"}:
        raise ParameterError(
            f"a run is compared for the loop's package (components plant and controller), "
            f"this one has {sorted(by_name)}"
        )
    plant_fmu, plant_set = by_name["plant"]
    ctrl_fmu, ctrl_set = by_name["controller"]
    plant_md = _with_parameter_set(fmpy.read_model_description(str(plant_fmu)), plant_set)
    ctrl_md = _with_parameter_set(fmpy.read_model_description(str(ctrl_fmu)), ctrl_set)
    plant_robot = robot_from_model_description(plant_md)
    robot, trajectory, params = controller_settings(ctrl_md, ctrl_fmu)
    if robot != plant_robot:
        raise ParameterError(
            "the controller's robot is not the plant's: no single Python loop to compare with"
        )
    starts = {v.name: float(v.start) for v in plant_md.modelVariables if v.name in plant_set}
    psi_s = [starts.get(f"psi_s[{i}]", 0.0) for i in range(6)]
    # the Cosserat plant FMU: the Python rod of its start values (the set's rod and load)
    plant = rod_plant_spec(plant_md) if is_rod_plant(plant_md) else None
    return {
        "robot": robot,
        "trajectory": trajectory,
        "psi_s": psi_s,
        "params": params,
        "plant": plant,
    }


def _run(folder: Path, archive: Path, components: list, importer: str, steps: int) -> dict:
    """Run the package in ``importer``; compare the plant's tip with the Jacobi loop's."""
    from tdcr_sys.cosim import plant_tip, run_ssp, simulate_jacobi
    from tdcr_sys.fmi.ssp import SSD_NAME
    from tdcr_sys.fmi.ssp_rod import ROD_RUN_TOL_MM

    dt, stop = _experiment((folder / SSD_NAME).read_text(encoding="utf-8"))
    if dt is None:
        raise ParameterError("the package names no fixed step (no FixedStepAlgorithm)")
    if stop is not None:
        steps = max(1, min(steps, round(stop / dt)))
    s = _loop_settings(folder, components)
    params = {k: v for k, v in s["params"].items() if v is not None}
    py = simulate_jacobi(
        dt=dt,
        duration=steps * dt,
        clock=importer,
        robot=s["robot"],
        trajectory=s["trajectory"],
        psi_s=s["psi_s"],
        plant=s["plant"],
        **params,
    )
    record = [("plant", [f"p[{i}]" for i in range(3)])]
    co = run_ssp(archive, importer, steps=steps, dt=dt, record=record)
    err = float(np.max(np.abs(co.signal("plant", "p") - plant_tip(py)[:, 1:])))
    tol = RUN_TOL_MM if s["plant"] is None else ROD_RUN_TOL_MM
    return {
        "importer": importer,
        "steps": steps,
        "dt": dt,
        "max_error": err,
        "ok": bool(err <= tol),
    }


def check_package(path, importer: str | None = None, steps: int = 1000) -> dict:
    """Check an SSP package of the loop; a failed check is a report, not an exception.

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file (or a folder holding ``SystemStructure.ssd``).
    importer : {"libcosim", "ecos"}, optional
        Also run the package in this importer and compare it with the
        Python loop (see the module docstring); default: no run.
    steps : int, optional
        Steps of the run (at most the package's stop time).

    Returns
    -------
    dict
        ``{"path", "kind": "ssp", "problems": [...], "package": {components,
        connections, parameters} or None, "fmus": {element: check_fmu
        report}, "run": {importer, steps, dt, max_error (mm), ok} or an
        ``error``, "ok": bool}``.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    """
    from tdcr_sys.fmi.check import check_archive, check_fmu
    from tdcr_sys.fmi.ssp import SSD_NAME, _parse_ssd, _safe_extract, check_ssp
    from tdcr_sys.validation import check_choice, check_integer

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no SSP package at {path}")
    if importer is not None:
        from tdcr_sys.cosim import IMPORTERS

        check_choice("importer", importer, IMPORTERS)
    steps = check_integer("steps", steps, 1)
    report = {"path": str(path), "kind": "ssp", "problems": [], "package": None, "fmus": {}}
    with scratch_folder("tdcr_check_") as tmp:
        try:
            if path.is_dir():
                folder = path
            else:
                check_archive(path)  # bounded before anything is unpacked
                folder = tmp / "ssp"
                with zipfile.ZipFile(path) as zf:
                    _safe_extract(zf, folder)
            report["package"] = check_ssp(folder)
            comps, _ = _parse_ssd((folder / SSD_NAME).read_text(encoding="utf-8"))
        except (TdcrError, zipfile.BadZipFile) as exc:
            report["problems"].append(str(exc).splitlines()[0])
            report["ok"] = False
            return report
        components = [(name, folder / src, params) for name, src, params in comps]
        for (name, fmu, _), (_, src, _) in zip(components, comps):
            rep = check_fmu(fmu, twin=rod_twin)
            rep["path"] = src  # the member, not the scratch copy that was checked
            report["fmus"][name] = rep
        if importer is not None:
            archive = path if path.is_file() else None
            try:
                if archive is None:
                    raise ParameterError("a run needs the .ssp archive, not a folder")
                report["run"] = _run(folder, archive, components, importer, steps)
            except (TdcrError, OSError) as exc:
                report["run"] = {"importer": importer, "ok": False, "error": str(exc)}
    report["ok"] = (
        not report["problems"]
        and all(r["ok"] for r in report["fmus"].values())
        and report.get("run", {"ok": True})["ok"]
    )
    return report
