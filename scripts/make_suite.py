"""Regenerate the benchmark suite's committed references (ridge/suite/data/<name>/) and the
book pages (docs/suite/):

    python scripts/make_suite.py [NAME ...] [--out DIR] [--runs DIR] [--resume]
                                 [--workers N | --scheduler ADDRESS]

(default: every case that has a reference). Each case is two exact runs (the default and a
refined quadrature: seconds) or, finite strain, our FEM at three meshes (minutes); every case's
runs are one study (ridge.runner.executor): serially here, or on N local Dask workers or a
running cluster, with the same bytes (docs/guide/studies.md). The runs stay in --runs (default
out/suite-runs): a command stopped (Ctrl-C) continues with --resume, which keeps the finished
runs and resumes the started ones; without it every run is made afresh. A case whose run fails
keeps its old reference and is named on stderr (exit 1); the others are written."""

import argparse
import sys
import time
from pathlib import Path

from ridge.problem.schema import ConfigError
from ridge.runner.executor import Executor, add_study_options
from ridge.suite.build import SuiteFailed, generate_many, write_pages
from ridge.suite.cases import CASES, case


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="make_suite.py", description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", metavar="NAME", help="suite cases (default: all "
                    "that have a reference)")
    ap.add_argument("--out", type=Path, help="write the references into OUT/<name> instead "
                    "(the book's pages are then not rewritten)")
    ap.add_argument("--runs", type=Path, default=Path("out/suite-runs"),
                    help="the runs' folders, one per case (default out/suite-runs); kept")
    ap.add_argument("--resume", action="store_true", help="keep the finished runs of an "
                    "earlier (stopped) command in --runs, resume the started ones")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    add_study_options(ap)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        cases = [case(n) for n in args.names] or [c for c in CASES if c.has_reference]
        for flag, folder in (("--out", args.out), ("--runs", args.runs)):
            if folder is not None and folder.exists() and not folder.is_dir():
                raise ConfigError(f"{flag} {folder}: must be a folder (or not exist yet); it "
                                  "is a file")
        executor = Executor(args.workers, args.scheduler)
    except ConfigError as exc:
        print(f"make_suite: error: {exc}", file=sys.stderr)
        return 2
    code = 0
    try:
        outs = {c.name: args.out / c.name for c in cases} if args.out else None
        made = generate_many(cases, outs, executor, progress=not args.quiet, runs=args.runs,
                             resume=args.resume)
    except KeyboardInterrupt:
        print(f"make_suite: stopped; no reference half-written, the finished runs are kept in "
              f"{args.runs}: continue with --resume", file=sys.stderr)
        return 130
    except SuiteFailed as exc:
        made, code = exc.made, 1
        for name, why in exc.failures.items():
            print(f"make_suite: {name}: not made, its reference kept: {why}", file=sys.stderr)
    except ConfigError as exc:
        print(f"make_suite: error: {exc}", file=sys.stderr)
        return 2
    for name, out in made.items():
        print(f"{name}: {out}", flush=True)
    if args.out is None:
        write_pages()
    print(f"{len(made)} references in {time.perf_counter() - t0:.1f} s", flush=True)
    return code


if __name__ == "__main__":   # a worker of --workers imports this script again
    sys.exit(main())
