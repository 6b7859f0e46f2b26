"""``tdcr-sys study``: run (or resume) a design-space study, and report on a study folder.

``study run`` shows a progress bar only when stderr is a terminal, prints
warnings (skipped journal lines) as ``tdcr-sys: warning:`` lines on stderr,
and on SIGTERM stops its worker processes, keeps the recorded cases and
exits with status 143.
"""

from __future__ import annotations

import itertools
import signal
import sys

from tdcr_sys.parameters import ENGINES
from tdcr_sys.validation import finite_float, path_text, positive_float, positive_int

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add ``study run`` and ``study report`` to the ``tdcr-sys`` sub-commands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-command collection of the ``tdcr-sys`` parser.
    """
    p = subparsers.add_parser(
        "study", help="design-space studies: parameter sweeps and Monte Carlo"
    )
    sub = p.add_subparsers(dest="study_command", required=True, parser_class=type(p))
    r = sub.add_parser(
        "run",
        help="run (or resume) a study described in a TOML file",
        description=(
            "Run (or resume) a study described in a TOML file. Every case is a result: one "
            "that fails, whose worker process dies ('worker died: ...') or that runs longer "
            "than --case-timeout ('timed out after S s') is recorded as failed and the others "
            "go on. With --workers 1 and no time limit the cases run in this process. A "
            "study has at most 1000000 cases, a swept parameter at most 100000 values. "
            "SIGTERM stops the workers and keeps the recorded cases (exit status 143)."
        ),
    )
    r.add_argument("study", metavar="STUDY.toml", type=path_text)
    r.add_argument(
        "--out",
        metavar="DIR",
        type=path_text,
        required=True,
        help="study folder (resumed if present)",
    )
    r.add_argument(
        "--workers", type=positive_int, help="local worker processes (default: CPU count)"
    )
    r.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)"
    )
    r.add_argument(
        "--case-timeout",
        type=positive_float,
        metavar="S",
        help="stop a case after S seconds and record it as failed (default: [run] timeout of "
        "the study file, else none; local workers only)",
    )
    r.add_argument(
        "--engine",
        choices=ENGINES,
        default=None,
        help="what steps each case: the Python blocks (fast), python-control (control) or "
        "the loop in C (compiled: the same results in a fraction of the time); default: "
        "[run] engine of the study file, else fast",
    )
    r.add_argument(
        "--retry-failed", action="store_true", help="run the cases recorded as failed again"
    )
    r.add_argument(
        "--no-progress", action="store_true", help="no progress bar (none unless stderr is a tty)"
    )
    r.add_argument("--dry-run", action="store_true", help="list the cases, run nothing")
    r.set_defaults(func=run)
    q = sub.add_parser(
        "report",
        help="plots and best/worst table of a study folder",
        description="Read a study folder (made by study run) and write report.md with the "
        "best and worst cases, the cases at the tendon limits, and the figures: each metric "
        "over each parameter (vs_<param>) and heat maps over two parameters. Prints "
        "report.md.",
    )
    q.add_argument("dir", metavar="DIR", type=path_text)
    q.add_argument(
        "--x",
        help="heat-map x parameter (default: the first swept parameter with more than one "
        "value, then sampled ones)",
    )
    q.add_argument("--y", help="heat-map y parameter (default: the next one, as for --x)")
    q.add_argument(
        "--rank",
        metavar="METRIC",
        help="metric of the best/worst table (default: the study's first metric)",
    )
    q.add_argument("--top", type=positive_int, default=5, help="rows per table (default 5)")
    q.add_argument(
        "--margin",
        type=finite_float,
        default=1.0,
        help="tendon margin counted as at the limit, mm (default 1)",
    )
    q.add_argument(
        "--bins",
        type=positive_int,
        help="bins per sampled heat-map axis (default: about 4 cases per cell, 2 to 10 bins)",
    )
    _add_figure_options(q)
    q.set_defaults(func=run)


def _add_figure_options(q) -> None:
    """Add ``--figure-format`` and ``--dpi`` to ``study report``.

    Parameters
    ----------
    q : argparse.ArgumentParser
        The ``study report`` parser.
    """
    from tdcr_sys.plotting.style import DPI, FORMATS, MAX_DPI, MIN_DPI

    q.add_argument(
        "--figure-format",
        default="png",
        metavar="FMT[,FMT]",
        help=f"figure formats, comma-separated: {', '.join(FORMATS)} (png; pdf and svg are "
        "vector files; report.md shows the PNG, else the SVG)",
    )
    q.add_argument(
        "--dpi",
        type=int,
        help=f"resolution of PNG figures, dots per inch, {MIN_DPI} to {MAX_DPI} ({DPI})",
    )


def run(args) -> int:
    """Run ``study run`` or ``study report``; return exit status 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``study`` arguments (``args.study_command`` is ``run`` or ``report``).
    """
    if args.study_command == "report":
        return _report(args)
    return _run(args)


def _dry_run(study) -> int:
    n = study.n_cases
    print(f"study {study.name!r}: {n} cases; parameters varied: {study.varied}")
    for c in itertools.islice(study.iter_cases(), 10):
        print(f"  case {c.index}: {c.values}  key {c.key[:12]}")
    if n > 10:
        print(f"  ... {n - 10} more")
    return 0


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread: the run stops like on Ctrl-C (workers ended)."""


def _on_sigterm(signum, frame):
    raise _Terminated


def _warn(msg: str) -> None:
    print(f"tdcr-sys: warning: {msg}", file=sys.stderr, flush=True)


def _run(args) -> int:
    from tdcr_sys.study import load_study, run_study

    study = load_study(args.study)
    if args.dry_run:
        return _dry_run(study)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        res = run_study(
            study,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_failed=args.retry_failed,
            progress=not args.no_progress and sys.stderr.isatty(),
            log=lambda msg: print(msg, flush=True),
            case_timeout_s=args.case_timeout,
            warn=_warn,
            engine=args.engine,
        )
    except _Terminated:
        print("tdcr-sys: terminated (SIGTERM); the recorded cases are kept", file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(
        f"{res.cases} cases: {res.ok} ok, {res.failed} failed "
        f"({res.executed} run now, {res.skipped} recorded before) in {res.wall_time_s:.1f} s"
    )
    if res.failed and not args.retry_failed:
        print("failed cases are kept as results; --retry-failed runs them again")
    print(f"wrote {res.files['parquet']} and {res.files['csv']}")
    return 0


def _report(args) -> int:
    from tdcr_sys.plotting.style import check_dpi, check_formats
    from tdcr_sys.study import report

    # Checked before the folder is read, with the options' names.
    formats = check_formats(args.figure_format, "--figure-format")
    dpi = check_dpi(args.dpi, "--dpi")
    rep = report(
        args.dir,
        x=args.x,
        y=args.y,
        rank=args.rank,
        top=args.top,
        margin_mm=args.margin,
        bins=args.bins,
        formats=formats,
        dpi=dpi,
    )
    print(rep.markdown, end="")
    print(f"wrote {len(rep.files)} files in {args.dir}")
    return 0
