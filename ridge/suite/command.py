"""The command line the suite's study scripts share (``scripts/make_suite.py``,
``scripts/bench_suite.py``): the cases, ``--out``, ``--runs``, ``--resume``, ``--quiet``,
``--verbose`` (the form compiler's messages; without it they are dropped, as by ``ridge``) and the
executor's ``--workers``/``--scheduler`` (docs/guide/studies.md), checked before anything is
written (one line, exit 2, from the script)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ridge.problem.schema import ConfigError

__all__ = ["parser", "setup"]


def parser(prog: str, description: str, out_help: str, runs_default: str,
           out_default: Path | None = None) -> argparse.ArgumentParser:
    """The parser of a suite study script; ``--runs`` defaults to ``runs_default`` (relative
    to where the command runs)."""
    from ridge.runner.executor import add_study_options

    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("names", nargs="*", metavar="NAME",
                    help="suite cases (default: all that have a reference)")
    ap.add_argument("--out", type=Path, default=out_default, help=out_help)
    ap.add_argument("--runs", type=Path, default=Path(runs_default),
                    help=f"the runs' folders, one per case (default {runs_default}); kept")
    ap.add_argument("--resume", action="store_true", help="keep the finished runs of an "
                    "earlier (stopped) command in --runs, resume the started ones")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--verbose", action="store_true",
                    help="show the form compiler's and the solvers' messages")
    add_study_options(ap)
    return ap


def setup(args):
    """``(cases, executor)`` of parsed ``args``: every case named (default: all that have a
    reference), ``--out`` and ``--runs`` folders or not there yet, the executor's options; a
    :class:`ConfigError` naming the first bad one."""
    from ridge.cli import configure_logging
    from ridge.runner.executor import Executor
    from ridge.suite.cases import CASES, case

    configure_logging(args.verbose, args.quiet)   # quiet by default, as the ridge command
    cases = [case(n) for n in args.names] or [c for c in CASES if c.has_reference]
    for flag, folder in (("--out", args.out), ("--runs", args.runs)):
        if folder is not None and folder.exists() and not folder.is_dir():
            raise ConfigError(f"{flag} {folder}: must be a folder (or not exist yet); it is a "
                              "file")
    return cases, Executor(args.workers, args.scheduler)
