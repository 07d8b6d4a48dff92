#!/usr/bin/env python
"""Issue 31's benchmark for the benchmark suite: ``scripts/make_suite.py`` serially and on a
local Dask cluster; writes ``results/dask/suite.json``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask_suite.py [--repeats 2] [NAME ...]

1. **End to end**, alternating serial and parallel ``repeats`` times: ``python
   scripts/make_suite.py NAME... --out DIR --runs DIR-runs --quiet`` and the same with
   ``--workers N``, each a command of its own (its start and imports included), timed from
   launch to exit.
2. **Per run** (for the bounds): each run's ``wall_seconds`` in the first serial command's
   ``--runs`` folder (the runs alone, one after another).
3. **Identity**: every file of every reference of each parallel command against the first
   serial command's, byte for byte.

The bounds a perfect executor of ``N`` workers could reach on these runs: the longest run
(``longest_run_s``: no split of the work is faster), the runs' sum over ``N``, and the greedy
longest-first schedule of the measured runs on ``N`` workers (``lpt_makespan_s``, within 4/3
of the optimum, Graham 1969), each with the serial command's time outside its runs added
(``outside_runs_s``: the command's start, imports, the drag curve, the assembly).
"""

from __future__ import annotations

import argparse
import filecmp
import heapq
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _per_run(runs: Path) -> list[dict]:
    """Each run's ``wall_seconds`` in a serial command's --runs folder: ``[{run, seconds}]``."""
    return [{"run": str(p.parent.relative_to(runs)),
             "seconds": json.loads(p.read_text())["wall_seconds"]}
            for p in sorted(runs.glob("*/*/summary.json"))]


def _lpt(seconds: list[float], workers: int) -> float:
    """The makespan of the longest-first greedy schedule on ``workers`` machines."""
    loads = [0.0] * workers
    for s in sorted(seconds, reverse=True):
        heapq.heapreplace(loads, loads[0] + s)
    return max(loads)


def _command(names: list[str], out: Path, workers: int) -> float:
    cmd = [sys.executable, str(ROOT / "scripts" / "make_suite.py"), *names, "--out", str(out),
           "--runs", f"{out}-runs", "--quiet"] + (["--workers", str(workers)] if workers > 1
                                                   else [])
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True,
                       env={**os.environ, "OMP_NUM_THREADS": "1"})
    seconds = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"bench_dask_suite: {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
    return seconds


def _identical(a: Path, b: Path) -> bool:
    names = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    return (names == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
            and all(filecmp.cmp(a / n, b / n, shallow=False) for n in names))


def main(argv=None) -> int:
    from ridge.runner.output import write_study_json
    from ridge.suite.cases import CASES, case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", metavar="NAME")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "dask" / "suite.json")
    args = ap.parse_args(argv)
    names = args.names or [c.name for c in CASES if c.has_reference]
    for n in names:
        case(n)
    work = Path(tempfile.mkdtemp(prefix="bench-dask-suite-"))
    try:
        serial, parallel, identical = [], [], []
        for i in range(args.repeats):
            serial.append(_command(names, work / f"serial-{i}", 1))
            parallel.append(_command(names, work / f"parallel-{i}", args.workers))
            identical.append(_identical(work / "serial-0", work / f"parallel-{i}"))
            if i == 0:
                runs = _per_run(work / "serial-0-runs")
            print(f"repeat {i + 1}: serial {serial[-1]:.1f} s, --workers {args.workers} "
                  f"{parallel[-1]:.1f} s, identical {identical[-1]}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    seconds = [r["seconds"] for r in runs]
    s_med, p_med = statistics.median(serial), statistics.median(parallel)
    outside = max(0.0, s_med - sum(seconds))
    bounds = {"longest_run_s": max(seconds) + outside,
              "sum_over_workers_s": sum(seconds) / args.workers + outside,
              "lpt_makespan_s": _lpt(seconds, args.workers) + outside}
    result = {
        "cases": names, "workers": args.workers, "repeats": args.repeats,
        "cpus": len(os.sched_getaffinity(0)),
        "serial_s": serial, "parallel_s": parallel,
        "speedup_of_medians": s_med / p_med,
        "bound_speedup": s_med / max(bounds.values()),
        "bounds": bounds, "outside_runs_s": outside,
        "runs_sum_s": sum(seconds), "runs": runs,
        "references_identical": all(identical),
        "command": "OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask_suite.py "
                   + " ".join(argv if argv is not None else sys.argv[1:]),
        "method": __doc__.strip(),
    }
    write_study_json(args.out, result)
    print(json.dumps({k: result[k] for k in ("speedup_of_medians", "bound_speedup",
                                              "references_identical")}), flush=True)
    return 0 if all(identical) else 1


if __name__ == "__main__":
    sys.exit(main())
