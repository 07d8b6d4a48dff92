#!/usr/bin/env python
"""The apparent contact angle of a sessile drop against its size; writes ``results/axisymmetric/contact_angle*``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_contact_angle.py          # ~3 min, 1 core

The angle in which a drop of contact radius ``R`` is in equilibrium on the layer it deforms,
``γ cos θ − γ sin θ φ = γSV − γSL`` with ``φ`` the top's slope at the line
(:mod:`ridge.problem.wetting`, docs/theory/axisymmetric.md), from three static solves per drop
(:func:`ridge.runner.contact_angle.apparent`). The paper's line (``γ = 0.2``, ``m = 1e−4``),
axisymmetric, the relaxed modulus ``G`` (``ℓ = γs/G``), ``L = max(50, 2R + 24)``.

1. ``contact_angle.csv`` (exact, uniform tension: Young's angle 90°): ``θ`` for ``G H/γs = 0.01 …
   100`` and ``R/H = 0.01 … 100``; the progress ``ψ = (θ − θ_Y)/(θ_N − θ_Y)`` from Young's (0)
   to the small-drop limit (1, :func:`ridge.problem.wetting.neumann_angle`); each ``θ`` again
   with the refined quadrature of scripts/bench_axisymmetric.py (its self-convergence).
2. ``contact_angle_transition.csv``: per ``G``, the radius ``R½`` at which ``ψ = 1/2`` (log-
   interpolated), against ``ℓ = γs/G`` and against the thin layer's ``(ℓ H³/3)^{1/4}`` (the radius
   at which the layer's bending-free stiffness ``3G R²/H³`` per unit area meets the tension's
   ``γs/R²``).
3. ``contact_angle_fem.csv``: the FEM against the exact ``θ`` (uniform tension), and the FEM
   alone with ``[surface] gamma_inside = 0.9`` (Young's 60°; the exact solver carries no
   unequal tensions).
4. ``contact_angle.png``; ``contact_angle.json``: the worst numbers and the provenance.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.cli import configure_logging  # noqa: E402
from ridge.runner.contact_angle import apparent  # noqa: E402
from ridge.runner.output import save_figure, write_rows_csv, write_study_json  # noqa: E402

OUT = ROOT / "results" / "axisymmetric"
MODULI = (0.01, 0.1, 1.0, 10.0, 100.0)
RADII = tuple(float(r) for r in np.geomspace(0.01, 100.0, 17))
#: the refined quadrature of scripts/bench_axisymmetric.py (its exact self-convergence)
REFINED = {"panels_per_decade": 20, "nodes_per_panel": 14, "cutoff": 16.0, "bessel_switch": 16.0}
FEM_CASES = ((1.0, 0.05, 1.0), (1.0, 1.0, 1.0), (1.0, 10.0, 1.0), (0.1, 1.0, 1.0),
             (1.0, 0.05, 0.9), (1.0, 1.0, 0.9), (1.0, 10.0, 0.9))


def drop(G: float, R: float, solver: str = "fourier", fourier: dict | None = None, **extra) -> dict:
    L = max(50.0, 2 * R + 24.0)
    raw = {"solver": solver, "geometry": {"axisymmetric": True, "L": L},
           "material": {"G": G}, "load": {"drop_R": R}, **extra}
    if solver == "fourier":   # the first panel within 2/L (exact/options.py)
        raw["fourier"] = {"k_first": min(0.01, 1.0 / L), **(fourier or {})}
    return raw


def exact_rows() -> list[dict]:
    rows = []
    for G in MODULI:
        for R in RADII:
            a = apparent(drop(G, R))
            b = apparent(drop(G, R, fourier=REFINED))
            span = a["theta_neumann"] - a["theta_young"]
            rows.append({"G": G, "R": R, "RG_over_gamma_s": R * G, "theta_young": a["theta_young"],
                         "theta_apparent": a["theta_apparent"], "theta_neumann": a["theta_neumann"],
                         "progress": (a["theta_apparent"] - a["theta_young"]) / span,
                         "slope_at_line": a["slope_at_line"],
                         "refined_minus_default_deg": b["theta_apparent"] - a["theta_apparent"],
                         "law_misfit": a["law_misfit"]})
        print(f"G = {G:g}: {len(RADII)} drops", flush=True)
    return rows


def transition(rows: list[dict]) -> list[dict]:
    out = []
    for G in MODULI:
        rs = [r for r in rows if r["G"] == G]
        psi = np.array([r["progress"] for r in rs])
        lr = np.log([r["R"] for r in rs])
        cross = np.flatnonzero((psi[:-1] - 0.5) * (psi[1:] - 0.5) <= 0)
        R_half = math.nan
        if len(cross):
            i = cross[0]
            R_half = float(np.exp(lr[i] + (0.5 - psi[i]) * (lr[i + 1] - lr[i]) / (psi[i + 1] - psi[i])))
        ell = 1.0 / G
        out.append({"G": G, "ell": ell, "R_half": R_half, "R_half_over_ell": R_half / ell,
                    "R_half_over_thin_layer_scale": R_half / (ell / 3.0) ** 0.25,
                    "progress_at_smallest_R": float(psi[0]), "progress_at_largest_R": float(psi[-1])})
    return out


def fem_rows() -> list[dict]:
    rows = []
    for G, R, inside in FEM_CASES:
        t0 = time.perf_counter()
        f = apparent(drop(G, R, "fem", surface={"gamma_inside": inside}))
        seconds = time.perf_counter() - t0
        row = {"G": G, "R": R, "gamma_inside": inside, "theta_young": f["theta_young"],
               "theta_neumann": f["theta_neumann"], "theta_fem": f["theta_apparent"],
               "theta_exact": math.nan, "fem_minus_exact_deg": math.nan,
               "slope_fem": f["slope_at_line"], "law_misfit_fem": f["law_misfit"],
               "fem_seconds_four_solves": seconds}
        if inside == 1.0:
            e = apparent(drop(G, R))
            row.update(theta_exact=e["theta_apparent"],
                       fem_minus_exact_deg=f["theta_apparent"] - e["theta_apparent"])
        rows.append(row)
        print({k: (round(v, 7) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    return rows


def figure(rows: list[dict], fem: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for G in MODULI:
        rs = [r for r in rows if r["G"] == G]
        a.semilogx([r["R"] for r in rs], [r["theta_apparent"] for r in rs], "o-", ms=3,
                   label=f"G H/γs = {G:g}")
        b.semilogx([r["RG_over_gamma_s"] for r in rs], [r["progress"] for r in rs], "o-", ms=3,
                   label=f"G H/γs = {G:g}")
    th_n = rows[0]["theta_neumann"]
    a.axhline(90.0, color="k", lw=0.8, ls="--")
    a.axhline(th_n, color="k", lw=0.8, ls=":")
    a.text(0.012, 89.6, "Young", fontsize=8)
    a.text(0.012, th_n + 0.15, "Neumann (linearised)", fontsize=8)
    for r in fem:
        if r["gamma_inside"] == 1.0:
            a.plot(r["R"], r["theta_fem"], "kx", ms=7)
    a.plot([], [], "kx", label="FEM")
    a.set(xlabel="R / H", ylabel="apparent angle θ (°)",
          title="a sessile drop's angle, Young's 90° (γ = 0.2)")
    b.set(xlabel="R G / γs", ylabel="(θ − θ_Y)/(θ_N − θ_Y)", title="the same against R/ℓ")
    a.legend(fontsize=7), b.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, OUT / "contact_angle.png", dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--skip-fem", action="store_true", help="the exact solution only")
    args = ap.parse_args()
    configure_logging(quiet=True)   # the FEM's form compiler stays quiet (ridge.cli)
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = exact_rows()
    write_rows_csv(OUT / "contact_angle.csv", rows)
    trans = transition(rows)
    write_rows_csv(OUT / "contact_angle_transition.csv", trans)
    meta = {"command": " ".join(["scripts/bench_contact_angle.py", *sys.argv[1:]]),
            "moduli": MODULI, "radii": RADII, "refined_quadrature": REFINED,
            "exact_self_convergence_worst_deg": max(abs(r["refined_minus_default_deg"]) for r in rows),
            "law_misfit_worst": max(r["law_misfit"] for r in rows), "transition": trans}
    fem = []
    if not args.skip_fem:
        fem = fem_rows()
        write_rows_csv(OUT / "contact_angle_fem.csv", fem)
        meta["fem_minus_exact_worst_deg"] = max(abs(r["fem_minus_exact_deg"]) for r in fem
                                                if r["gamma_inside"] == 1.0)
    figure(rows, fem)
    meta["seconds"] = time.perf_counter() - t0
    write_study_json(OUT / "contact_angle.json", meta)
    print(f"wrote {OUT}/contact_angle* in {meta['seconds']:.0f} s")


if __name__ == "__main__":
    main()
