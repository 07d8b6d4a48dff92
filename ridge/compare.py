"""``ridge compare``: align the outputs of several runs and measure how far apart they are.

The first folder is the reference. Histories are aligned on the reference's times: where the other
run has the same time it is taken as is, otherwise it is interpolated (monotone cubic in ``log t``
for ``t > 0``; the ``0⁺`` row and the static ``t = inf`` row match only themselves). Profiles are
compared at the snapshot times both runs have, interpolated linearly in ``x`` onto the
reference's samples; their relative differences are relative to the largest ``|value|`` of the
reference profile at that time (a profile crosses zero; its scale does not).

A difference ``|a − b|`` at a point passes when ``|a − b| ≤ atol + rtol |b|`` (``b`` the
reference), numpy's ``isclose`` rule; ``--rtol``/``--atol`` set it for every observable and a
TOML file ``[tolerances.<observable>] rtol = …, atol = …`` per observable.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .observables import OBSERVABLES
from .output import atomic_write_text, fmt, save_figure
from .schema import ConfigError

__all__ = ["Run", "load_run", "compare_runs", "Difference", "Tolerance", "load_tolerances",
           "markdown_table", "plot_overlays", "write_report"]


@dataclass
class Run:
    path: Path
    summary: dict
    history: dict[str, np.ndarray]
    profiles: dict[float, dict[str, np.ndarray]]

    @property
    def label(self) -> str:
        return f"{self.summary.get('solver', '?')} ({self.path.name})"

    @property
    def observables(self) -> list[str]:
        return [c for c in self.history if c != "t"]


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [[float(v) for v in row] for row in reader]
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def load_run(path: str | Path) -> Run:
    path = Path(path)
    for name in ("summary.json", "history.csv"):
        if not (path / name).is_file():
            raise ConfigError(f"{path}: not a ridge run folder (no {name})")
    summary = json.loads((path / "summary.json").read_text())
    history = _read_csv(path / "history.csv")
    profiles: dict[float, dict[str, np.ndarray]] = {}
    if (path / "profiles.csv").is_file():
        p = _read_csv(path / "profiles.csv")
        for t in np.unique(p["t"]):
            sel = p["t"] == t
            profiles[float(t)] = {k: v[sel] for k, v in p.items() if k != "t"}
    return Run(path, summary, history, profiles)


@dataclass(frozen=True)
class Tolerance:
    rtol: float = 0.0
    atol: float = 0.0

    def passes(self, diff: np.ndarray, scale: np.ndarray) -> np.ndarray:
        return diff <= self.atol + self.rtol * scale


def load_tolerances(path: str | Path | None, rtol: float | None, atol: float | None,
                    ) -> tuple[Tolerance | None, dict[str, Tolerance]]:
    """The default tolerance (``None``: report only) and per-observable ones from a TOML file."""
    default = None
    if rtol is not None or atol is not None:
        default = Tolerance(rtol or 0.0, atol or 0.0)
    per: dict[str, Tolerance] = {}
    if path is not None:
        from .config import read_toml
        raw = read_toml(path, "tolerances")
        for name, tab in raw.get("tolerances", {}).items():
            if not isinstance(tab, dict) or set(tab) - {"rtol", "atol"}:
                raise ConfigError(f"[tolerances.{name}]: allowed keys are rtol, atol")
            for k, v in tab.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                    raise ConfigError(f"[tolerances.{name}] {k} = {v!r}: must be a number in [0, inf)")
            per[name] = Tolerance(float(tab.get("rtol", 0.0)), float(tab.get("atol", 0.0)))
    return default, per


@dataclass
class Difference:
    """The largest difference of one observable between a run and the reference."""

    observable: str
    run: str
    max_abs: float
    at_abs: float       #: time (or "x@t" for profiles) of the largest absolute difference
    max_rel: float      #: largest |a − b|/|b| over points with b ≠ 0
    at_rel: float
    points: int
    tolerance: Tolerance | None = None
    failed_points: int = 0
    where: str = "history"

    @property
    def ok(self) -> bool:
        return self.failed_points == 0


def _align(ref_t: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y(t)`` at the reference times ``ref_t``: exact matches, else PCHIP in log t (NaN outside)."""
    from scipy.interpolate import PchipInterpolator

    out = np.full(len(ref_t), np.nan)
    lookup = {float(tt): i for i, tt in enumerate(t)}
    pos = (t > 0) & np.isfinite(t) & np.isfinite(y)
    interp = PchipInterpolator(np.log(t[pos]), y[pos]) if pos.sum() >= 2 else None
    for i, tt in enumerate(ref_t):
        j = lookup.get(float(tt))
        if j is None:  # also tolerate rounding in the last digit
            close = np.nonzero(np.isclose(t, tt, rtol=1e-12, atol=0))[0]
            j = int(close[0]) if len(close) else None
        if j is not None:
            out[i] = y[j]
        elif interp is not None and 0 < tt < math.inf and t[pos][0] <= tt <= t[pos][-1]:
            out[i] = float(interp(math.log(tt)))
    return out


def _difference(name, label, where, ref, other, coords, tol, scale=None) -> Difference:
    """``scale`` is what relative differences are relative to: ``|ref|`` pointwise by default."""
    scale = np.abs(ref) if scale is None else scale
    ok = np.isfinite(ref) & np.isfinite(other)
    diff = np.abs(other - ref)
    if not ok.any():
        return Difference(name, label, math.nan, math.nan, math.nan, math.nan, 0, tol, 0, where)
    d = np.where(ok, diff, -1.0)
    ia = int(np.argmax(d))
    nz = ok & (scale != 0)
    rel = np.where(nz, diff / np.where(nz, scale, 1.0), -1.0)
    ir = int(np.argmax(rel))
    failed = 0 if tol is None else int(np.sum(ok & ~tol.passes(diff, scale)))
    # NaN on one side only (e.g. a dimple one solver sees and the other not) is a failure
    failed += 0 if tol is None else int(np.sum(np.isfinite(ref) != np.isfinite(other)))
    return Difference(name, label, float(diff[ia]), coords[ia], float(rel[ir]) if nz.any() else math.nan,
                      coords[ir], int(ok.sum()), tol, failed, where)


def compare_runs(runs: list[Run], default: Tolerance | None = None,
                 per: dict[str, Tolerance] | None = None) -> list[Difference]:
    """Differences of every observable (history) and field (profiles) of runs[1:] from runs[0]."""
    per = per or {}
    ref = runs[0]
    out: list[Difference] = []
    names = [n for n in ref.observables if all(n in r.history for r in runs[1:])]
    for run in runs[1:]:
        for name in names:
            other = _align(ref.history["t"], run.history["t"], run.history[name])
            out.append(_difference(name, run.label, "history", ref.history[name], other,
                                   ref.history["t"], per.get(name, default)))
        common = [t for t in ref.profiles if any(math.isclose(t, s, rel_tol=1e-12) or t == s
                                                 for s in run.profiles)]
        for field_name in ("uy", "ux", "slope"):
            refs, others, coords, scales = [], [], [], []
            for t in common:
                s = next(s for s in run.profiles if s == t or math.isclose(t, s, rel_tol=1e-12))
                rp, op = ref.profiles[t], run.profiles[s]
                refs.append(rp[field_name])
                scales.append(np.full(len(rp["x"]), np.max(np.abs(rp[field_name]))))
                others.append(np.interp(rp["x"], op["x"], op[field_name], left=np.nan, right=np.nan))
                coords.extend(f"x={x:.3g}@t={t:g}" for x in rp["x"])
            if refs:
                key = f"profile.{field_name}"
                out.append(_difference(key, run.label, "profile", np.concatenate(refs),
                                       np.concatenate(others), coords, per.get(key, default),
                                       np.concatenate(scales)))
    return out


def _fmt(v) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v:.3g}"


def markdown_table(runs: list[Run], diffs: list[Difference]) -> str:
    ref = runs[0]
    lines = [f"Reference: **{ref.label}** — `{ref.path}`", ""]
    p = ref.summary.get("parameters", {})
    lines.append("Parameters: " + ", ".join(f"{k} = {v:g}" for k, v in p.items())
                 + f"; case {ref.summary.get('case')}")
    for run in runs[1:]:
        q = run.summary.get("parameters", {})
        changed = {k: v for k, v in q.items() if p.get(k) != v}
        if changed or run.summary.get("case") != ref.summary.get("case"):
            lines.append(f"*Note: {run.label} differs: "
                         + ", ".join(f"{k} = {v:g}" for k, v in changed.items())
                         + f" (case {run.summary.get('case')})*")
    lines += ["", "| observable | run | max abs diff | at | max rel diff | at | points | tolerance | verdict |",
              "|---|---|---|---|---|---|---|---|---|"]
    for d in diffs:
        tol = "—" if d.tolerance is None else f"rtol {d.tolerance.rtol:g}, atol {d.tolerance.atol:g}"
        verdict = "—" if d.tolerance is None else ("ok" if d.ok else f"**FAIL** ({d.failed_points})")
        at_a = d.at_abs if isinstance(d.at_abs, str) else f"t={_fmt(d.at_abs)}"
        at_r = d.at_rel if isinstance(d.at_rel, str) else f"t={_fmt(d.at_rel)}"
        lines.append(f"| {d.observable} | {d.run} | {_fmt(d.max_abs)} | {at_a} | {_fmt(d.max_rel)} | "
                     f"{at_r} | {d.points} | {tol} | {verdict} |")
    return "\n".join(lines) + "\n"


def plot_overlays(runs: list[Run], out: Path) -> list[Path]:
    """One PNG of every history observable against t, one of the profiles at the snapshots."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    names = [n for n in OBSERVABLES if n in runs[0].history] + \
            [n for n in runs[0].observables if n.startswith("slope_at_")]
    static = all(not np.isfinite(r.history["t"]).any() or len(r.history["t"]) == 1 for r in runs)
    if not static:
        cols = 3
        rows = math.ceil(len(names) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
        for ax, name in zip(axes.flat, names):
            for k, run in enumerate(runs):
                t, y = run.history["t"], run.history.get(name)
                if y is None:
                    continue
                sel = t > 0
                ax.plot(t[sel], y[sel], ("-", "--", ":", "-.")[k % 4], label=run.label)
            ax.set_xscale("log")
            ax.set_xlabel("t̃ = t G/η")
            ax.set_title(name)
        for ax in axes.flat[len(names):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=8)
        fig.tight_layout()
        path = out / "history.png"
        save_figure(fig, path)
        plt.close(fig)
        written.append(path)
    if runs[0].profiles:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        times = sorted(runs[0].profiles)
        for k, run in enumerate(runs):
            for j, t in enumerate(times):
                prof = next((run.profiles[s] for s in run.profiles
                             if s == t or math.isclose(s, t, rel_tol=1e-12)), None)
                if prof is None:
                    continue
                x = prof["x"]
                sel = x > 0
                kw = dict(ls=("-", "--", ":", "-.")[k % 4], color=f"C{j % 10}",
                          label=f"t={t:g}" if k == 0 else None)
                axes[0].plot(x, prof["uy"], **kw)
                axes[1].plot(x, prof["ux"], **kw)
                axes[2].plot(x[sel], prof["slope"][sel], **kw)
        axes[0].set_xlim(-5, 5)
        axes[1].set_xlim(-5, 5)
        axes[2].set_xscale("log")
        for ax, lab in zip(axes, ("ũ_y(x̃, 0)", "ũ_x(x̃, 0)", "∂ũ_y/∂x̃")):
            ax.set_xlabel("x̃ = x/H")
            ax.set_ylabel(lab)
        axes[0].legend(fontsize=7, title=" / ".join(f"{('—', '--', ':', '-.')[k % 4]} {r.label}"
                                                     for k, r in enumerate(runs)), title_fontsize=7)
        fig.tight_layout()
        path = out / "profiles.png"
        save_figure(fig, path)
        plt.close(fig)
        written.append(path)
    return written


def write_report(runs: list[Run], diffs: list[Difference], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    table = markdown_table(runs, diffs)
    atomic_write_text(out / "compare.md", table)
    rows = ["observable,run,where,max_abs,max_rel,points,failed_points"]
    rows += [f"{d.observable},{d.run},{d.where},{fmt(d.max_abs)},{fmt(d.max_rel)},{d.points},{d.failed_points}"
             for d in diffs]
    atomic_write_text(out / "compare.csv", "\n".join(rows) + "\n")
    return [out / "compare.md", out / "compare.csv", *plot_overlays(runs, out)]
