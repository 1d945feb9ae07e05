"""Command line of the ``nlp`` console script:

- ``nlp run CASE.yaml [--out DIR] [--workers N] [--fresh] [--no-figures] [--format F]``
- ``nlp design CASE.yaml [--out DIR] [--workers N] [--fresh]`` (the smallest fully wrapped v)
- ``nlp plot RESULTS_DIR [--format png|pdf|svg] [--workers N]``: redraw every figure from the
  CSVs of a results folder (no solver import)
- ``nlp clean [RESULTS_DIR ...]``: remove the profile caches (``.cache``; default: every
  ``results/*/.cache``)
- ``nlp --version``

Thin: parse, validate, call :func:`nlp.pipeline.run_case` (or :mod:`nlp.figures`), report.
Bad input ends with a one-line message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from .case import Case, CaseError, load_case

if TYPE_CHECKING:  # the solver is imported only by the commands that solve
    from .execute import ProfileResult

FORMATS = ("png", "pdf", "svg")  # as nlp.plots.FORMATS (not imported: --help stays instant)


def version() -> str:
    """The installed distribution's version, else the package's ``__version__``."""
    from importlib import metadata

    for dist in ("membrane-wrapping", "nlp"):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    import nlp

    return str(getattr(nlp, "__version__", "unknown"))


def _out_path(text: str) -> Path:
    """``--out``: a folder; an empty path is refused (it would silently mean the current one)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty path (write --out . for the current folder)")
    return Path(text)


def _case_arguments(parser: argparse.ArgumentParser, case_help: str) -> None:
    """The arguments ``run`` and ``design`` share."""
    parser.add_argument("case", type=Path, help=case_help)
    parser.add_argument("--out", type=_out_path, default=None,
                        help="output directory (default: results/<name>/; '.' for the current "
                             "folder)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: the case's execution.workers, else "
                             "all cores)")
    parser.add_argument("--fresh", action="store_true",
                        help="recompute every profile, ignoring the cache")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="nlp",
        description="Membrane wrapping of elastic and rigid nanoparticles (Yi & Gao 2014): "
                    "energy profiles, shapes and phase diagrams from a YAML case.")
    p.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file and write CSV tables and figures",
                         description="Run a YAML case (see cases/example.yaml for every key).")
    _case_arguments(run, "the YAML case file")
    run.add_argument("--no-figures", action="store_true",
                     help="write the CSV tables only (draw the figures later with nlp plot)")
    run.add_argument("--format", choices=FORMATS, default="png",
                     help="figure file format (default: png; pdf and svg are vector)")
    run.add_argument("--scheduler", default=None, metavar="ADDRESS|case",
                     help="run the profiles on a Dask cluster at this tcp:// or tls:// address, "
                          "or with 'case' at the case file's execution.scheduler (needs "
                          "nlp[dask]; a case file's scheduler is never used without this flag; "
                          "default: local processes)")
    design = sub.add_parser(
        "design", help="phase against v and the smallest v that is fully wrapped",
        description="Bisect in the reduced area v for the smallest v at which the particle is "
                    "fully wrapped (a case with a design: block; see docs/design.md).")
    _case_arguments(design, "the YAML case file (with a design: block)")
    plot = sub.add_parser(
        "plot", help="redraw every figure of a results folder from its CSV tables",
        description="Redraw the figures of a results folder (written by nlp run) from its CSV "
                    "tables alone: nothing is solved.")
    plot.add_argument("results", type=Path, help="the results folder (with profiles.csv)")
    plot.add_argument("--format", choices=FORMATS, default="png",
                      help="figure file format (default: png; pdf and svg are vector)")
    plot.add_argument("--workers", type=int, default=1,
                      help="processes drawing figures (default: 1)")
    plot.add_argument("--quiet", action="store_true", help="no output")
    clean = sub.add_parser(
        "clean", help="remove profile caches (.cache folders)",
        description="Remove the profile cache (.cache) of each results folder; the tables and "
                    "figures stay. Without a folder: every results/*/.cache here.")
    clean.add_argument("results", type=Path, nargs="*",
                       help="results folders (default: results/*)")
    clean.add_argument("--quiet", action="store_true", help="no output")
    return p


def _written(out: Path, written: dict[str, Path]) -> str:
    """The "wrote" line: every file name with its extension, sorted."""
    names = sorted(Path(p).name for p in written.values())
    return f"nlp: wrote {len(names)} files to {out}/: " + ", ".join(names)


def _plot(args: argparse.Namespace) -> int:
    """``nlp plot``: redraw the figures of a results folder (no solver import)."""
    if args.workers < 1:
        print(f"nlp: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    from .figures import redraw  # imported late: --help stays instant

    try:
        written = redraw(args.results, fmt=args.format, workers=args.workers)
    except (FileNotFoundError, ValueError) as exc:
        print(f"nlp: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(_written(args.results, written), file=sys.stderr)
        if not (args.results / "shapes.csv").is_file():
            print(f"nlp: {args.results}: no shapes.csv (nlp run writes it): the shape galleries "
                  "and the figures with particle outlines were left as they are", file=sys.stderr)
    return 0


def _size(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink())


def _clean(args: argparse.Namespace) -> int:
    """``nlp clean``: remove the ``.cache`` folder of each results folder."""
    folders = args.results or sorted(p for p in Path("results").glob("*") if p.is_dir())
    for folder in folders:
        if not folder.is_dir():
            print(f"nlp: {folder}: not a folder", file=sys.stderr)
            return 2
    total = 0
    for folder in folders:
        cache = folder / ".cache"
        if cache.is_dir() and not cache.is_symlink():
            size = _size(cache)
            shutil.rmtree(cache)
            total += size
            if not args.quiet:
                print(f"nlp: removed {cache}/ ({size / 1e6:.1f} MB)", file=sys.stderr)
    if not args.quiet:
        print(f"nlp: {total / 1e6:.1f} MB of caches removed", file=sys.stderr)
    return 0


def _bar(done: int, total: int, width: int = 24) -> str:
    n = int(round(width * done / max(total, 1)))
    return "[" + "#" * n + "." * (width - n) + f"] {done}/{total}"


def _reporter(quiet: bool):
    t0 = time.perf_counter()

    def report(done: int, total: int, res: ProfileResult) -> None:
        if quiet:
            return
        pt = res.point
        v = "none" if pt.v is None else f"{pt.v:g}"
        k = "rigid" if math.isinf(pt.k) else f"{pt.k:g}"
        lowest = res.table[res.table.get("lowest", False) == True]  # noqa: E712
        full = lowest[lowest["full_wrap"] == True] if "full_wrap" in lowest else lowest[:0]  # noqa: E712
        f_full = f"{full['f'].iloc[0]:.4f}" if len(full) else "not reached"
        how = "cached" if res.cached else f"{res.seconds:.1f} s"
        print(f"{_bar(done, total)}  v={v} k={k} sigma={pt.sigma:g}: f_full {f_full} ({how}; "
              f"{time.perf_counter() - t0:.0f} s elapsed)", file=sys.stderr, flush=True)
    return report


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nlp`` console script. Exit status: 0 done, 1 a file-system, network
    or worker failure, 2 bad input, 130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM);
    every failure is one line on stderr, warnings too."""
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        try:
            return _main(argv)
        except KeyboardInterrupt:  # outside a run (reading the case, importing the solver)
            _interrupted(130)
            return 130


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"nlp: warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def _scheduler(args: argparse.Namespace, case: Case) -> tuple[str | None, int]:
    """(the Dask scheduler to use or None, 0), or (None, 2) after a one-line message. A case
    file's ``execution.scheduler`` is used only with ``--scheduler case``."""
    from .case import SCHEDULER_ALLOWED, check_scheduler_address

    wanted = getattr(args, "scheduler", None)
    if wanted is None:
        if case.execution.scheduler is not None:
            print(f"nlp: warning: {args.case}: execution.scheduler "
                  f"{case.execution.scheduler} ignored (a case file's scheduler is used only "
                  "with --scheduler case)", file=sys.stderr)
        return None, 0
    if wanted == "case":
        if case.execution.scheduler is None:
            print(f"nlp: --scheduler case: {args.case} has no execution.scheduler",
                  file=sys.stderr)
            return None, 2
        return case.execution.scheduler, 0
    try:
        return check_scheduler_address(wanted), 0
    except ValueError as exc:
        print(f"nlp: --scheduler: {exc} (got {wanted[:80]!r}; allowed: {SCHEDULER_ALLOWED}, "
              "or case)", file=sys.stderr)
        return None, 2


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "plot":
        return _plot(args)
    if args.command == "clean":
        return _clean(args)
    try:
        case = load_case(args.case)
    except CaseError as exc:
        print(f"nlp: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print(f"nlp: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    workers = args.workers or case.execution.workers or os.cpu_count() or 1
    if args.command == "design":
        return _design(args, case, workers)
    from .pipeline import run_case  # imported late: --help and bad cases stay instant

    out = args.out or case.output_dir
    scheduler, code = _scheduler(args, case)
    if code:
        return code
    if not args.quiet:
        where = f"the Dask scheduler {scheduler}" if scheduler else f"{workers} worker(s)"
        print(f"nlp: {case.name}: {len(case.sweep())} profiles, {where} -> {out}/",
              file=sys.stderr)
    written, code = _guarded(args, lambda: run_case(
        case, out, workers=workers, fresh=args.fresh, scheduler=scheduler,
        report=_reporter(args.quiet), plot=not args.no_figures, fmt=args.format))
    if code:
        return code
    if not args.quiet:
        print(_written(out, written), file=sys.stderr)
    return 0


def _interrupted(status: int) -> None:
    what = "terminated (SIGTERM)" if status == 143 else "interrupted (SIGINT)"
    print(f"nlp: {what}; finished profiles are cached, the output folder keeps its last "
          "complete set", file=sys.stderr, flush=True)


def _os_error(exc: OSError) -> str:
    """One line naming the path (or address) and the problem of ``exc``."""
    where = exc.filename if exc.filename is not None else ""
    if exc.filename2 is not None:
        where = f"{where} -> {exc.filename2}"
    problem = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
    return f"{where}: {problem}" if where else problem


def _guarded(args: argparse.Namespace, call):
    """(result, 0) of ``call()``, or (None, exit status) after a one-line message: 130/143 when
    interrupted (also if CasADi wrapped the KeyboardInterrupt in a SystemError), 1 for a
    file-system, network or worker failure, 2 for bad input."""
    from .execute import WorkerDied, exit_status, interruptible, stop_requested

    try:
        with interruptible(on_timeout=_interrupted):
            try:
                return call(), 0
            except KeyboardInterrupt:
                status = exit_status()
            except SystemError as exc:
                inner = exc.__cause__ or exc.__context__
                if stop_requested() is None and not isinstance(inner, KeyboardInterrupt):
                    raise
                status = exit_status()
        _interrupted(status)
        return None, status
    except OSError as exc:
        print(f"nlp: {_os_error(exc)}", file=sys.stderr)
        return None, 1
    except WorkerDied as exc:
        print(f"nlp: {exc}", file=sys.stderr)
        return None, 1
    except ValueError as exc:
        print(f"nlp: {args.case}: {' '.join(str(exc).split())}", file=sys.stderr)
        return None, 2


def _design(args: argparse.Namespace, case: Case, workers: int) -> int:
    """``nlp design``: run the bisection of :func:`nlp.design.design_scan`, print its summary."""
    if case.design is None:
        print(f"nlp: {args.case}: design: missing block (got nothing; allowed: a design: "
              "mapping with reduced_area (axisymmetric: reduced_volume), tolerance, grid, all "
              "optional, e.g. design: {})",
              file=sys.stderr)
        return 2
    from .design import design_scan  # imported late: --help and bad cases stay instant

    out = args.out or case.output_dir
    if not args.quiet:
        print(f"nlp: {case.name}: design scan, {case.design.grid} coarse v + bisection, "
              f"{workers} worker(s) -> {out}/", file=sys.stderr)
    result, code = _guarded(args, lambda: design_scan(case, out, workers=workers,
                                                      fresh=args.fresh,
                                                      report=_reporter(args.quiet)))
    if code:
        return code
    print(result.summary())
    if not args.quiet:
        print(_written(out, result.written), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
