"""The ``ridge`` command.

    ridge run CONFIG.toml --out DIR [--set section.key=value ...] [--force] [--quiet] [--resume]
              [--verbose] [--workers N | --scheduler ADDRESS]   (a [sweep]: ridge.runner.executor)
    ridge compare REF_DIR DIR [DIR ...] [--rtol R] [--atol A] [--tolerances T.toml] [--out OUT]
                  [--allow-failed] [--no-plots]
    ridge converge STUDY.toml [...] [--out DIR] [--force | --resume] [--workers N | --scheduler A]
    ridge verify DIR [--rtol R] [--tolerances T.toml] [--with fem,bem] [--out OUT]
    ridge suite list | show NAME | export NAME DIR | verify NAME DIR [--out OUT]   (ridge.suite)
    ridge --version          the release (package metadata) and, in a git checkout, the commit

Exit codes: 0 done; 1 a solver failed (what it computed is kept, the message names the step) or
(compare, verify) a quantity failed: a tolerance exceeded, a quantity missing, no point to
compare; a study (a [sweep], ``converge``) whose runs did not all end ok, after its table is
written (each run's status); 2 bad input (one line naming the key, the value and the allowed
range; nothing written) — also a run folder another run holds, a checkpoint that is not this
run's, an ``--out`` that is not a folder; 74 (EX_IOERR) the disk is full: for ``run`` the
finished steps are kept, free space and continue with ``--resume``; for ``compare`` and
``verify`` (whose report is written whole or not at all) nothing was written, free space and
run it again. Without ``--out``, ``compare`` and ``verify`` print their table and write nothing.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import warnings
from pathlib import Path

from ridge.runner import mpi
from ridge.runner.config import load_config
from ridge.problem.schema import ConfigError
from ridge.runner.executor import ClusterLost, add_study_options
from ridge.runner.workers import start_worker_server
from ridge.runner.solvers import SolverError

__all__ = ["main"]


def _say(msg: str, *, err: bool = False) -> None:
    if mpi.is_root():
        print(msg, file=sys.stderr if err else sys.stdout, flush=True)


def _num(v) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, ".6g")


def _report(summary: dict, out: Path) -> None:
    final = summary.get("final", {})
    parts = [f"{summary['solver']} {summary['case']}: {summary['steps']} times",
             f"wall {summary['wall_seconds']:.2f} s"]
    _say(f"ridge: wrote {out}/ (history.csv, profiles.csv, summary.json) — " + ", ".join(parts))
    keys = [k for k in final if k != "t"]
    t = final.get("t")
    _say(f"  at t = {_num(t)}: " + ", ".join(f"{k} = {_num(final[k])}" for k in keys))
    if "late_time_rate" in summary:
        a, b = summary["late_time_window"]
        _say(f"  late-time decay rate of the rescaled height on [{a:g}, {b:g}]: "
             f"{_num(summary['late_time_rate'])}")
    for w in summary.get("warnings", []):
        _say(f"  warning: {w}")


def cmd_run(args) -> int:
    from ridge.runner.study import run

    config = load_config(args.config, args.set or [])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summaries = run(config, Path(args.out), force=args.force, progress=not args.quiet,
                        resume=args.resume, workers=args.workers, scheduler=args.scheduler)
    bad = [s for s in summaries if s.get("status") != "ok"]
    if config.sweep and bad:
        _say(f"ridge: {len(bad)} of {len(summaries)} sweep points did not end ok; their status "
             f"is in {args.out}/sweep.csv, why in {args.out}/failures.json", err=True)
        return 1
    if not args.quiet:
        if config.sweep:
            _say(f"ridge: wrote {len(summaries)} runs under {args.out}/ and {args.out}/sweep.csv")
        else:
            _report(summaries[0], Path(args.out))
    return 0


def cmd_compare(args) -> int:
    """Exit 0: every gated quantity within tolerance, or (no tolerance given) a report, said so;
    1: a quantity failed — tolerance exceeded, missing, or no evidence; 2: bad input."""
    from ridge.verification.compare import (compare_runs, load_run, load_tolerances, markdown_table, verdict,
                          write_report)
    from ridge.runner.output import check_report_folder

    if len(args.dirs) < 2:
        raise ConfigError("compare: give at least two run folders (the first is the reference)")
    out = check_report_folder(args.out) if args.out is not None else None
    default, per = load_tolerances(args.tolerances, args.rtol, args.atol)
    runs = [load_run(d) for d in args.dirs]
    diffs = compare_runs(runs, default, per, allow_failed=args.allow_failed)
    if not args.quiet:
        _say(markdown_table(runs, diffs))
    if out is not None:   # without --out nothing is written (the table above is the report)
        written = write_report(runs, diffs, out, plots=not args.no_plots)
        if not args.quiet:
            _say(f"ridge: wrote {', '.join(str(p) for p in written)}")
    _say(f"ridge: compare: {verdict(diffs)}", err=True)
    return 0 if all(d.ok for d in diffs) else 1


def cmd_converge(args) -> int:
    from ridge.verification.converge import run_study

    for study in args.studies:
        result = run_study(study, Path(args.out) if args.out else None, quiet=args.quiet,
                           force=args.force, resume=args.resume, workers=args.workers,
                           scheduler=args.scheduler)
        orders = ", ".join(f"{k} {v:.2f}" for k, v in result["observed_order"].items())
        expected = result.get("expected_order")
        _say(f"ridge: {result['study']}: observed orders {orders}"
             + (f" (expected {expected:g})" if expected else ""))
    return 0


def cmd_verify(args) -> int:
    from ridge.verification.verifier import verify

    solvers = tuple(s.strip() for s in args.with_.split(",") if s.strip()) if args.with_ else ()
    report = verify(args.dir, rtol=args.rtol, tolerances=args.tolerances, with_=solvers,
                    out=Path(args.out) if args.out else None)
    if not args.quiet:
        _say(report.table())
        if report.files:
            _say(f"ridge: wrote {', '.join(str(p) for p in report.files)}")
    if not report.ok:
        _say(report.summary_line(), err=True)
        return 1
    return 0


def cmd_suite(args) -> int:
    """``ridge suite``: the benchmark suite (:mod:`ridge.suite.build`)."""
    from ridge.problem.schema import ConfigError
    from ridge.suite import build

    if args.action == "list":
        if args.name or args.dir:
            raise ConfigError("ridge suite list: takes no NAME or DIR")
        _say(build.list_table().rstrip())
        return 0
    if not args.name:
        raise ConfigError(f"ridge suite {args.action}: NAME missing; allowed: "
                          f"{', '.join(build.CASES[i].name for i in range(len(build.CASES)))}")
    if args.action == "show":
        _say(build.show(args.name).rstrip())
        return 0
    if not args.dir:
        raise ConfigError(f"ridge suite {args.action} {args.name}: DIR missing")
    if args.action == "export":
        out = build.export(args.name, args.dir)
        if not args.quiet:
            _say(f"ridge: wrote {out} (plain CSV/JSON, README.md, compare_with_reference.py)")
        return 0
    report = build.verify(args.name, args.dir, out=Path(args.out) if args.out else None)
    if not args.quiet:
        _say(report.table())
    if not report.ok:
        _say(report.summary_line(), err=True)
        return 1
    return 0


def _version() -> str:
    """``ridge 0.1.0`` (the release, ridge.runner.output.ridge_version), and the commit in a checkout."""
    from ridge.runner.output import git_commit, ridge_version
    commit = git_commit()
    return f"ridge {ridge_version()}" + ("" if commit == "unknown" else f" (git {commit})")


class _VersionAction(argparse.Action):
    """``--version``, asked of git only when given (not on every command)."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(_version())
        parser.exit()


#: a report (verify, compare) is written whole or not at all (ridge.runner.output.report_folder)
REPORT_DISK_FULL = "nothing was written; free space and run it again"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ridge", description=(
        "Growth and decay of a visco-elastocapillary wetting ridge: FEM, BEM and exact solvers."))
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run one case with one solver")
    p.add_argument("config", help="TOML config file (keys: docs/reference, the book)")
    p.add_argument("--out", required=True, help="output folder (must be new or empty)")
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override a config value, e.g. --set material.G=0.5 --set solver=fem")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--verbose", action="store_true",
                   help="also the libraries' INFO log (FFCx compiling forms: the C compiler's lines)")
    p.add_argument("--resume", action="store_true",
                   help="continue a killed run in --out from its last checkpoint (a [sweep]: "
                        "keep its finished points, resume the rest)")
    add_study_options(p)
    p.set_defaults(func=cmd_run, disk_full="the finished steps are kept, free space and "
                   "continue with --resume")

    c = sub.add_parser("compare", help="align several runs and report their differences")
    c.add_argument("dirs", nargs="+", help="run folders; the first is the reference")
    c.add_argument("--rtol", type=float, help="relative tolerance for every observable")
    c.add_argument("--atol", type=float, help="absolute tolerance for every observable")
    c.add_argument("--tolerances", help="TOML with [tolerances.<observable>] rtol/atol")
    c.add_argument("--no-plots", action="store_true", help="skip the overlay PNGs")
    c.add_argument("--allow-failed", action="store_true",
                   help="compare a run whose status is not ok (a failed run) over its rows")
    c.add_argument("--out", help="folder for compare.md, compare.csv and the PNGs (new, or one "
                   "to add them to); without it the table is printed and nothing is written")
    c.add_argument("--quiet", action="store_true")
    c.set_defaults(func=cmd_compare, disk_full=REPORT_DISK_FULL)

    v = sub.add_parser("converge", help="refinement studies: error tables, observed orders, plots")
    v.add_argument("studies", nargs="+", help="study TOML files (see ridge/verification/converge.py)")
    v.add_argument("--out", help="output folder (default: beside the study file, named after it)")
    v.add_argument("--force", action="store_true",
                   help="replace the results of an earlier run of the study in its folder")
    v.add_argument("--resume", action="store_true",
                   help="continue a stopped study: keep its finished levels, resume the rest")
    add_study_options(v)
    v.add_argument("--quiet", action="store_true")
    v.set_defaults(func=cmd_converge)

    w = sub.add_parser("verify", help="check a result folder (docs/format.md) against the exact "
                       "solution (and our solvers)")
    w.add_argument("dir", help="result folder: run.toml (or summary.json), history.csv, profiles.csv")
    w.add_argument("--tolerances", help="TOML with [tolerances.<observable>] rtol/atol")
    w.add_argument("--rtol", type=float, help="relative tolerance for every observable (atol kept)")
    w.add_argument("--out", help="folder for verify.md, verify.csv, parting.png (new, or one to "
                   "add them to); without it the table is printed and nothing is written")
    w.add_argument("--with", dest="with_", metavar="fem,bem",
                   help="also compare with our solvers run on the same case")
    w.add_argument("--quiet", action="store_true")
    w.set_defaults(func=cmd_verify, disk_full=REPORT_DISK_FULL)

    u = sub.add_parser("suite", help="the benchmark suite: list, show NAME, export NAME DIR, "
                       "verify NAME DIR (docs/suite/index.md)")
    u.add_argument("action", choices=("list", "show", "export", "verify"))
    u.add_argument("name", nargs="?", help="a suite case (ridge suite list)")
    u.add_argument("dir", nargs="?", help="export: the folder to write; verify: your result")
    u.add_argument("--out", help="verify: folder for the report (as ridge verify --out)")
    u.add_argument("--quiet", action="store_true")
    u.set_defaults(func=cmd_suite, disk_full=REPORT_DISK_FULL)
    return parser


class _CompilerNote:
    """Without ``--verbose``: the compiler's INFO records are dropped, and the first one says,
    once, what the pause is (``ridge: compiling the FEM forms …``), unless ``--quiet``."""

    def __init__(self, note: bool):
        self.note = note

    def filter(self, record) -> bool:
        if record.levelno >= logging.WARNING:
            return True
        if self.note and record.name == "root" and "libffcx_" in record.getMessage():
            self.note = False
            _say("ridge: compiling the FEM forms (FFCx, a first run only: they are cached; "
                 "--verbose shows the compiler)", err=True)
        return False


def configure_logging(verbose: bool = False, quiet: bool = False) -> None:
    """The application configures logging, the libraries do not: one stderr handler on the root
    logger, passing WARNING and above unless ``verbose``. Installed before a solver is imported,
    it makes FFCx's import-time ``logging.basicConfig()`` a no-op, so the INFO records that
    setuptools logs on the root logger while FFCx compiles forms (``INFO:root:running
    build_ext`` and the gcc command lines, 32 lines on a first FEM run) become one line saying
    what the pause is (none with ``quiet``); ``verbose`` shows them. A root logger that already
    has a handler (a test harness, an embedding program) is left as it is."""
    root = logging.getLogger()
    if root.handlers:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s:%(name)s:%(message)s"))
    if verbose:
        handler.setLevel(logging.INFO)
        root.setLevel(logging.INFO)
    else:
        handler.addFilter(_CompilerNote(note=not quiet))
    root.addHandler(handler)


def _terminate(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv=None) -> int:
    signal.signal(signal.SIGTERM, _terminate)  # SIGTERM stops like Ctrl-C: .part files kept
    parser = build_parser()
    args = parser.parse_args(argv)
    mpi.quick_singleton()
    if isinstance(getattr(args, "workers", None), int) and args.workers > 1 \
            and args.scheduler is None and not mpi.launched():
        start_worker_server()  # the workers' imports run while this process reads the study
    configure_logging(getattr(args, "verbose", False), getattr(args, "quiet", False))
    try:
        return args.func(args)
    except ConfigError as exc:
        _say(f"ridge: error: {exc}", err=True)
        mpi.abort_all(2)
        return 2
    except SolverError as exc:
        _say(f"ridge: solver failed: {exc} (history up to the last good step kept)", err=True)
        mpi.abort_all(1)
        return 1
    except ClusterLost as exc:
        _say(f"ridge: error: {exc}", err=True)
        return 1
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        if args.command == "converge" or (out is not None and (Path(out) / "study.json").is_file()):
            _say("ridge: interrupted; the finished runs are kept, continue the study with "
                 "--resume", err=True)
        elif out is not None and any(Path(out).rglob("run.json")):
            _say("ridge: interrupted; finished steps kept in history.csv.part, continue with "
                 "--resume", err=True)
        else:  # killed while the solver was set up (a modal basis, say): no run started yet
            _say("ridge: interrupted before the run started (nothing kept); run it again, "
                 "without --resume", err=True)
        mpi.abort_all(130)
        return 130
    except Exception as exc:  # an unexpected failure: under MPI end every rank, not just this one
        from ridge.runner.output import disk_full
        if disk_full(exc):
            where = f"--out {args.out}" if getattr(args, "out", None) else "output"
            advice = getattr(args, "disk_full", "free space and run it again")
            _say(f"ridge: error: {where}: {exc.strerror}; {advice}", err=True)
            mpi.abort_all(74)
            return 74
        if mpi.size() > 1:
            import traceback
            traceback.print_exc()
            print(f"ridge: error on rank {mpi.rank()}: {exc}", file=sys.stderr, flush=True)
            mpi.abort_all(1)
        raise


if __name__ == "__main__":
    sys.exit(main())
