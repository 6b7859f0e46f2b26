"""``tdcr-sys`` run in this process: the same parser, error policy and output as the program.

``main`` is what the console script calls; running it here spares a new
interpreter's ~2 s of imports, for the many bad-input checks. The
``run_cli`` fixture (tests/conftest.py) runs the real program.
"""

import io
from contextlib import redirect_stderr, redirect_stdout

from tdcr_sys.cli import main


def run_main(argv) -> tuple[int, str, str]:
    """``main(argv)``: exit status, stdout and stderr (argparse's own exits included).

    Parameters
    ----------
    argv : sequence
        The arguments after ``tdcr-sys`` (converted with ``str``).
    """
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's usage errors
            rc = exc.code if isinstance(exc.code, int) else 2
    return rc, out.getvalue(), err.getvalue()
