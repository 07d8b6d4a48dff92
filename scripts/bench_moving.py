#!/usr/bin/env python
"""Issue 13's targets and figures for a moving contact line; writes ``results/moving/``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_moving.py            # ~5 min on 1 core
    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_moving.py --skip-fem

1. Exact (the issue's case: Zener ``G = 0.3, G1 = 30, γ = 0.2, m = 1e−3``): the steady ridge at
   several speeds (``steady_ridge.png``), ``F_d(v)`` over eight decades with its maximum ``v*``
   refined by Brent's method in ``log v`` (``drag_vs_v.png``), the drag from the modes against
   its real-space quadrature, the cost of one steady profile (median of 5), the transient of the
   run ``v = 1, t_end = 10`` and its distance from the steady ridge at ``t_end``
   (``transient.png``).
2. FEM in the line's frame (``[load] frame = "line"``, fem/travel.py) on the issue's own case:
   the largest error over every step of ``uy_line`` and ``drag``, the state at ``t_end`` against
   the steady ridge, the energy balance, the CPU time; the time error by halving the step on
   ``t ≤ 1``; the stick–slip path at ``m = 1e−3``. Then the lab frame's reduced case (``m =
   0.02``, ``L = 30``, ``t_end = 2``, a fixed mesh refined along the path, steps of ``m/10`` of
   travel) as the cross-check.
3. ``v*`` by exact at both widths, and by the FEM marched at ``v*`` of the reduced case to
   ``t = 4`` (the exact transient is within 3e−5 of steady there).
4. A stick–slip path (``stick_slip_path.csv``), exact and FEM on the reduced case
   (``stick_slip.png``).

5. The BEM in the line frame (``bem_reference/travel.py``; ``--skip-bem``): the issue's case
   against the exact transient on the same grid at every step and against the steady ridge
   at ``t_end`` (``bem_transient.png``), its CPU time (median of 3, ``time.process_time``);
   the carry-over's refinement in the top spacing and in ``dt``, carrying ``w`` or ``u``
   (``bem_carry.csv``); the stick–slip path at ``m = 1e−3`` (``stick_slip_bem.png``); ``v*`` by
   the BEM (and by the FEM once it has the line frame: ``LOAD_REACH["fem"]["moving_line"]``)
   marched at five speeds, the three-solver table ``table.csv`` and
   ``drag_vs_v_solvers.png``.

Wall times are in-process runs (``run_single``) on a loaded 2-core machine.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.exact.moving import MovingLayer  # noqa: E402
from ridge.runner.config import parse_config  # noqa: E402
from ridge.runner.driver import run_single  # noqa: E402
from ridge.problem.observables import surface_grid  # noqa: E402
from ridge.runner.output import atomic_write_text, csv_line, save_figure, write_study_json  # noqa: E402
from ridge.problem.parameters import Parameters  # noqa: E402

OUT = ROOT / "results" / "moving"
RUNS = ROOT / "out" / "moving-runs"
TARGET = {"case": "moving", "material": {"G": 0.3, "G1": 30.0},
          "load": {"gamma": 0.2, "m": 1e-3, "velocity": 1.0}, "geometry": {"L": 50.0},
          "time": {"t_end": 10.0}, "output": {"probes": [-0.01, 0.01], "snapshots": [0.0, 10.0],
                                              "fields": False}}
#: the lab frame's reduced case (fixed mesh refined along the path): the cross-check
REDUCED = {"case": "moving", "material": {"G": 0.3, "G1": 30.0},
           "load": {"gamma": 0.2, "m": 0.02, "velocity": 1.0, "frame": "lab"},
           "geometry": {"L": 30.0},
           "time": {"t_end": 2.0, "dt_first": 1e-3, "dt_max": 2e-3},
           "output": {"probes": [-0.1, 0.1], "snapshots": [0.0, 2.0], "fields": False},
           "mesh": {"h_min": 4e-3, "h_max": 0.5}}


def merged(base: dict, **sections) -> dict:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for sec, vals in sections.items():
        if isinstance(vals, dict):
            out.setdefault(sec, {}).update(vals)
        else:
            out[sec] = vals
    return out


CPU: dict = {}  # run name -> CPU seconds of the run in this process (not for --reuse'd runs)
REUSE = False   # --reuse: read a finished run folder of the same config instead of rerunning


def run(raw: dict, name: str):
    import json

    cfg = parse_config(raw)
    done = RUNS / name / "summary.json"
    if REUSE and done.is_file() and \
            json.loads(done.read_text())["config"] == json.loads(json.dumps(cfg.as_dict())):
        summary = json.loads(done.read_text())
        wall = summary["wall_seconds"]
        cpu = RUNS / f"{name}.bench_cpu.json"
        if cpu.is_file():
            CPU[name] = json.loads(cpu.read_text())["cpu_seconds"]
    else:
        t0, c0 = time.perf_counter(), time.process_time()
        summary = run_single(cfg, RUNS / name, force=True, progress=False)
        wall = time.perf_counter() - t0
        CPU[name] = time.process_time() - c0   # in-process CPU time (the machine is shared)
        # beside the run folder, not in it: --force of the next run into it removes only
        # ridge's own files and refuses a folder holding any other
        write_study_json(RUNS / f"{name}.bench_cpu.json", {"cpu_seconds": CPU[name]})
    with open(RUNS / name / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    hist = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    return hist, summary, wall


def errors(h, ref) -> dict:
    """Largest error over every step: ``uy_line`` relative; ``drag`` relative where
    ``|drag| ≥ 1e−2 max|drag|`` and in units of ``max|drag|`` elsewhere (near its zeros: the
    start, where it rises from 0, and the reversals of a path) — the issue's measure."""
    assert np.array_equal(h["t"], ref["t"])
    uy = float(np.max(np.abs(h["uy_line"] / ref["uy_line"] - 1)))
    scale = np.max(np.abs(ref["drag"]))
    d = np.abs(h["drag"] - ref["drag"])
    big = np.abs(ref["drag"]) >= 1e-2 * scale
    return {"uy_line_rel": uy, "drag_rel_where_large": float(np.max(d[big] / np.abs(ref["drag"][big]))),
            "drag_abs_over_max_near_zero": float(np.max(d[~big]) / scale) if (~big).any() else 0.0,
            "drag_abs_over_max": float(np.max(d) / scale)}


def exact_part(res: dict, plt) -> dict:
    p = Parameters(G=0.3, G1=30.0, gamma=0.2, m=1e-3, L=50.0)
    layer = MovingLayer(p)
    # --- cost of one steady profile on the default sample grid (median of 5) -----------------
    x = surface_grid(p.L, p.m)
    costs = []
    for _ in range(5):
        t0 = time.perf_counter()
        lay = MovingLayer(p)
        lay.fields(lay.steady_amplitude(1.0), x)
        costs.append(time.perf_counter() - t0)
    res["exact_steady_profile_seconds_median"] = statistics.median(costs)
    res["exact_steady_profile_samples"] = len(x)
    # --- F_d(v) over eight decades, v* by Brent in log v -------------------------------------
    from scipy.optimize import minimize_scalar

    v = np.logspace(-4, 4, 161)
    d = np.array([layer.drag(layer.steady_amplitude(s))[0] for s in v])
    i = int(np.argmax(d))
    opt = minimize_scalar(lambda lv: -layer.drag(layer.steady_amplitude(10 ** lv))[0],
                          bracket=(np.log10(v[i - 1]), np.log10(v[i]), np.log10(v[i + 1])),
                          tol=1e-10)
    v_star = float(10 ** opt.x)
    U = layer.steady_amplitude(v_star)
    modal, direct = float(layer.drag(U)[0]), float(layer.drag_direct(U)[0])
    res["exact"] = {"v_star": v_star, "drag_star": modal, "drag_star_direct": direct,
                    "modal_vs_direct_rel": abs(modal - direct) / abs(modal)}
    res["drag_modal_vs_direct_rel_max_over_v"] = float(max(
        abs(layer.drag(layer.steady_amplitude(s))[0] / layer.drag_direct(
            layer.steady_amplitude(s))[0] - 1) for s in v[::10]))
    atomic_write_text(OUT / "drag_vs_v.csv", "v,drag\n" + "".join(
        f"{a!r},{b!r}\n" for a, b in zip(v, d)))
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.loglog(v, d, "k-")
    ax.plot([v_star], [modal], "ro")
    ax.annotate(f"v* = {v_star:.4g}\nF_d* = {modal:.4g}", (v_star, modal),
                textcoords="offset points", xytext=(10, -30))
    ax.set_xlabel("line speed v (H per η/G)")
    ax.set_ylabel("drag F_d (γs)")
    ax.set_title("steady drag, Zener G=0.3, G1=30, γ=0.2, m=1e-3", fontsize=9)
    save_figure(fig, OUT / "drag_vs_v.png")
    plt.close(fig)
    # --- the steady ridge at several speeds --------------------------------------------------
    xi = np.linspace(-3, 3, 1201)
    fig, ax = plt.subplots(figsize=(6, 3.8))
    rows = ["v,xi,uy\n"]
    for s in (0.0, 0.1, 0.5, v_star, 5.0, 50.0, 1e9):
        Us = layer.steady_amplitude(s) if s else layer.load_hat * layer.modes.Ainf
        uy = layer.fields(Us, xi)["uy"][0]
        lab = "v = 0 (relaxed)" if s == 0 else ("v → ∞ (G+G1)" if s > 1e8 else f"v = {s:.3g}")
        ax.plot(xi, uy, label=lab)
        rows += [f"{s!r},{a!r},{b!r}\n" for a, b in zip(xi, uy)]
    atomic_write_text(OUT / "steady_ridge.csv", "".join(rows))
    ax.set_xlabel("ξ = x − x0 (line moving to +x)")
    ax.set_ylabel("u_y")
    ax.legend(fontsize=7)
    ax.set_title("steady travelling ridge: it tilts and lags behind the line", fontsize=9)
    save_figure(fig, OUT / "steady_ridge.png")
    plt.close(fig)
    # --- the target transient (exact, through the driver) and its distance from steady ---------
    hist, summ, wall = run(merged(TARGET, solver="fourier"), "exact-target")
    steady, _, _ = run(merged(TARGET, solver="fourier", fourier={"steady": True}),
                       "exact-target-steady")
    res["exact_target"] = {"steps": len(hist["t"]) - 1, "wall_seconds": wall,
                           "t_end_vs_steady": {k: float(abs(hist[k][-1] / steady[k][0] - 1))
                                               for k in ("uy_line", "drag", "uy_peak")}}
    return hist, steady


#: the FEM in the line's frame (fem/travel.py) on the issue's case: the window meshed as the
#: static ridge (the physics defaults of meshes/defaults.py), steps of 1/TAU_STEPS of the
#: Maxwell time τ (the arms' relaxation and the tip's passage set the step, not m/v): at τ/4
#: the drag was 1.1e-3 of its max off exact, at τ/5 4.8e-4 (measured on this case)
LINE_MESH: dict = {}
TAU_STEPS = 5


def line_target(tau_steps: int = TAU_STEPS, **sections) -> dict:
    cfg = parse_config(merged(TARGET, solver="fem"))
    dt = cfg.material.arms[0].tau / tau_steps
    return merged(merged(TARGET, solver="fem", mesh=LINE_MESH, time={"dt_max": dt}), **sections)


def energy_summary(summ: dict) -> dict:
    e = summ["solver_info"]["energy"]
    return {k: e[k] for k in ("residual_over_work", "transported_over_work", "load_work")}


def fem_line_part(res: dict, exact_hist, exact_steady) -> dict:
    """The issue's own case in the line frame: every step against exact, ``t_end`` against the
    steady ridge, the energy balance, the CPU time; the time error by halving the step on the
    first unit of time; the stick–slip path at the issue's width."""
    fem, summ, wall = run(line_target(), "fem-line-target")
    ex, _, _ = run(merged(line_target(), solver="fourier"), "exact-line-target")  # same grid
    si = summ["solver_info"]
    out = {**errors(fem, ex), "steps": len(fem["t"]) - 1, "dofs": si["dofs"],
           "cells": si["cells"], "dt_max": summ["config"]["time"]["dt_max"],
           "wall_seconds": wall, "cpu_seconds": CPU.get("fem-line-target"),
           "t_end_vs_steady": {k: float(abs(fem[k][-1] / exact_steady[k][0] - 1))
                               for k in ("uy_line", "drag", "uy_peak")},
           "energy": energy_summary(summ), "transport_matrices":
               si["moving"].get("transport_matrices"), "timings": si["timings"]}
    res["fem_line_target"] = out
    # --- the same run at finer steps: the energy balance's price -----------------------------------
    finer = []
    for k in (7, 8, 2 * TAU_STEPS):
        fk_, sk_, wk_ = run(line_target(k), f"fem-line-target-tau{k}")
        ek_, _, _ = run(merged(line_target(k), solver="fourier"), f"exact-line-target-tau{k}")
        finer.append({"tau_steps": k, **errors(fk_, ek_), "steps": len(fk_["t"]) - 1,
                      "dt_max": sk_["config"]["time"]["dt_max"], "wall_seconds": wk_,
                      "cpu_seconds": CPU.get(f"fem-line-target-tau{k}"),
                      "energy": energy_summary(sk_)})
    res["fem_line_target_finer_steps"] = finer
    # --- the time error: the step halved, on t <= 1 ---------------------------------------------
    halving = []
    for k in (TAU_STEPS, 2 * TAU_STEPS):
        raw = line_target(k, time={"t_end": 1.0}, output={"snapshots": [0.0, 1.0]})
        h, sm, _ = run(raw, f"fem-line-t1-tau{k}")
        ex1, _, _ = run(merged(raw, solver="fourier"), f"exact-line-t1-tau{k}")  # its grid
        halving.append({"dt_max": sm["config"]["time"]["dt_max"], **errors(h, ex1),
                        "energy": energy_summary(sm), "cpu_seconds": CPU.get(f"fem-line-t1-tau{k}")})
    res["fem_line_halving_t1"] = halving
    # --- stick–slip at the width, in the line frame -----------------------------------
    path = OUT / "stick_slip_path.csv"
    raw = merged(TARGET, load={"velocity": 0.0, "path": str(path)}, geometry={"L": 50.0},
                 time={"t_end": 2.0}, output={"snapshots": [0.0, 2.0]})
    slip_speed = 3.0   # the path's fastest segment: 0.3 in 0.1
    tau = parse_config(merged(raw, solver="fem")).material.arms[0].tau
    fem_k, summ_k, wall_k = run(merged(raw, solver="fem", mesh=LINE_MESH,
                                       time={"dt_max": tau / (TAU_STEPS * slip_speed)}),
                                "fem-line-stick-slip")
    ex_k, _, _ = run(merged(raw, solver="fourier", time={"dt_max": tau / (TAU_STEPS * slip_speed)}),
                     "exact-stick-slip-m1e-3")
    res["fem_line_stick_slip"] = {**errors(fem_k, ex_k), "wall_seconds": wall_k,
                                  "cpu_seconds": CPU.get("fem-line-stick-slip"),
                                  "steps": len(fem_k["t"]) - 1, "energy": energy_summary(summ_k)}
    return {"target": fem, "stick_slip": (fem_k, ex_k)}


def fem_part(res: dict, plt, exact_hist, exact_steady) -> None:
    # --- the issue's own case, in the line frame ---------------------------------------------
    path = OUT / "stick_slip_path.csv"
    knots = [(0.0, 0.0), (0.3, 0.0), (0.4, 0.3), (0.8, 0.3), (0.9, 0.6), (1.3, 0.6),
             (1.4, 0.9), (2.0, 0.9)]
    atomic_write_text(path, "t,x0\n" + "".join(f"{a!r},{b!r}\n" for a, b in knots))
    line = fem_line_part(res, exact_hist, exact_steady)
    # --- reduced case against exact, lab frame (the cross-check) --------------------------------
    fem, summ, wall = run(merged(REDUCED, solver="fem"), "fem-reduced")
    ex, _, _ = run(merged(REDUCED, solver="fourier"), "exact-reduced")
    e = summ["solver_info"]["energy"]
    res["fem_reduced"] = {**errors(fem, ex), "steps": len(fem["t"]) - 1, "wall_seconds": wall,
                          "dofs": summ["solver_info"]["dofs"],
                          "energy_residual_over_work": e["residual_over_work"],
                          "load_work": e["load_work"]}
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    axs[0].plot(exact_hist["t"], exact_hist["drag"], "k-", label="exact, m = 1e-3")
    axs[0].axhline(exact_steady["drag"][0], color="k", ls=":", label="steady, m = 1e-3")
    axs[0].plot(ex["t"], ex["drag"], "b-", lw=3, alpha=0.4, label="exact, m = 0.02")
    axs[0].plot(fem["t"], fem["drag"], "r--", label="FEM lab frame, m = 0.02")
    axs[0].plot(line["target"]["t"], line["target"]["drag"], "g--",
                label="FEM line frame, m = 1e-3")
    axs[0].set_xlabel("t")
    axs[0].set_ylabel("drag F_d")
    axs[0].legend(fontsize=7)
    axs[1].plot(exact_hist["t"], exact_hist["uy_line"], "k-")
    axs[1].plot(ex["t"], ex["uy_line"], "b-", lw=3, alpha=0.4)
    axs[1].plot(fem["t"], fem["uy_line"], "r--")
    axs[1].plot(line["target"]["t"], line["target"]["uy_line"], "g--")
    axs[1].set_xlabel("t")
    axs[1].set_ylabel("u_y at the line")
    fig.suptitle("approach to the steady ridge after the line starts at v = 1", fontsize=9)
    save_figure(fig, OUT / "transient.png")
    plt.close(fig)
    # --- the energy balance with finer steps at the start and m/40 of travel a step ----------
    _, summ_e, wall_e = run(merged(REDUCED, solver="fem", time={"t_end": 0.3, "dt_first": 1e-4,
                                                                "dt_max": 5e-4},
                                   output={"snapshots": [0.0, 0.3]}), "fem-energy-fine")
    e = summ_e["solver_info"]["energy"]
    res["fem_energy_fine"] = {"dt_first": 1e-4, "dt_max": 5e-4, "t_end": 0.3,
                              "residual_over_work": e["residual_over_work"],
                              "load_work": e["load_work"], "wall_seconds": wall_e}
    # --- v* by the FEM (reduced width), marched to t = 4 -----------------------------------------
    p = Parameters(G=0.3, G1=30.0, gamma=0.2, m=0.02, L=50.0)
    lay = MovingLayer(p)
    from scipy.optimize import minimize_scalar
    opt = minimize_scalar(lambda lv: -lay.drag(lay.steady_amplitude(10 ** lv))[0],
                          bracket=(-0.5, 0.0, 0.5), tol=1e-10)
    v_star = float(10 ** opt.x)
    raw = merged(REDUCED, load={"velocity": v_star}, geometry={"L": 50.0},
                 time={"t_end": 4.0, "dt_first": 1e-3, "dt_max": 2e-3},
                 output={"snapshots": [0.0, 4.0]}, mesh={"rate": 0.3})
    fem_s, summ_s, wall_s = run(merged(raw, solver="fem"), "fem-vstar")
    ex_s, _, _ = run(merged(raw, solver="fourier"), "exact-vstar")
    res["reduced_v_star"] = {"v_star": v_star, "exact_drag_star": float(-opt.fun),
                             "exact_drag_t4": float(ex_s["drag"][-1]),
                             "fem_drag_t4": float(fem_s["drag"][-1]),
                             "fem_vs_exact_t4_rel": float(abs(fem_s["drag"][-1] /
                                                              ex_s["drag"][-1] - 1)),
                             "fem_t4_vs_steady_rel": float(abs(fem_s["drag"][-1] / -opt.fun - 1)),
                             **{f"run_{k}": v for k, v in errors(fem_s, ex_s).items()},
                             "wall_seconds": wall_s, "steps": len(fem_s["t"]) - 1,
                             "dofs": summ_s["solver_info"]["dofs"],
                             "energy_residual_over_work":
                                 summ_s["solver_info"]["energy"]["residual_over_work"]}
    # --- stick–slip ----------------------------------------------------------------------------
    # slips at v = 3: steps of 1e-3 keep the travel per step at m/7 (the grid lands on the knots)
    raw = merged(REDUCED, load={"velocity": 0.0, "path": str(path)}, geometry={"L": 40.0},
                 time={"dt_max": 1e-3})
    fem_k, summ_k, wall_k = run(merged(raw, solver="fem"), "fem-stick-slip")
    ex_k, _, _ = run(merged(raw, solver="fourier"), "exact-stick-slip")
    res["stick_slip_reduced"] = {**errors(fem_k, ex_k), "wall_seconds": wall_k,
                                 "energy_residual_over_work":
                                     summ_k["solver_info"]["energy"]["residual_over_work"]}
    fig, axs = plt.subplots(3, 1, figsize=(6, 6.5), sharex=True)
    axs[0].plot(ex_k["t"], ex_k["x0"], "k-")
    axs[0].set_ylabel("x0(t)")
    fl, el = line["stick_slip"]
    for ax, col in zip(axs[1:], ("drag", "uy_line")):
        ax.plot(ex_k["t"], ex_k[col], "b-", lw=3, alpha=0.4, label="exact, m = 0.02")
        ax.plot(fem_k["t"], fem_k[col], "r--", label="FEM lab frame, m = 0.02")
        ax.plot(el["t"], el[col], "k-", lw=3, alpha=0.3, label="exact, m = 1e-3")
        ax.plot(fl["t"], fl[col], "g--", label="FEM line frame, m = 1e-3")
        ax.set_ylabel(col)
    axs[1].legend(fontsize=7)
    axs[2].set_xlabel("t")
    fig.suptitle("stick–slip path (Zener G = 0.3, G1 = 30)", fontsize=9)
    save_figure(fig, OUT / "stick_slip.png")
    plt.close(fig)


def g(v, digits=3):
    return "—" if v is None else f"{v:.{digits}g}"


def bem_table_rows(res: dict) -> list[str]:
    """The ``v*`` table's rows of the line-frame BEM (and FEM, once it has the frame)."""
    bv, fv = res.get("bem_vstar"), res.get("fem_vstar")
    if not bv:
        return ["| 1e-3 | BEM | — | — | not run (--skip-bem) |"]
    how = (f"line frame, marched to t = {bv['t_end']:g} at 5 speeds (±0.03 decade), parabola "
           f"in log v (the same parabola on the exact steady drags: v* off by "
           f"{g(bv['parabola_error_v_star_rel'], 2)}, F_d by "
           f"{g(bv['parabola_error_drag_star_rel'], 2)}); the exact transient at t = "
           f"{bv['t_end']:g} is {g(bv['farthest_from_steady_rel'], 2)} from steady")
    out = []
    if fv:
        out.append(f"| 1e-3 | FEM (line frame) | {g(fv['v_star'], 6)} | {g(fv['drag_star'], 6)} | "
                   f"{how} |")
    out.append(f"| 1e-3 | BEM | {g(bv['v_star'], 6)} | {g(bv['drag_star'], 6)} | {how} |")
    return out


def bem_target_rows(res: dict) -> list[str]:
    """The issue's targets as the line-frame BEM meets them."""
    bt, bc, bs = res.get("bem_target"), res.get("bem_carry"), res.get("bem_stick_slip")
    if not bt:
        return ["| BEM, the same | not run (--skip-bem) |"]
    out = [
        f"| BEM, m = 1e-3, v = 1, t_end = 10: uy_line, drag within 1e-3 of exact at every step; "
        f"≤ 60 s | uy_line {g(bt['uy_line_rel'], 2)}; drag {g(bt['drag_rel_where_large'], 2)} "
        f"relative where ≥ 1e-2 of its max, {g(bt['drag_abs_over_max_near_zero'], 2)} of max "
        f"near 0; {bt['steps']} steps, {bt['unknowns']} unknowns, "
        f"{g(bt['cpu_seconds_median'], 3)} s CPU (median of {len(bt['cpu_seconds_runs'])}, "
        f"loaded machine) |",
        f"| BEM state at t_end within 1e-3 of the steady ridge | uy_line "
        f"{g(bt['t_end_vs_steady']['uy_line'], 2)}, drag {g(bt['t_end_vs_steady']['drag'], 2)},"
        f" uy_peak {g(bt['t_end_vs_steady']['uy_peak'], 2)} |",
    ]
    if bc:
        out.append(f"| BEM carry-over (bem_carry.csv) | observed order of the drag at t = 1 in "
                   f"the top spacing {g(bc['order_in_top_spacing_drag_t_end'], 2)}, in dt "
                   f"{g(bc['order_in_dt_drag_t_end'], 2)} / "
                   f"{g(bc['order_in_dt_drag_t_end_finer'], 2)} |")
    if bs:
        out.append(f"| BEM stick–slip path (m = 1e-3) | uy_line {g(bs['uy_line_rel'], 2)}, drag "
                   f"{g(bs['drag_rel_where_large'], 2)} rel / "
                   f"{g(bs['drag_abs_over_max_near_zero'], 2)} of max near its zeros |")
    return out


def write_report(res: dict) -> None:
    """``results/moving/README.md``: the table and the targets, from ``bench.json``'s numbers."""
    ex, red, fr = res["exact"], res.get("reduced_v_star", {}), res.get("fem_reduced", {})
    tgt, ft = res["exact_target"], res.get("fem_line_target", {})
    fh, fk = res.get("fem_line_halving_t1", []), res.get("fem_line_stick_slip", {})
    ss, en = res.get("stick_slip_reduced", {}), res.get("fem_energy_fine", {})
    ends = res.get("ends", {})
    lines = [
        "# A moving contact line: results (docs/theory/moving.md)",
        "",
        "Written by `scripts/bench_moving.py` (numbers in `bench.json`; timings on a 2-core "
        "machine shared with other jobs). Zener `G = 0.3, G1 = 30, γ = 0.2`.",
        "",
        "## Speed of the largest drag",
        "",
        "| m | solver | v* | F_d(v*) | how |",
        "|---|---|---|---|---|",
        f"| 1e-3 | exact | {g(ex['v_star'], 6)} | {g(ex['drag_star'], 6)} | steady ridge, Brent "
        f"in log v; modal vs real-space drag {g(ex['modal_vs_direct_rel'], 2)} |",
    ]
    lines += bem_table_rows(res)
    if red:
        lines += [
            f"| 0.02 | exact | {g(red['v_star'], 6)} | {g(red['exact_drag_star'], 6)} | steady "
            "ridge |",
            f"| 0.02 | FEM | {g(red['v_star'], 6)} (marched) | {g(red['fem_drag_t4'], 6)} | "
            f"marched to t = 4: {g(red['fem_vs_exact_t4_rel'], 2)} from the exact transient, "
            f"{g(red['fem_t4_vs_steady_rel'], 2)} from steady; {red['steps']} steps, "
            f"{red['dofs']} DOFs, {g(red['wall_seconds'], 3)} s |",
        ]
    lines += [
        "",
        "## The issue's targets",
        "",
        "| target | measured |",
        "|---|---|",
        f"| exact steady profile ≤ 1 s | {g(res['exact_steady_profile_seconds_median'], 2)} s "
        f"(median of 5, {res['exact_steady_profile_samples']} samples) |",
        f"| steady drag: modes vs real-space quadrature ≤ 1e-8 | "
        f"{g(res['drag_modal_vs_direct_rel_max_over_v'], 2)} (worst over 17 speeds, 1e-4…1e4) |",
        f"| marched state at t_end = 10 within 1e-3 of steady (exact, v = 1) | uy_line "
        f"{g(tgt['t_end_vs_steady']['uy_line'], 2)}, drag {g(tgt['t_end_vs_steady']['drag'], 2)}"
        f" ({tgt['steps']} steps, {g(tgt['wall_seconds'], 2)} s) |",
    ]
    if ft:
        lines += [
            f"| FEM line frame, m = 1e-3, v = 1, t_end = 10: uy_line, drag within 1e-3 of exact "
            f"at every step | uy_line {g(ft['uy_line_rel'], 2)}; drag "
            f"{g(ft['drag_rel_where_large'], 2)} relative where ≥ 1e-2 of its max, "
            f"{g(ft['drag_abs_over_max_near_zero'], 2)} of max near 0 ({ft['steps']} steps, "
            f"dt ≤ {g(ft['dt_max'], 3)}, {ft['dofs']} DOFs) |",
            f"| FEM line frame: state at t_end within 1e-3 of the steady ridge | uy_line "
            f"{g(ft['t_end_vs_steady']['uy_line'], 2)}, drag {g(ft['t_end_vs_steady']['drag'], 2)}"
            f", uy_peak {g(ft['t_end_vs_steady']['uy_peak'], 2)} |",
            f"| FEM line frame: energy balance ≤ 1e-4 of the load's work | "
            f"{g(ft['energy']['residual_over_work'], 2)} (the carry's transported energy "
            f"{g(ft['energy']['transported_over_work'], 2)} of the work, sampled) |",
            f"| FEM line frame ≤ 60 s | {g(ft['cpu_seconds'], 3)} s CPU in-process, "
            f"{g(ft['wall_seconds'], 3)} s wall (loaded machine) |",
        ]
        lines += [f"| FEM line frame at dt ≤ {g(t10['dt_max'], 3)} (τ/{t10['tau_steps']}), "
                  f"t_end = 10 | uy_line {g(t10['uy_line_rel'], 2)}, drag "
                  f"{g(t10['drag_abs_over_max'], 2)} of max, energy "
                  f"{g(t10['energy']['residual_over_work'], 2)}; {g(t10['cpu_seconds'], 3)} s CPU |"
                  for t10 in res.get("fem_line_target_finer_steps", [])]
        lines += [f"| FEM line frame, t ≤ 1, dt ≤ {g(h['dt_max'], 3)} (time error by halving) | "
                  f"uy_line {g(h['uy_line_rel'], 2)}, drag {g(h['drag_abs_over_max'], 2)} of max, "
                  f"energy {g(h['energy']['residual_over_work'], 2)} |" for h in fh]
    if fk:
        lines += [f"| FEM line frame, stick–slip (m = 1e-3): drag within 1e-3 of max|drag| | "
                  f"{g(fk['drag_abs_over_max'], 2)} of max; uy_line {g(fk['uy_line_rel'], 2)}; "
                  f"energy {g(fk['energy']['residual_over_work'], 2)} ({fk['steps']} steps, "
                  f"{g(fk['cpu_seconds'], 3)} s CPU) |"]
    lines += [
    ]
    lines += bem_target_rows(res)
    if fr:
        lines += [
            f"| FEM uy_line, drag within 1e-3 of exact at every step (reduced: m = 0.02, "
            f"t_end = 2, v = 1) | uy_line {g(fr['uy_line_rel'], 2)}; drag "
            f"{g(fr['drag_rel_where_large'], 2)} relative where ≥ 1e-2 of its max, "
            f"{g(fr['drag_abs_over_max_near_zero'], 2)} of max near 0 ({fr['steps']} steps, "
            f"{fr['dofs']} DOFs, {g(fr['wall_seconds'], 3)} s) |",
            f"| energy balance ≤ 1e-4 of the load's work | {g(fr['energy_residual_over_work'], 2)}"
            " at m/10 of travel a step; "
            + (f"{g(en['residual_over_work'], 2)} with dt_first = 1e-4, dt ≤ 5e-4 (m/40), "
               f"t_end = 0.3" if en else "") + " |",
        ]
    if ss:
        lines += [f"| stick–slip path (reduced) | uy_line {g(ss['uy_line_rel'], 2)}, drag "
                  f"{g(ss['drag_rel_where_large'], 2)} rel / {g(ss['drag_abs_over_max_near_zero'], 2)}"
                  f" of max near its zeros; energy {g(ss['energy_residual_over_work'], 2)} |"]
    if ends:
        lines += ["", "## Where the ends start to matter", "",
                  "Static FEM ridge (m = 0.02) with the clamped ends at a distance d from the "
                  "line, against the infinite layer (the last row is the FEM's own error):", "",
                  "| d | uy(0) | slope(0.1) |", "|---|---|---|"]
        lines += [f"| {r['end_distance']:g} | {g(r['uy0_rel'], 2)} | {g(r['slope_0.1_rel'], 2)} |"
                  for r in ends["static_fem_vs_infinite_layer"]]
        lines += ["", f"The path check's reach for this layer: {g(ends['ridge_reach_used_by_the_check'])}"
                  " (a line may come that close to an end)."]
    lines += ["", "Figures: `steady_ridge.png`, `drag_vs_v.png`, `transient.png`, "
              "`stick_slip.png` (data beside each as CSV where it is not a run folder; run "
              "folders in `out/moving-runs/`).", ""]
    atomic_write_text(OUT / "README.md", "\n".join(lines))


def ends_part(res: dict) -> None:
    """Where the clamped ends start to matter: the static FEM ridge (m = 0.02) with the ends at
    ``L/2`` from the line, against the infinite layer, ``uy(0)`` and the slope at 0.1; and the
    reach :func:`ridge.runner.moving_checks.ridge_reach` derives from the exact ridge for the same layer."""
    from ridge.problem.material import Material
    from ridge.runner.moving_checks import ridge_reach

    rows = []
    for L in (12.0, 16.0, 20.0, 24.0, 30.0, 40.0):
        raw = {"case": "static", "material": {"G": 0.3, "G1": 30.0}, "load": {"m": 0.02},
               "geometry": {"L": L}, "output": {"probes": [0.1], "fields": False},
               "mesh": {"h_min": 4e-3}}
        f, _, _ = run(merged(raw, solver="fem"), f"fem-ends-L{L:g}")
        e, _, _ = run(merged(raw, solver="fourier"), f"exact-ends-L{L:g}")
        rows.append({"end_distance": L / 2, "uy0_rel": float(f["uy_max"][0] / e["uy_max"][0] - 1),
                     "slope_0.1_rel": float(f["slope_at_0.1"][0] / e["slope_at_0.1"][0] - 1)})
    p = Parameters(G=0.3, G1=30.0, gamma=0.2, m=0.02, L=40.0)
    res["ends"] = {"static_fem_vs_infinite_layer": rows,
                   "ridge_reach_used_by_the_check": ridge_reach(p, Material.zener(0.3, 30.0),
                                                                (0.0,)),
                   "note": "FEM floor (its own discretisation error) is the value at the "
                           "largest end distance"}


# --- the BEM in the line frame (bem_reference/travel.py) ------------------------------------------
#: the BEM's steps from the physics: τ = G/G1 = 0.01 (the Maxwell arm's time) sets the step,
#: dt ≤ τ/10; the line's start (a kink of x0(t), the drag rises from 0 on τ) is graded from
#: dt_first = τ/1000 doubling every 32 steps (the default grid's blocks). Not m/v: the
#: window travels with the line, so the load never has to be resolved on its way.
BEM_TIME = {"dt_first": 1e-5, "dt_max": 1e-3}
#: the layout: the default's, with 200 top elements (the default 400 costs 4x per step for
#: errors already below 1e-4; the refinement is in bem_carry.csv)
BEM_LAYOUT = {"top": 200}


def run_cpu(raw: dict, name: str, repeats: int = 1):
    """:func:`run` with the in-process CPU seconds (``time.process_time``), the median of
    ``repeats`` runs, each with the BEM's assembled-system cache cleared (so every run pays
    its assembly)."""
    from ridge.bem import solver as bem_solver

    import json

    cpus, out = [], None
    side = RUNS / f"{name}.cpu.json"      # the CPU seconds of the run a --reuse reads back
    for _ in range(repeats):
        bem_solver._system.cache_clear()
        t0 = time.process_time()
        out = run(raw, name)
        cpus.append(time.process_time() - t0)
    if REUSE and side.is_file() and json.loads(side.read_text())["config"] == \
            out[1]["config"]:
        cpus = json.loads(side.read_text())["cpu_seconds_runs"]
    else:
        write_study_json(side, {"config": out[1]["config"], "cpu_seconds_runs": cpus})
    return (*out, statistics.median(cpus), cpus)


def carry_mode(mode: str):
    """Context: the BEM's line frame carries ``w = B u`` (``"w"``, the default) or ``u``."""
    import contextlib

    from ridge.bem.travel import TravellingBemSolver

    @contextlib.contextmanager
    def ctx():
        old = TravellingBemSolver.carry_mode
        TravellingBemSolver.carry_mode = mode
        try:
            yield
        finally:
            TravellingBemSolver.carry_mode = old
    return ctx()


def bem_target(res: dict, plt, exact_steady) -> dict:
    """The issue's case in the BEM's line frame: every step against the exact transient on
    the same grid, the state at ``t_end`` against the steady ridge, the CPU time (median of 3)."""
    raw = merged(TARGET, load={"frame": "line"}, time=BEM_TIME)
    bem, summ, _, cpu, cpus = run_cpu(merged(raw, solver="bem", bem=BEM_LAYOUT), "bem-target",
                                      repeats=1 if REUSE else 3)
    ex, _, _ = run(merged(raw, solver="fourier"), "exact-target-bem-grid")
    info = summ["solver_info"]
    res["bem_target"] = {
        **errors(bem, ex), "steps": len(bem["t"]) - 1, "unknowns": info["unknowns"],
        "layout": {**BEM_LAYOUT, "min_spacing": info["min_spacing"],
                   "top_growth_ratio": info["top_growth_ratio"]},
        "time": BEM_TIME, "elements": info["elements"], "carry": info["carry"],
        "factorisations": info["factorisations"],
        "t_end_vs_steady": {k: float(abs(bem[k][-1] / exact_steady[k][0] - 1))
                            for k in ("uy_line", "drag", "uy_peak")},
        "exact_t_end_vs_steady": {k: float(abs(ex[k][-1] / exact_steady[k][0] - 1))
                                  for k in ("uy_line", "drag")},
        "cpu_seconds_median": cpu, "cpu_seconds_runs": cpus,
        "note": "CPU seconds in-process (time.process_time) on a loaded 2-core machine",
    }
    fig, axs = plt.subplots(2, 2, figsize=(9, 5.5), sharex="col")
    for j, col in enumerate(("drag", "uy_line")):
        axs[0, j].plot(ex["t"], ex[col], "k-", lw=3, alpha=0.4, label="exact")
        axs[0, j].plot(bem["t"], bem[col], "r--", label="BEM, line frame")
        axs[0, j].axhline(exact_steady[col][0], color="k", ls=":", label="steady (exact)")
        axs[0, j].set_ylabel(col)
        scale = np.abs(ex[col]).max()
        axs[1, j].semilogy(bem["t"][1:], np.abs(bem[col] - ex[col])[1:] / scale, "r-")
        axs[1, j].set_ylabel(f"|BEM − exact| / max|{col}|")
        axs[1, j].set_xlabel("t")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("BEM in the line frame, issue's case (m = 1e-3, v = 1)", fontsize=9)
    save_figure(fig, OUT / "bem_transient.png")
    plt.close(fig)
    return bem


def bem_carry(res: dict) -> None:
    """What the carry-over costs: the issue's case to ``t = 1`` (the ridge near steady), the
    top refined (100, 200, 400 elements) and the step refined (``dt_max`` 2e-3 … 5e-4), carrying
    ``w`` or ``u``; beside each, the same layout's static error (``v = 0``: the layout's own
    error, without any carry). ``results/moving/bem_carry.csv``."""
    t_end = 1.0
    base = merged(TARGET, load={"frame": "line"}, time={**BEM_TIME, "t_end": t_end},
                  output={"snapshots": [0.0, t_end]})
    exact = {}
    rows = []
    cases = [("w", 200, 1e-3), ("w", 300, 1e-3), ("w", 400, 1e-3), ("u", 200, 1e-3),
             ("u", 400, 1e-3), ("w", 400, 2e-3), ("w", 400, 5e-4)]
    for mode, top, dt in cases:
        raw = merged(base, time={"dt_max": dt})
        if dt not in exact:
            exact[dt] = run(merged(raw, solver="fourier"), f"exact-carry-dt{dt:g}")[0]
        ex = exact[dt]
        with carry_mode(mode):
            b, summ, _, cpu, _ = run_cpu(merged(raw, solver="bem", bem={"top": top}),
                                         f"bem-carry-{mode}-{top}-{dt:g}")
        still = merged(raw, load={"velocity": 0.0}, time={"t_end": 1e-3, "dt_first": 1e-3,
                                                            "dt_max": 1e-3},
                       output={"snapshots": [0.0]})
        s_b = run(merged(still, solver="bem", bem={"top": top}), f"bem-static-{top}")[0]
        s_e = run(merged(still, solver="fourier"), "exact-static")[0]
        e = errors(b, ex)
        rows.append({"carry": mode, "top": top, "dt_max": dt, "steps": len(b["t"]) - 1,
                     "uy_line_rel_max": e["uy_line_rel"],
                     "drag_rel_where_large": e["drag_rel_where_large"],
                     "uy_line_rel_t_end": float(abs(b["uy_line"][-1] / ex["uy_line"][-1] - 1)),
                     "drag_rel_t_end": float(abs(b["drag"][-1] / ex["drag"][-1] - 1)),
                     "static_uy_line_rel": float(abs(s_b["uy_line"][0] / s_e["uy_line"][0] - 1)),
                     "cpu_seconds": cpu, "shifts": summ["solver_info"]["carry"]["shifts"],
                     "shift_operators": summ["solver_info"]["carry"]["operators"]})
        print("bem carry", rows[-1], flush=True)
    cols = list(rows[0])
    atomic_write_text(OUT / "bem_carry.csv", ",".join(cols) + "\n" + "".join(
        ",".join(repr(r[c]) if not isinstance(r[c], str) else r[c] for c in cols) + "\n"
        for r in rows))
    # the observed orders: in the top spacing (w, dt 1e-3) and in dt/τ (w, top 400)
    by = {(r["carry"], r["top"], r["dt_max"]): r for r in rows}

    def order(a, b, key, ratio=2.0):
        return float(np.log(by[a][key] / by[b][key]) / np.log(ratio))
    res["bem_carry"] = {
        "rows": rows,
        "order_in_top_spacing_drag_t_end": order(("w", 200, 1e-3), ("w", 400, 1e-3),
                                                 "drag_rel_t_end"),
        "order_in_dt_drag_t_end": order(("w", 400, 2e-3), ("w", 400, 1e-3), "drag_rel_t_end"),
        "order_in_dt_drag_t_end_finer": order(("w", 400, 1e-3), ("w", 400, 5e-4),
                                              "drag_rel_t_end"),
    }


def parabola_max(v, d):
    """The maximum of the parabola through ``(log v, d)`` (least squares): ``(v*, d*)``."""
    a, b, c = np.polyfit(np.log(v), d, 2)
    lv = -b / (2 * a)
    return float(np.exp(lv)), float(np.polyval([a, b, c], lv))


def bem_vstar(res: dict, plt) -> dict:
    """``v*`` by the BEM: marched in the line frame to ``t = 4`` at five speeds around the
    exact ``v*`` (±0.03 decade), the maximum of the parabola in ``log v`` through their final
    drags. How far from steady each run is: the exact transient at ``t = 4`` against the exact
    steady drag; the parabola's own error: the same fit to the exact steady drags."""
    from ridge.exact.moving import MovingLayer
    from ridge.problem.loads import Path as LinePath

    p = Parameters(G=0.3, G1=30.0, gamma=0.2, m=1e-3, L=50.0)
    layer = MovingLayer(p)
    v_ex = res["exact"]["v_star"]
    # ±0.03 decade: the parabola's own error is 1.8e-4 in v* (4e-7 in F_d) there, 2.0e-3 at
    # ±0.1 decade (measured on the exact steady drags, reported below)
    speeds = v_ex * 10 ** np.array([-0.03, -0.015, 0.0, 0.015, 0.03])
    t_end = 4.0
    rows = []
    for s in speeds:
        raw = merged(TARGET, load={"frame": "line", "velocity": float(s)},
                     time={**BEM_TIME, "t_end": t_end}, output={"snapshots": [0.0, t_end]})
        b, _, _, cpu, _ = run_cpu(merged(raw, solver="bem", bem=BEM_LAYOUT), f"bem-v{s:.6g}")
        steady = float(layer.drag(layer.steady_amplitude(float(s)))[0])
        transient = float(layer.drag(layer.amplitude(LinePath.constant_speed(float(s), t_end),
                                                     [t_end]))[0])
        rows.append({"v": float(s), "bem_drag_t_end": float(b["drag"][-1]),
                     "exact_drag_t_end": transient, "exact_steady_drag": steady,
                     "exact_t_end_from_steady_rel": abs(transient / steady - 1),
                     "bem_vs_exact_t_end_rel": abs(b["drag"][-1] / transient - 1),
                     "cpu_seconds": cpu})
        print("bem v*", rows[-1], flush=True)
    v = np.array([r["v"] for r in rows])
    vb, db = parabola_max(v, [r["bem_drag_t_end"] for r in rows])
    vs, ds = parabola_max(v, [r["exact_steady_drag"] for r in rows])
    res["bem_vstar"] = {"rows": rows, "t_end": t_end, "v_star": vb, "drag_star": db,
                        "parabola_on_exact_steady": {"v_star": vs, "drag_star": ds},
                        "parabola_error_v_star_rel": abs(vs / v_ex - 1),
                        "parabola_error_drag_star_rel": abs(ds / res["exact"]["drag_star"] - 1),
                        "farthest_from_steady_rel": max(r["exact_t_end_from_steady_rel"]
                                                        for r in rows)}
    return res["bem_vstar"]


def fem_vstar(res: dict) -> dict | None:
    """``v*`` by the FEM in the line frame, as :func:`bem_vstar` (the same speeds, ``t_end``
    and parabola); ``None`` (and a printed note) while the FEM carries no line frame
    (``LOAD_REACH["fem"]["moving_line"]``, issue 13's ``travelfem`` part)."""
    from ridge.problem.loads import LOAD_REACH

    if not LOAD_REACH["fem"]["moving_line"]:
        print("note: the FEM has no line frame yet (LOAD_REACH['fem']['moving_line'] is False); "
              "its v* row at m = 1e-3 is skipped (the lab-frame FEM at m = 0.02 is the "
              "reduced_v_star row)", flush=True)
        return None
    rows = []
    for r in res["bem_vstar"]["rows"]:
        raw = merged(TARGET, load={"frame": "line", "velocity": r["v"]},
                     time={**BEM_TIME, "t_end": res["bem_vstar"]["t_end"]},
                     output={"snapshots": [0.0, res["bem_vstar"]["t_end"]]})
        f, _, _, cpu, _ = run_cpu(merged(raw, solver="fem"), f"fem-line-v{r['v']:.6g}")
        rows.append({"v": r["v"], "fem_drag_t_end": float(f["drag"][-1]),
                     "fem_vs_exact_t_end_rel": abs(f["drag"][-1] / r["exact_drag_t_end"] - 1),
                     "cpu_seconds": cpu})
    vf, df = parabola_max(np.array([r["v"] for r in rows]), [r["fem_drag_t_end"] for r in rows])
    res["fem_vstar"] = {"rows": rows, "v_star": vf, "drag_star": df}
    return res["fem_vstar"]


def vstar_table(res: dict, plt) -> None:
    """``results/moving/table.csv``: ``v*`` and ``F_d(v*)`` by the three solvers, and the
    figure of the marched drags on the exact ``F_d(v)``."""
    ex, bv, fv = res["exact"], res["bem_vstar"], res.get("fem_vstar")
    far = bv["farthest_from_steady_rel"]
    rows = [("fourier", 1e-3, ex["v_star"], ex["drag_star"], "steady ridge, Brent in log v", 0.0)]
    if fv is not None:
        rows.append(("fem", 1e-3, fv["v_star"], fv["drag_star"],
                     f"line frame marched to t = {bv['t_end']:g} at 5 speeds, parabola in log v",
                     far))
    rows.append(("bem", 1e-3, bv["v_star"], bv["drag_star"],
                 f"line frame marched to t = {bv['t_end']:g} at 5 speeds, parabola in log v", far))
    red = res.get("reduced_v_star")
    if red:
        rows.append(("fem (lab frame)", 0.02, red["v_star"], red["fem_drag_t4"],
                     "lab frame marched to t = 4 at the exact v* of m = 0.02 (no search)",
                     red["fem_t4_vs_steady_rel"]))
    atomic_write_text(OUT / "table.csv", "solver,m,v_star,drag_star,how,from_steady_rel\n" + "".join(
        csv_line(row) + "\n" for row in rows))
    res["table"] = [dict(zip(("solver", "m", "v_star", "drag_star", "how", "from_steady_rel"), r))
                    for r in rows]
    # figure: the exact curve near v*, the BEM's (and FEM's) marched drags at t_end
    from ridge.exact.moving import MovingLayer

    layer = MovingLayer(Parameters(G=0.3, G1=30.0, gamma=0.2, m=1e-3, L=50.0))
    vv = ex["v_star"] * np.logspace(-0.3, 0.3, 61)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.semilogx(vv, [layer.drag(layer.steady_amplitude(s))[0] for s in vv], "k-",
                label="exact, steady")
    ax.semilogx([r["v"] for r in bv["rows"]], [r["bem_drag_t_end"] for r in bv["rows"]], "rs",
                mfc="none", label=f"BEM, line frame, t = {bv['t_end']:g}")
    if fv is not None:
        ax.semilogx([r["v"] for r in fv["rows"]], [r["fem_drag_t_end"] for r in fv["rows"]],
                    "b^", mfc="none", label=f"FEM, line frame, t = {bv['t_end']:g}")
    ax.plot([ex["v_star"]], [ex["drag_star"]], "ko")
    ax.plot([bv["v_star"]], [bv["drag_star"]], "r+", ms=12, label="BEM v* (parabola)")
    ax.set_xlabel("line speed v")
    ax.set_ylabel("drag F_d")
    ax.legend(fontsize=7)
    ax.set_title("the largest steady drag: exact, and the solvers marched in the line frame "
                 "(m = 1e-3)", fontsize=8)
    fig.tight_layout()
    save_figure(fig, OUT / "drag_vs_v_solvers.png")
    plt.close(fig)


def bem_stick_slip(res: dict, plt) -> None:
    """The stick–slip path of :func:`fem_part` (its CSV), BEM in the line frame against exact,
    at the issue's width ``m = 1e−3``."""
    path = OUT / "stick_slip_path.csv"
    if not path.is_file():
        knots = [(0.0, 0.0), (0.3, 0.0), (0.4, 0.3), (0.8, 0.3), (0.9, 0.6), (1.3, 0.6),
                 (1.4, 0.9), (2.0, 0.9)]
        atomic_write_text(path, "t,x0\n" + "".join(f"{a!r},{b!r}\n" for a, b in knots))
    # the slips start and stop abruptly (kinks of x0(t) at v = 3): the drag jumps on τ there,
    # and the grid, graded from t = 0 only, lands on the kinks without refining after them;
    # dt_max = τ/40 (2.0e-3 of the drag at τ/10, measured)
    raw = merged(TARGET, load={"frame": "line", "velocity": 0.0, "path": str(path)},
                 time={**BEM_TIME, "dt_max": 2.5e-4, "t_end": 2.0},
                 output={"snapshots": [0.0, 2.0]})
    b, _, _, cpu, _ = run_cpu(merged(raw, solver="bem", bem=BEM_LAYOUT), "bem-stick-slip")
    ex, _, _ = run(merged(raw, solver="fourier"), "exact-stick-slip-bem-grid")
    res["bem_stick_slip"] = {**errors(b, ex), "cpu_seconds": cpu, "steps": len(b["t"]) - 1}
    fig, axs = plt.subplots(3, 1, figsize=(6, 6.5), sharex=True)
    axs[0].plot(ex["t"], ex["x0"], "k-")
    axs[0].set_ylabel("x0(t)")
    for ax, col in zip(axs[1:], ("drag", "uy_line")):
        ax.plot(ex["t"], ex[col], "b-", lw=3, alpha=0.4, label="exact")
        ax.plot(b["t"], b[col], "r--", label="BEM, line frame")
        ax.set_ylabel(col)
    axs[1].legend(fontsize=7)
    axs[2].set_xlabel("t")
    fig.suptitle("stick–slip path, BEM in the line frame (m = 1e-3)", fontsize=9)
    save_figure(fig, OUT / "stick_slip_bem.png")
    plt.close(fig)


def bem_part(res: dict, plt, exact_steady) -> None:
    bem_target(res, plt, exact_steady)
    write_study_json(OUT / "bench.json", res)
    bem_carry(res)
    write_study_json(OUT / "bench.json", res)
    bem_stick_slip(res, plt)
    bem_vstar(res, plt)
    fem_vstar(res)
    vstar_table(res, plt)


#: the keys of bench.json each part writes (a skipped part keeps them from the last run)
FEM_KEYS = ("fem_line_target", "fem_line_target_finer_steps", "fem_line_halving_t1",
            "fem_line_stick_slip", "fem_reduced", "fem_energy_fine", "reduced_v_star",
            "stick_slip_reduced", "ends")
BEM_KEYS = ("bem_target", "bem_carry", "bem_stick_slip", "bem_vstar", "fem_vstar", "table")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-fem", action="store_true")
    ap.add_argument("--skip-bem", action="store_true")
    ap.add_argument("--reuse", action="store_true", help="reuse finished run folders in "
                    "out/moving-runs/ made with the same config")
    args = ap.parse_args()
    global REUSE
    REUSE = args.reuse
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    OUT.mkdir(parents=True, exist_ok=True)
    res: dict = {"machine": "2 cores shared by several jobs (timings under load)"}
    # a part skipped keeps its numbers of the last run that made them (bench.json)
    import json
    prev = json.loads((OUT / "bench.json").read_text()) if (OUT / "bench.json").is_file() else {}
    kept = (FEM_KEYS if args.skip_fem else ()) + (BEM_KEYS if args.skip_bem else ())
    res.update({k: prev[k] for k in kept if k in prev})
    hist, steady = exact_part(res, plt)
    write_study_json(OUT / "bench.json", res)
    if not args.skip_fem:
        fem_part(res, plt, hist, steady)
        ends_part(res)
    if not args.skip_bem:
        bem_part(res, plt, steady)
    write_study_json(OUT / "bench.json", res)
    write_report(res)
    print(__import__("json").dumps(res, indent=1))


if __name__ == "__main__":
    main()
