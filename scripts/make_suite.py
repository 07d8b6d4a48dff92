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

import sys
import time

from ridge.problem.schema import ConfigError
from ridge.suite import command
from ridge.suite.build import SuiteFailed, generate_many, write_pages


def main(argv=None) -> int:
    args = command.parser("make_suite.py", __doc__.splitlines()[0],
                          "write the references into OUT/<name> instead (the book's pages are "
                          "then not rewritten)", "out/suite-runs").parse_args(argv)
    t0 = time.perf_counter()
    try:
        cases, executor = command.setup(args)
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
