"""``tdcr-sys fmu build-ssp``: the whole Fig. 3 loop as an SSP package (plant and controller).

``--plant cosserat`` packages the Cosserat plant FMU instead of the CC
plant FMU (:mod:`tdcr_sys.fmi.ssp_rod`).
"""

from __future__ import annotations

from tdcr_sys.fmi.description import FMI_VERSIONS
from tdcr_sys.parameters import IK_OBJECTIVES, SATURATIONS
from tdcr_sys.scenarios import DISTURBANCES, SCENARIOS
from tdcr_sys.validation import finite_float, nonneg_float, path_text, positive_float

__all__ = ["register", "run"]

_DESCRIPTION = (
    "Build the closed loop of Fig. 3 as an SSP 1.0 package: SystemStructure.ssd and, in "
    "resources/, the plant FMU and the controller FMU, connected by name (plant p, psi, q "
    "-> controller; controller q_dot -> plant), with the start pose and the loop parameters "
    "as a parameter set. Runs in libcosim (cosim run, libcosimpy) and Ecos (ecospy). Every "
    "connection and parameter is checked against the FMUs' model descriptions and the .ssd "
    "against the SSP 1.0 schema before the package is written."
)


def register(sub) -> None:
    """Add ``fmu build-ssp`` to the ``fmu`` sub-commands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command collection of ``tdcr-sys fmu``.
    """
    p = sub.add_parser(
        "build-ssp",
        help="build the closed loop as an SSP 1.0 package (both FMUs, needs gcc)",
        description=_DESCRIPTION,
    )
    p.add_argument(
        "--out", type=path_text, default=None, help="output .ssp (default: build/tdcr_loop.ssp)"
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing .ssp")
    p.add_argument(
        "--scenario",
        choices=list(SCENARIOS),
        default="circle",
        help="the controller's path and the experiment's stop time: circle or spiral "
        "(default circle)",
    )
    p.add_argument(
        "--disturbance",
        choices=list(DISTURBANCES),
        default="none",
        help="disturbance preset in the parameter set: none, paper or differential (default none)",
    )
    p.add_argument(
        "--psi-s",
        dest="psi_s",
        type=finite_float,
        nargs=6,
        metavar="A",
        help="the plant's start configuration theta_1 phi_1 ... phi_3, rad (default straight)",
    )
    p.add_argument("--dt", type=positive_float, default=1e-3, help="step, s (default 0.001)")
    p.add_argument(
        "--duration",
        type=positive_float,
        help="stop time of the default experiment, s (default: the scenario's, "
        + ", ".join(f"{s.duration:g} s for the {s.name}" for s in SCENARIOS.values())
        + ")",
    )
    p.add_argument("--kp", type=nonneg_float, help="proportional gain, 1/s (default 30)")
    p.add_argument("--k0", type=nonneg_float, help="null-space gain, 1/s (default 1)")
    p.add_argument("--objective", choices=list(IK_OBJECTIVES), help="null-space objective")
    p.add_argument("--damping", type=nonneg_float, help="damped least squares lambda, mm")
    p.add_argument(
        "--omega-max", dest="omega_max", type=positive_float, help="motor speed limit, rad/s"
    )
    p.add_argument("--saturation", choices=list(SATURATIONS), help="motor saturation")
    p.add_argument(
        "--fmi-version",
        choices=FMI_VERSIONS,
        default="2.0",
        help="FMI version of both FMUs (default 2.0: what libcosim and Ecos run)",
    )
    p.add_argument(
        "--plant",
        choices=("cc", "cosserat"),
        default="cc",
        help="the plant FMU: cc (default) or cosserat (the Cosserat rod: its rod settings and "
        "tip load in the parameter set, tension[0..8] offered as outputs)",
    )
    _rod_options(p)
    p.add_argument("--plant-fmu", type=path_text, help="use this plant FMU instead of building one")
    p.add_argument(
        "--controller-fmu", type=path_text, help="use this controller FMU instead of building one"
    )
    p.set_defaults(func=run)


def _rod_options(p) -> None:
    """The rod's settings and loads of ``--plant cosserat``: values of the plant's parameter set."""
    from tdcr_sys.cli.rod_loads import ROD_FLAGS, add_load_options

    g = p.add_argument_group(
        "rod settings (--plant cosserat: the plant's parameter set; the tip load acts from t = 0, "
        "the package has no source of a load step)"
    )
    for flag, kind, metavar, what in ROD_FLAGS:
        g.add_argument(flag, type=kind, metavar=metavar, help=what)
    add_load_options(g, timed=False)


def _rod_settings(args) -> dict:
    """The rod settings given (``build_ssp``'s ``rod``), refused without ``--plant cosserat``."""
    from tdcr_sys.cli.rod_loads import LOADS, ROD_FLAGS
    from tdcr_sys.errors import ParameterError

    names = [flag[2:].replace("-", "_") for flag, *_ in ROD_FLAGS]
    names += [option for *_, option in LOADS]
    rod = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    if rod and args.plant != "cosserat":
        flag = "--" + next(iter(rod)).replace("_", "-")
        raise ParameterError(
            f"{flag} is a setting of --plant cosserat; the CC plant has no rod", name=flag
        )
    return rod


def run(args) -> int:
    """Build the SSP package; print its path; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``fmu build-ssp`` arguments.
    """
    from tdcr_sys.cli.main import refuse_existing
    from tdcr_sys.fmi.ssp import DEFAULT_SSP, build_ssp

    rod = _rod_settings(args)
    refuse_existing([DEFAULT_SSP if args.out is None else args.out], args.force)
    params = {
        k: getattr(args, k)
        for k in ("kp", "k0", "objective", "damping", "omega_max", "saturation")
        if getattr(args, k) is not None
    }
    path = build_ssp(
        args.out,
        scenario=args.scenario,
        disturbance=args.disturbance,
        psi_s=args.psi_s,
        dt=args.dt,
        duration=args.duration,
        fmi_version=args.fmi_version,
        plant_fmu=args.plant_fmu,
        controller_fmu=args.controller_fmu,
        plant=args.plant,
        rod=rod,
        **params,
    )
    print(path)
    return 0
