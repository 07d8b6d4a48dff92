#!/usr/bin/env python
"""Issue 17's modal time method against stepping; writes ``results/modal/bench.{csv,json,png}``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_modal.py              # ~3 min loaded
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_modal.py --repeats 1 --set fem.degree=3
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_modal.py --frontier --solvers fem \
        --variants modal --tag _frontier          # the cheapest explicit mesh meeting 1e−6

The paper's growth history (``G = 0.1, G1 = 100, γ = 0.2, m = 1e−4, L = 50, t_end = 6``, the
default FEM mesh and BEM layout, the default time grid's 487 output times for both methods):
for each solver and time method the CPU seconds of the whole in-process run
(``ridge.api.run``, ``time.process_time``; fields off; the median of ``--repeats``; the
driver's static solve for the relaxed height included), the largest relative error over the
history of ``u_y,max`` and of the slope at ``x = 1e−2`` against the exact Fourier solution, the
modal basis (size, factorised moduli, back-substitutions, the estimated error) and the largest
difference between the modal and the stepped history (= the stepped run's time error).
``--set`` passes overrides to the FEM and BEM runs (e.g. ``fem.degree=3`` where that key
exists). The machine is 2 cores shared with other jobs: timings are under load.

FEM modal rows also split the CPU seconds (``time.process_time``, same median run): the
modal basis (``build``: its ``factorise``, ``back_substitute`` and ``error_bounds`` parts
from ``solver_info.time_method.cpu_s``), the FEM set-up before it (mesh from the cache,
forms, assembly, sampler: a ``FemSolver`` built alone) and the driver's separate static
solve for the relaxed height (``ridge.runner.driver._rescaled``: a whole second solver).
``--frontier`` runs on :data:`FRONTIER`, the cheapest explicit P3 mesh measured to meet
1e−6 in both errors (``results/modal/bench_frontier.csv``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.api import run  # noqa: E402
from ridge.runner.config import apply_overrides, parse_config  # noqa: E402
from ridge.runner.output import CsvStream, save_figure, software_versions, write_study_json, git_commit  # noqa: E402

OUT = ROOT / "results" / "modal"
#: the explicit P3 mesh of the 1e−6 frontier point (m = 1e−4): the default load and tip zones
#: (h_min = h_load = m/2, load zone 3m, tip zone to ℓ/5 = 1e−3 graded at 0.8), then h = 0.15 d
#: (default 0.4) up to h_max = 0.5 (default 1): 30176 DOFs. Scan (modal, loaded machine; DOFs,
#: max rel. error u_y,max / slope(1e−2)): rate 0.2 21272, 5.2e−7 / 4.9e−6; rate 0.15 30176,
#: 1.6e−7 / 6.4e−7; rate 0.12 40480, 7.3e−8 / 7.1e−7; h_min m/3, tip 0.6, rate 0.15 34550,
#: 1.2e−7 / 1.04e−6; h_min m/4, tip 0.4, rate 0.1 68856, 1.1e−8 / 1.2e−6. The slope at 1e−2
#: does not converge monotonically (mesh-irregularity noise, issue 17's femdef part)
FRONTIER = ["fem.degree=3", "mesh.h_min=5e-05", "mesh.h_load=5e-05",
            "mesh.load_radius=0.0003", "mesh.tip_radius=0.000999001", "mesh.tip_rate=0.8",
            "mesh.rate=0.15", "mesh.h_max=0.5"]
COLUMNS = ("uy_max", "slope_at_0.01")


def timed(raw: dict, repeats: int):
    """The run's result and the median CPU seconds of ``repeats`` in-process runs."""
    cfg = parse_config(raw)
    times, res = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        res = run(cfg)
        times.append(time.process_time() - t0)
    return res, statistics.median(times), times


def cpu_split(raw: dict, tm: dict) -> dict:
    """The FEM modal run's CPU seconds by part (module docstring)."""
    from ridge.fem.solver import FemSolver
    from ridge.runner.driver import time_grid
    from ridge.runner.solvers import create_solver
    from ridge.problem.parameters import Case

    cfg = parse_config(raw)
    x = np.array([0.0, 1e-2])
    t0 = time.process_time()
    FemSolver(cfg, x, time_grid(cfg))
    setup = time.process_time() - t0
    t0 = time.process_time()
    static = cfg.replace(case=Case.STATIC)
    next(iter(create_solver(static, x, None).run()))
    c = tm.get("cpu_s", {})
    return {"build_cpu_s": c.get("total", ""), "factorise_cpu_s": c.get("factorise", ""),
            "back_substitute_cpu_s": c.get("back_substitute", ""),
            "error_bounds_cpu_s": c.get("error_bounds", ""), "setup_cpu_s": setup,
            "static_cpu_s": time.process_time() - t0}


def rel_error(res, exact) -> dict:
    assert np.array_equal(res.history["t"], exact.history["t"])
    return {c: float(np.max(np.abs(res.history[c] / exact.history[c] - 1.0))) for c in COLUMNS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], dest="sets",
                    help="section.key=value for the FEM and BEM runs")
    ap.add_argument("--tag", default="", help="suffix of the output files (e.g. _p3)")
    ap.add_argument("--frontier", action="store_true",
                    help="the FEM on the FRONTIER mesh (added to --set)")
    ap.add_argument("--solvers", default="fem,bem")
    ap.add_argument("--variants", default="step,modal-1e-6,modal",
                    help="step, modal-<rtol> and/or modal (the default rtol)")
    args = ap.parse_args(argv)
    if args.frontier:
        args.sets = FRONTIER + args.sets
    OUT.mkdir(parents=True, exist_ok=True)

    base = {"case": "growth", "output": {"fields": False}}
    exact, t_exact, _ = timed({**base, "solver": "fourier"}, 1)
    rows, runs = [], {}
    variants = []
    for v in args.variants.split(","):
        if v == "step":
            variants.append(("step", {"method": "step"}))
        elif v == "modal":
            variants.append(("modal", {"method": "modal"}))
        else:
            variants.append(("modal", {"method": "modal", "modal_rtol": float(v.split("-", 1)[1])}))
    for solver in args.solvers.split(","):
        for name, time_keys in variants:
            raw = apply_overrides({**base, "solver": solver, "time": dict(time_keys)}, args.sets)
            res, cpu, all_cpu = timed(raw, args.repeats)
            info = res.summary["solver_info"]
            tm = info.get("time_method", {"method": "step"})
            row = {"solver": solver, "method": tm["method"],
                   "modal_rtol": parse_config(raw).time.modal_rtol if name == "modal" else "",
                   "cpu_s": cpu, **{f"err_{c}": v for c, v in rel_error(res, exact).items()},
                   "basis": tm.get("basis_size", tm.get("modes", "")),
                   "factorised_moduli": tm.get("factorised_moduli",
                                               len(tm.get("basis", {}).get("poles", [])) or ""),
                   "back_substitutions": tm.get("back_substitutions", ""),
                   "error_estimate": tm.get("error_estimate", tm.get("max_rel_diff_direct", "")),
                   "steps": res.summary["steps"], "dofs": info.get("dofs", info.get("unknowns", ""))}
            if solver == "fem" and tm["method"] == "modal":
                row.update(cpu_split(raw, tm))
            key = f"{solver}_{name}_{row['modal_rtol']}"
            runs[key] = {"row": row, "cpu_repeats": all_cpu, "time_method": tm,
                         "timings": info.get("timings", {}), "config": raw}
            if name == "modal" and f"{solver}_step_" in runs:
                step = runs[f"{solver}_step_"]["res"]
                row["vs_step"] = float(max(np.max(np.abs(res.history[c] / step.history[c] - 1))
                                           for c in COLUMNS))
            runs[key]["res"] = res
            rows.append(row)
            print({k: (f"{v:.3g}" if isinstance(v, float) else v) for k, v in row.items()},
                  flush=True)

    cols = ["solver", "method", "modal_rtol", "cpu_s", "err_uy_max", "err_slope_at_0.01",
            "vs_step", "basis", "factorised_moduli", "back_substitutions", "error_estimate",
            "steps", "dofs", "build_cpu_s", "factorise_cpu_s", "back_substitute_cpu_s",
            "error_bounds_cpu_s", "setup_cpu_s", "static_cpu_s"]
    table = CsvStream(OUT / f"bench{args.tag}.csv", cols)
    for r in rows:
        table.write({c: r.get(c, "") for c in cols})
    table.close()
    write_study_json(OUT / f"bench{args.tag}.json", {
        "case": "the paper's growth history (G=0.1, G1=100, gamma=0.2, m=1e-4, L=50, t_end=6)",
        "measure": "max over the history of |value/exact - 1|; CPU = time.process_time of the "
                   "whole in-process run, median of repeats, fields off",
        "load_note": "2-core machine shared with other jobs: timings are under load",
        "overrides": args.sets, "exact_cpu_s": t_exact, "versions": software_versions(),
        "commit": git_commit(),
        "runs": {k: {kk: vv for kk, vv in v.items() if kk != "res"} for k, v in runs.items()}})

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    t = exact.history["t"]
    for key, v in runs.items():
        res = v["res"]
        label = f"{v['row']['solver']} {v['row']['method']}" + (
            f" (rtol {v['row']['modal_rtol']:g})" if v["row"]["modal_rtol"] != "" else "")
        err = np.abs(res.history["uy_max"] / exact.history["uy_max"] - 1.0)
        axes[0].loglog(t[1:], err[1:], label=label)
        axes[1].loglog(v["row"]["cpu_s"], v["row"]["err_uy_max"], "o", label=label)
    axes[0].set_xlabel("t (units of η/G)")
    axes[0].set_ylabel("|u_y,max / exact − 1|")
    axes[0].set_title("error over the growth history")
    axes[1].set_xlabel("CPU s (median, in-process, loaded machine)")
    axes[1].set_ylabel("max |u_y,max / exact − 1|")
    axes[1].set_title("cost and accuracy")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, OUT / f"bench{args.tag}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
