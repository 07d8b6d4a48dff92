#!/usr/bin/env python
"""Issue 31's benchmark: a sweep of FEM growth runs serially and on a local Dask cluster;
writes ``results/dask/bench.json`` and ``results/dask/memory.csv``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask.py              # 8 runs to t = 6, --workers 2
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask.py --points 4 --t-end 0.5 --repeats 1
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask.py --set mesh.rate=0.1 --name heavy

The sweep: ``configs/fem_growth.toml`` (the paper's growth case, the default P3 mesh) to
``--t-end`` with ``[sweep] load.gamma`` over ``--points`` values (one mesh for all: the mesh cache
is warmed by one static run first, so neither timing pays for gmsh). Timed end to end as a user
runs it: ``ridge run … --quiet`` against ``ridge run … --quiet --workers 2``, each a fresh
process (its imports, and the parallel one the start and stop of its cluster, included),
serial and parallel alternating ``--repeats`` times (a shared machine's load drifts), and after
each pair the same sweep split by hand (``by_hand_s``): ``--workers`` serial ``ridge run``
processes started at once, each on its share of the points — the speed-up the host allows a
process per core, with no scheduler at all (:func:`by_hand`).
Reported: the wall times, the speed-up of the medians (issue 31's target: >= 1.7x on 2
workers on this 2-core machine; ``by_hand_speedup_of_medians`` beside it), whether every
``history.csv`` is byte-identical between the three, the memory of each worker process after each of its runs (one more parallel sweep
through :class:`ridge.runner.executor.Executor`, which returns it): the C heap still allocated
(``heap_mb``, glibc's ``mallinfo2``: flat means the FEM frees what it allocates) and the
resident size (``rss_mb``: the embedded cluster's workers, in one glibc arena, keep the heap a
run freed for the next, so it rises to the largest run's high-water mark and stays there) — and
the load average before and after (``os.getloadavg``).

What the target can be on this sweep (``amdahl``, from each serial sweep's own runs,
:func:`bound`): every worker process pays once what the serial process pays once — its start
and its first run's imports (``fixed_s``) — so even perfect workers, with no scheduling cost
and no contention, take ``fixed_s + 4 run_s`` for 8 runs on 2; ``first_run_start_s`` says
when the first run began in each (the parallel one waits for its cluster).

The fixed cost of a process cluster (importing ``distributed``, starting the scheduler and two
worker processes, each importing DOLFINx on its first run, and closing them;
``scripts/bench_dask_overhead.py`` measures each) is a large part of a sweep whose runs take
1.5 s each, as the paper's growth case does: ``--set KEY=VALUE`` (any run key, repeatable)
makes every run heavier (``mesh.rate=0.1``: a finer far field, about 4 s a run) and ``--name``
writes ``results/dask/NAME.json`` and ``NAME_memory.csv`` beside the default ``bench``, so the
speed-up is measured on both sides of that cost.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from ridge.problem.parameters import Case  # noqa: E402
from ridge.runner.config import load_config  # noqa: E402
from ridge.runner.driver import run_single, sweep_points  # noqa: E402
from ridge.runner.executor import Executor, Task  # noqa: E402
from ridge.runner.output import atomic_write_text, write_study_json  # noqa: E402

OUT = ROOT / "results" / "dask"


def sweep_gammas(points: int) -> list[float]:
    return [round(0.1 + 0.05 * i, 4) for i in range(points)]


def sweep_sets(gammas: list[float], t_end: float, extra: list[str] = ()) -> list[str]:
    return [f"time.t_end={t_end!r}", f"output.snapshots=[0.0, {t_end!r}]", "output.fields=false",
            *extra, f"sweep.gamma={gammas!r}"]


def ridge_run(sets: list[str], folder: Path, workers: int) -> list[str]:
    """The ``ridge run`` command of the sweep into ``folder``."""
    cmd = [str(Path(sys.executable).parent / "ridge"), "run",
           str(ROOT / "configs" / "fem_growth.toml"), "--out", str(folder), "--quiet",
           "--workers", str(workers)]
    for s in sets:
        cmd += ["--set", s]
    return cmd


def cli_sweep(sets: list[str], folder: Path, workers: int) -> tuple[float, dict]:
    """Wall seconds of ``ridge run`` of the sweep into ``folder``, a fresh process, and when its
    runs ran (:func:`timeline`)."""
    t0, wall0 = time.perf_counter(), time.time()
    subprocess.run(ridge_run(sets, folder, workers), check=True)
    return time.perf_counter() - t0, timeline(folder, wall0)


def by_hand(parts: list[list[str]], folders: list[Path]) -> float:
    """Wall seconds of the sweep split by hand: one serial ``ridge run`` process per part of its
    points, all started at once (what a user without a scheduler does in two terminals). The
    workers pay what Dask's do — each its own start, imports and first run, and the machine's
    contention between them — but nothing for scheduling: the speed-up of this split is what
    the host allows, against which the cluster's is read."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(ridge_run(sets, folder, 1)) for sets, folder in zip(parts, folders)]
    if any(p.wait() for p in procs):
        raise SystemExit("bench_dask: a by-hand part failed")
    return time.perf_counter() - t0


def timeline(folder: Path, wall0: float) -> dict:
    """When the sweep's first run started (``first_start_s``, after the command was launched
    at ``wall0``) and each run's own wall time (``summary.json``'s ``wall_seconds``, its
    solver's setup included; the first run of a process also imports DOLFINx and MPI)."""
    runs = []
    for p in sorted(folder.iterdir()):
        if p.is_dir():
            summary = p / "summary.json"
            wall = json.loads(summary.read_text())["wall_seconds"]
            runs.append((summary.stat().st_mtime - wall - wall0, wall))
    runs.sort()
    return {"first_start_s": runs[0][0], "run_walls_s": [w for _, w in runs]}


def bound(total_s: float, walls: list[float], workers: int) -> dict:
    """What ``workers`` perfect workers could do with a serial sweep of ``total_s`` whose runs
    took ``walls`` (in order): the steady run ``run_s`` (the median of the runs after the
    first), the rest of the serial time fixed (``fixed_s``: the command's start, the first
    run's imports, the table), paid once by every worker process as by the one serial process;
    the best parallel time ``fixed_s + ceil(runs / workers) * run_s`` (no scheduling cost, no
    contention between the workers), and ``speedup``, the serial time over it (Amdahl)."""
    run_s = statistics.median(walls[1:]) if len(walls) > 1 else walls[0]
    fixed_s = total_s - len(walls) * run_s
    best_s = fixed_s + -(-len(walls) // workers) * run_s
    return {"run_s": run_s, "fixed_s": fixed_s, "best_parallel_s": best_s,
            "speedup": total_s / best_s}


def histories(folder: Path) -> dict[str, bytes]:
    return {p.name: (p / "history.csv").read_bytes() for p in sorted(folder.iterdir())
            if p.is_dir()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--t-end", type=float, default=6.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a run key for every run of the sweep (repeatable)")
    ap.add_argument("--name", default="bench", help="the result files' stem (default bench)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    gammas = sweep_gammas(args.points)
    sets = sweep_sets(gammas, args.t_end, args.set)
    parts = [sweep_sets(gammas[w::args.workers], args.t_end, args.set) for w in range(args.workers)]
    config = load_config(ROOT / "configs" / "fem_growth.toml", sets)
    load0 = os.getloadavg()
    serial_s, parallel_s, hand_s, identical = [], [], [], []
    serial_lines, parallel_lines, bounds = [], [], []
    with tempfile.TemporaryDirectory(prefix="ridge-bench-dask-") as tmp:
        tmp = Path(tmp)
        static = sweep_points(config)[0][2].replace(case=Case.STATIC)
        run_single(static, tmp / "warm", progress=False)  # the mesh cache, for every sweep
        for r in range(args.repeats):
            t, line = cli_sweep(sets, tmp / f"serial{r}", 1)
            serial_s.append(t)
            serial_lines.append(line)
            bounds.append(bound(t, line["run_walls_s"], args.workers))
            t, line = cli_sweep(sets, tmp / f"parallel{r}", args.workers)
            parallel_s.append(t)
            parallel_lines.append(line)
            hands = [tmp / f"hand{r}-{w}" for w in range(args.workers)]
            hand_s.append(by_hand(parts, hands))
            a, b = histories(tmp / f"serial{r}"), histories(tmp / f"parallel{r}")
            c = {k: v for h in hands for k, v in histories(h).items()}
            identical.append(len(a) == args.points and a == b == c)
            print(f"repeat {r}: serial {serial_s[-1]:.1f} s, --workers {args.workers} "
                  f"{parallel_s[-1]:.1f} s, by hand {hand_s[-1]:.1f} s, histories identical: "
                  f"{identical[-1]}", flush=True)
        t0 = time.perf_counter()
        with Executor(args.workers).session():  # the fixed cost: a cluster started and stopped
            t1 = time.perf_counter()
        cluster_s = {"start": t1 - t0, "stop": time.perf_counter() - t1}
        tasks = [Task(name, cfg, tmp / "memory" / name) for name, _, cfg in sweep_points(config)]
        parallel = Executor(args.workers).map(tasks, desc="memory", progress=False)
    load1 = os.getloadavg()
    by_worker: dict[int, list[float]] = {}
    heap_by_worker: dict[int, list[float]] = {}
    rows = ["point,pid,rss_mb,heap_mb,wall_s"]
    for o in parallel:
        rows.append(f"{o.name},{o.worker.get('pid')},{o.worker.get('rss_mb', 0):.1f},"
                    f"{o.worker.get('heap_mb', float('nan')):.1f},"
                    f"{(o.summary or {}).get('wall_seconds', float('nan')):.3f}")
        by_worker.setdefault(o.worker.get("pid"), []).append(o.worker.get("rss_mb", 0.0))
        heap_by_worker.setdefault(o.worker.get("pid"), []).append(
            o.worker.get("heap_mb", float("nan")))

    def growth(per_worker):
        return {str(k): ((v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else None)
                for k, v in per_worker.items()}

    speedup = statistics.median(serial_s) / statistics.median(parallel_s)
    result = {
        "sweep": {"config": "configs/fem_growth.toml", "t_end": args.t_end, "points": args.points,
                  "vary": "load.gamma", "set": args.set, "steps": [(o.summary or {}).get("steps") for o in parallel]},
        "workers": args.workers, "repeats": args.repeats,
        "serial_s": serial_s, "parallel_s": parallel_s, "speedup_of_medians": speedup,
        "by_hand_s": hand_s,
        "by_hand_speedup_of_medians": statistics.median(serial_s) / statistics.median(hand_s),
        "target_speedup": 1.7, "cluster_seconds": cluster_s,
        "first_run_start_s": {"serial": statistics.median(x["first_start_s"] for x in serial_lines),
                              "parallel": statistics.median(x["first_start_s"]
                                                            for x in parallel_lines)},
        "amdahl": {"repeats": bounds,
                   "median_speedup": statistics.median(b["speedup"] for b in bounds)},
        "median_run_wall_s": statistics.median((o.summary or {}).get("wall_seconds", 0.0)
                                               for o in parallel),
        "statuses": sorted({o.status for o in parallel}),
        "history_identical": all(identical),
        "rss_mb_by_worker": {str(k): v for k, v in by_worker.items()},
        "rss_growth_mb_per_run": growth(by_worker),
        "heap_mb_by_worker": {str(k): v for k, v in heap_by_worker.items()},
        "heap_growth_mb_per_run": growth(heap_by_worker),
        "loadavg_before": load0, "loadavg_after": load1, "cpus": os.cpu_count(),
        "command": "OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask.py "
                   + " ".join(argv if argv is not None else sys.argv[1:]),
    }
    out.mkdir(parents=True, exist_ok=True)
    memory = "memory.csv" if args.name == "bench" else f"{args.name}_memory.csv"
    write_study_json(out / f"{args.name}.json", result)
    atomic_write_text(out / memory, "\n".join(rows) + "\n")
    print(json.dumps({k: result[k] for k in ("serial_s", "parallel_s", "speedup_of_medians",
                                             "by_hand_s", "by_hand_speedup_of_medians",
                                             "first_run_start_s", "amdahl",
                                             "cluster_seconds", "median_run_wall_s",
                                             "history_identical", "statuses",
                                             "rss_growth_mb_per_run",
                                             "heap_growth_mb_per_run", "loadavg_before",
                                             "loadavg_after")}, indent=1))
    return 0 if result["history_identical"] and result["statuses"] == ["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
