"""``tdcr-sys study``: placeholder that delegates to the library module (being moved)."""


def register(subparsers) -> None:
    """Add the ``study`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    from tdcr_sys.study import add_cli

    add_cli(subparsers)
