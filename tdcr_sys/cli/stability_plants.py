"""``tdcr-sys stability`` options of the loop through another plant (``--plant cosserat``).

The same controller closed around the Cosserat rod instead of the CC model
it inverts, at the analysis's target, linearized beside the CC loop:
eigenvalues, the margins at the motor cut, the rod's tensions; see
:mod:`tdcr_sys.stability.plants`.  Nothing numeric is imported until the
comparison runs, so ``--help`` stays light.
"""

from __future__ import annotations

from tdcr_sys.cli import rod_loads

__all__ = ["add_arguments", "check", "results", "PLANT_NAMES"]

# The plants the comparison takes from the command line.
PLANT_NAMES = ("cosserat",)


def add_arguments(p) -> None:
    """Add this analysis's options to the ``stability`` parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``stability`` parser.
    """
    g = p.add_argument_group("loop through another plant")
    g.add_argument(
        "--plant",
        choices=PLANT_NAMES,
        help="also close the same controller around the robot as a Cosserat rod (which bends "
        "under load; the controller still inverts the CC model), find its equilibrium at the "
        "same target and compare its eigenvalues and margins at the motors with the CC loop's; "
        "plots with --plot",
    )
    rod_loads.add_load_options(g, timed=False)


def check(args) -> dict:
    """Check this analysis's option values; return what :func:`results` needs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``stability`` arguments.

    Raises
    ------
    ParameterError
        For a rod load without ``--plant cosserat``, or ``--plant`` with an
        orientation task (the comparison closes the position loop).
    """
    from tdcr_sys.errors import ParameterError

    loads = rod_loads.given(args)
    if args.plant is None:
        if loads:
            raise ParameterError(
                f"{loads[0]} loads the rod of --plant cosserat: give --plant cosserat",
                name=loads[0],
            )
        return {"plant": None}
    if args.task != "position":
        raise ParameterError(
            f"--plant compares the position loops; --task {args.task} is not compared yet "
            "(use --task position)",
            name="--plant",
        )
    from tdcr_sys.plants import as_plant
    from tdcr_sys.robot import Robot

    # built here, so that the plant's own checks of its loads run before any analysis
    return {"plant": as_plant(rod_loads.load_spec(args), Robot())}


def results(an, opt, args):
    """Yield ``("plants", comparison)`` when ``--plant`` is given.

    Parameters
    ----------
    an : tdcr_sys.stability.StabilityAnalysis
        The CC analysis (its target, gains, sample time and parameters are
        the comparison's).
    opt : dict
        What :func:`check` returned.
    args : argparse.Namespace
        Parsed ``stability`` arguments.
    """
    if opt["plant"] is None:
        return
    from tdcr_sys.stability.plants import compare_plants

    eq = an.equilibrium
    yield (
        "plants",
        compare_plants(
            [opt["plant"]],
            target=eq.target,
            psi0=eq.psi0,
            kp=eq.kp,
            k0=eq.k0,
            dt=an.dt,
            robot=eq.robot,
            psi_start=args.start,
            t_max=args.t_max,
            **eq.params,
        ),
    )
