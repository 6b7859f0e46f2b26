"""The ``tdcr-sys`` command line: one parser, one error policy, a module per command.

Each command module (``info``, ``scenarios``, ``simulate``, ``stability``,
``fmu``, ``diagram``, ``study``) declares its sub-parser in ``register`` and
imports the library only when it runs, so that ``tdcr-sys --help`` and every
``tdcr-sys CMD --help`` start without loading python-control, SciPy or
matplotlib.
"""

from tdcr_sys.cli.main import main

__all__ = ["main"]
