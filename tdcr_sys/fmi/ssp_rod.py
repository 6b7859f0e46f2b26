"""The Cosserat plant in the loop's SSP package: its component, and the Python loop it runs.

:func:`tdcr_sys.fmi.ssp.build_ssp` with ``plant="cosserat"`` puts the
Cosserat plant FMU (:func:`tdcr_sys.fmi.build.build_cosserat_fmu`) where
the CC plant FMU was, under the same element name ``plant`` and the same
connections; :func:`rod_component` is that component:

* its parameter set: the start pose ``psi_s``, the rod's parameters
  (:data:`ROD_PARAMETERS`: ``youngs_modulus`` GPa, ``poisson``,
  ``backbone_radius`` mm, ``backbone_density`` kg/m^3, ``disc_mass`` g,
  ``gravity[0..2]`` m/s^2, ``discs_per_segment``) and the tip load
  ``tip_force[0..2]`` (N) and ``tip_moment[0..2]`` (N*mm): the start values
  of inputs no connection feeds, which libcosim and Ecos set before the
  initialization and then leave alone, so the load acts from t = 0 on (a
  load step needs a source the package does not have: set the inputs in
  the importer, e.g. Ecos's ``set_real``);
* its connectors: the loop's, and ``tension[0..8]`` (N), declared so that
  an importer finds them.  Neither libcosim nor Ecos loads a package whose
  system has connectors of its own (measured: libcosim refuses the file,
  Ecos looks for an element of the empty name), so the tensions are
  offered as the plant's outputs, read as ``plant.tension[i]``.

:func:`rod_plant_spec` reads such a package back (the plant's start values
with the parameter set applied) as the spec of the Python Cosserat plant
(:func:`tdcr_sys.plants.as_plant`), which :mod:`tdcr_sys.fmi.ssp_check`
runs under :func:`tdcr_sys.cosim.simulate_jacobi` to compare.
"""

from __future__ import annotations

from pathlib import Path

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import check_array

__all__ = [
    "ROD_PARAMETERS",
    "TENSIONS",
    "ROD_RUN_TOL_MM",
    "is_rod_plant",
    "rod_component",
    "rod_plant_spec",
]

# The rod's fields the FMU has as parameters (the tendon model is built in)
ROD_PARAMETERS = ("youngs_modulus", "poisson", "backbone_radius", "backbone_density", "disc_mass")
TENSIONS = tuple(f"tension[{i}]" for i in range(9))
# The importer's rod tip against the Python Jacobi loop on its clock, mm: the C rod
# solver's round-off against the Python solver's (5.9e-10 mm open loop,
# tests/unit/fmi/test_cosserat_fmu.py), carried through the loop
# (tests/system/test_ssp_cosserat.py measures it)
ROD_RUN_TOL_MM = 1e-7
_IDENTIFIER = "tdcr_cosserat_plant"  # cosserat_description.COSSERAT_IDENTIFIER


def is_rod_plant(md) -> bool:
    """Whether a model description is the Cosserat plant FMU's (its model identifier).

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The FMU's model description.
    """
    cs = md.coSimulation
    return cs is not None and cs.modelIdentifier == _IDENTIFIER


def rod_component(
    folder: Path, robot, psi, rod: dict | None = None, fmi_version: str = "2.0", plant_fmu=None
):
    """The Cosserat plant FMU of the ``plant`` component and its parameter set (rod and load).

    Parameters
    ----------
    folder : Path
        Where the FMU is built (when ``plant_fmu`` is None).
    robot : Robot
        The loop's robot (the rod's must be it).
    psi : list of float
        The start configuration, rad.
    rod : dict, optional
        ``gravity`` (m/s^2), ``tip_force`` (N), ``tip_moment`` (N*mm), each
        3 numbers in the base frame (default zero), and fields of
        :class:`tdcr_sys.rod.model.RodModel` (``youngs_modulus`` GPa,
        ``poisson``, ``backbone_radius`` mm, ``discs_per_segment``...) for
        the rod of ``robot``; its parameters' values are the set's.
    fmi_version : {"2.0", "3.0"}, optional
        FMI version of the FMU built.
    plant_fmu : str or Path, optional
        Use this Cosserat plant FMU instead of building one.

    Returns
    -------
    (Path, dict)
        The FMU and its parameter values (the component's outputs are
        :data:`TENSIONS`).

    Raises
    ------
    ParameterError
        For a rod field out of range, a non-finite load, or a given FMU
        that is not the Cosserat plant's.
    """
    import fmpy

    from tdcr_sys.fmi.build import build_cosserat_fmu
    from tdcr_sys.rod.model import RodModel

    fields = dict(rod or {})
    given = {k: fields.pop(k, None) for k in ("gravity", "tip_force", "tip_moment")}
    rod = RodModel(robot=robot, **fields)
    what = "x, y, z in the base frame"
    units = {"gravity": "m/s^2", "tip_force": "N", "tip_moment": "N*mm"}
    loads = {
        name: check_array(name, (0.0,) * 3 if v is None else v, (3,), what=f"{what}, {units[name]}")
        for name, v in given.items()
    }
    if plant_fmu is None:
        plant_fmu = build_cosserat_fmu(
            Path(folder) / f"{_IDENTIFIER}.fmu",
            rod,
            fmi_version=fmi_version,
            gravity=loads["gravity"],
        )
    plant_fmu = Path(plant_fmu)
    if plant_fmu.is_file() and not is_rod_plant(fmpy.read_model_description(str(plant_fmu))):
        raise ParameterError(
            f"--plant cosserat needs the Cosserat plant FMU ({_IDENTIFIER}); {plant_fmu.name} "
            "is another model",
            name="plant_fmu",
            value=str(plant_fmu),
        )
    values = {f"psi_s[{i}]": float(x) for i, x in enumerate(psi)}
    values.update({name: float(getattr(rod, name)) for name in ROD_PARAMETERS})
    values["discs_per_segment"] = int(rod.discs_per_segment)
    for name, vector in loads.items():
        values.update({f"{name}[{i}]": float(v) for i, v in enumerate(vector)})
    return plant_fmu, values


def rod_plant_spec(md) -> dict:
    """The Python Cosserat plant's spec of a Cosserat plant FMU's start values.

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription
        The FMU's model description, the package's parameter set applied
        to its start values.

    Returns
    -------
    dict
        ``{"kind": "cosserat", "tip_force", "tip_moment", "gravity", rod
        fields}`` (:meth:`tdcr_sys.plants.cosserat.CosseratPlant.from_options`);
        the load from t = 0, as the package's inputs hold it.
    """
    start = {v.name: v.start for v in md.modelVariables if v.start is not None}
    spec = {"kind": "cosserat"}
    for name in ("tip_force", "tip_moment", "gravity"):
        spec[name] = [float(start.get(f"{name}[{i}]", 0.0)) for i in range(3)]
    spec.update({name: float(start[name]) for name in ROD_PARAMETERS if name in start})
    if "discs_per_segment" in start:
        spec["discs_per_segment"] = int(start["discs_per_segment"])
    return spec
