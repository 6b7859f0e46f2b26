"""``tdcr-sys fmu``: placeholder that delegates to the library module (being moved)."""


def register(subparsers) -> None:
    """Add the ``fmu`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    from tdcr_sys.fmu import add_cli

    add_cli(subparsers)
