#!/usr/bin/env python3
"""Regenerate every panel of Figs 2–6 of Chan, Soft Matter 18, 7280 (2022), and results/REPORT.md.

    .venv/bin/python scripts/paper.py [--solvers fourier,fem,bem] [--out results] [--runs out/paper-runs]
                                      [--workers N | --scheduler ADDRESS]

Each panel is computed by every solver asked for (FEM and BEM at L = 50 with clamped ends, the
exact Fourier solution of the infinitely long layer overlaid) and written as
``results/paper/fig<N><panel>.png`` with its data as ``.csv`` (long format: solver, series, x, y).
The run folders go to ``--runs`` (scratch, not committed). Nothing here types in a number of the
paper: every finding in the report is computed from the runs.

Everything is written to a scratch folder ``<out>/.paper.tmp-*`` first and moved into ``<out>``
only when every step succeeded (:func:`publish`: ``paper/`` and ``render/`` renamed whole,
``REPORT.md`` replaced); a failure anywhere (a solver, the tip rendering) leaves ``<out>`` as it
was. A run of some figures only (``--figures 5``) refreshes their panels in ``paper/`` and
leaves ``REPORT.md``, ``findings.json``, ``agreement.json`` and ``render/`` alone (their
findings need every figure).

``paper/agreement.json`` is the three-way table of the report with the tolerance each value
is reproducible to; ``tests/test_paper.py`` recomputes it (and the exact solver's headline
values) from today's code and holds it to that tolerance, so a change of a default that moves
a committed number fails CI until ``make paper`` is rerun.

``--workers N`` / ``--scheduler ADDRESS`` compute the runs as studies of the executor
(:mod:`ridge.runner.executor`, docs/guide/studies.md) before the figures are drawn: the figures
are first planned — drawn into a scratch folder with every missing run standing in as NaN
(:class:`Pending`), which records the runs they ask for — and the recorded runs computed in
parallel; planning repeats until no figure asks for a missing run (a figure whose plan stops at
a stand-in asks for its later runs on the next round), then the figures are drawn from the runs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ridge.verification.compare import Run, load_run  # noqa: E402
from ridge.problem.schema import ConfigError  # noqa: E402
from ridge.runner.config import parse_config  # noqa: E402
from ridge.runner.driver import run_single  # noqa: E402
from ridge.runner.executor import Executor, Task, add_study_options  # noqa: E402
from ridge.problem.observables import late_time_rate, rescaled_height  # noqa: E402
from ridge.runner.output import atomic_write_text, csv_line, save_figure, write_json  # noqa: E402

SOLVER_STYLE = {"fourier": dict(ls="-", lw=2.2, alpha=0.45), "fem": dict(ls="--", lw=1.3),
                "bem": dict(ls=":", lw=1.6)}
SOLVER_NAME = {"fourier": "exact (Fourier, L = ∞)", "fem": "FEM (L = 50)", "bem": "BEM (L = 50)"}
PAPER = dict(G=0.1, G1=100.0, gamma=0.2, m=1e-4, L=50.0)


class Pending:
    """Stands in for a run not computed yet while the figures are planned: NaN everywhere."""

    class _Nan(dict):  # a history or a profile: NaN columns on eight times
        def __missing__(self, key):
            return np.full(8, np.nan) if key != "t" else np.linspace(0.0, 1.0, 8)

    class _Values(dict):  # a section of a summary: NaN values
        def __missing__(self, key):
            return math.nan

    class _Summary(dict):
        def __missing__(self, key):
            return Pending._Values()

    def __init__(self, out: Path):
        self.path, self.summary = out, Pending._Summary()
        self.history, self.profiles = Pending._Nan(), {0.0: Pending._Nan()}


class Study:
    """Runs a case with a solver once (cached by its config) and loads its outputs."""

    def __init__(self, solvers, runs_dir: Path, quiet: bool, executor: Executor | None = None):
        self.solvers, self.runs_dir, self.quiet = list(solvers), runs_dir, quiet
        self.wall: dict[str, float] = {s: 0.0 for s in self.solvers}
        self.count: dict[str, int] = {s: 0 for s in self.solvers}
        self.executor = executor
        self.wanted: dict[Path, tuple[str, dict]] | None = None  # planning: the missing runs
        self.made: set[Path] = set()  # the runs this process made (current whatever the tree)

    def raw(self, solver, case, t_end=6.0, snapshots=(0.0,), probes=(0.01, 1.0), ppd=40,
            sections=None, **params) -> dict:
        p = {**PAPER, **params}
        tau = p["G"] / p["G1"]
        raw = {"case": case, "solver": solver,
               "material": {"G": p["G"], "G1": p["G1"]}, "load": {"gamma": p["gamma"], "m": p["m"]},
               "geometry": {"L": p["L"]},
               "output": {"probes": list(probes), "points_per_decade": ppd, "fields": False,
                          "snapshots": [s for s in snapshots if s <= t_end]},
               **(sections or {}).get(solver, {})}
        if case != "static":
            raw["time"] = {"t_end": t_end, "dt_first": min(1e-5, tau / 100), "dt_max": min(0.05, t_end / 40)}
        if p["m"] < 1e-5:  # resolve a narrow load (the paper's Fig 4d)
            if solver == "fem":
                raw.setdefault("mesh", {}).update(h_min=p["m"] / 5)
            if solver == "bem":
                raw.setdefault("bem", {}).update(min_spacing=p["m"] / 100)
            raw["output"]["x_lo"] = p["m"] / 100
        return raw

    def get(self, solver, case, **kw) -> Run:
        """The run of ``solver`` on ``case``: a run folder of ``--runs`` is reused only when it
        was made by this very commit of the code (its summary's ``versions.ridge_git``, without
        ``+dirty``) or by this process: a run of older code, or of uncommitted changes in an
        earlier process, is made again."""
        raw = self.raw(solver, case, **kw)
        key = hashlib.sha1(json.dumps(raw, sort_keys=True).encode()).hexdigest()[:12]
        out = self.runs_dir / f"{solver}-{case}-{key}"
        if out not in self.made and not self._current(out / "summary.json"):
            if self.wanted is not None:
                self.wanted[out] = (solver, raw)
                return Pending(out)
            t0 = time.perf_counter()
            run_single(parse_config(raw), out, force=True, progress=not self.quiet)
            self.made.add(out)
            self.wall[solver] += time.perf_counter() - t0
            self.count[solver] += 1
        return load_run(out)

    @staticmethod
    def _current(summary: Path) -> bool:
        from ridge.runner.output import git_commit
        try:
            made_by = json.loads(summary.read_text())["versions"]["ridge_git"]
        except (OSError, ValueError, KeyError, TypeError):
            return False
        return made_by == git_commit() and not made_by.endswith("+dirty") and made_by != "unknown"

    def each(self, case, **kw):
        for solver in self.solvers:
            yield solver, self.get(solver, case, **kw)

    def prefetch(self, draw) -> None:
        """Plan ``draw(study, scratch)`` (the figures) and compute the runs it asks for on the
        executor, round after round, on one cluster, until it asks for none (the module
        docstring)."""
        with self.executor.session():
            rounds = 1
            while self._round(draw, rounds):
                rounds += 1

    def _round(self, draw, rounds: int) -> bool:
        """One round of :meth:`prefetch`: False when the plan asked for no missing run."""
        import tempfile

        self.wanted = {}
        try:
            with tempfile.TemporaryDirectory(prefix="ridge-paper-plan-") as scratch:
                draw(self, Path(scratch))
        finally:
            wanted, self.wanted = self.wanted, None
        if not wanted:
            return False
        again = [out.name for out in wanted if out in self.made]
        if again:  # a plan that asks for what it was given would loop for ever
            raise SystemExit(f"paper: round {rounds} asks again for runs it made: {', '.join(again)}")
        tasks = [Task(out.name, parse_config(raw), out) for out, (_, raw) in wanted.items()]
        outcomes = self.executor.map(tasks, desc=f"paper runs, round {rounds}",
                                     progress=not self.quiet)
        bad = [o for o in outcomes if not o.ok]
        if bad:
            raise SystemExit("paper: " + "; ".join(f"{o.name} ({o.status}): {o.error}"
                                                   for o in bad))
        self.made.update(wanted)
        for (solver, _), o in zip(wanted.values(), outcomes):
            self.wall[solver] += o.summary["wall_seconds"]
            self.count[solver] += 1
        print(f"paper: round {rounds}: {len(tasks)} runs", flush=True)
        return True


class Panel:
    """One figure panel: curves per (solver, series), written as PNG + CSV."""

    def __init__(self, name: str, xlabel: str, ylabel: str, title: str, xlog=False, ylog=False):
        self.name, self.title = name, title
        self.fig, self.ax = plt.subplots(figsize=(5.2, 3.9))
        self.ax.set_xlabel(xlabel)
        self.ax.set_ylabel(ylabel)
        if xlog:
            self.ax.set_xscale("log")
        if ylog:
            self.ax.set_yscale("log")
        self.rows: list[str] = ["solver,series,x,y"]
        self.series: list[str] = []
        self.solvers: list[str] = []

    def curve(self, solver: str, series: str, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if series not in self.series:
            self.series.append(series)
        if solver not in self.solvers:
            self.solvers.append(solver)
        color = f"C{self.series.index(series) % 10}"
        self.ax.plot(x, y, color=color, **SOLVER_STYLE[solver])
        self.rows += [csv_line((solver, series, f"{a:.10g}", f"{b:.10g}")) for a, b in zip(x, y)]

    def save(self, out: Path):
        from matplotlib.lines import Line2D
        handles = [Line2D([], [], color=f"C{i % 10}", lw=2) for i in range(len(self.series))]
        handles += [Line2D([], [], color="k", **SOLVER_STYLE[s]) for s in self.solvers]
        labels = self.series + [SOLVER_NAME[s] for s in self.solvers]
        self.ax.legend(handles, labels, fontsize=7, ncol=2 if len(labels) > 6 else 1)
        self.ax.set_title(self.title, fontsize=9)
        self.fig.tight_layout()
        save_figure(self.fig, out / f"{self.name}.png")
        plt.close(self.fig)
        atomic_write_text(out / f"{self.name}.csv", "\n".join(self.rows) + "\n")


def hist(run: Run, name: str):
    t = run.history["t"]
    sel = t > 0
    return t[sel], run.history[name][sel]


def profile_series(run: Run, t: float):
    if isinstance(run, Pending):
        return Pending._Nan()
    for s, prof in run.profiles.items():
        if s == t or math.isclose(s, t, rel_tol=1e-9):
            return prof
    raise KeyError(f"no profile at t = {t} in {run.path}")


# --- Fig 2: profiles during growth and decay -----------------------------------------------
SNAP = (0.0, 0.001, 0.01, 0.02, 0.1, 0.5, 1.0, 2.0, 6.0)


def fig2(study: Study, out: Path, findings: dict):
    for case, tag in (("growth", "a"), ("decay", "b")):
        p = Panel(f"fig2{tag}", "t̃", "Γ(t)/γ", f"Fig 2{tag}: load history ({case})")
        t = np.array([-1.0, -1e-9, 0.0, 6.0])
        g = np.array([0, 0, 1, 1]) if case == "growth" else np.array([1, 1, 0, 0])
        p.ax.step(t, g, where="post", color="k")
        p.rows += [csv_line(("load", case, float(a), int(b))) for a, b in zip(t, g)]
        p.ax.set_xlim(-1, 6)
        save_figure(p.fig, out / f"{p.name}.png")
        plt.close(p.fig)
        atomic_write_text(out / f"{p.name}.csv", "\n".join(p.rows) + "\n")
    for case, (ty, tx) in (("growth", ("c", "e")), ("decay", ("d", "f"))):
        py = Panel(f"fig2{ty}", "x̃", "ũ_y(x̃, 0, t̃)", f"Fig 2{ty}: {case}, G̃=0.1, G̃1=100, γ̃=0.2")
        px = Panel(f"fig2{tx}", "x̃", "ũ_x(x̃, 0, t̃)", f"Fig 2{tx}: {case}, G̃=0.1, G̃1=100, γ̃=0.2")
        for solver, run in study.each(case, snapshots=SNAP):
            if case == "decay":  # t = 0⁻: the relaxed static ridge the decay starts from
                st = study.get(solver, "static")
                prof = next(iter(st.profiles.values()))
                sel = np.abs(prof["x"]) <= 5
                py.curve(solver, "t=0−", prof["x"][sel], prof["uy"][sel])
                px.curve(solver, "t=0−", prof["x"][sel], prof["ux"][sel])
            for t in (0.0, 0.1, 0.5, 1.0, 2.0, 6.0):
                prof = profile_series(run, t)
                sel = np.abs(prof["x"]) <= 5
                label = "t=0+" if t == 0 else f"t={t:g}"
                py.curve(solver, label, prof["x"][sel], prof["uy"][sel])
                px.curve(solver, label, prof["x"][sel], prof["ux"][sel])
        py.save(out)
        px.save(out)


# --- Fig 3: characteristic quantities -------------------------------------------------------
def fig3(study: Study, out: Path, findings: dict):
    for case, (ta, tc) in (("growth", ("a", "c")), ("decay", ("b", "d"))):
        pa = Panel(f"fig3{ta}", "t̃", "displacement", f"Fig 3{ta}: {case}, G̃ = 0.1", xlog=True)
        pc = Panel(f"fig3{tc}", "t̃", "position", f"Fig 3{tc}: {case}, G̃ = 0.1", xlog=True)
        for solver, run in study.each(case, snapshots=SNAP):
            t, h = hist(run, "uy_max")
            pa.curve(solver, "ũ_y,max", t, h)
            pa.curve(solver, "|ũ_y,min|", t, np.abs(hist(run, "uy_min")[1]))
            pa.curve(solver, "ũ_x,max", t, hist(run, "ux_max")[1])
            pc.curve(solver, "|x̃_min|", t, np.abs(hist(run, "x_min")[1]))
            pc.curve(solver, "|x̃_max|", t, np.abs(hist(run, "x_max")[1]))
            f = findings.setdefault(solver, {})
            f[f"|x_min| at 0+ ({case})"] = abs(run.history["x_min"][0])
            f[f"|x_max| at 0+ ({case})"] = abs(run.history["x_max"][0])
            f[f"|x_min| grows during {case}"] = bool(np.all(np.diff(np.abs(run.history["x_min"])) > -1e-9))
        pa.save(out)
        pc.save(out)
    for case, tag, sym in (("growth", "e", "ũ_g"), ("decay", "f", "ũ_d")):
        p = Panel(f"fig3{tag}", "t̃", sym, f"Fig 3{tag}: {case}, G̃1 = 100, γ̃ = 0.2", ylog=True)
        for G in (0.01, 0.1, 1.0):
            for solver, run in study.each(case, G=G, t_end=8.0, snapshots=()):
                t, h = run.history["t"], run.history["uy_max"]
                h_inf = study.get(solver, "static", G=G).history["uy_max"][0] if case == "growth" else 0.0
                u = rescaled_height(h, h[0], h_inf)
                p.curve(solver, f"G̃={G:g}", t, u)
                rate = late_time_rate(t, u, 2.0, 6.0)
                findings.setdefault(solver, {})[f"late-time rate of {sym} on [2, 6], G̃={G:g}"] = rate
        p.save(out)


# --- Fig 4: static ridges over G ------------------------------------------------------------
G_SWEEP = (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0, 10000.0)
PROBES4 = (1e-4, 1e-3, 1e-2, 0.1, 1.0)


def _num(v) -> float:
    """JSON null (a NaN when written) back to NaN."""
    return math.nan if v is None else float(v)


def _loglog_slope(x, y, lo, hi):
    x, y = np.asarray(x, float), np.asarray(y, float)
    sel = (x >= lo) & (x <= hi) & (y > 0)
    return float(np.polyfit(np.log(x[sel]), np.log(y[sel]), 1)[0]) if sel.sum() >= 2 else math.nan


def fig4(study: Study, out: Path, findings: dict):
    pa = Panel("fig4a", "G̃", "ũ_y,max(t̃ → ∞)", "Fig 4a: static ridge height", xlog=True, ylog=True)
    pb = Panel("fig4b", "x̃", "ũ_y − ũ_y,max", "Fig 4b: static tip, |x̃| < 0.01")
    pc = Panel("fig4c", "x̃", "∂ũ_y/∂x̃", "Fig 4c: static slope", xlog=True)
    for solver in study.solvers:
        heights = []
        for G in G_SWEEP:
            run = study.get(solver, "static", G=G, probes=PROBES4, ppd=60)
            heights.append(run.history["uy_max"][0])
            prof = next(iter(run.profiles.values()))
            sel = np.abs(prof["x"]) <= 0.01
            pb.curve(solver, f"G̃={G:g}", prof["x"][sel], prof["uy"][sel] - run.history["uy_max"][0])
            sel = prof["x"] > 0
            pc.curve(solver, f"G̃={G:g}", prof["x"][sel], prof["slope"][sel])
        pa.curve(solver, "ridge height", G_SWEEP, heights)
        findings.setdefault(solver, {})["exponent of uy_max(G), G = 100…10⁴"] = \
            _loglog_slope(G_SWEEP, heights, 99, 1e4 + 1)
    for p in (pa, pb, pc):
        p.save(out)

    # (d) x_γ over G with a narrow load, and the inset: the slope for two load widths at G = 1e3
    m_narrow = 1e-7
    pd = Panel("fig4d", "G̃", "x̃_γ", f"Fig 4d: constant-slope region (m̃ = {m_narrow:g}, 1 % of −γ̃/2)",
               xlog=True, ylog=True)
    pi = Panel("fig4d_inset", "x̃", "∂ũ_y/∂x̃", "Fig 4d inset: G̃ = 1000, two load widths", xlog=True)
    for solver in study.solvers:
        xg = []
        for G in G_SWEEP:
            run = study.get(solver, "static", G=G, m=m_narrow, probes=(0.01,), ppd=40)
            xg.append(_num(run.summary["final"]["x_gamma"]))
        pd.curve(solver, "x̃_γ", G_SWEEP, xg)
        f = findings.setdefault(solver, {})
        f["exponent of x_gamma(G), G = 10…10⁴"] = _loglog_slope(G_SWEEP, xg, 9, 1e4 + 1)
        f["x_gamma at G = 1 (m = 1e-7)"] = xg[G_SWEEP.index(1.0)]
        f["theta_s at G = 0.1, static (deg)"] = study.get(solver, "static", probes=PROBES4, ppd=60).summary["final"]["theta_s"]
        for m in (1e-4, m_narrow):
            run = study.get(solver, "static", G=1000.0, m=m, probes=(0.01,), ppd=40)
            prof = next(iter(run.profiles.values()))
            sel = prof["x"] > 0
            pi.curve(solver, f"m̃={m:g}", prof["x"][sel], prof["slope"][sel])
    pd.save(out)
    pi.save(out)


# --- Fig 5: the tip during growth -----------------------------------------------------------
def _slope_vs_x(study, panel, case, times, **kw):
    for solver, run in study.each(case, snapshots=times, **kw):
        for t in times:
            prof = profile_series(run, t)
            sel = prof["x"] > 0
            panel.curve(solver, "t=0+" if t == 0 else f"t={t:g}", prof["x"][sel], prof["slope"][sel])


def fig5(study: Study, out: Path, findings: dict):
    pa = Panel("fig5a", "x̃", "∂ũ_y/∂x̃", "Fig 5a: growth, G̃ = 0.1, G̃1 = 100", xlog=True)
    _slope_vs_x(study, pa, "growth", (0.0, 0.001, 0.02, 0.1, 1.0, 6.0))
    pa.save(out)
    pb = Panel("fig5b", "x̃", "∂ũ_y/∂x̃", "Fig 5b: growth, G̃ = 10³, G̃1 = 10⁴", xlog=True)
    _slope_vs_x(study, pb, "growth", (0.0, 0.01, 0.1, 1.0, 6.0), G=1000.0, G1=10000.0)
    pb.save(out)

    pc = Panel("fig5c", "t̃/G̃ = tγs/(ηH)", "∂ũ_y/∂x̃ at x̃ = 0.01", "Fig 5c: growth, G̃1 = 100",
               xlog=True)
    curves = {}
    for G in (0.01, 0.1, 1.0):
        for solver, run in study.each("growth", G=G, t_end=min(6.0, 20 * G), snapshots=()):
            t, s = hist(run, "slope_at_0.01")
            pc.curve(solver, f"G̃={G:g}", t / G, s)
            curves.setdefault(solver, []).append((t / G, s))
    pc.save(out)
    for solver, cs in curves.items():  # collapse: spread of the curves on a common t/G grid
        for lo, hi in ((1e-3, 0.1), (1e-3, 5.0)):
            grid = np.geomspace(lo, hi, 60)
            vals = np.array([np.interp(np.log(grid), np.log(a), b) for a, b in cs])
            findings.setdefault(solver, {})[
                f"collapse of slope(0.01) vs t/G, G = 0.01…1, t/G in [{lo:g}, {hi:g}] (max spread / |slope|)"] = \
                float(np.max(np.ptp(vals, axis=0) / np.abs(vals).max(axis=0)))

    pd = Panel("fig5d", "t̃/G̃", "∂ũ_y/∂x̃ at x̃ = 0.01", "Fig 5d: growth, G̃ = 0.01", xlog=True)
    for G1 in (10.0, 100.0, 1000.0):
        for solver, run in study.each("growth", G=0.01, G1=G1, t_end=0.2, snapshots=()):
            t, s = hist(run, "slope_at_0.01")
            pd.curve(solver, f"G̃1={G1:g}", t / 0.01, s)
    pd.save(out)

    pe = Panel("fig5e", "t̃/G̃", "(∂ũ_y/∂x̃)/(γ̃/2) at x̃ = 0.01", "Fig 5e: growth, G̃ = 0.1, G̃1 = 100",
               xlog=True)
    spread = {}
    for gamma in (0.1, 0.2, 0.4):
        for solver, run in study.each("growth", gamma=gamma, t_end=2.0, snapshots=()):
            t, s = hist(run, "slope_at_0.01")
            pe.curve(solver, f"γ̃={gamma:g}", t / 0.1, s / (gamma / 2))
            spread.setdefault(solver, []).append(s / (gamma / 2))
    pe.save(out)
    for solver, cs in spread.items():
        a = np.array(cs)
        findings.setdefault(solver, {})["slope(0.01)/(gamma/2) independent of gamma (max spread)"] = \
            float(np.max(np.ptp(a, axis=0)))


# --- Fig 6: the tip during decay ------------------------------------------------------------
def fig6(study: Study, out: Path, findings: dict):
    pa = Panel("fig6a", "x̃", "∂ũ_y/∂x̃", "Fig 6a: decay, G̃ = 0.1, G̃1 = 100", xlog=True)
    _slope_vs_x(study, pa, "decay", (0.0, 0.001, 0.02, 0.1, 1.0, 6.0))
    pa.save(out)
    for tag, xo in (("b", 0.01), ("c", 1.0)):
        p = Panel(f"fig6{tag}", "t̃/G̃", f"|∂ũ_y/∂x̃| at x̃ = {xo:g}", f"Fig 6{tag}: decay, G̃1 = 100",
                  xlog=True, ylog=True)
        for G in (0.1, 0.01):
            for solver, run in study.each("decay", G=G, t_end=min(6.0, 60 * G), snapshots=()):
                t, s = hist(run, f"slope_at_{xo:g}")
                p.curve(solver, f"G̃={G:g}", t / G, np.abs(s))
        p.save(out)
    for tag, xo in (("d", 0.01), ("e", 1.0)):
        p = Panel(f"fig6{tag}", "t̃/G̃", f"(∂ũ_y/∂x̃)/(γ̃/2) at x̃ = {xo:g}", f"Fig 6{tag}: decay, G̃ = 0.01",
                  xlog=True)
        for gamma in (0.1, 0.2, 0.4):
            for solver, run in study.each("decay", G=0.01, gamma=gamma, t_end=0.6, snapshots=()):
                t, s = hist(run, f"slope_at_{xo:g}")
                p.curve(solver, f"γ̃={gamma:g}", t / 0.01, s / (gamma / 2))
        p.save(out)


# --- agreement and report -------------------------------------------------------------------
def agreement(study: Study) -> list[dict]:
    """Three-way agreement on ridge height and tip slope: growth (every step) and static."""
    rows = []
    for case in ("growth", "static"):
        runs = {s: study.get(s, case, snapshots=SNAP) for s in study.solvers}
        pairs = [(a, b) for a in study.solvers for b in study.solvers if a < b]
        for a, b in pairs:
            ra, rb = runs[a], runs[b]
            ta, tb = ra.history["t"], rb.history["t"]
            if len(ta) != len(tb) or not np.allclose(ta, tb, rtol=1e-12):
                continue
            for name in ("uy_max", "slope_at_0.01", "slope_at_1"):
                ya, yb = ra.history[name], rb.history[name]
                scale = np.abs(yb) if name != "slope_at_1" else np.full_like(yb, np.abs(yb).max())
                rows.append({"case": case, "pair": f"{a} vs {b}", "observable": name,
                             "max_rel": float(np.max(np.abs(ya - yb) / scale)),
                             "relative_to": "pointwise" if name != "slope_at_1" else "max |value|"})
    return rows


#: The tolerance of each value of ``agreement.json``: an absolute one on the relative
#: differences. FEM runs of the paper's growth case on dolfinx 0.5.2 / PETSc 3.18 and 0.9.0 /
#: PETSc 3.22 agree within 2.9e-10 relative in every observable (fem/README.md), serial and
#: two MPI ranks within 1e-10 of the scale (tests/test_fem_mpi.py), so a relative difference
#: is reproducible to about 3e-10; 1e-8 leaves 30x of that, and a default that moves the
#: agreement (7.9e-5 → 2.5e-6 for the FEM's P2 → P3 modal) moves it by far more.
AGREEMENT_ATOL = 1e-8
#: The exact solver's headline values (relative tolerance): its quadrature is refined to
#: 7e-15 (README's accuracy table), its values reproducible to a few ulps.
EXACT_RTOL = 1e-12
COMMAND = "make paper  (scripts/paper.py --out results --runs out/paper-runs)"


def exact_headline(study: Study) -> list[dict]:
    """The exact solver's values behind the three-way table: ``uy_max`` and the slopes at the
    end of the growth (t = 6) and of the static ridge."""
    rows = []
    for case in ("growth", "static"):
        run = study.get("fourier", case, snapshots=SNAP)
        for name in ("uy_max", "slope_at_0.01", "slope_at_1"):
            rows.append({"case": case, "observable": name, "t": float(run.history["t"][-1]),
                         "value": float(run.history[name][-1]), "rtol": EXACT_RTOL})
    return rows


def agreement_record(study: Study, agree: list[dict]) -> dict:
    """``agreement.json``: the three-way table with its tolerances, how it is computed, the
    command, and the exact solver's headline values."""
    from ridge.runner.output import git_commit, software_versions
    return {
        "what": "three-way agreement of REPORT.md: max over the history (growth: every time of "
                "the paper's grid; static: the one state) of |a - b| / |b| (pointwise) or "
                "/ max|b| (slope_at_1), for the paper's case G = 0.1, G1 = 100, gamma = 0.2, "
                "m = 1e-4, L = 50, every solver at its defaults",
        "how": "scripts/paper.py: agreement(Study(...)) on Study.get(solver, case, snapshots=SNAP)",
        "command": COMMAND,
        "check": "tests/test_paper.py recomputes every row and asserts |value - recomputed| <= "
                 "tolerance",
        "tolerance": {"max_rel": AGREEMENT_ATOL, "kind": "absolute, on max_rel",
                      "exact_rtol": EXACT_RTOL},
        "rows": [{**r, "tolerance": AGREEMENT_ATOL} for r in agree],
        "exact": exact_headline(study) if "fourier" in study.solvers else [],
        "commit": git_commit(), "versions": software_versions(),
    }


def publish(scratch: Path, out: Path, names) -> None:
    """Move ``scratch/<name>`` to ``out/<name>`` for each name that exists in ``scratch``: a
    file by ``os.replace``, a folder by renaming the old one aside, the new one in, then
    deleting the old (each step a rename in one file system: ``out`` has at every moment
    either the old folder or the new one, whole)."""
    for name in names:
        new, dest = scratch / name, out / name
        if not new.exists():
            continue
        if new.is_dir():
            old = scratch / f".old-{name}"
            if dest.exists():
                os.rename(dest, old)
            os.rename(new, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(new, dest)


def report(study: Study, findings: dict, agree: list[dict], out: Path, wall: float) -> str:
    solvers = study.solvers
    lines = ["# Reproduction of Chan, Soft Matter 18, 7280 (2022): findings against computation", "",
             "Written by `make paper` (`scripts/paper.py`); every value below is computed by the "
             "solver named in its column, none is typed in. FEM and BEM solve the layer of length "
             "L = 50 with clamped ends; the exact solution is the infinitely long layer.", "",
             "## The paper's findings (docs/theory/observables.md#the-papers-findings)", "",
             "Each finding sits beside the panel that shows it (click for the full size); the "
             "panels' data are the `.csv` files beside the PNGs.", "",
             "| finding | paper says | " + " | ".join(SOLVER_NAME[s] for s in solvers) + " | figure |",
             "|---|---|" + "---|" * len(solvers) + "---|"]
    claims = {  # finding -> (the paper's statement, the panels that show it)
        "late-time rate of ũ_g on [2, 6], G̃=0.1": ("ũ_g ~ exp(−1.15 t̃) at late times", ["fig3e"]),
        "late-time rate of ũ_d on [2, 6], G̃=0.1": ("ũ_d relaxes like ũ_g", ["fig3f"]),
        "late-time rate of ũ_g on [2, 6], G̃=0.01": ("same rate for several G̃", ["fig3e"]),
        "late-time rate of ũ_g on [2, 6], G̃=1": ("same rate for several G̃", ["fig3e"]),
        "theta_s at G = 0.1, static (deg)": ("θs = 168.6° for G̃ ≤ 10", ["fig4c", "fig4b"]),
        "|x_min| at 0+ (growth)": ("|x_min| ≈ 1 at 0⁺", ["fig3c"]),
        "|x_max| at 0+ (growth)": ("|x_max| ≈ 1 at 0⁺", ["fig3c"]),
        "|x_min| grows during growth": ("|x_min| keeps growing during growth", ["fig3c"]),
        "|x_min| grows during decay": ("… and during decay", ["fig3d"]),
        "exponent of uy_max(G), G = 100…10⁴": ("ũ_y,max ∝ G̃⁻¹ for G̃ ≫ 1", ["fig4a"]),
        "exponent of x_gamma(G), G = 10…10⁴": ("x_γ ∝ G̃⁻¹ for G̃ ≫ 1", ["fig4d"]),
        "x_gamma at G = 1 (m = 1e-7)": ("x_γ ≈ 1e−3 at G̃ = 1", ["fig4d", "fig4d_inset"]),
        "collapse of slope(0.01) vs t/G, G = 0.01…1, t/G in [0.001, 0.1] (max spread / |slope|)": (
            "slope(x_o=0.01) vs t/G independent of G̃", ["fig5c"]),
        "collapse of slope(0.01) vs t/G, G = 0.01…1, t/G in [0.001, 5] (max spread / |slope|)": (
            "(until x_o leaves the tip region)", ["fig5c"]),
        "slope(0.01)/(gamma/2) independent of gamma (max spread)": ("slope scales with γ̃", ["fig5e"]),
    }
    figdir = out / "paper"

    def thumbs(names):
        return " ".join(f'<a href="paper/{n}.png"><img src="paper/{n}.png" width="240" alt="{n}"></a>'
                        for n in names if (figdir / f"{n}.png").exists()) or "—"

    for key, (claim, figs) in claims.items():
        vals = []
        for s in solvers:
            v = findings.get(s, {}).get(key)
            vals.append("—" if v is None else (str(v) if isinstance(v, bool) else f"{v:.4g}"))
        cell = lambda text: text.replace("|", "\\|")  # noqa: E731  (|x_min| inside a table)
        lines.append(f"| {cell(key)} | {cell(claim)} | " + " | ".join(vals) + f" | {thumbs(figs)} |")
    shown = [  # the paper's findings that are shapes, not numbers: the panels, side by side
        ("Fig 2: a sharp tip is kept during growth; it rounds off quickly on decay (profiles "
         "ũ_y, ũ_x at several times; the rendering shows the tip and the Maxwell-arm stress)",
         ["fig2c", "fig2d", "fig2e", "fig2f"], True),
        ("Fig 3a, b: ridge height, dimple and in-plane extrema against time, growth and decay",
         ["fig3a", "fig3b"], False),
        ("Fig 5a, b, d: the slope against log x during growth settles on Neumann's −γ̃/2 near the "
         "contact line first; slope(0.01) against t/G̃ at G̃ = 0.01", ["fig5a", "fig5b", "fig5d"], False),
        ("Fig 6: the same during decay, at x_o = 0.01 and x_o = 1", ["fig6a", "fig6b", "fig6c", "fig6d",
                                                                    "fig6e"], False),
    ]
    lines += ["", "### Findings shown by shape", "", "| finding | figure |", "|---|---|"]
    for text, figs, render in shown:
        cell = thumbs(figs)
        if render and (out / "render" / "ridge_tip.png").exists():
            cell += ' <a href="render/ridge_tip.png"><img src="render/ridge_tip.png" width="480" alt="tip"></a>'
        lines.append(f"| {text.replace('|', chr(92) + '|')} | {cell} |")
    lines += ["", "The late-time rate is a local one: the thin-film modes (k → 0) relax at "
              "λ₀ = G1/(G+G1) (units G/η) with an amplitude ∝ k² and λ − λ₀ ∝ k⁴, so "
              "ũ ~ t^(−3/4) e^(−λ₀ t) and the rate fitted on a window [t₁, t₂] exceeds λ₀ by about "
              "3/(4t); see `scripts/bench_exact.py`.", "",
              "## Three-way agreement (paper's case, identical time grids)", "",
              "| case | pair | observable | max relative difference | relative to |", "|---|---|---|---|---|"]
    for r in agree:
        lines.append(f"| {r['case']} | {r['pair']} | {r['observable']} | {r['max_rel']:.2e} | {r['relative_to']} |")
    lines += ["", f"Each value is reproducible to {AGREEMENT_ATOL:g} (absolute; `paper/agreement.json` "
              "says why, with the exact solver's values behind the table); `tests/test_paper.py` "
              "recomputes the table from today's code and fails when a committed value has drifted "
              "past it (then rerun `make paper`)."]
    lines += ["", "## Cost", "", "| solver | runs | wall (s) |", "|---|---|---|"]
    for s in solvers:
        lines.append(f"| {SOLVER_NAME[s]} | {study.count[s]} | {study.wall[s]:.1f} |")
    lines += ["", f"Total wall time of `make paper`: {wall:.0f} s.", ""]
    text = "\n".join(lines)
    atomic_write_text(out / "REPORT.md", text)
    return text


FIGURES = {"2": fig2, "3": fig3, "4": fig4, "5": fig5, "6": fig6}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", default="fourier,fem,bem")
    ap.add_argument("--figures", default=",".join(FIGURES))
    ap.add_argument("--out", default=str(ROOT / "results"))
    ap.add_argument("--runs", default=str(ROOT / "out" / "paper-runs"))
    ap.add_argument("--quiet", action="store_true")
    add_study_options(ap)   # the runs computed on Dask workers first
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    figures = args.figures.split(",")
    for f in figures:
        if f not in FIGURES:
            print(f"paper: --figures contains {f!r}: must be among {','.join(FIGURES)}", file=sys.stderr)
            return 2
    full = set(figures) == set(FIGURES)
    try:
        executor = Executor(args.workers, args.scheduler)
    except ConfigError as exc:
        print(f"paper: error: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=".paper.tmp-", dir=out))
    try:
        if not full and (out / "paper").is_dir():  # the other figures' panels stay
            shutil.copytree(out / "paper", scratch / "paper")
        (scratch / "paper").mkdir(exist_ok=True)
        study = Study(args.solvers.split(","), Path(args.runs), args.quiet, executor)
        findings: dict = {}
        if executor.parallel:
            def draw(st, plan_dir):
                import warnings
                plans = [lambda f=f: FIGURES[f](st, plan_dir, {}) for f in figures]
                if full:
                    plans.append(lambda: agreement(st))
                for plan in plans:
                    try:
                        with warnings.catch_warnings(), np.errstate(all="ignore"):
                            warnings.simplefilter("ignore")
                            plan()
                    except Exception:  # a stand-in's NaN ended this plan: its next runs next round
                        pass
                    finally:
                        plt.close("all")
            study.prefetch(draw)
        for f in figures:
            t1 = time.perf_counter()
            FIGURES[f](study, scratch / "paper", findings)
            print(f"paper: Fig {f} done in {time.perf_counter() - t1:.1f} s", flush=True)
        names = ["paper"]
        if full:
            if "fem" in study.solvers:  # the deformed tip, rendered from the FEM fields (own process)
                rc = subprocess.run([sys.executable, str(ROOT / "scripts" / "render_tip.py"), "--out",
                                     str(scratch / "render"), "--run",
                                     str(Path(args.runs) / "render-run")]).returncode
                if rc != 0:
                    print(f"paper: scripts/render_tip.py failed (exit {rc}); {out} is unchanged",
                          file=sys.stderr)
                    return 1
                names.append("render")
            agree = agreement(study)
            write_json(scratch / "paper" / "findings.json", {"findings": findings, "agreement": agree})
            write_json(scratch / "paper" / "agreement.json", agreement_record(study, agree))
            text = report(study, findings, agree, scratch, time.perf_counter() - t0)
            names.append("REPORT.md")
        publish(scratch, out, names)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    if full:
        print(text)
    else:
        print(f"paper: wrote the panels of Fig {','.join(figures)} to {out / 'paper'}; REPORT.md, "
              "findings.json and render/ are written by a run of every figure")
    return 0


if __name__ == "__main__":
    sys.exit(main())
