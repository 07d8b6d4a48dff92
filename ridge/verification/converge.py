"""``ridge converge STUDY.toml``: a refinement study of one setting, errors and observed orders.

A study file names a base run config, the key it refines and its values::

    [study]
    base = "configs/growth.toml"        # relative to the study file, else to the project root
    set = ["solver=fem", "time.t_end=1"]  # overrides applied to every level
    vary = "mesh.h_min"                  # the refined key (any --set key), or a list of keys
    values = [1e-4, 5e-5, 2e-5, 1e-5]    # coarse to fine (a list per level when vary is a list)
    h = "value"                          # refinement parameter from the (first) value: value | inverse
    against = "exact"                    # exact (same config, solver = fourier) | finest level
                                         # | exact-recursion (the exact modes marched by the
                                         #   solvers' own time recursion on the same grid: the
                                         #   reference for a spatial study of a history; levels
                                         #   that ran modal, with no time error, are compared
                                         #   with the exact solution)
    x_axis = "dofs"                      # abscissa of the plot: "h" or a summary solver_info key
    observables = ["uy_max", "slope_at_0.01", "slope_at_1"]
    fit_levels = 3                       # observed order: least squares over the finest levels
    expected_order = 2.0                 # optional: reported beside the observed one

Error of an observable: ``max_t |a(t) − e(t)| / max_t |e(t)|`` over the history (or the single
static row), with ``e`` the reference aligned by :func:`ridge.verification.compare._align`; the pointwise
``max_t |a − e|/|e|`` is written too. Writes ``errors.csv``, ``orders.json`` and ``<name>.png``.
"""

from __future__ import annotations

import hashlib
import math
import re
import time
from pathlib import Path

import numpy as np

from ridge.verification.compare import _align, load_run
from ridge.runner.config import apply_overrides, parse_config, read_toml
from ridge.runner.output import (atomic_write_text, cache_dir, fmt, save_figure, software_versions,
                                 write_json)
from ridge.runner.solvers import SolverError, time_method
from ridge.problem.schema import ConfigError

__all__ = ["run_study", "observed_order"]

ROOT = Path(__file__).resolve().parents[2]
STUDY_KEYS = {"base", "set", "vary", "values", "h", "against", "x_axis", "observables",
              "fit_levels", "expected_order", "name"}


def observed_order(h, err, levels: int) -> float:
    """Slope of ``log err`` against ``log h`` over the ``levels`` finest points (dolfiny's fit)."""
    h, err = np.asarray(h, float)[-levels:], np.asarray(err, float)[-levels:]
    ok = (err > 0) & np.isfinite(err)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)[0])


def _load_study(path: Path) -> dict:
    study = read_toml(path, "study").get("study")
    if not isinstance(study, dict):
        raise ConfigError(f"{path}: needs a [study] table")
    unknown = sorted(set(study) - STUDY_KEYS)
    if unknown:
        raise ConfigError(f"[study] {unknown[0]}: unknown key; allowed keys: {', '.join(sorted(STUDY_KEYS))}")
    for key in ("base", "vary", "values"):
        if key not in study:
            raise ConfigError(f"[study] {key}: missing")
    if not isinstance(study["values"], list) or len(study["values"]) < 2:
        raise ConfigError(f"[study] values = {study['values']!r}: must be a list of at least 2 values")
    if study.get("h", "value") not in ("value", "inverse"):
        raise ConfigError(f"[study] h = {study['h']!r}: must be value or inverse")
    if study.get("against", "exact") not in ("exact", "exact-recursion", "finest"):
        raise ConfigError(f"[study] against = {study['against']!r}: must be exact, "
                          "exact-recursion or finest")
    fit = study.get("fit_levels", 3)
    if isinstance(fit, bool) or not isinstance(fit, int) or not 2 <= fit <= len(study["values"]):
        raise ConfigError(f"[study] fit_levels = {fit!r}: must be an integer in [2, {len(study['values'])}]")
    return study


def _base_path(study: dict, path: Path) -> Path:
    """The study's base config: beside the study file, else where ridge runs (as a path given
    to ``ridge run``), else in the source checkout ridge runs from (its ``configs/``; an
    installed wheel has none)."""
    base = Path(study["base"])
    for cand in dict.fromkeys((path.parent / base, Path.cwd() / base, ROOT / base)):
        if cand.is_file():
            return cand
    raise ConfigError(f"[study] base = {study['base']!r}: no such config (looked beside the study, "
                      f"in {Path.cwd()} and in {ROOT})")


def _info(summary: dict, key: str):
    node = summary.get("solver_info", {})
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return math.nan
        node = node[part]
    return float(node)


def _errors(run, ref, names):
    out = {}
    for name in names:
        e = _align(run.history["t"], ref.history["t"], ref.history[name])
        a = run.history[name]
        ok = np.isfinite(a) & np.isfinite(e)
        diff = np.abs(a[ok] - e[ok])
        scale = np.max(np.abs(e[ok])) if ok.any() else math.nan
        out[name] = float(diff.max() / scale) if ok.any() else math.nan
        nz = np.abs(e[ok]) > 0
        out[f"{name}_pointwise"] = float(np.max(diff[nz] / np.abs(e[ok][nz]))) if nz.any() else math.nan
    return out


#: a study's name is a folder name: it may not climb out of (``..``) or past (``/x``) its place
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")
#: what a study writes into its folder (with ``--force`` these are replaced, nothing else)
STUDY_FILES = ("errors.csv", "orders.json")


def _check_out(out: Path, name: str, force: bool) -> None:
    """Refuse a non-empty study folder unless ``force``, and with it a folder holding files the
    study does not write. Writes nothing."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if not out.is_dir() or not any(out.iterdir()):
        return
    if not force:
        raise ConfigError(f"--out {out}: folder exists and is not empty; pass --force to "
                          "replace the study's results")
    mine = set(STUDY_FILES) | {f"{name}.png"}
    bad = next((p for p in sorted(out.iterdir()) if p.name not in mine and not p.name.startswith(".")), None)
    if bad is not None:
        raise ConfigError(f"--out {out}: --force replaces only the study's files, and {bad} is "
                          "not one; move it away or choose another folder")


#: the [time] keys that only the time-stepping method reads
STEP_KEYS = ("time.dt_first", "time.steps_per_block", "time.block_growth", "time.dt_max",
             "time.order")


def _stepping_for_a_time_study(raw: dict, keys: list[str]) -> dict:
    """A study that refines the time step studies the stepping method: under ``[time] method =
    "auto"`` (which runs a fixed load modal, with no time error and nothing to refine) its
    levels step; an explicit ``"modal"`` is refused in one line."""
    stepped = [k for k in keys if k in STEP_KEYS]
    if not stepped:
        return raw
    method = raw.get("time", {}).get("method", "auto")
    if method == "modal":
        raise ConfigError(f"[study] vary = {stepped[0]!r}: refines the time step, and [time] "
                          "method = \"modal\" has none (use method = \"step\" or \"auto\")")
    return apply_overrides(raw, ['time.method="step"'])


def _refuse_failed(name, outcomes, scratch) -> None:
    """A study whose runs did not all end ok stops here, naming them (after every run ran)."""
    bad = [o for o in outcomes if not o.ok]
    if bad:
        raise SolverError(f"converge {name}: " + "; ".join(
            f"{o.name} ({o.status}): {o.error}" for o in bad) + f" (the runs are in {scratch})")


def _stepped(run) -> bool:
    """Whether the run marched its history in time steps (``solver_info.time_method.method``
    not ``"modal"``): only then does its history carry the recursion's time error."""
    tm = run.summary.get("solver_info", {}).get("time_method")
    return not (isinstance(tm, dict) and tm.get("method") == "modal")


def run_study(path: str | Path, out: Path | None = None, quiet: bool = False,
              force: bool = False, resume: bool = False, workers: int = 1,
              scheduler: str | None = None) -> dict:
    """Run the study's levels (and its exact reference) as one study of the executor
    (:mod:`ridge.runner.executor`: serially, ``workers`` local Dask processes or ``scheduler``),
    then write the table from the finished runs. ``resume`` keeps the levels a stopped study
    finished and resumes the others. A level that did not end ok stops the study after the
    others ran (:class:`SolverError`, naming it); its folder stays as the run left it."""
    from ridge.runner import rundir
    from ridge.runner.executor import Executor, Task

    executor = Executor(workers, scheduler)
    path = Path(path)
    study = _load_study(path)
    name = study.get("name", path.stem)
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name in (".", ".."):
        raise ConfigError(f"[study] name = {str(name)[:60]!r}: must be a folder name (letters, "
                          "digits, '.', '_', '-'; no '/', not '..')")
    out = Path(out) if out else path.parent / name
    _check_out(out, name, force or resume)
    base_file = _base_path(study, path)
    base_raw = read_toml(base_file)
    base_raw = apply_overrides(base_raw, list(study.get("set", [])))
    names = list(study.get("observables", ["uy_max", "slope_at_0.01", "slope_at_1"]))
    keys = study["vary"] if isinstance(study["vary"], list) else [study["vary"]]
    base_raw = _stepping_for_a_time_study(base_raw, keys)
    levels = []
    for v in study["values"]:  # validate every level before running any
        vs = v if isinstance(v, list) else [v]
        if len(vs) != len(keys):
            raise ConfigError(f"[study] values entry {v!r}: needs one value per key of vary {keys}")
        sets = [f"{k}={x!r}" if not isinstance(x, str) else f"{k}={x}" for k, x in zip(keys, vs)]
        cfg = parse_config(apply_overrides(base_raw, sets), str(base_file))
        levels.append((vs[0], cfg))
    # the levels' run folders, one set per study output (two studies of the same name writing
    # to different --out at once met in a shared folder, and the second one's lock refused it)
    tag = hashlib.sha1(str(out.resolve()).encode()).hexdigest()[:10]
    scratch = cache_dir("converge") / f"{name}-{tag}"
    against = study.get("against", "exact")
    reference = against
    if against == "exact-recursion" and time_method(levels[-1][1])[0] == "modal":
        reference = "exact"  # modal levels have no time error: the recursion's would be measured
    tasks = [Task(f"level{i}", cfg, scratch / f"level{i}") for i, (_, cfg) in enumerate(levels)]
    if against.startswith("exact"):  # the reference, in the same batch as the levels
        ref_cfg = levels[-1][1].replace(solver="fourier", sections={})
        if reference == "exact-recursion":
            from ridge.exact.options import FourierOptions
            ref_cfg = ref_cfg.replace(sections={"fourier": FourierOptions(time="recursion")})
        tasks.append(Task("exact", ref_cfg, scratch / "exact"))
    if not resume:  # a fresh study: the runs of an earlier one go first (their lock held)
        for task in tasks:
            if task.out.is_dir():
                with rundir.locked(task.out):
                    rundir.clear(task.out)
    outcomes = executor.map(tasks, desc=f"converge {name}", progress=not quiet)
    _refuse_failed(name, outcomes, scratch)
    runs = [load_run(t.out) for t in tasks]
    walls = [o.summary["wall_seconds"] for o in outcomes]
    if against == "exact-recursion" and (reference == "exact") == _stepped(runs[-2]):
        raise SolverError(f"converge {name}: the finest level ran "
                          f"{'stepping' if _stepped(runs[-2]) else 'modal'}, not as its config "
                          f"said (a modal fallback); set [time] method explicitly in the study")
    if not quiet:
        for (v, _), wall in zip(levels, walls):
            print(f"converge {name}: {', '.join(keys)} = {v} done in {wall:.1f} s", flush=True)
    if against.startswith("exact"):
        ref = runs.pop()
        walls.pop()
        compared = list(zip([lv[0] for lv in levels], runs, walls))
    else:
        ref = runs[-1]
        compared = list(zip([lv[0] for lv in levels][:-1], runs[:-1], walls[:-1]))
    hvals = [1.0 / float(v) if study.get("h", "value") == "inverse" else float(v) for v, _, _ in compared]
    x_axis = study.get("x_axis", "h")
    rows = []
    for (v, run, wall), h in zip(compared, hvals):
        row = {"value": v, "h": h, "x": h if x_axis == "h" else _info(run.summary, x_axis), "wall_s": wall}
        row.update(_errors(run, ref, names))
        rows.append(row)
    fit = int(study.get("fit_levels", 3))
    fit = min(fit, len(rows))
    orders = {n: observed_order([r["h"] for r in rows], [r[n] for r in rows], fit) for n in names}
    result = {"study": name, "vary": ", ".join(keys), "against": study.get("against", "exact"),
              "reference": reference,
              "x_axis": x_axis, "fit_levels": fit, "observed_order": orders,
              "expected_order": study.get("expected_order"), "levels": rows,
              "versions": software_versions()}  # the code (commit) and libraries that made it
    retried = {t.name: o.retried for t, o in zip(tasks, outcomes) if o.retried}
    if retried:  # the runs the cluster ran more than once, and how each earlier attempt ended
        result["retried"] = retried
    out.mkdir(parents=True, exist_ok=True)
    cols = ["value", "h", "x", "wall_s"] + [c for n in names for c in (n, f"{n}_pointwise")]
    atomic_write_text(out / "errors.csv", "\n".join(
        [",".join(cols)] + [",".join(fmt(r[c]) for c in cols)
                            for r in rows]) + "\n")
    write_json(out / "orders.json", result)
    _plot(result, names, out / f"{name}.png")
    return result


def _plot(result: dict, names, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["levels"]
    fig, ax = plt.subplots(figsize=(5.4, 4.0))
    x = np.array([r["x"] for r in rows], float)
    for n in names:
        e = np.array([r[n] for r in rows], float)
        ax.loglog(x, e, "o-", label=f"{n}: order {result['observed_order'][n]:.2f}")
    ax.set_xlabel(result["x_axis"] if result["x_axis"] != "h" else result["vary"])
    ax.set_ylabel(f"relative error vs {result['against']}")
    ax.set_title(f"{result['study']}: {result['vary']}", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)

