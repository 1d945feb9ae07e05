"""Command line: ``nlp run CASE.yaml [--out DIR] [--workers N] [--fresh]`` and
``nlp design CASE.yaml [--out DIR] [--workers N] [--fresh]`` (the smallest fully wrapped v).

Thin: parse, validate, call :func:`nlp.pipeline.run_case`, report. Bad input ends with a one-line
message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from .case import Case, CaseError, load_case
from .execute import ProfileResult


def _case_arguments(parser: argparse.ArgumentParser, case_help: str) -> None:
    """The arguments ``run`` and ``design`` share."""
    parser.add_argument("case", type=Path, help=case_help)
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default: results/<name>/)")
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
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file and write CSV tables and PNG figures",
                         description="Run a YAML case (see cases/example.yaml for every key).")
    _case_arguments(run, "the YAML case file")
    run.add_argument("--scheduler", default=None,
                     help="run the profiles on a Dask cluster at this address (needs nlp[dask]; "
                          "default: the case's execution.scheduler, else local processes)")
    design = sub.add_parser(
        "design", help="phase against v and the smallest v that is fully wrapped",
        description="Bisect in the reduced area v for the smallest v at which the particle is "
                    "fully wrapped (a case with a design: block; see docs/design.md).")
    _case_arguments(design, "the YAML case file (with a design: block)")
    return p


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
    """Entry point of the ``nlp`` console script."""
    args = _parser().parse_args(argv)
    try:
        case = load_case(args.case)
    except CaseError as exc:
        print(f"nlp: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print(f"nlp: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    workers = args.workers or (case.workers if case.workers > 1 else (os.cpu_count() or 1))
    if args.command == "design":
        return _design(args, case, workers)
    from .pipeline import run_case  # imported late: --help and bad cases stay instant

    out = args.out or case.output_dir
    if not args.quiet:
        print(f"nlp: {case.name}: {len(case.sweep())} profiles, {workers} worker(s) -> {out}/",
              file=sys.stderr)
    written, code = _guarded(args, lambda: run_case(
        case, out, workers=workers, fresh=args.fresh, scheduler=args.scheduler or case.scheduler,
        report=_reporter(args.quiet)))
    if code:
        return code
    if not args.quiet:
        print(f"nlp: wrote {len(written)} files to {out}/:", ", ".join(sorted(written)),
              file=sys.stderr)
    return 0


def _guarded(args: argparse.Namespace, call):
    """(result, 0) of ``call()``, or (None, exit status) after a one-line message."""
    try:
        return call(), 0
    except KeyboardInterrupt:
        print("nlp: interrupted; finished profiles are cached, no partial CSV was written",
              file=sys.stderr)
        return None, 130
    except ValueError as exc:
        print(f"nlp: {args.case}: {exc}", file=sys.stderr)
        return None, 2


def _design(args: argparse.Namespace, case: Case, workers: int) -> int:
    """``nlp design``: run the bisection of :func:`nlp.design.design_scan`, print its summary."""
    if case.design is None:
        print(f"nlp: {args.case}: design: missing block (got nothing; allowed: a design: "
              "mapping with reduced_area, tolerance, grid, all optional, e.g. design: {})",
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
        print(f"nlp: wrote {len(result.written)} files to {out}/:",
              ", ".join(sorted(result.written)), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
