"""Entry point of ``tdcr-sys`` and its one error policy.

A :class:`tdcr_sys.errors.TdcrError` (bad input, unreachable target, a
failed FMU build, ...) or an ``OSError`` (a folder that cannot be written)
ends the program with exit status 2 and one line on stderr.  Any other
exception is a bug of tdcr_sys and shows its traceback.
"""

from __future__ import annotations

import os
import sys

from tdcr_sys.errors import TdcrError

__all__ = ["main", "report_error"]


def report_error(exc: BaseException) -> int:
    """Print ``exc`` as one ``tdcr-sys: error:`` line on stderr; return exit status 2.

    Parameters
    ----------
    exc : BaseException
        The error to report (its first message line is printed).
    """
    text = str(exc)
    msg = text.splitlines()[0] if text else type(exc).__name__
    print(f"tdcr-sys: error: {msg}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    """Run ``tdcr-sys`` with ``argv``; return the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).
    """
    from tdcr_sys.cli.parser import build_parser

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # output piped into e.g. `head`, which closed early: not an error of ours
        # (caught before OSError, of which it is one)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (TdcrError, OSError) as exc:
        return report_error(exc)
    except KeyboardInterrupt:
        print("tdcr-sys: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
