#!/usr/bin/env python
"""Measure the FEM solver's targets (issue 3) and print a table.

    .venv/bin/python scripts/bench_fem.py            # everything (~1 min)
    .venv/bin/python scripts/bench_fem.py --quick    # accuracy + timing of the paper case only
    .venv/bin/python scripts/bench_fem.py --set mesh.rate=0.15   # any config override

1. The paper's growth case (G = 0.1, G1 = 100, γ = 0.2, m = 1e-4, L = 50, t_end = 6) with
   default settings: relative error of u_y,max(t) and of the slope at x = 1e-2 against the exact
   Fourier solution at every step (target 1e-4), split into the space error (FEM against the
   exact modal solution marched with the same time recursion, ``[fourier] time = "recursion"``)
   and the time error (that recursion against the closed form).
2. Wall time of the growth run (target ≤ 3 s) and of a static solve (target ≤ 0.5 s), in this
   process with the form cache warm (best of ``--repeat``), split into setup / factorisations /
   back-substitutions; and the time per step inside a block against one back-substitution.
3. The finite length: observables for L = 50, 100, 200 (static, and growth at a few times)
   against L = 200 and the infinite layer.

Timings on a shared two-core machine are noisy; the table gives the best and the median.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from exact.options import FourierOptions  # noqa: E402
from exact.solver import FourierLayer  # noqa: E402
from ridge.config import load_config  # noqa: E402
from ridge.observables import Profile, observe, surface_grid  # noqa: E402
from ridge.timegrid import TimeGrid  # noqa: E402


def build(overrides):
    cfg = load_config(None, ['solver="fem"'] + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, cfg.output.points_per_decade, cfg.x_lo)
    grid = None if cfg.case.value == "static" else TimeGrid.build(cfg.time, cfg.output.snapshots)
    return cfg, x, grid


def run(overrides):
    from fem.solver import create

    cfg, x, grid = build(overrides)
    t0 = time.perf_counter()
    solver = create(cfg, x, grid)
    hist = list(solver.run())
    wall = time.perf_counter() - t0
    return cfg, x, grid, hist, solver, wall


def at0_and_probe(hist):
    uy = np.array([pr.uy[pr.at(0.0)] for _, pr in hist])
    sl = np.array([pr.slope[pr.at(0.01)] for _, pr in hist])
    return uy, sl


def accuracy(overrides):
    cfg, x, grid, hist, solver, wall = run(overrides)
    times = np.array([t for t, _ in hist])
    pts = np.array([0.0, 0.01])
    exact = FourierLayer(cfg.params).fields(cfg.case, times, pts)
    marched = FourierLayer(cfg.params, FourierOptions(time="recursion"),
                           order=cfg.time.order).fields(cfg.case, times, pts, grid)
    uy, sl = at0_and_probe(hist)
    rows = {}
    for name, fem_v, col in (("uy_max", uy, 0), ("slope(1e-2)", sl, 1)):
        total = np.abs(fem_v / exact["uy" if col == 0 else "slope"][:, col] - 1)
        space = np.abs(fem_v / marched["uy" if col == 0 else "slope"][:, col] - 1)
        tim = np.abs(marched["uy" if col == 0 else "slope"][:, col]
                     / exact["uy" if col == 0 else "slope"][:, col] - 1)
        rows[name] = (total, space, tim)
    return cfg, times, rows, solver, wall


def fmt_row(cols, widths):
    return "  ".join(str(c).ljust(w) for c, w in zip(cols, widths))


def section_accuracy(overrides):
    cfg, times, rows, solver, wall = accuracy(overrides)
    info = solver.info
    print(f"\n## 1. Paper growth case, default settings: {info['cells']} cells, {info['dofs']} DOFs, "
          f"min angle {info['min_angle_deg']:.1f}°, {len(times) - 1} steps, "
          f"{info['factorisations']} factorisations")
    w = (14, 12, 10, 12, 12, 8)
    print(fmt_row(["quantity", "max total", "at t", "max space", "max time", "target"], w))
    ok = True
    for name, (total, space, tim) in rows.items():
        i = int(np.argmax(total))
        print(fmt_row([name, f"{total.max():.2e}", f"{times[i]:.3g}", f"{space.max():.2e}",
                       f"{tim.max():.2e}", "1e-4"], w))
        ok &= total.max() <= 1e-4
    print("   at selected times (total relative error uy_max / slope):")
    for t in (0.0, 1e-3, 1e-2, 0.1, 1.0, 6.0):
        i = int(np.argmin(np.abs(times - t)))
        print(f"     t = {times[i]:<8.4g} {rows['uy_max'][0][i]:.2e} / {rows['slope(1e-2)'][0][i]:.2e}")
    print(f"   accuracy targets met: {ok}")
    return ok


def section_timing(overrides, repeat):
    from fem.solver import create  # noqa: F401  (imports and JIT cache warm before timing)

    print(f"\n## 2. Wall time in-process, form cache warm (best / median of {repeat})")
    results = {}
    for label, extra in (("growth t_end=6", []), ("static", ['case="static"'])):
        walls, solvers = [], []
        for _ in range(repeat):
            *_, solver, wall = run(list(overrides) + extra)
            walls.append(wall)
            solvers.append(solver)
        best = solvers[int(np.argmin(walls))]
        T = best.info["timings"]
        results[label] = (min(walls), statistics.median(walls), T, best.info)
    w = (16, 8, 8, 8, 22, 22, 8)
    print(fmt_row(["run", "best s", "median", "setup", "factorise (n, each)",
                   "back-subst (n, each)", "target"], w))
    for label, (best, med, T, info) in results.items():
        nf, ns = info["factorisations"], info["solves"]
        target = "3 s" if "growth" in label else "0.5 s"
        ns -= info.get("iterated_steps", 0)
        print(fmt_row([label, f"{best:.2f}", f"{med:.2f}", f"{T['setup']:.2f}",
                       f"{T['factorise']:.2f} ({nf}, {1e3 * T['factorise'] / nf:.1f} ms)",
                       f"{T['solve']:.2f} ({ns}, {1e3 * T['solve'] / ns:.2f} ms)", target], w))
    _, _, T, info = results["growth t_end=6"]
    # steps inside a block: everything but the factorisations and the iterated block starts
    n_iter = info.get("iterated_steps", 0)
    per_step = (T["run"] - T["factorise"] - T.get("solve_iterated", 0.0)) / (info["solves"] - n_iter)
    back = T["solve"] / (info["solves"] - n_iter)
    if n_iter:
        print(f"   block starts iterated on the block factorisation: {n_iter} steps, "
              f"{info['iterated_back_substitutions']} back-substitutions, "
              f"{T['solve_iterated']:.2f} s")
    print(f"   per step inside a block: {1e3 * per_step:.2f} ms = {per_step / back:.2f} x one "
          f"back-substitution ({1e3 * back:.2f} ms; sampling {1e3 * T['sample'] / info['solves']:.2f} ms)")
    print("   (in-process: dolfinx/ufl/petsc4py already imported; `ridge run` below pays them)")


def section_cli(overrides, repeat):
    """The whole `ridge run` command: process start, imports, mesh from cache, run, outputs."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    ridge = root / ".venv" / "bin" / "ridge"
    if not ridge.exists():
        return
    print(f"\n## 2b. `ridge run` wall, whole process (best / median of {repeat})")
    for label, args in (("configs/growth.toml (8 snapshots, fields)", ["configs/growth.toml"]),
                        ("configs/fem_growth.toml (5 snapshots)", ["configs/fem_growth.toml"]),
                        ("configs/fem_static.toml", ["configs/fem_static.toml"])):
        walls = []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as out:
                cmd = [str(ridge), "run", *args, "--set", 'solver="fem"', "--out", out, "--force"]
                for o in overrides:
                    cmd += ["--set", o]
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True)
                walls.append(time.perf_counter() - t0)
                if proc.returncode != 0:
                    print(f"   {label}: failed: {proc.stderr.strip().splitlines()[-1:]}")
                    break
        print(f"   {label:<44} {min(walls):.2f} s / {statistics.median(walls):.2f} s")


def section_length(overrides):
    print("\n## 3. The finite length L (clamped ends): relative difference to L = 200 "
          "(and to the infinite layer)")
    Ls = (50.0, 100.0, 200.0)
    probes = "output.probes=[0.01, 1.0]"
    keys = ("uy_max", "uy_min", "x_min", "ux_max", "x_max", "slope_at_0.01", "slope_at_1")
    static, growth = {}, {}
    for L in Ls:
        common = list(overrides) + [f"geometry.L={L}", probes]
        cfg, x, _, hist, *_ = run(common + ['case="static"'])
        static[L] = (observe(hist[0][1], cfg.output.probes), cfg, x)
        cfg, x, _, hist, *_ = run(common + ["output.snapshots=[0.0, 0.1, 1.0, 6.0]"])
        growth[L] = {t: observe(pr, cfg.output.probes) for t, pr in hist
                     if t in (0.0, 0.1, 1.0, 6.0)}
    obs_200, cfg, x = static[200.0]
    ex = FourierLayer(cfg.params).fields(cfg.case, [math.inf], x)
    inf_obs = observe(Profile(x, ex["ux"][0], ex["uy"][0], ex["slope"][0], ex["dux"][0]),
                      cfg.output.probes)
    w = (14, 13, 13, 13, 13)
    print(fmt_row(["static", "L=50 vs 200", "L=100 vs 200", "L=200", "L=200 vs inf"], w))
    for k in keys:
        v200 = obs_200[k]
        print(fmt_row([k, f"{static[50.0][0][k] / v200 - 1:+.1e}",
                       f"{static[100.0][0][k] / v200 - 1:+.1e}", f"{v200:.6g}",
                       f"{v200 / inf_obs[k] - 1:+.1e}"], w))
    print(fmt_row(["growth", "L=50 vs 200", "L=100 vs 200", "L=200", ""], w))
    for t in (0.0, 0.1, 1.0, 6.0):
        for k in ("uy_max", "slope_at_0.01", "slope_at_1"):
            v200 = growth[200.0][t][k]
            print(fmt_row([f"{k} t={t:g}", f"{growth[50.0][t][k] / v200 - 1:+.1e}",
                           f"{growth[100.0][t][k] / v200 - 1:+.1e}", f"{v200:.6g}", ""], w))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="sections 1 and 2 only")
    ap.add_argument("--repeat", type=int, default=3, help="timing repetitions (default 3)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override, e.g. mesh.rate=0.15")
    args = ap.parse_args(argv)
    print(f"# FEM benchmark ({time.strftime('%Y-%m-%d %H:%M:%S')}, load average "
          f"{os.getloadavg()[0]:.2f}, {os.cpu_count()} cores)  overrides: {args.set or 'none'}")
    ok = section_accuracy(args.set)
    section_timing(args.set, args.repeat)
    section_cli(args.set, args.repeat)
    if not args.quick:
        section_length(args.set)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
