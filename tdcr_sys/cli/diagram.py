"""``tdcr-sys diagram``: write, check or tabulate the block diagrams drawn from the model."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``diagram [--out DIR] [--table | --check]`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "diagram",
        help="draw Fig. 3 (and the FMU variant, the plant alone) from the live model",
        description=(
            "Write the block diagrams of the closed loop, drawn from the python-control "
            "interconnect, as DOT, SVG, PNG and Mermaid."
        ),
    )
    from tdcr_sys.validation import path_text

    p.add_argument(
        "--out", type=path_text, default="diagrams", help="output folder (default: diagrams)"
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite diagram files in --out that differ from the model",
    )
    from tdcr_sys.parameters import TASKS

    p.add_argument(
        "--task",
        choices=TASKS,
        default="position",
        help="the loop of this task: position (the three diagrams of the paper's loop, "
        "default), or pointing or pose (one more diagram, fig3_loop_<task>, of the "
        "orientation task's loop; not with --check)",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--table",
        action="store_true",
        help="print the connection table (signal, source, destinations) and write nothing",
    )
    mode.add_argument(
        "--check",
        action="store_true",
        help="exit 1 if the files in --out differ from the model; write nothing",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the table, check the folder, or write the diagrams; return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``diagram`` arguments (``out``, ``table``, ``check``).

    Returns
    -------
    int
        0, or 1 when ``--check`` finds stale files.
    """
    from tdcr_sys import diagram

    if args.table:
        loop = diagram.loop_system(task=args.task)
        print(diagram.connection_table(diagram.wiring(loop)), end="")
        return 0
    if args.check and args.task != "position":
        from tdcr_sys.errors import ParameterError

        raise ParameterError(
            "--check compares the committed diagrams of the paper's loop; --task draws "
            "another loop",
            name="--task",
        )
    if args.check:
        stale = diagram.stale_files(args.out)
        if stale:
            print(
                f"stale diagrams in {args.out}: {', '.join(stale)}; regenerate with "
                f"`{diagram.REGENERATE_COMMAND}`"
            )
            return 1
        print(f"{args.out}: every diagram matches the model")
        return 0
    for path in diagram.write_diagrams(args.out, overwrite=args.force, task=args.task):
        print(path)
    return 0
