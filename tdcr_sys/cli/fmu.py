"""``tdcr-sys fmu``: build the plant FMU, or check one against the Python plant.

``fmu check`` (like ``simulate --plant fmu``) runs the native code inside the
FMU: check only FMUs you trust.
"""

from __future__ import annotations

from tdcr_sys.fmi.build import DEFAULT_OUT
from tdcr_sys.fmi.check import MAX_FMU_BYTES, MAX_FMU_FILES
from tdcr_sys.fmi.description import FMI_VERSIONS

__all__ = ["register", "run", "format_check_report"]

_WARNING = (
    "Warning: an FMU is a program. 'fmu check' and 'simulate --plant fmu' load the binary "
    "inside it and run its native code with your rights: use only FMUs you trust."
)
_DESCRIPTION = (
    "Build the forward-kinematics plant as an FMU (FMI 2.0 or 3.0, Model Exchange and "
    "Co-Simulation, linux64), or check an FMU against the Python plant. " + _WARNING
)
_CHECK_DESCRIPTION = (
    "Validate an FMU with FMPy and simulate it in Model Exchange and Co-Simulation against "
    f"the Python plant. Archives over {MAX_FMU_BYTES // 2**20} MiB unpacked or with more than "
    f"{MAX_FMU_FILES} members are refused before extraction. " + _WARNING
)


def register(subparsers) -> None:
    """Add ``fmu build [--out PATH] [--fmi-version V]`` and ``fmu check PATH [--json]``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "fmu",
        help="build or check the FK plant FMU (FMI 2.0 or 3.0, ME + CS)",
        description=_DESCRIPTION,
    )
    sub = p.add_subparsers(dest="fmu_command", required=True, parser_class=type(p))
    b = sub.add_parser("build", help="compile and zip the FMU (needs gcc)")
    b.add_argument(
        "--out", default=None, help=f"output .fmu (default: {DEFAULT_OUT} in the current folder)"
    )
    b.add_argument(
        "--fmi-version",
        choices=FMI_VERSIONS,
        default="2.0",
        help="FMI version of the FMU (default: 2.0)",
    )
    b.set_defaults(func=run)
    c = sub.add_parser(
        "check",
        help="validate with FMPy and simulate in ME and CS (runs the FMU's code)",
        description=_CHECK_DESCRIPTION,
    )
    c.add_argument("path", help="the .fmu file")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(func=run)
    from tdcr_sys.cli import fmu_ssp

    fmu_ssp.register(sub)


def format_check_report(report: dict) -> str:
    """The text of a :func:`tdcr_sys.fmi.check.check_fmu` report: verdict, problems, modes.

    Parameters
    ----------
    report : dict
        The report (``path``, ``ok``, ``problems``, ``modes``); errors in
        ``max_error`` are mm or rad.
    """
    lines = [f"{report['path']}: {'OK' if report['ok'] else 'FAILED'}"]
    lines += [f"  validation: {problem}" for problem in report["problems"]]
    if not report["problems"]:
        lines.append("  validation: no problems (fmpy.validation.validate_fmu)")
    for mode, entry in report["modes"].items():
        detail = (
            f"{entry['steps']} steps, max |FMU - Python| = {entry['max_error']:.3g}"
            if "max_error" in entry
            else entry.get("error", "")
        )
        lines.append(f"  {mode}: {'ok' if entry['ok'] else 'FAILED'} ({detail})")
    return "\n".join(lines)


def run(args) -> int:
    """Build or check; return exit status 0 (check: 1 if the FMU fails it).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``fmu build`` (``out``, ``fmi_version``) or ``fmu check``
        (``path``, ``json``) arguments.
    """
    if args.fmu_command == "build":
        from tdcr_sys.fmi.build import build_fmu

        print(build_fmu(args.out, fmi_version=args.fmi_version))
        return 0
    from tdcr_sys.files import to_json
    from tdcr_sys.fmi.check import check_fmu

    report = check_fmu(args.path)
    print(to_json(report) if args.json else format_check_report(report))
    return 0 if report["ok"] else 1
