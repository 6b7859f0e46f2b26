"""``tdcr-sys diagram``: placeholder that delegates to the library module (being moved)."""


def register(subparsers) -> None:
    """Add the ``diagram`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    from tdcr_sys.diagram import add_cli

    add_cli(subparsers)
