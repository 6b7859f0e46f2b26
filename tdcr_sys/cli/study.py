"""``tdcr-sys study``: run (or resume) a design-space study, and report on a study folder."""

from __future__ import annotations

from tdcr_sys.errors import ParameterError
from tdcr_sys.validation import finite_float, positive_int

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
    r = sub.add_parser("run", help="run (or resume) a study described in a TOML file")
    r.add_argument("study", metavar="STUDY.toml")
    r.add_argument("--out", metavar="DIR", help="study folder (resumed if present); required")
    r.add_argument(
        "--workers", type=positive_int, help="local worker processes (default: CPU count)"
    )
    r.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)"
    )
    r.add_argument(
        "--retry-failed", action="store_true", help="run the cases recorded as failed again"
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--dry-run", action="store_true", help="list the cases, run nothing")
    r.set_defaults(func=run)
    q = sub.add_parser("report", help="plots and best/worst table of a study folder")
    q.add_argument("dir", metavar="DIR")
    q.add_argument("--x", help="heat-map x parameter")
    q.add_argument("--y", help="heat-map y parameter")
    q.add_argument("--rank", metavar="METRIC", help="metric of the best/worst table")
    q.add_argument("--top", type=positive_int, default=5, help="rows per table (default 5)")
    q.add_argument(
        "--margin", type=finite_float, default=1.0, help="tendon margin counted as at the limit, mm"
    )
    q.add_argument("--bins", type=positive_int, help="bins per sampled heat-map axis")
    q.set_defaults(func=run)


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
    cases = study.cases()
    print(f"study {study.name!r}: {len(cases)} cases; parameters varied: {study.varied}")
    for c in cases[:10]:
        print(f"  case {c.index}: {c.values}  key {c.key[:12]}")
    if len(cases) > 10:
        print(f"  ... {len(cases) - 10} more")
    return 0


def _run(args) -> int:
    from tdcr_sys.study import load_study, run_study

    study = load_study(args.study)
    if args.dry_run:
        return _dry_run(study)
    if not args.out:
        raise ParameterError("study run needs --out DIR (the study folder)", name="--out")
    res = run_study(
        study,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        retry_failed=args.retry_failed,
        progress=not args.no_progress,
        log=lambda msg: print(msg, flush=True),
    )
    print(
        f"{res.cases} cases: {res.ok} ok, {res.failed} failed "
        f"({res.executed} run now, {res.skipped} recorded before) in {res.wall_time_s:.1f} s"
    )
    if res.failed and not args.retry_failed:
        print("failed cases are kept as results; --retry-failed runs them again")
    print(f"wrote {res.files['parquet']} and {res.files['csv']}")
    return 0


def _report(args) -> int:
    from tdcr_sys.study import report

    rep = report(
        args.dir,
        x=args.x,
        y=args.y,
        rank=args.rank,
        top=args.top,
        margin_mm=args.margin,
        bins=args.bins,
    )
    print(rep.markdown, end="")
    print(f"wrote {len(rep.files)} files in {args.dir}")
    return 0
