"""Entry point of ``tdcr-sys`` and its one error policy.

A :class:`tdcr_sys.errors.TdcrError` (bad input, unreachable target, a
failed FMU build, ...) or an ``OSError`` (a folder that cannot be written)
ends the program with exit status 2 and one line on stderr.  Any other
exception is a bug of tdcr_sys and shows its traceback.

Warnings raised while a command runs (numpy, SciPy, python-control) are
held back: after a failure only the error line is printed; after a success
each distinct warning is printed once as a ``tdcr-sys: warning:`` line.
SIGTERM stops a command like Ctrl-C does, so that temporary files are
removed and locks released (exit status 143).
"""

from __future__ import annotations

import os
import signal
import sys
import warnings

from tdcr_sys.errors import TdcrError

__all__ = ["main", "report_error", "refuse_existing", "Terminated"]


class Terminated(BaseException):
    """SIGTERM arrived: unwinds the command like ``KeyboardInterrupt`` (exit status 143)."""


def _terminate(signum, frame):
    raise Terminated()


def refuse_existing(paths, force: bool, where: str = "") -> None:
    """The overwrite rule of every command that writes: existing outputs need ``--force``.

    Parameters
    ----------
    paths : iterable of str or Path
        The files (or folders) the command is about to write.
    force : bool
        Whether ``--force`` was given (then nothing is refused).
    where : str, optional
        The option or folder named in the message (e.g. ``"--plot DIR"``).

    Raises
    ------
    ResultsExistError
        If ``force`` is False and any of ``paths`` exists.
    """
    from tdcr_sys.errors import ResultsExistError

    if force:
        return
    existing = [str(p) for p in paths if os.path.lexists(p)]
    if existing:
        shown = ", ".join(existing[:5]) + (
            f" and {len(existing) - 5} more" if len(existing) > 5 else ""
        )
        raise ResultsExistError(
            f"{where + ': ' if where else ''}{shown} already "
            f"{'exists' if len(existing) == 1 else 'exist'}; use --force to overwrite"
        )


def report_error(exc: BaseException) -> int:
    """Print ``exc`` as one ``tdcr-sys: error:`` line on stderr; return exit status 2.

    Parameters
    ----------
    exc : BaseException
        The error to report (its first message line is printed).
    """
    from tdcr_sys.cli.parser import ERROR_PREFIX

    text = str(exc)
    msg = text.splitlines()[0] if text else type(exc).__name__
    print(f"{ERROR_PREFIX} {msg}", file=sys.stderr)
    return 2


def _report_warnings(caught) -> None:
    seen = set()
    for w in caught:
        text = str(w.message).splitlines()[0] if str(w.message) else w.category.__name__
        if text not in seen:
            seen.add(text)
            print(f"tdcr-sys: warning: {text}", file=sys.stderr)


def main(argv=None) -> int:
    """Run ``tdcr-sys`` with ``argv``; return the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).
    """
    from tdcr_sys.cli.parser import build_parser

    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        # Python's own filters decide what is shown (deprecations stay hidden)
        with warnings.catch_warnings(record=True) as caught:
            code = int(args.func(args) or 0)
        _report_warnings(caught)
        return code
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
    except Terminated:
        print("tdcr-sys: terminated", file=sys.stderr)
        return 143
    finally:
        # whatever an unwound command left half-made (a no-op after a success)
        from tdcr_sys.files import remove_staged

        remove_staged()
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
