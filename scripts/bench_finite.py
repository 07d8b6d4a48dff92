#!/usr/bin/env python
"""Measure the finite-strain FEM's targets (issue 16); write ``results/finite/``.

    .venv/bin/python scripts/bench_finite.py                  # everything
    .venv/bin/python scripts/bench_finite.py --only small     # one part: small | time | tip |
                                                              # prestretch | growth | dead

1. ``small``: the small-load coefficient ``c`` of ``(u_f − u_l)/u_l ≈ c γ`` at the tip
   (``u_y(0)``), finite against the linear FEM on the same mesh and element (the finite
   solver's, written out for both: :func:`same_mesh`), where ``γ²/(8 G m) ≪ 1``;
   at ``G = 1, m = 1e-2`` (test mesh) and the paper's ``G = 0.1, m = 1e-4`` (default mesh).
   (The growth history's coefficient: part 5.)
2. ``time``: wall time of one static finite-strain solve at the default mesh (in process,
   form cache warm, median of ``--repeat``), with its load steps and Newton iterations.
3. ``tip``: ``tip_alpha`` against the vector Neumann angle ``asin(γ/2)``: the Gaussian load
   (deformed) as ``m → 0`` (``h_min = m/5``), and the point load (``[finite] load = "point"``,
   the ``m = 0`` problem) as ``h_min → 0``, with its corner angle (one-sided slopes at the
   tip vertex); de Pascalis et al.'s case ``G = 2.7, γ = 1.33`` and ``G = 1`` with
   ``γ = 0.2, 0.6, 1.0``.

Outputs: ``results/finite/bench.json`` (everything), ``tip_alpha.csv`` (the sequences),
``small_load.csv``, ``tip_alpha.png``, ``prestretch.csv``. Timings on a shared two-core machine
are noisy.

4. ``prestretch``: ``tip_alpha`` at ``λ = 1, 1.5, 2`` (``G = 1, γ = 0.6``): the Gaussian load at
   m = 0.03, 0.01 and the point load at ``h_min = 1e-2, 1e-3, 1e-4``, with the apparent angle at
   ``|x| = 0.01``. Masurel et al. (PRL 122, 248004 (2019)) is not compared: their formula is not
   in the searchable corpora and is not typed from memory.
5. ``growth``: the finite Zener's small-load coefficient against the linear FEM's history
   (``small_load_growth.csv``) and the paper's growth case in finite strain (wall time; point
   and Gaussian load).
6. ``dead``: issue 23's dead load (``[finite] load = "reference"``, ``γ = 0.2, m = 1e-2``,
   ``L = 50``) at ``G = 1, 0.3, 0.1, 0.03`` on the fine tip mesh ``h_min = 2e-5``, where the
   residual's round-off floor lies above ``atol``: the load reached, load steps, Newton
   iterations, the steps ended by the correction test (``[finite] step_tolerance``), ``u_y(0)``
   (``dead_load.csv``).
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
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ridge.runner.config import load_config  # noqa: E402
from ridge.problem.observables import surface_grid  # noqa: E402
from ridge.runner.output import CsvStream, save_figure, write_study_json  # noqa: E402
from ridge.runner.solvers import SolverError  # noqa: E402

OUT = ROOT / "results" / "finite"
FINITE = 'fem.kinematics="finite"'


def solve(overrides):
    from ridge.fem.factory import create

    cfg = load_config(None, ['solver="fem"', 'case="static"'] + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    t0 = time.perf_counter()
    solver = create(cfg, x, None)
    try:
        (_, prof), = list(solver.run())
        err = None
    except SolverError as exc:
        prof, err = None, str(exc)
    return prof, solver, time.perf_counter() - t0, err


def small_load(results):
    rows = []
    cases = {"G=1,m=1e-2 (test mesh)": ["G=1", "m=1e-2", "mesh.h_min=2e-3", "mesh.rate=0.4"],
             "G=0.1,m=1e-4 (default mesh)": ["G=0.1", "m=1e-4"]}
    out = {}
    for name, base in cases.items():
        base = same_mesh(base)
        gammas = [1e-3, 2e-3, 4e-3, 8e-3]
        rel = []
        for g in gammas:
            lin, *_ = solve(base + [f"gamma={g}"])
            fin, s, wall, err = solve(base + [FINITE, f"gamma={g}"])
            i = lin.at(0.0)
            r = (fin.uy[i] - lin.uy[i]) / lin.uy[i]
            rel.append(r)
            rows.append({"case": name, "gamma": g, "rel_diff_uy0": r, "coefficient": r / g})
            print(f"small  {name:28s} γ = {g:g}: (u_f − u_l)/u_l = {r:.4e}  (/γ = {r / g:.4f})")
        lg, lr = np.log(gammas), np.log(np.abs(rel))
        order = float(np.polyfit(lg, lr, 1)[0])
        # coefficient: the γ → 0 limit of r/γ, linear extrapolation of r/γ in γ
        coef = np.polyfit(gammas, np.array(rel) / np.array(gammas), 1)
        out[name] = {"gammas": gammas, "rel_diff": rel, "observed_order": order,
                     "coefficient": float(coef[1]), "coefficient_slope": float(coef[0])}
        print(f"small  {name}: order {order:.3f}, coefficient c = {coef[1]:.4f}")
    results["small_load"] = {"static": out, "growth": "see results['growth']['small_load']"}
    table = CsvStream(OUT / "small_load.csv", ["case", "gamma", "rel_diff_uy0", "coefficient"])
    table.write_many(rows)
    table.close()


def timing(results, repeat):
    # default mesh (h_min = 2e-5 = m/5); γ²/(8Gm) = 3.1: a strained tip within reach
    base = ["G=1", "gamma=0.05", "m=1e-4", FINITE]
    solve(base)  # warm the form cache
    walls, info = [], None
    for _ in range(repeat):
        _, s, wall, err = solve(base)
        walls.append(wall)
        info = s.info
    results["timing"] = {"config": base, "walls": walls, "median": statistics.median(walls),
                         "dofs": info["dofs"], "cells": info["cells"],
                         "load_steps": len(info["continuation"]["steps"]),
                         "newton_iterations": info["continuation"].get("newton_iterations"),
                         "failed_attempts": info["continuation"]["failed_attempts"],
                         "timings": info["timings"], "error": err}
    print(f"time   static finite solve at the default mesh ({info['dofs']} DOFs): median "
          f"{statistics.median(walls):.2f} s of {walls}")


SERIES = {"G=2.7,gamma=1.33 (de Pascalis)": ("2.7", "1.33"),
          "G=1,gamma=0.2": ("1", "0.2"), "G=1,gamma=0.6": ("1", "0.6"),
          "G=1,gamma=1.0": ("1", "1.0")}


def tip_sequences(results, ms, hs, only=None):
    """Two limits: the Gaussian (deformed) load as ``m → 0`` with ``h_min = m/5``, and the point
    load (the ``m = 0`` problem) as ``h_min → 0``."""
    series = dict(SERIES)
    rows, out = [], {}
    if only:
        series = {k: v for k, v in series.items() if any(o in k for o in only)}
    runs = [("gaussian", m, [f"m={m:g}", f"mesh.h_min={m / 5:g}"]) for m in ms] + \
        [("point", h, ['finite.load="point"', f"mesh.h_min={h:g}"]) for h in hs]
    for name, (G, g) in series.items():
        seq = []
        for load, size, extra in runs:
            if load == "point" and size < 1e-4 and "Pascalis" not in name:
                continue  # the finest point-load level only for de Pascalis's case
            # a failing continuation stops at an increment of 1e-2 γ (not 1e-4): minutes saved
            prof, s, wall, err = solve([FINITE, f"G={G}", f"gamma={g}", *extra,
                                        "finite.min_step=1e-2", "finite.max_iterations=15"])
            tip = s.info.get("tip") or s.info.get("at_failure")
            neumann = math.degrees(math.asin(float(g) / 2))
            row = {"series": name, "load": load, "m": size if load == "gaussian" else math.nan,
                   "h_min": size / 5 if load == "gaussian" else size,
                   "status": "ok" if err is None else "failed",
                   "tip_alpha": tip.get("tip_alpha", math.nan),
                   "tip_alpha_raw": tip.get("tip_alpha_raw", math.nan),
                   "tip_alpha_corner": tip.get("tip_alpha_corner", math.nan),
                   "neumann_alpha": neumann,
                   "linear_alpha": math.degrees(math.atan(float(g) / 2)),
                   "rel_to_neumann": tip.get("tip_alpha", math.nan) / neumann - 1,
                   "raw_rel_to_neumann": tip.get("tip_alpha_raw", math.nan) / neumann - 1,
                   "corner_rel_to_neumann": tip.get("tip_alpha_corner", math.nan) / neumann - 1,
                   "neumann_residual": tip.get("neumann_residual", math.nan),
                   "dux_at_tip": tip.get("dux_at_tip", math.nan),
                   "reached_load": s.info["continuation"].get("reached_load"),
                   "load_steps": len(s.info["continuation"]["steps"]),
                   "failed_attempts": s.info["continuation"]["failed_attempts"],
                   "newton_iterations": sum(st["iterations"]
                                            for st in s.info["continuation"]["steps"]),
                   "dofs": s.info["dofs"], "wall": wall}
            rows.append(row)
            seq.append(row)
            print(f"tip    {name:30s} {load:8s} {size:g}: {row['status']} (load "
                  f"{row['reached_load']:.4g}), α = {row['tip_alpha']:.4f}° (Neumann "
                  f"{neumann:.4f}°, rel {row['rel_to_neumann']:+.2e}; raw "
                  f"{row['raw_rel_to_neumann']:+.2e}; corner {row['corner_rel_to_neumann']:+.2e};"
                  f" linear {row['linear_alpha']:.4f}°), {row['load_steps']} steps, "
                  f"{row['newton_iterations']} its, {wall:.1f} s", flush=True)
        out[name] = seq
    results["tip_alpha"] = out
    table = CsvStream(OUT / "tip_alpha.csv", list(rows[0]))
    table.write_many(rows)
    table.close()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, seq in out.items():
        gs = [r for r in seq if r["status"] == "ok" and r["load"] == "gaussian"]
        pt = [r for r in seq if r["status"] == "ok" and r["load"] == "point"]
        lines = ax1.loglog([r["m"] for r in gs], [abs(r["rel_to_neumann"]) for r in gs], "o-",
                           label=name)
        ax1.loglog([r["m"] for r in gs], [abs(r["raw_rel_to_neumann"]) for r in gs], ":",
                   color=lines[0].get_color())
        c = lines[0].get_color()
        ax2.loglog([r["h_min"] for r in pt], [abs(r["corner_rel_to_neumann"]) for r in pt],
                   "s-", color=c, label=name + " (corner)")
        ax2.loglog([r["h_min"] for r in pt], [abs(r["rel_to_neumann"]) for r in pt], "o--",
                   color=c, mfc="none", label=name + " (extrapolated)")
    for ax in (ax1, ax2):
        ax.axhline(0.01, color="k", lw=0.8, ls="--", label="1 %")
        ax.set_ylabel("|tip_alpha / asin(γ/2) − 1|")
        ax.legend(fontsize=6)
    ax1.set_xlabel("Gaussian load (deformed), width m/H  [h$_{min}$ = m/5]  (dotted: raw angle)")
    ax2.set_xlabel("point load: element size at the tip, h$_{min}$/H")
    save_figure(fig, OUT / "tip_alpha.png")


def prestretch(results):
    """``G = 1, γ = 0.6``, ``λ = 1, 1.5, 2``: the Gaussian load at ``m = 0.03, 0.01``
    (``h_min = m/5``) and the point load at ``h_min = 1e-2, 1e-3, 1e-4``."""
    rows = []
    runs = [("gaussian", m, [f"m={m:g}", f"mesh.h_min={m / 5:g}"]) for m in (3e-2, 1e-2)] + \
        [("point", h, ['finite.load="point"', f"mesh.h_min={h:g}"]) for h in (1e-2, 1e-3, 1e-4)]
    for load, size, extra in runs:
        for lam in (1.0, 1.5, 2.0):
            prof, s, wall, err = solve([FINITE, "G=1", "gamma=0.6", *extra,
                                        f"material.prestretch={lam}"])
            tip = s.info.get("tip") or s.info.get("at_failure")
            neumann = math.degrees(math.asin(0.3))
            row = {"load": load, "m": size if load == "gaussian" else math.nan,
                   "h_min": size / 5 if load == "gaussian" else size, "prestretch": lam,
                   "status": "ok" if err is None else "failed",
                   "tip_alpha": tip.get("tip_alpha", math.nan),
                   "tip_alpha_corner": tip.get("tip_alpha_corner", math.nan),
                   "tip_alpha_raw": tip.get("tip_alpha_raw", math.nan), "neumann_alpha": neumann,
                   "rel_to_neumann": tip.get("tip_alpha", math.nan) / neumann - 1,
                   "corner_rel_to_neumann": tip.get("tip_alpha_corner", math.nan) / neumann - 1,
                   "raw_at": tip.get("tip_alpha_raw_at", math.nan),
                   "uy0": float(prof.uy[prof.at(0.0)]) if prof is not None else math.nan,
                   # the apparent half-angle at the observation scale X = ±0.01 (deformed slope)
                   "alpha_at_0.01": 0.5 * (math.degrees(math.atan(prof.slope[prof.at(-0.01)]))
                                           - math.degrees(math.atan(prof.slope[prof.at(0.01)])))
                   if prof is not None else math.nan,
                   "dux_at_tip": tip.get("dux_at_tip", math.nan), "wall": wall}
            rows.append(row)
            print(f"pre    {load:8s} {size:g} λ = {lam:g}: {row['status']}, α = "
                  f"{row['tip_alpha']:.4f}° (rel to Neumann {row['rel_to_neumann']:+.2e}; corner "
                  f"{row['corner_rel_to_neumann']:+.2e}; raw {row['tip_alpha_raw']:.3f}° at "
                  f"{row['raw_at']:.2g}), α(0.01) = {row['alpha_at_0.01']:.3f}°, u_y(0) = {row['uy0']:.5f}",
                  flush=True)
    results["prestretch"] = rows
    table = CsvStream(OUT / "prestretch.csv", list(rows[0]))
    table.write_many(rows)
    table.close()


def same_mesh(overrides) -> list[str]:
    """``overrides`` with the finite-strain FEM's resolved mesh written out (every size, its
    load zone: ridge.meshes.defaults.finite_reference_base) and P2: the linear FEM would fill
    the same zeros from the physics, on P3 by default, so a difference of the two solvers would
    hold their meshes' difference (an offset of 3e-4 in u_y(0) at gamma -> 0, measured: the
    observed order came out -0.23 instead of 1). On one mesh and element the finite solver's
    linearisation is the linear discrete problem, and the difference is the physics' O(gamma)."""
    from ridge.meshes.defaults import finite_reference_base, refined

    cfg = load_config(None, ['solver="fem"', 'case="static"'] + list(overrides))
    mesh = refined(finite_reference_base(cfg.section("mesh"), cfg.params.m), 1.0)
    return list(overrides) + [f"mesh.{k}={v!r}" for k, v in mesh.items()] + ["fem.degree=2"]


def march(overrides):
    from ridge.fem.factory import create
    from ridge.runner.driver import time_grid

    cfg = load_config(None, ['solver="fem"'] + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    t0 = time.perf_counter()
    solver = create(cfg, x, time_grid(cfg))
    out, err = [], None
    try:
        for t, prof in solver.run():
            out.append((t, prof))
    except SolverError as exc:
        err = str(exc)
    return out, solver, time.perf_counter() - t0, err


def growth(results, paper=True):
    """1. The small-load coefficient of the finite-strain Zener's growth history against the
    linear FEM's (test mesh, a short grid to t = 30). 2. The paper's growth case (default mesh
    and time grid) in finite strain: wall time, with the point load and with the Gaussian."""
    small = same_mesh(["G=1", "m=1e-2", "mesh.h_min=2e-3", "mesh.rate=0.4"]) + [
             'case="growth"', "time.t_end=30", "time.dt_first=1e-3", "time.steps_per_block=2", "time.dt_max=4",
             "output.snapshots=[0.0,30.0]", "output.fields=false"]
    rows, coef = [], {}
    for g in (1e-3, 4e-3):
        fin, *_ = march(small + [FINITE, f"gamma={g}"])
        lin, *_ = march(small + [f"gamma={g}"])
        i = fin[0][1].at(0.0)
        for (t, f), (_, l) in zip(fin, lin):
            r = (f.uy[i] - l.uy[i]) / l.uy[i]
            rows.append({"gamma": g, "t": t, "rel_diff_uy0": r, "coefficient": r / g})
        coef[g] = {"t": [t for t, _ in fin],
                   "coefficient": [(f.uy[i] - l.uy[i]) / l.uy[i] / g
                                   for (_, f), (_, l) in zip(fin, lin)]}
        print(f"growth small γ = {g:g}: coefficient at 0+ {coef[g]['coefficient'][0]:.5f}, at "
              f"t = {fin[-1][0]:g} {coef[g]['coefficient'][-1]:.5f}", flush=True)
    table = CsvStream(OUT / "small_load_growth.csv", list(rows[0]))
    table.write_many(rows)
    table.close()
    out = {"small_load": {str(k): v for k, v in coef.items()}}
    if paper:
        for load in ("point", "deformed"):
            hist, s, wall, err = march(['case="growth"', FINITE, f'finite.load="{load}"',
                                        "output.fields=false"])
            t_last = hist[-1][0] if hist else math.nan
            out[f"paper_{load}"] = {
                "wall": wall, "steps": len(hist), "reached_t": t_last, "error": err,
                "newton_iterations": s.info.get("zener", {}).get("newton_iterations"),
                "uy_max_end": float(hist[-1][1].uy[hist[-1][1].at(0.0)]) if hist else None,
                "tip_alpha_end": hist[-1][1].extra.get("tip_alpha") if hist else None,
                "dofs": s.info["dofs"]}
            print(f"growth paper ({load} load): {len(hist)} times to t = {t_last:g} in "
                  f"{wall:.1f} s{'; ' + err if err else ''}", flush=True)
    results["growth"] = out


def dead_load(results):
    """Issue 23: the dead load on the fine tip mesh, continuation to γ = 0.2 or where it stops."""
    rows = []
    for G in (1.0, 0.3, 0.1, 0.03):
        prof, s, wall, err = solve([FINITE, 'finite.load="reference"', f"G={G:g}", "gamma=0.2",
                                    "m=1e-2", "mesh.h_min=2e-5"])
        cont = s.info["continuation"]
        steps = cont["steps"]
        tip = s.info.get("tip") or s.info.get("at_failure") or {}
        row = {"G": G, "status": "ok" if err is None else "failed",
               "reached_load": cont.get("reached_load"), "load_steps": len(steps),
               "failed_attempts": cont["failed_attempts"],
               "newton_iterations": sum(st["iterations"] for st in steps),
               "by_correction": sum(st["reason"] == 4 for st in steps),
               "atol": s.info["newton_tolerances"]["atol"],
               "last_residual": steps[-1]["residuals"][-1] if steps else math.nan,
               "uy0": float(prof.uy[prof.at(0.0)]) if prof is not None else math.nan,
               "dux_at_tip": tip.get("dux_at_tip", math.nan), "dofs": s.info["dofs"], "wall": wall}
        rows.append(row)
        print(f"dead   G = {G:g}: {row['status']} at load {row['reached_load']:.4g}, "
              f"{row['load_steps']} steps ({row['by_correction']} by the correction test), "
              f"{row['failed_attempts']} failed attempts, {row['newton_iterations']} its, "
              f"last residual {row['last_residual']:.2e} (atol {row['atol']:.2e}), u_y(0) = "
              f"{row['uy0']:.12f}, du_x/dX(0) = {row['dux_at_tip']:.3f}, {wall:.1f} s", flush=True)
    results["dead_load"] = rows
    table = CsvStream(OUT / "dead_load.csv", list(rows[0]))
    table.write_many(rows)
    table.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("small", "time", "tip", "prestretch", "growth", "dead"),
                    action="append")
    ap.add_argument("--series", nargs="+", help="tip: only these series (names as printed)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ms", type=float, nargs="+", default=[1e-1, 3e-2, 1e-2, 3e-3, 1e-3])
    ap.add_argument("--hs", type=float, nargs="+", default=[1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5],
                    help="tip: h_min of the point-load sequence (1e-5 only for de Pascalis)")
    args = ap.parse_args(argv)
    parts = args.only or ["small", "time", "tip", "prestretch", "growth", "dead"]
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "bench.json"
    import json
    results = json.loads(path.read_text()) if path.exists() else {}
    if "small" in parts:
        small_load(results)
    if "time" in parts:
        timing(results, args.repeat)
    if "tip" in parts:
        tip_sequences(results, args.ms, args.hs, args.series)
    if "prestretch" in parts:
        prestretch(results)
    if "growth" in parts:
        growth(results)
    if "dead" in parts:
        dead_load(results)
    results["note"] = "2 shared cores, other jobs running: timings under load"
    write_study_json(path, results)


if __name__ == "__main__":
    main()
