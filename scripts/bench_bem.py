#!/usr/bin/env python
"""Benchmark of the BEM core against the issue's targets; prints one table per target.

    .venv/bin/python scripts/bench_bem.py            # everything (~2 min on 1 core)
    .venv/bin/python scripts/bench_bem.py --quick    # skip the large static layouts

1. Paper's growth case (G = 0.1, G1 = 100, gamma = 0.2, m = 1e-4, L = 50, t_end = 6, the
   default time grid) at the paper's markers (50/50/200/400, smallest spacing 1e-6):
   max over all steps of |u_y,max/exact − 1| and |slope(1e-2)/exact − 1|, wall time
   (solver creation + run, in process; best and median of ``--repeat`` runs).
2. Static at G = 1: u_y,max error against the exact Fourier solution for growing marker
   counts, until 1e-5 relative is met: with the paper's evenly spaced base, and with the base
   graded like the top (``base_min_spacing = 0.02``).
3. Recursion against the paper's history sum at 1000 (and 3000) steps of equal size: time
   of the marching (assembly excluded) and the largest difference of the answers.

Set OMP_NUM_THREADS=1 (as the Makefile does) for timings comparable to ``make``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bem_reference import solver as bem_solver  # noqa: E402
from bem_reference.solver import create  # noqa: E402
from exact.solver import FourierLayer  # noqa: E402
from ridge.config import load_config  # noqa: E402
from ridge.observables import surface_grid  # noqa: E402
from ridge.timegrid import TimeGrid  # noqa: E402

PAPER = ['solver="bem"', "material.G=0.1", "material.G1=100.0", "load.gamma=0.2", "load.m=1e-4",
         "geometry.L=50.0", "time.t_end=6.0"]


def run(overrides, x=None):
    cfg = load_config(None, PAPER + list(overrides))
    p = cfg.params
    if x is None:
        x = surface_grid(p.L, p.m, cfg.output.probes, cfg.output.points_per_decade)
    grid = None if cfg.case.value == "static" else TimeGrid.build(cfg.time, cfg.output.snapshots)
    bem_solver._system.cache_clear()  # time the assembly every time
    t0 = time.perf_counter()
    solver = create(cfg, x, grid)
    out = list(solver.run())
    wall = time.perf_counter() - t0
    return cfg, solver, out, wall


def growth(repeat: int):
    print("\n## 1. Paper's growth case at the paper's markers (50/50/200/400, d = 1e-6)")
    walls, result = [], None
    for _ in range(repeat):
        cfg, solver, out, wall = run(['case="growth"'])
        walls.append(wall)
        result = (cfg, solver, out)
    cfg, solver, out = result
    t = np.array([s for s, _ in out])
    prof0 = out[0][1]
    i0, i1 = prof0.at(0.0), prof0.at(1e-2)
    uy = np.array([p.uy[i0] for _, p in out])
    sl = np.array([p.slope[i1] for _, p in out])
    ex = FourierLayer(cfg.params).fields(cfg.case, t, np.array([0.0, 1e-2]))
    eu = np.abs(uy / ex["uy"][:, 0] - 1)
    es = np.abs(sl / ex["slope"][:, 1] - 1)
    info = solver.info
    print(f"| quantity | measured | target |\n|---|---|---|")
    print(f"| steps (time grid default), factorisations | {len(t) - 1}, {info['factorisations']} | |")
    print(f"| max_t uy_max rel. error vs exact | {eu.max():.2e} (at t = {t[eu.argmax()]:g}) | 1e-3 |")
    print(f"| max_t slope(1e-2) rel. error | {es.max():.2e} (at t = {t[es.argmax()]:g}) | 1e-3 |")
    print(f"| uy_max rel. error at 0+ / t = 6 | {eu[0]:.2e} / {eu[-1]:.2e} | |")
    print(f"| wall (create + run), best / median of {repeat} | {min(walls):.2f} s / "
          f"{statistics.median(walls):.2f} s | 2 s |")
    print(f"| of which assembly / factorisations / solves | {info['t_assembly_s']:.2f} / "
          f"{info['t_factor_s']:.2f} / {info['t_solve_s']:.2f} s | |")
    return eu.max(), es.max(), min(walls)


def static_counts(quick: bool):
    print("\n## 2. Static, G = 1: marker counts for 1e-5 relative in uy_max")
    even = [(50, 200, 400, 1e-6, 0.0), (50, 200, 400, 1e-5, 0.0), (50, 400, 800, 1e-5, 0.0),
            (50, 800, 1600, 1e-5, 0.0), (50, 900, 1800, 1e-5, 0.0)]
    graded = [(50, 200, 400, 1e-5, 0.02), (50, 200, 800, 1e-5, 0.02),
              (50, 200, 1600, 1e-5, 0.02), (50, 200, 1700, 1e-5, 0.02)]
    if quick:
        even, graded = even[:3], graded[:2]
    print("| ends | base | top | min_spacing | base_min_spacing | uy_max rel. error | "
          "slope(1e-2) rel. error | wall |")
    print("|---|---|---|---|---|---|---|---|")
    x = np.array([0.0, 1e-2])
    found = []
    for levels in (even, graded):
        for lvl in levels:
            e_u = _static_row(*lvl, x)
            if e_u <= 1e-5:
                found.append(lvl)
                break
    print(f"first layouts within 1e-5 (evenly spaced base; graded base): {found}")
    return found


def _static_row(ends, base, top, d, db, x):
    cfg, solver, out, wall = run(['case="static"', "material.G=1.0", f"bem.ends={ends}",
                                  f"bem.base={base}", f"bem.top={top}",
                                  f"bem.min_spacing={d}", f"bem.base_min_spacing={db}"], x)
    p = out[0][1]
    ex = FourierLayer(cfg.params).fields("static", np.array([math.inf]), x)
    e_u = abs(p.uy[0] / ex["uy"][0, 0] - 1)
    e_s = abs(p.slope[1] / ex["slope"][0, 1] - 1)
    print(f"| {ends} | {base} | {top} | {d:g} | {db:g} | {e_u:.2e} | {e_s:.2e} | {wall:.1f} s |")
    return e_u


def history_vs_recursion(steps_list=(1000, 3000), kernel_steps=(1000,)):
    """The recursion against both history sums at equal steps: ``history`` (vector sums, using
    the separation of the Zener kernel) and ``history-kernel`` (the kernel applied to every
    past increment at every step, as the paper's eq. 10 is written)."""
    print("\n## 3. Recursion against the history sums (paper's layout, equal steps dt = 1e-3)")
    print("| steps | method | march | of which the history sum | slower than recursion | max rel. diff |")
    print("|---|---|---|---|---|---|")
    rows = []
    for n in steps_list:
        res = {}
        methods = ("recursion", "history") + (("history-kernel",) if n in kernel_steps else ())
        for method in methods:
            cfg, solver, out, wall = run(['case="growth"', f'bem.method="{method}"',
                                          f"time.t_end={n * 1e-3:g}", "time.dt_first=1e-3",
                                          "time.dt_max=1e-3", f"time.steps_per_block={n}",
                                          "time.block_growth=1.0", "output.snapshots=[0.0]"],
                                         np.array([0.0, 1e-2, 1.0]))
            march = wall - solver.info["t_assembly_s"]
            res[method] = (np.array([[p.uy, p.slope] for _, p in out]), march,
                           solver.info["t_history_s"])
        a = res["recursion"][0]
        for method in methods:
            b = res[method][0]
            diff = np.abs(a - b).max() / np.abs(a).max()
            sp = res[method][1] / res["recursion"][1]
            print(f"| {n} | {method} | {res[method][1]:.2f} s | {res[method][2]:.2f} s | "
                  f"{sp:.1f}x | {diff:.1e} |")
            rows.append((n, method, sp, diff))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the large static layouts")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the timed growth run")
    args = ap.parse_args(argv)
    growth(args.repeat)
    static_counts(args.quick)
    history_vs_recursion((1000,) if args.quick else (1000, 3000))


if __name__ == "__main__":
    main()
