#!/usr/bin/env python
"""Where a Dask study's time goes beside its runs (issue 31); writes ``results/dask/NAME.json``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask_overhead.py                # NAME overhead
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask_overhead.py --set mesh.rate=0.05 --name overhead_heavier

The run is ``scripts/bench_dask.py``'s heavy one (the paper's FEM growth case to t = 6, fields
off, ``mesh.rate=0.1``; ``--set KEY=VALUE`` changes it), through ``ridge.run``. Three probes:

1. ``cluster``: the fixed cost of a study's embedded cluster, each in a fresh process:
   importing ``distributed``; starting ``Executor(2)``'s ``LocalCluster``; both workers
   importing DOLFINx and the FEM (what their first run pays; a serial study pays it once too);
   closing it.
2. ``thread``: the run in a ``threading.Thread`` against the same run in the main thread,
   alternating (a Dask worker runs every task in such a thread), in a process without and one
   with ``MALLOC_ARENA_MAX=1`` (the embedded cluster's setting, ``ridge.runner.executor``):
   the median of each and their ratio.
3. ``contention``: the run pinned to core 0 alone, then with the same run looping on core 1
   (``taskset``; Linux), alternating: what two runs side by side cost each other on this
   machine, with no Dask at all.

Wall times on a shared machine drift by ±20 % between minutes: each probe alternates its two
sides and reports the medians and every sample.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "dask"


def raw_config(sets: list[str]) -> dict:
    raw = {"case": "growth", "solver": "fem", "time": {"t_end": 6.0},
           "output": {"fields": False, "snapshots": [0.0, 6.0]}, "mesh": {"rate": 0.1}}
    for s in sets:
        key, value = s.split("=", 1)
        section, name = key.split(".")
        raw.setdefault(section, {})[name] = json.loads(value)
    return raw


def timed_run(raw: dict) -> float:
    import warnings

    import ridge
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    ridge.run(raw)
    return time.perf_counter() - t0


def child(mode: str, raw: dict, n: int) -> dict:
    """In a fresh process: ``thread`` (main against a thread, alternating) or ``loop`` (run
    until killed: the competitor)."""
    timed_run(raw)   # the forms, the mesh cache, the imports
    if mode == "loop":
        while True:
            timed_run(raw)
    out = {"main": [], "thread": []}
    for _ in range(n):
        out["main"].append(timed_run(raw))
        box = []
        t = threading.Thread(target=lambda: box.append(timed_run(raw)))
        t.start()
        t.join()
        out["thread"].append(box[0])
    return out


def cluster_probe() -> dict:
    code = ("import time, json\nt0 = time.perf_counter()\nimport distributed\nt1 = time.perf_counter()\n"
            "from ridge.runner.executor import Executor\n"
            "def imp(i):\n    import dolfinx, ridge.fem.solver\n    return i\n"
            "if __name__ == '__main__':\n"
            "    ex = Executor(2)\n    t2 = time.perf_counter()\n    client, cluster = ex._client()\n"
            "    t3 = time.perf_counter()\n    client.gather(client.map(imp, range(2), pure=False))\n"
            "    t4 = time.perf_counter()\n    client.close(); cluster.close()\n    t5 = time.perf_counter()\n"
            "    print(json.dumps({'import_distributed_s': t1 - t0, 'cluster_start_s': t3 - t2,"
            " 'workers_import_dolfinx_s': t4 - t3, 'cluster_close_s': t5 - t4}))\n")
    with tempfile.TemporaryDirectory(prefix="ridge-cluster-probe-") as tmp:
        script = Path(tmp) / "probe.py"
        script.write_text(code)
        rows = []
        for _ in range(3):
            out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                                 check=True, cwd=ROOT).stdout
            rows.append(json.loads(out.strip().splitlines()[-1]))
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]} | {"samples": rows}


def thread_probe(sets: list[str], n: int) -> dict:
    out = {}
    base = {k: v for k, v in os.environ.items() if k != "MALLOC_ARENA_MAX"}
    for label, extra in (("default", {}), ("MALLOC_ARENA_MAX=1", {"MALLOC_ARENA_MAX": "1"})):
        cmd = ["taskset", "-c", "0", sys.executable, __file__, "--child", "thread", "--n", str(n),
               *sum((["--set", s] for s in sets), [])]
        res = json.loads(subprocess.run(cmd, env={**base, **extra}, capture_output=True,
                                        text=True, check=True).stdout.strip().splitlines()[-1])
        med = {k: statistics.median(v) for k, v in res.items()}
        out[label] = {"samples": res, "median_main_s": med["main"],
                      "median_thread_s": med["thread"],
                      "thread_over_main": med["thread"] / med["main"]}
        print("thread", label, out[label]["thread_over_main"], flush=True)
    return out


def contention_probe(raw: dict, sets: list[str], reps: int, n: int) -> dict:
    alone, paired = [], []
    for _ in range(reps):
        for _ in range(n):
            alone.append(timed_run(raw))
        cmd = ["taskset", "-c", "1", sys.executable, __file__, "--child", "loop",
               *sum((["--set", s] for s in sets), [])]
        comp = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(2 * statistics.median(alone))   # its warm-up run, then it loops
            for _ in range(n):
                paired.append(timed_run(raw))
        finally:
            comp.kill()
            comp.wait()
        print("contention", alone[-n:], paired[-n:], flush=True)
    return {"alone_s": alone, "paired_s": paired, "median_alone_s": statistics.median(alone),
            "median_paired_s": statistics.median(paired),
            "paired_over_alone": statistics.median(paired) / statistics.median(alone)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--name", default="overhead")
    ap.add_argument("--n", type=int, default=4, help="runs on each side of a probe")
    ap.add_argument("--child", choices=("thread", "loop"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    raw = raw_config(args.set)
    if args.child:
        print(json.dumps(child(args.child, raw, args.n)))
        return 0
    from ridge.runner.output import write_study_json

    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    timed_run(raw)   # the mesh cache for every probe
    result = {"run": raw, "cluster": cluster_probe()}
    print("cluster", {k: v for k, v in result["cluster"].items() if k != "samples"}, flush=True)
    result["thread"] = thread_probe(args.set, args.n)
    os.sched_setaffinity(0, {0})   # the contention probe's measured side: core 0
    result["contention"] = contention_probe(raw, args.set, 2, max(2, args.n // 2))
    result.update(wall_s=time.perf_counter() - t0, cpus=os.cpu_count(),
                  command="OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_dask_overhead.py "
                          + " ".join(argv if argv is not None else sys.argv[1:]))
    write_study_json(OUT / f"{args.name}.json", result)
    print(json.dumps({k: result[k] for k in ("thread", "contention")}, indent=1)[:2000])
    return 0


if __name__ == "__main__":
    sys.exit(main())
