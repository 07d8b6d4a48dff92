#!/usr/bin/env python
"""Issue 29's targets for the poroelastic layer; writes ``results/poroelastic/``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_poroelastic.py              # ~15 min, 1 core
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_poroelastic.py --skip-fem   # exact only

The case: the paper's load (γ = 0.2, m = 1e−4, L = 50) on a drained poroelastic layer, G = 0.1
(ℓ = γs/G = 10 H) unless said, D = 1 (times in H²/D), the default time grid (487 steps to
t = 6).

1. ``limits.csv`` (exact): the 0⁺ profile against the incompressible ridge at G (the Zener's
   static solver at G); t = 10⁴ against the drained static ridge; the drained static ridge
   against the literature's closed form of the compressible layer on the same quadrature
   (``compressible_layer_compliance``); ν = 0, 0.3, 0.45, drained and sealed. Largest difference
   of u_y, the slope and u_x over the profile, relative to its largest value.
2. ``fem.csv``: the FEM's growth against the exact history, ν = 0, 0.3, 0.45, max over every
   step of |u_y(0)/exact − 1| and |slope(0.05)/exact − 1| (from 0⁺, and from t = 0.01 where the
   drained boundary layer √(Dt) = 0.1 is wider than the top's elements), on the default mesh
   and on the layered drained top (``[mesh] top_h = 5e-5``, the strip's other keys at their
   defaults, with ``[time] dt_first = 3e-8``: docs/theory/poroelastic.md), and sealed on the
   default mesh; its 0⁺ against the
   incompressible Taylor–Hood solve on the same mesh; its late state (t = 20) against its
   drained static solve; the wall times.
3. ``time_order.csv``: backward Euler and BDF2, self-convergence of u_y(0) on four nested grids
   (dt_first, dt_max halved and steps_per_block doubled each level; t_end = 1), errors against
   the finest at the common times; observed orders.
4. ``findings.csv``, ``findings.png``: the exact u_y(0) and tip slope (x = 0.05) histories for
   ℓ/H = 1/G = 0.01 … 100; the progress φ = (u − u(0⁺))/(u(∞) − u(0⁺)) and its half time
   t½ in units of H²/D and of ℓ²/D; growth against decay (the decay's progress from u∞ − u(0⁺) to 0 is φ itself, by
   linearity: checked), drained against sealed.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.exact.solver import FourierLayer  # noqa: E402
from ridge.problem.observables import surface_grid  # noqa: E402
from ridge.problem.parameters import Case  # noqa: E402
from ridge.problem.poroelastic import compressible_layer_compliance  # noqa: E402
from ridge.runner.config import load_config, parse_config  # noqa: E402
from ridge.runner.output import atomic_write_text, save_figure, write_study_json  # noqa: E402
from ridge.time.timegrid import TimeGrid  # noqa: E402

OUT = ROOT / "results" / "poroelastic"
X = np.array([0.0, 0.05])
NUS = (0.0, 0.3, 0.45)
#: the layered drained top and its time grid's start (docs/theory/poroelastic.md, "Meshes")
LAYERED_TOP = ["mesh.top_h=5e-5", "time.dt_first=3e-8"]
HISTORY: list[dict] = []   # the FEM's error at every step (fem_history.csv)


def poro(nu=0.3, G=0.1, top="drained"):
    return ['material.model="poroelastic"', f"material.G={G}", f"material.nu={nu}",
            f'material.top="{top}"', "output.probes=[0.05, 1.0]"]


def write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write_text(path, buf.getvalue())


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# --- 1. limits of the exact solution ----------------------------------------------------------------
def limits() -> list[dict]:
    rows = []
    inc_cfg = parse_config({"material": {"G": 0.1}})
    x = surface_grid(inc_cfg.params.L, inc_cfg.params.m, (0.05, 1.0), 20, inc_cfg.x_lo)
    x = x[np.abs(x) <= 10.0]
    inc = FourierLayer(inc_cfg.params).fields(Case.STATIC, None, x)
    for nu in NUS:
        for top in ("drained", "sealed"):
            cfg = load_config(None, poro(nu, top=top))
            layer = FourierLayer(cfg.params, cfg.section("fourier"), material=cfg.material)
            g = layer.fields(Case.GROWTH, np.array([0.0, 1e4]), x)
            st = layer.fields(Case.STATIC, None, x)
            k = layer.modes.k
            C = compressible_layer_compliance(k, 0.1, nu)
            Wc, _ = layer.rule.weights(np.abs(x))
            uy_cf = (Wc @ (layer.load_hat * C / (1 + k * k * C))) / math.pi
            row = {"nu": nu, "top": top}
            for q in ("uy", "slope", "ux"):
                row[f"zero_plus_vs_incompressible_{q}"] = rel(g[q][0], inc[q][0])
                row[f"t1e4_vs_drained_static_{q}"] = rel(g[q][1], st[q][0])
            row["drained_static_vs_closed_form_uy"] = rel(st["uy"][0], uy_cf)
            rows.append(row)
    return rows


def exact_timing() -> dict:
    """The exact growth history on the default grid, as ``ridge run`` does it (in process)."""
    from ridge.runner.driver import run_single

    cfg = load_config(ROOT / "configs" / "poroelastic_growth.toml", ["output.fields=false"])
    best, cpu = math.inf, math.inf
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        run_single(cfg, ROOT / "out" / "poroelastic-bench" / "exact", force=True, progress=False)
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    grid = TimeGrid.build(cfg.time, cfg.output.snapshots)
    return {"exact_growth_wall_seconds_best_of_3": best, "exact_growth_cpu_seconds_best_of_3": cpu,
            "steps": grid.n_steps,
            "note": "a shared, loaded 2-core machine: wall time is the CPU time plus waiting"}


# --- 2. FEM against exact -----------------------------------------------------------------------------
def run_fem(sets):
    from ridge.fem.factory import create

    cfg = load_config(None, ['solver="fem"', "output.fields=false", *sets])
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    grid = None if cfg.case is Case.STATIC else TimeGrid.build(cfg.time, cfg.output.snapshots)
    t0 = time.perf_counter()
    solver = create(cfg, x, grid, None)
    try:
        hist = list(solver.run())
        info = dict(solver.info)
        mesh = solver.mesh_options
    finally:
        solver.close()
    wall = time.perf_counter() - t0
    t = np.array([h[0] for h in hist])
    uy = np.array([h[1].uy[h[1].at(0.0)] for h in hist])
    sl = np.array([h[1].slope[h[1].at(0.05)] for h in hist])
    return cfg, t, uy, sl, hist, info, mesh, wall


def fem_rows() -> list[dict]:
    rows = []
    for mesh_name, mesh, top in (("default", [], "drained"), ("layered top", LAYERED_TOP, "drained"),
                                 ("default", [], "sealed")):
        for nu in NUS:
            cfg, t, uy, sl, hist, info, mopts, wall = run_fem(poro(nu, top=top) + mesh)
            ex = FourierLayer(cfg.params, cfg.section("fourier"), material=cfg.material) \
                .fields(Case.GROWTH, t, X)
            e_uy = np.abs(uy / ex["uy"][:, 0] - 1)
            e_sl = np.abs(sl / ex["slope"][:, 1] - 1)
            late = t >= 0.01
            same = [f"mesh.{k}={getattr(mopts, k)}" for k in
                    ("h_min", "rate", "h_max", "tip_rate", "tip_radius", "ec_rate", "ec_radius",
                     "load_radius", "h_load", "top_h", "top_rate", "top_depth", "top_extent",
                     "top_spread")]
            _, _, inc_uy, _, inc_hist, _, _, _ = run_fem(['case="static"', "material.G=0.1",
                                                          "output.probes=[0.05, 1.0]"]
                                                         + [s for s in same if "top" not in s or mesh])
            inc_prof, prof0 = inc_hist[0][1], hist[0][1]
            def settled(e, tol=1e-4):
                """The first time from which the error stays within tol."""
                bad = np.flatnonzero(e > tol)
                return float(t[bad[-1] + 1]) if len(bad) and bad[-1] + 1 < len(t) else \
                    (float(t[0]) if not len(bad) else float("inf"))
            for ti, a, b in zip(t, e_uy, e_sl):
                HISTORY.append({"mesh": mesh_name, "top": top, "nu": nu, "t": float(ti),
                                "rel_err_uy0": float(a),
                                "rel_err_slope005": float(b)})
            row = {"mesh": mesh_name, "top": top, "nu": nu, "dofs": info["dofs"], "steps": len(t) - 1,
                   "t_from_which_uy0_err_le_1e-4": settled(e_uy),
                   "t_from_which_slope005_err_le_1e-4": settled(e_sl),
                   "max_rel_err_uy0": float(e_uy.max()), "max_rel_err_slope005": float(e_sl.max()),
                   "t_of_max_uy_err": float(t[int(e_uy.argmax())]),
                   "max_rel_err_uy0_t_ge_0.01": float(e_uy[late].max()),
                   "max_rel_err_slope005_t_ge_0.01": float(e_sl[late].max()),
                   "final_rel_err_uy0": float(e_uy[-1]),
                   "zero_plus_vs_incompressible_fem_uy": rel(prof0.uy, inc_prof.uy),
                   "zero_plus_vs_incompressible_fem_slope": rel(prof0.slope, inc_prof.slope),
                   "wall_seconds": wall, "factorisations": info["factorisations"]}
            if mesh_name == "default" and top == "drained":   # t → ∞: against the drained static solve
                _, tl, uyl, sll, hl, _, _, _ = run_fem(poro(nu) + ["time.t_end=20.0"])
                _, _, _, _, hs, _, _, _ = run_fem(poro(nu) + ['case="static"'] +
                                                  [s for s in same if "top" not in s])
                row["t20_vs_fem_drained_static_uy"] = rel(hl[-1][1].uy, hs[0][1].uy)
                row["t20_vs_fem_drained_static_slope"] = rel(hl[-1][1].slope, hs[0][1].slope)
            rows.append(row)
            print(row, flush=True)
    return rows


def fem_timing() -> dict:
    from ridge.runner.driver import run_single

    cfg = load_config(ROOT / "configs" / "poroelastic_growth.toml",
                      ['solver="fem"', "output.fields=false"])
    t0, c0 = time.perf_counter(), time.process_time()
    run_single(cfg, ROOT / "out" / "poroelastic-bench" / "fem", force=True, progress=False)
    return {"fem_growth_wall_seconds": time.perf_counter() - t0,
            "fem_growth_cpu_seconds": time.process_time() - c0}


# --- 3. time order ---------------------------------------------------------------------------------
def time_order() -> list[dict]:
    rows = []
    for order in (1, 2):
        levels = []
        for lev in range(4):
            f = 2 ** lev
            sets = poro(0.3) + ["mesh.h_max=0.5", "time.t_end=1.0", f"time.order={order}",
                                f"time.dt_first={4e-5 / f}", f"time.dt_max={0.2 / f}",
                                f"time.steps_per_block={8 * f}"]
            _, t, uy, sl, *_ = run_fem(sets)
            levels.append((t, uy, sl))
        t_ref, uy_ref, sl_ref = levels[-1]
        t0 = levels[0][0]
        common = [i for i, ti in enumerate(t_ref)
                  if np.any(np.abs(t0 - ti) <= 1e-9 * max(ti, 1e-12)) and ti > 0]
        errs, on_common = [], []
        for t, uy, sl in levels:
            idx = [int(np.argmin(np.abs(t - t_ref[i]))) for i in common]
            on_common.append(uy[idx])
        for t_, uy in zip(levels[:-1], on_common[:-1]):
            errs.append(float(np.max(np.abs(uy - on_common[-1]))))
        # successive differences |u_l − u_{l+1}|: unbiased by the finest level's own error
        diffs = [float(np.max(np.abs(on_common[i] - on_common[i + 1]))) for i in range(3)]
        for lev, e in enumerate(errs):
            rows.append({"order": order, "level": lev, "steps": len(levels[lev][0]) - 1,
                         "max_abs_err_uy0_vs_finest": e,
                         "max_abs_diff_to_next_level": diffs[lev],
                         "observed_order_vs_finest": (math.log2(errs[lev - 1] / e) if lev else float("nan")),
                         "observed_order_successive": (math.log2(diffs[lev - 1] / diffs[lev])
                                                       if lev else float("nan"))})
    return rows


# --- 4. findings ---------------------------------------------------------------------------------------
def findings():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.geomspace(1e-6, 1e3, 181)
    rows, curves = [], {}
    for G in (100.0, 10.0, 1.0, 0.1, 0.01):
        ell = 1.0 / G
        for top in ("drained", "sealed"):
            cfg = load_config(None, poro(0.3, G=G, top=top))
            layer = FourierLayer(cfg.params, cfg.section("fourier"), material=cfg.material)
            xs = np.array([0.0, 0.05])
            g = layer.fields(Case.GROWTH, t, xs)
            d = layer.fields(Case.DECAY, t, xs)
            st = layer.fields(Case.STATIC, None, xs)
            u0, uinf = g["uy"][0, 0], st["uy"][0, 0]
            phi = (g["uy"][:, 0] - u0) / (uinf - u0)
            phid = (d["uy"][:, 0] - (uinf - u0)) / (0.0 - (uinf - u0))  # decay: from u∞ − u(0⁺) to 0
            s0, sinf = g["slope"][0, 1], st["slope"][0, 1]
            psi = (g["slope"][:, 1] - s0) / (sinf - s0) if abs(sinf - s0) > 1e-12 else np.full_like(t, np.nan)
            def half(y):
                i = int(np.argmax(y >= 0.5))
                return float(np.exp(np.interp(0.5, y[i - 1:i + 1], np.log(t[i - 1:i + 1])))) if i > 0 else float("nan")
            th = half(phi)
            rows.append({"G": G, "ell_over_H": ell, "top": top, "uy0_zero_plus": u0, "uy0_drained": uinf,
                         "growth_ratio": uinf / u0, "t_half_H2_over_D": th,
                         "t_half_ell2_over_D": th / ell ** 2,
                         "t_half_slope005_H2_over_D": half(psi) if np.all(np.isfinite(psi)) else float("nan"),
                         "slope005_zero_plus": s0, "slope005_drained": sinf,
                         "decay_vs_growth_progress_max_dev": float(np.max(np.abs(phid - phi))),
                         "phi_at_t_1e-3": float(np.interp(-3, np.log10(t), phi)),
                         "phi_at_t_1": float(np.interp(0, np.log10(t), phi))})
            curves[(G, top)] = (phi, psi, g["uy"][:, 0], g["slope"][:, 1])
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    for (G, top), (phi, psi, uy, sl) in curves.items():
        if top != "drained":
            continue
        ell = 1.0 / G
        ax[0].semilogx(t, phi, label=f"ℓ/H = {ell:g}")
        ax[1].semilogx(t / ell ** 2, phi, label=f"ℓ/H = {ell:g}")
        ax[2].semilogx(t, sl, label=f"ℓ/H = {ell:g}")
    for (G, top), (phi, *_ ) in curves.items():
        if top == "sealed" and G == 0.1:
            ax[0].semilogx(t, phi, "k--", label="ℓ/H = 10, sealed")
    ax[0].set(xlabel="t / (H²/D)", ylabel="φ = (u_y(0,t) − u_y(0,0⁺)) / (u_y(0,∞) − u_y(0,0⁺))",
              title="ridge height, growth (decay: the same φ)")
    ax[1].set(xlabel="t / (ℓ²/D)", ylabel="φ", title="the same against ℓ²/D")
    ax[2].set(xlabel="t / (H²/D)", ylabel="slope at x = 0.05 H", title="tip slope, growth")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, OUT / "findings.png")
    plt.close(fig)
    return rows


def findings_md(rows) -> str:
    """The findings table (from ``findings.csv``'s rows), as markdown."""
    head = ("| ℓ/H | top | u_y(0,0⁺) | u_y(0,∞) | ratio | t½ / (H²/D) | t½ / (ℓ²/D) | "
            "t½ slope(0.05) / (H²/D) |\n|---|---|---|---|---|---|---|---|\n")
    body = "".join(f"| {r['ell_over_H']:g} | {r['top']} | {r['uy0_zero_plus']:.4g} | "
                   f"{r['uy0_drained']:.4g} | {r['growth_ratio']:.3g} | "
                   f"{r['t_half_H2_over_D']:.3g} | {r['t_half_ell2_over_D']:.3g} | "
                   f"{r['t_half_slope005_H2_over_D']:.3g} |\n" for r in rows)
    return ("# Poroelastic ridge: which time governs (exact solution, ν = 0.3, γ = 0.2, "
            "m = 1e−4, D = 1)\n\nt½: the time at which the progress φ = (u − u(0⁺))/(u(∞) − "
            "u(0⁺)) reaches 1/2 (u_y(0), or the slope at x = 0.05). Decay has the same φ "
            "(largest deviation in findings.csv). Written by scripts/bench_poroelastic.py; "
            "figure: findings.png.\n\n" + head + body)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-fem", action="store_true")
    ap.add_argument("--findings-only", action="store_true",
                    help="rewrite findings.csv/.md/.png only (the exact solution, ~1 min)")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    meta = {"command": " ".join(["scripts/bench_poroelastic.py", *sys.argv[1:]]),
            "git_commit": subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                                         capture_output=True, text=True).stdout.strip()}
    if args.findings_only:
        rows = findings()
        write_csv(OUT / "findings.csv", rows)
        atomic_write_text(OUT / "findings.md", findings_md(rows))
        write_study_json(OUT / "findings.json", meta)
        return
    t0 = time.perf_counter()
    write_csv(OUT / "limits.csv", limits())
    meta.update(exact_timing())
    rows = findings()
    write_csv(OUT / "findings.csv", rows)
    atomic_write_text(OUT / "findings.md", findings_md(rows))
    if not args.skip_fem:
        meta.update(fem_timing())
        write_csv(OUT / "fem.csv", fem_rows())
        write_csv(OUT / "fem_history.csv", HISTORY)
        write_csv(OUT / "time_order.csv", time_order())
    meta["bench_seconds"] = time.perf_counter() - t0
    write_study_json(OUT / "bench.json", meta)
    print(meta)


if __name__ == "__main__":
    main()
