#!/usr/bin/env python
"""Measure issue 27's targets (a Shuttleworth surface, linear and finite strain); write
``results/shuttleworth/``.

    .venv/bin/python scripts/bench_shuttleworth.py               # everything (~10 min, 2 cores)
    .venv/bin/python scripts/bench_shuttleworth.py --only linear # one part: linear | growth |
                                                                 # exact | cost | finite |
                                                                 # neumann | experiment

1. ``linear``: static, the paper's case (``G = 0.1, G1 = 100, γ = 0.2, m = 1e−4, L = 50``),
   ``Λ = 0 … 1e6``: FEM (default mesh) and BEM (quadratic top, default layout) against the
   exact 2×2 solution in ``u_y(0)`` and the slopes at ``x = 1e−2, 1`` (``u_y`` relative to
   ``u_y(0)``, each slope relative to its own exact value), the FEM also on a mesh capped at
   ``h_max = 0.1`` (the default's coarse far field limits the slope at ``x = 1`` once ``u_x``
   carries the surface's tension), and FEM against BEM (the same finite layer: where ``Λ``
   spreads a tangential load beyond ``L/2`` the clamped ends move both away from the
   infinite layer).
   ``long`` (``--only long``): the BEM at ``L = 200, 800`` and the FEM at ``L = 200`` (its
   default mesh, ``h_max = 0.25`` and ``0.1``) against the exact solution for the ``Λ`` where
   the ends matter at ``L = 50``: the finite length, not the discretisation.
2. ``growth``: ``Λ = 0, 5, 1e6``, growth to ``t = 1``: BEM stepped against the exact 2×2
   recursion on the same grid, BEM and FEM modal (default mesh and ``h_max = 0.1``) against
   the Talbot history; the worst step
   of ``uy_max``, ``slope_at_0.01``, ``slope_at_1`` (each relative to its column's largest
   value). ``bem_steps``: at ``Λ = 1e6`` the BEM stepped, its history against the
   time-exact one at 32, 64, 128 steps a block (``bem_steps.csv``).
3. ``exact``: the exact solution's self-convergence: the default Filon rule and Talbot nodes
   against a rule with twice the panels per decade, 16 nodes per panel, cutoff 20, k_first
   1e−3, and 40 Talbot nodes (static and growth, ``Λ = 0, 5, 1e6``).
4. ``cost``: CPU time of ``ridge.run`` (in process, ``time.process_time``, the least of 9
   after a warm-up run, Λ = 0 and 5 alternating, fields off; wall time on this shared machine
   swings by 2x) with
   ``Λ = 0`` and ``Λ = 5``, static and growth (``t_end = 6``), each solver.
5. ``finite``: finite strain → linear as ``γ → 0`` with ``Λ = 5`` (test mesh: ``G = 1,
   m = 1e−2``): ``(u_f − u_l)/u_l`` at the tip, its observed order.
6. ``neumann``: the point-loaded tip (``G = 1, γ = 0.6``), ``Λ = 0`` and ``5``: the
   surface-stress Neumann residual ``γ − Υ(λ⁻) sin α⁻ − Υ(λ⁺) sin α⁺`` as ``h_min → 0``
   (1e−2 … 3e−4), its observed order, the contact-line stretch, the solve's wall time.
7. ``experiment``: a ridge on a gel pre-stretched by ``λ0 = 1 … 2`` (point load, ``G = 1``,
   ``γ = 0.6``, ``h_min = 1e−3``), ``Λ = 0`` and ``Λ = 5`` (Xu et al., *Nat. Commun.* 8, 555
   (2017), DOI 10.1038/s41467-017-00636-y, report a surface modulus "many times larger than
   the zero-strain surface tension"; 5 stands for that order, their fitted number is not typed
   here from memory): the tip angle, the apparent angle at ``|x| = 0.01`` and ``0.1``, the
   contact-line stretch, the surface stress there and ``u_y(0)`` against ``λ0``
   (``experiment.csv``, ``experiment.png``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402

import ridge  # noqa: E402
from ridge.runner.config import load_config, parse_config  # noqa: E402
from ridge.runner.output import CsvStream, git_commit, save_figure, software_versions, write_study_json  # noqa: E402
from ridge.runner.solvers import SolverError  # noqa: E402

OUT = ROOT / "results" / "shuttleworth"
X = np.array([0.0, 1e-2, 1.0])


def surface(lam):
    return {"surface": {"stiffness": float(lam), "stiffness_inside": float(lam)}}


def static_profile(solver, lam, **extra):
    from ridge.bem.factory import create as bem
    from ridge.exact.solver import create as exact
    from ridge.fem.factory import create as fem
    cfg = parse_config({"case": "static", "solver": solver, "output": {"fields": False},
                        **surface(lam), **extra})
    t0 = time.perf_counter()
    _, prof = next(iter({"fem": fem, "bem": bem, "fourier": exact}[solver](cfg, X, None).run()))
    return prof, time.perf_counter() - t0


def rel(a, b):
    """``u_y`` relative to ``u_y(0)``; each slope relative to its own exact value."""
    return {"uy0": abs(a.uy[0] - b.uy[0]) / abs(b.uy[0]),
            "slope_0.01": abs(a.slope[1] - b.slope[1]) / abs(b.slope[1]),
            "slope_1": abs(a.slope[2] - b.slope[2]) / abs(b.slope[2])}


def linear(results):
    rows = []
    for lam in (0.0, 0.1, 1.0, 5.0, 10.0, 100.0, 1e4, 1e6):
        ex, _ = static_profile("fourier", lam)
        fe, tf = static_profile("fem", lam)
        ff, tff = static_profile("fem", lam, mesh={"h_max": 0.1})
        be, tb = static_profile("bem", lam)
        row = {"Lambda": lam, "uy0_exact": ex.uy[0], "slope_0.01_exact": ex.slope[1],
               "slope_1_exact": ex.slope[2]}
        for name, prof in (("fem", fe), ("fem_hmax0.1", ff), ("bem", be)):
            row.update({f"{name}_{k}": v for k, v in rel(prof, ex).items()})
        row.update({f"fem_vs_bem_{k}": v for k, v in rel(fe, be).items()})
        row.update({f"fem_hmax0.1_vs_bem_{k}": v for k, v in rel(ff, be).items()})
        row.update({"fem_s": tf, "fem_hmax0.1_s": tff, "bem_s": tb})
        rows.append(row)
        print("linear", {k: f"{v:.3g}" for k, v in row.items()}, flush=True)
    results["linear_static"] = rows
    _table("linear_static.csv", rows)


#: the FEM's meshes on the long layers: its default (made for 1e-4, ridge.meshes.defaults) and
#: the two far-field sizes that resolve a stiff surface's spread ``sqrt(Λ H/G)``
LONG_FEM = {"fem": {}, "fem_hmax0.25": {"mesh": {"h_max": 0.25}},
            "fem_hmax0.1": {"mesh": {"h_max": 0.1}}}


def long_layer(results):
    """Λ = 5 … 100 spreads the tangential load over ``sqrt(Λ H/G)`` = 7 … 30 > L/2 = 25: both
    solvers on longer layers (the FEM on 200 only: at 800 its mesh is 4x the cost for nothing
    the BEM's 800 does not already show)."""
    rows = []
    for lam in (5.0, 10.0, 100.0):
        ex, _ = static_profile("fourier", lam)
        for L in (50.0, 200.0, 800.0):
            be, tb = static_profile("bem", lam, geometry={"L": L})
            row = {"Lambda": lam, "L": L, **{f"bem_{k}": v for k, v in rel(be, ex).items()},
                   "bem_s": tb}
            for name, extra in (LONG_FEM.items() if L <= 200.0 else ()):
                fe, tf = static_profile("fem", lam, geometry={"L": L}, **extra)
                row.update({f"{name}_{k}": v for k, v in rel(fe, ex).items()}, **{f"{name}_s": tf})
            rows.append(row)
            print("long", {k: f"{v:.3g}" for k, v in row.items()}, flush=True)
    results["long_layer"] = rows
    _table("long_layer.csv", rows)


def growth(results):
    rows = []
    cols = ("uy_max", "slope_at_0.01", "slope_at_1")
    for lam in (0.0, 5.0, 1e6):
        base = {"case": "growth", "time": {"t_end": 1.0}, "output": {"fields": False},
                **surface(lam)}
        runs = {"exact_talbot": {"solver": "fourier", "fourier": {"time": "talbot"}},
                "exact_recursion": {"solver": "fourier", "fourier": {"time": "recursion"}},
                "bem_step": {"solver": "bem", "time": {"t_end": 1.0, "method": "step"}},
                "bem_modal": {"solver": "bem", "time": {"t_end": 1.0, "method": "modal"}},
                "fem_modal": {"solver": "fem", "time": {"t_end": 1.0, "method": "modal"}},
                "fem_modal_hmax0.1": {"solver": "fem", "time": {"t_end": 1.0, "method": "modal"},
                                      "mesh": {"h_max": 0.1}}}
        h = {k: ridge.run({**base, **v}).history for k, v in runs.items()}
        for a, b in (("bem_step", "exact_recursion"), ("bem_modal", "exact_talbot"),
                     ("fem_modal", "exact_talbot"), ("fem_modal_hmax0.1", "exact_talbot"),
                     ("exact_recursion", "exact_talbot")):
            row = {"Lambda": lam, "run": a, "reference": b}
            for c in cols:
                row[c] = float(np.abs(h[a][c] - h[b][c]).max() / np.abs(h[b][c]).max())
            rows.append(row)
            print("growth", row, flush=True)
    results["growth"] = rows
    _table("growth.csv", rows)


def bem_steps(results):
    """Λ = 1e6, the BEM stepped (``[time] method = "step"``; before bdc82d0 its modal
    decomposition failed its residual check there and the run stepped by itself): its history
    against the time-exact (Talbot) one as the step shrinks (``steps_per_block`` 32, 64, 128:
    the default grid's time error is 2.5e-5, second order)."""
    rows = []
    lam, cols = 1e6, ("uy_max", "slope_at_0.01", "slope_at_1")
    base = {"case": "growth", "output": {"fields": False}, **surface(lam)}
    for spb in (32, 64, 128):
        t = {"t_end": 1.0, "method": "step", "steps_per_block": spb}
        b = ridge.run({**base, "solver": "bem", "time": t}).history
        ex = ridge.run({**base, "solver": "fourier", "fourier": {"time": "talbot"},
                        "time": t}).history
        row = {"Lambda": lam, "steps_per_block": spb, "steps": len(b["t"]) - 1}
        for c in cols:
            row[c] = float(np.abs(b[c] - ex[c]).max() / np.abs(ex[c]).max())
        rows.append(row)
        print("bem_steps", row, flush=True)
    results["bem_steps"] = rows
    _table("bem_steps.csv", rows)


def exact_convergence(results):
    from ridge.exact.options import FourierOptions
    from ridge.exact.shuttleworth import StiffSurfaceLayer
    from ridge.problem.loads import build_load
    from ridge.problem.parameters import Parameters
    p = Parameters()
    load = build_load(p.gamma, p.m)
    fine = FourierOptions(panels_per_decade=20, nodes_per_panel=16, cutoff=20.0, k_first=1e-3,
                          talbot_nodes=40)
    times = np.concatenate([[0.0], np.geomspace(1e-4, 6.0, 12)])
    x = np.array([0.0, 1e-3, 1e-2, 0.1, 1.0, 5.0])
    rows = []
    for lam in (0.0, 5.0, 1e6):
        for case in ("static", "growth"):
            t = None if case == "static" else times
            a = StiffSurfaceLayer(p, load, stiffness=lam).fields(case, t, x)
            b = StiffSurfaceLayer(p, load, stiffness=lam, options=fine).fields(case, t, x)
            row = {"Lambda": lam, "case": case}
            for n in ("uy", "slope"):
                row[n] = float(np.abs(a[n] - b[n]).max() / np.abs(b[n]).max())
            rows.append(row)
            print("exact", row, flush=True)
    results["exact_self_convergence"] = rows
    _table("exact_convergence.csv", rows)


def cost(results):
    rows = []
    for solver in ("fourier", "bem", "fem"):
        for case in ("static", "growth"):
            # Λ = 0 and Λ = 5 alternating (the machine's speed drifts by ±20 % between runs),
            # the least CPU of 9 each (noise only adds time)
            raws = {lam: {"case": case, "solver": solver, "output": {"fields": False},
                          **surface(lam)} for lam in (0.0, 5.0)}
            for raw in raws.values():
                ridge.run(raw)  # warm (forms, caches)
            ts = {lam: [] for lam in raws}
            for _ in range(9):
                for lam, raw in raws.items():
                    t0 = time.process_time()
                    ridge.run(raw)
                    ts[lam].append(time.process_time() - t0)
            wall = {lam: min(v) for lam, v in ts.items()}
            row = {"solver": solver, "case": case, "cpu_s_Lambda0": wall[0.0],
                   "cpu_s_Lambda5": wall[5.0], "ratio": wall[5.0] / wall[0.0]}
            rows.append(row)
            print("cost", row, flush=True)
    results["cost"] = rows
    _table("cost.csv", rows)


SMALL = ['solver="fem"', 'case="static"', "G=1", "m=1e-2", "mesh.h_min=2e-3", "mesh.rate=0.4",
         "mesh.h_max=0.5", "mesh.tip_rate=0.4", "mesh.tip_radius=1e-3", "mesh.load_radius=1e-12",
         "mesh.h_load=2e-3", "fem.degree=2"]
FINITE = ['fem.kinematics="finite"']
STIFF5 = ["surface.stiffness=5", "surface.stiffness_inside=5"]


def solve(overrides, x=None):
    from ridge.fem.factory import create
    from ridge.problem.observables import surface_grid
    cfg = load_config(None, list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo) if x is None else x
    t0 = time.perf_counter()
    s = create(cfg, x, None)
    try:
        (_, prof), = list(s.run())
        err = None
    except SolverError as exc:
        prof, err = None, str(exc)
    return prof, s, time.perf_counter() - t0, err


def finite(results):
    gammas = [1e-3, 2e-3, 4e-3, 8e-3]
    rows = []
    for g in gammas:
        lin, *_ = solve(SMALL + STIFF5 + [f"gamma={g}"])
        fin, *_ = solve(SMALL + FINITE + STIFF5 + [f"gamma={g}", "finite.first_step=1"])
        i = lin.at(0.0)
        r = (fin.uy[i] - lin.uy[i]) / lin.uy[i]
        rows.append({"gamma": g, "rel_diff_uy0": r, "coefficient": r / g})
        print("finite", rows[-1], flush=True)
    order = float(np.polyfit(np.log(gammas), np.log(np.abs([r["rel_diff_uy0"] for r in rows])),
                             1)[0])
    results["finite_to_linear"] = {"Lambda": 5.0, "rows": rows, "observed_order": order}
    print("finite order", order)
    _table("finite_to_linear.csv", rows)


POINT = ['solver="fem"', 'case="static"', "G=1", "gamma=0.6", 'fem.kinematics="finite"',
         'finite.load="point"', "mesh.rate=0.2"]


def neumann(results):
    rows = []
    for lam in (0.0, 5.0):
        for h in (1e-2, 3e-3, 1e-3, 3e-4):
            prof, s, wall, err = solve(POINT + [f"mesh.h_min={h}", f"surface.stiffness={lam}",
                                                f"surface.stiffness_inside={lam}"])
            tip = s.info.get("tip", {})
            row = {"Lambda": lam, "h_min": h, "status": "ok" if err is None else err,
                   "stress_neumann_rel": tip.get("stress_neumann_residual", math.nan) / 0.6,
                   "vector_neumann_rel": tip.get("neumann_residual", math.nan) / 0.6,
                   "tip_stretch_left": tip.get("tip_stretch_left", math.nan),
                   "tip_stretch_right": tip.get("tip_stretch_right", math.nan),
                   "tip_stress": tip.get("tip_stress_left", math.nan),
                   "tip_alpha_corner": tip.get("tip_alpha_corner", math.nan),
                   "dofs": s.info.get("dofs"), "wall_s": wall}
            rows.append(row)
            print("neumann", row, flush=True)
    out = {}
    for lam in (0.0, 5.0):
        seq = [r for r in rows if r["Lambda"] == lam and r["status"] == "ok"]
        hs = np.array([r["h_min"] for r in seq])
        e = np.abs([r["stress_neumann_rel"] for r in seq])
        out[str(lam)] = {"observed_order_last_two": float(math.log(e[-2] / e[-1])
                                                          / math.log(hs[-2] / hs[-1])),
                         "observed_order_fit": float(np.polyfit(np.log(hs), np.log(e), 1)[0]),
                         "finest": float(e[-1])}
    results["neumann"] = {"rows": rows, "orders": out}
    print("neumann orders", out)
    _table("neumann.csv", rows)


def experiment(results):
    rows = []
    x = np.array([-0.1, -0.01, 0.0, 0.01, 0.1])
    for lam in (0.0, 5.0):
        for l0 in (1.0, 1.25, 1.5, 1.75, 2.0):
            prof, s, wall, err = solve(POINT + ["mesh.h_min=1e-3", f"material.prestretch={l0}",
                                                f"surface.stiffness={lam}",
                                                f"surface.stiffness_inside={lam}"], x=x)
            tip = s.info.get("tip", {})
            row = {"Lambda": lam, "prestretch": l0, "status": "ok" if err is None else err}
            if err is None:
                row.update({
                    "tip_alpha_deg": tip["tip_alpha_corner"],
                    "apparent_alpha_0.01_deg": math.degrees(math.atan(
                        0.5 * (prof.slope[1] - prof.slope[3]))),
                    "apparent_alpha_0.1_deg": math.degrees(math.atan(
                        0.5 * (prof.slope[0] - prof.slope[4]))),
                    "tip_stretch": 0.5 * (tip["tip_stretch_left"] + tip["tip_stretch_right"]),
                    "tip_surface_stress": 0.5 * (tip["tip_stress_left"] + tip["tip_stress_right"]),
                    "surface_stress_at_prestretch": 1.0 + lam * (l0 - 1.0),
                    "stress_neumann_residual": tip["stress_neumann_residual"],
                    "vector_neumann_residual": tip["neumann_residual"],
                    "uy0": prof.uy[2], "wall_s": wall})
            rows.append(row)
            print("experiment", row, flush=True)
    results["experiment"] = rows
    _table("experiment.csv", rows)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.0))
    for lam, mk in ((0.0, "o-"), (5.0, "s-")):
        seq = [r for r in rows if r["Lambda"] == lam and r["status"] == "ok"]
        l0 = [r["prestretch"] for r in seq]
        lab = f"Λ = {lam:g}" + (" (no Shuttleworth effect)" if lam == 0 else " (Shuttleworth)")
        c = axes[0].plot(l0, [r["tip_alpha_deg"] for r in seq], mk, label=lab + ": tip")[0]
        axes[0].plot(l0, [r["apparent_alpha_0.01_deg"] for r in seq], "--", color=c.get_color(),
                     label=lab + ": apparent, |x| = 0.01")
        axes[1].plot(l0, [r["tip_stretch"] for r in seq], mk, label=lab)
        axes[2].plot(l0, [r["tip_surface_stress"] for r in seq], mk, label=lab + ": at the tip")
        axes[2].plot(l0, [r["surface_stress_at_prestretch"] for r in seq], ":",
                     color=c.get_color(), label=lab + ": Υ(λ0)")
    axes[0].axhline(math.degrees(math.asin(0.3)), color="k", lw=0.8, ls=":",
                    label="asin(γ/2γs)")
    axes[0].set_ylabel("half-angle of the ridge α (degrees)")
    axes[1].set_ylabel("contact-line stretch λ_cl")
    axes[2].set_ylabel("surface stress Υ / γs")
    for ax in axes:
        ax.set_xlabel("pre-stretch λ0")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle("finite strain, point load γ = 0.6 γs, G = γs/H, h_min = 1e-3 H")
    fig.tight_layout()
    save_figure(fig, OUT / "experiment.png")


def _table(name, rows):
    cols = list(dict.fromkeys(k for r in rows for k in r))
    table = CsvStream(OUT / name, cols)
    for r in rows:
        table.write({c: r.get(c, "") for c in cols})
    table.close()


PARTS = {"linear": linear, "long": long_layer, "growth": growth, "bem_steps": bem_steps,
         "exact": exact_convergence, "cost": cost,
         "finite": finite, "neumann": neumann, "experiment": experiment}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", choices=sorted(PARTS), action="append")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    parts = args.only or [p for p in PARTS if p != "long"] + ["long"]
    results = {}
    t0 = time.perf_counter()
    for name in parts:
        PARTS[name](results)
    tag = "" if args.only is None else "_" + "_".join(args.only)
    write_study_json(OUT / f"bench{tag}.json", {
        "command": " ".join([".venv/bin/python", "scripts/bench_shuttleworth.py", *sys.argv[1:]]),
        "commit": git_commit(), "versions": software_versions(),
        "wall_s": time.perf_counter() - t0,
        "load_note": "2-core machine shared with other jobs: timings are under load",
        **results})


if __name__ == "__main__":
    main()
