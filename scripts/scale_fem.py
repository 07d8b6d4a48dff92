#!/usr/bin/env python3
"""FEM at scale: a refined mesh of at least 1e6 DOFs, ``mpirun -n 1`` against ``-n 2``.

    .venv/bin/python scripts/scale_fem.py [--h-max 0.02] [--steps 12] [--out results/bench]

Solves the paper's growth case for its first ``--steps`` steps (the ``0⁺`` jump plus one block)
on a mesh refined everywhere, once serially and once on two ranks, checks the two histories
agree, and writes the wall times, the solver's own breakdown and the speed-up to
``results/bench/scale.json``. dolfinx's own MPI is the distributed engine (no other).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.runner.output import write_study_json  # noqa: E402

ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")


class RunFailed(RuntimeError):
    """A ``ridge run`` of the study exited non-zero: its own one-line error."""


def run(n: int, out: Path, sets: list[str]) -> tuple[float, dict]:
    ridge = str(Path(sys.executable).parent / "ridge")
    cmd = [ridge, "run", str(ROOT / "configs" / "growth.toml"), "--out", str(out), "--force",
           "--quiet", *sum((["--set", s] for s in sets), [])]
    if n > 1:
        cmd = [shutil.which("mpirun") or "mpirun", "-n", str(n), *cmd]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode:
        last = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
        if p.returncode < 0:
            last = f"killed by signal {-p.returncode} (9: the kernel's out-of-memory killer?)"
        raise RunFailed(f"mpirun -n {n}: ridge run exited {p.returncode}: {last}")
    return wall, json.loads((out / "summary.json").read_text())


def history(out: Path) -> np.ndarray:
    with open(out / "history.csv") as fh:
        rows = list(csv.reader(fh))
    return np.array(rows[1:], dtype=float)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h-max", type=float, default=0.02)
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"),
                    help="folder of scale.json (its runs go to OUT/scale-runs, removed after)")
    args = ap.parse_args(argv)
    dt_first = 1e-5
    t_end = dt_first * (args.steps - 1)
    # time.method = "step": the per-step cost under MPI is the stepping method's (auto: modal);
    # mesh.max_cells: the run's guard against an accidental huge mesh (1e5 cells) is this
    # study's point (3.4e5 cells at h_max = 0.02); fem.degree = 2: 1.5e6 DOFs (P3, the default
    # degree, gives 3.4e6 there, and its MUMPS factorisation took 24 GB on one rank: killed)
    sets = ['time.method="step"', "solver=fem", "fem.degree=2", f"mesh.h_max={args.h_max}",
            "mesh.rate=0.05", "mesh.max_cells=2000000", f"time.t_end={t_end}", "time.steps_per_block=32",
            "output.snapshots=[0.0]", "output.fields=false"]
    dest = Path(args.out)
    scratch = dest / "scale-runs"
    try:
        # build (and cache) the mesh once, outside the timings: the same stepped growth for
        # one step (a static run would mesh by the modal/static size law, another mesh, and
        # -n 1 would pay gmsh: 14 s of its 82 s, measured)
        run(1, scratch / "warm", sets + [f"time.t_end={dt_first}"])
        result = {"h_max": args.h_max, "steps": args.steps}
        for n in (1, 2):
            wall, summary = run(n, scratch / f"np{n}", sets)
            info = summary["solver_info"]
            result[f"np{n}"] = {"wall_s": wall, "dofs": info.get("dofs"),
                                "cells": info.get("cells"), "timings": info.get("timings")}
            print(f"scale: mpirun -n {n}: {wall:.1f} s, {info.get('dofs')} DOFs", flush=True)
        a, b = history(scratch / "np1"), history(scratch / "np2")
    except RunFailed as exc:
        print(f"scale_fem: {exc}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result["max_rel_difference_np1_np2"] = float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-30)))
    result["speedup"] = result["np1"]["wall_s"] / result["np2"]["wall_s"]
    dest.mkdir(parents=True, exist_ok=True)
    write_study_json(dest / "scale.json", result)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
