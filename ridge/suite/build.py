"""The benchmark suite's machinery: generate a case's reference, show it, export it, verify a
result against it, render its book page (``ridge suite list | show | export | verify``).

A case's reference (committed under ``ridge/suite/data/<name>/``) is a result folder in the
ridge result format, version 2 (docs/format.md): ``run.toml`` (the case), ``history.csv``,
``profiles.csv`` (every value the shortest decimal that reads back as the double the exact
solver computed: 17 significant digits written), ``path.csv`` for a path, and
``reference.json``: the error bound of each column and the digits it gives, the provenance,
the tolerances a result is held to.

**The error bound** is measured, not assumed: the exact solver's run of the case
(:mod:`ridge.exact`, its default quadrature) against the same run with a refined quadrature
(:data:`REFINED`: twice the panels per decade, 16 nodes per panel, the wavenumber cutoff 16/m);
their largest difference in a column, relative to the column's largest magnitude, bounds the
reference's quadrature error (the closed-form time history has none of its own, a Talbot
inversion's is refined with it: ``SuiteCase.refined``; docs/theory/exact.md),
and ``digits = floor(−log10(bound))`` (at most 15).

**Verifying a result** (:func:`verify`): the result folder must declare the suite's case
(:func:`declared_differences`: every key of the case; a difference is a one-line refusal naming
it), and is then checked by ``ridge verify`` — the exact solution at the result's own times
and points, so a result at other times than the reference's is verified as well. The exported
``compare_with_reference.py`` does the comparison without ridge, against the committed numbers
(at the reference's times; docs/suite/index.md).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ridge.problem.schema import ConfigError
from ridge.suite.cases import CASES, REFINED, SuiteCase, case

__all__ = ["DATA", "REFINED", "generate", "generate_many", "reference_runs", "case_task",
           "assemble", "SuiteFailed", "reference_folder", "show", "export", "verify",
           "declared_differences", "page", "index_page", "load_reference"]

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).with_name("data")
#: the most significant digits a reference claims (double precision's, less its last)
MAX_DIGITS = 15
#: columns that are the position of a flat extremum: an error e of the profile moves them by
#: O(sqrt e), so they have about half the digits of the values
POSITIONS = ("x_min", "x_max", "peak_offset")


def _case_file(c: SuiteCase) -> str:
    """The case file (``run.toml``, format version 2) of a suite case."""
    from ridge.verification.format import _toml_value

    cfg = c.run_config()
    code = ("ridge FEM (finite strain, refined mesh), suite reference" if c.finite else
            "ridge exact (Fourier), suite reference")
    lines = [f"# ridge benchmark suite: {c.name} ({c.title}); ridge result format, version 2",
             f"code = {_toml_value(code)}", "format = 2",
             f"case = {_toml_value(cfg['case'])}"]
    if c.steady:
        lines.append("steady = true")
    if c.finite:
        lines.append('kinematics = "finite"')
    for section in ("material", "load", "geometry", "surface", "time", "output"):
        table = dict(cfg.get(section, {}))
        if section == "output":
            table = {k: v for k, v in table.items() if k not in ("fields", "checkpoint_every",
                                                                  "snapshots")}
        if table:
            lines.append(f"[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _path_csv(c: SuiteCase) -> str:
    return "t,x0\n" + "".join(f"{t!r},{x!r}\n" for t, x in c.path)


def case_task(c: SuiteCase, out: Path, cfg: dict | None = None, level: float = 1.0):
    """A run of case ``c`` into the folder ``out`` as a task of the executor
    (:class:`ridge.runner.executor.Task`): the config ``cfg`` (default the case's own,
    :meth:`SuiteCase.run_config`) with the case's path file written beside the folder and, a
    finite-strain case, on the references' base mesh refined ``level`` times."""
    from ridge.runner.config import parse_config
    from ridge.runner.executor import Task
    from ridge.problem.schema import merge_tables

    cfg = c.run_config() if cfg is None else cfg
    out.parent.mkdir(parents=True, exist_ok=True)
    if c.path:
        path_file = (out.parent / f"{out.name}-path.csv").absolute()   # a relative path
        # would be read relative to the run's folder
        path_file.write_text(_path_csv(c))
        cfg = merge_tables(cfg, {"load": {"path": str(path_file)}})
    if c.finite:
        from ridge.meshes.defaults import finite_reference_base, refined
        from ridge.meshes.options import MeshOptions
        cfg = {**cfg, "mesh": refined(finite_reference_base(MeshOptions(), cfg["load"]["m"]),
                                      level)}
    return Task(f"{c.name}/{out.name}", parse_config(cfg, source=f"suite case {c.name}"), out)


def reference_runs(c: SuiteCase, work: Path) -> list:
    """The runs case ``c``'s reference is made of, as tasks of the executor in folders
    ``work/<role>``: the default and the refined quadrature (a pair: its two solvers), a
    finite-strain case its :attr:`SuiteCase.mesh_levels`, a drag curve none (its curve is
    computed where it is assembled: :func:`assemble`). Independent runs: a study
    (:func:`generate_many`) runs every case's at once."""
    if c.kind == "drag-curve":
        return []
    if c.finite:
        return [case_task(c, work / f"level-{f:g}", level=f) for f in c.mesh_levels]
    cfg = c.run_config()
    other = ({**cfg, "solver": c.pair[1]} if c.pair else   # the pair's other solver
             {**cfg, "fourier": {**cfg.get("fourier", {}), **(c.refined or REFINED)}})
    return [case_task(c, work / "default"), case_task(c, work / "refined", other)]


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    import csv

    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def _bounds(a: Path, b: Path) -> dict[str, dict]:
    """Per column of ``a``'s CSVs: the largest |a − b| and it relative to max |b|."""
    out = {}
    for name in ("history.csv", "profiles.csv"):
        if not (a / name).exists():
            continue
        ha, va = _table(a / name)
        hb, vb = _table(b / name)
        assert ha == hb and va.shape == vb.shape, (name, ha, hb)
        for j, col in enumerate(ha):
            if col in ("t", "x"):
                continue
            x, y = va[:, j], vb[:, j]
            both = np.isfinite(x) & np.isfinite(y)
            if not both.any():
                continue
            diff = float(np.max(np.abs(x[both] - y[both])))
            scale = float(np.max(np.abs(y[both])))
            key = col if name == "history.csv" else f"profile.{col}"
            out[key] = _bound(diff, scale)
    return out


def _bound(diff: float, scale: float) -> dict:
    """An absolute error bound with its relative size and significant digits."""
    rel = diff / scale if scale > 0 else (0.0 if diff == 0 else math.inf)
    digits = (MAX_DIGITS if rel <= 10.0 ** -MAX_DIGITS
              else max(0, int(math.floor(-math.log10(rel)))))
    return {"abs": diff, "rel": rel, "digits": digits, "scale": scale}


def _digits_and_rule(bounds: dict, tolerances: dict) -> dict:
    """The part of every reference.json that follows from its bounds and tolerances."""
    return {
        "digits": min((b["digits"] for b in bounds.values()), default=MAX_DIGITS),
        # positions of flat extrema (x_min, x_max, peak_offset) carry sqrt of the error
        "digits_of_values": min((b["digits"] for k, b in bounds.items() if k not in POSITIONS),
                                default=MAX_DIGITS),
        "written_digits": 17,
        "tolerances": tolerances,
        "tolerance_rule": "|value - reference| <= atol + rtol * scale; scale = |reference| "
                          "in a history, the largest |reference| of the profile at that time "
                          "in a profile (docs/format.md)",
    }


def _exact_method(run: Path) -> str:
    """What the exact reference is, in the reference run's own words (its ``solver_info``:
    the layer's transform and how its history is evaluated)."""
    info = json.loads((run / "summary.json").read_text()).get("solver_info", {})
    time_method = info.get("time_method")
    return (f"ridge's {info.get('method', 'exact solution')}"
            + (f", history by {time_method}" if time_method else "")
            + " (docs/theory/exact.md)")


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def generate(c: SuiteCase | str, out: Path | None = None, executor=None) -> Path:
    """Write the reference folder of case ``c`` to ``out`` (default its committed place,
    :data:`DATA`/name), replacing it whole: two exact runs (default and refined quadrature),
    the default one's CSVs with the measured error bound. Seconds per case. ``executor``
    (:class:`ridge.runner.executor.Executor`, default serial here) runs its runs."""
    c = case(c) if isinstance(c, str) else c
    made = generate_many([c], {c.name: out} if out is not None else None, executor)
    return made[c.name]


class SuiteFailed(RuntimeError):
    """Some cases' references could not be made; the others were (``made``: name -> folder)."""

    def __init__(self, failures: dict[str, str], made: dict[str, Path]):
        self.failures, self.made = failures, made
        super().__init__("; ".join(f"suite case {n}: {why}" for n, why in failures.items()))


def generate_many(cases, outs: dict | None = None, executor=None, desc: str = "suite runs",
                  progress: bool = False, runs: Path | None = None,
                  resume: bool = False) -> dict[str, Path]:
    """The references of ``cases`` (:func:`generate` of each), their runs as one study of
    ``executor`` (default: serially here; ``Executor(N)``: on N local Dask workers, any order,
    the same bytes: each run is the same code on the same config in a fresh process's state,
    docs/guide/studies.md), then each reference assembled here from its finished runs.
    ``outs``: name -> folder (default :data:`DATA`/name). ``runs``: the runs' folders
    (``runs/<case>/<run>``, kept; default a temporary folder beside the first output); made
    afresh, or with ``resume`` the finished runs kept and the started ones resumed
    (:func:`ridge.runner.executor.clear_stale`). A case whose run failed keeps its old
    reference and is named in :class:`SuiteFailed`, raised after every other case is written;
    a full disk or a stopped study (SIGINT) raises at once, no reference half-written."""
    import contextlib

    from ridge.runner.executor import Executor, clear_stale

    cases = [case(c) if isinstance(c, str) else c for c in cases]
    for c in cases:
        if not c.has_reference:
            raise ConfigError(f"suite case {c.name!r}: no reference: {c.refused}")
    outs = {c.name: Path((outs or {}).get(c.name) or DATA / c.name) for c in cases}
    executor = executor or Executor()
    with contextlib.ExitStack() as stack:
        if runs is None:   # beside the references: a cluster's workers share the file system
            # the references are written to; a node's /tmp they may not
            parent = next(iter(outs.values())).parent if outs else DATA
            parent.mkdir(parents=True, exist_ok=True)
            runs = stack.enter_context(tempfile.TemporaryDirectory(prefix=".make-suite-",
                                                                   dir=parent))
        else:   # one study at a time in a folder of runs (a second would clear the first's)
            from ridge.runner import rundir
            stack.enter_context(rundir.locked(Path(runs), "--runs"))
        work = Path(runs)
        tasks = {c.name: reference_runs(c, work / c.name) for c in cases}
        flat = [t for c in cases for t in tasks[c.name]]
        clear_stale(flat, resume)
        outcomes = dict(zip((t.name for t in flat), executor.map(flat, desc, progress)))
        made, failures = {}, {}
        for c in cases:
            bad = [outcomes[t.name] for t in tasks[c.name] if not outcomes[t.name].ok]
            if bad:
                failures[c.name] = "; ".join(f"run {o.name} {o.status}: {o.error}" for o in bad)
                continue
            try:
                made[c.name] = assemble(c, work / c.name, outs[c.name])
            except ConfigError as exc:
                failures[c.name] = str(exc).removeprefix(f"suite case {c.name!r}: ")
    if failures:
        raise SuiteFailed(failures, made)
    return made


def assemble(c: SuiteCase, work: Path, out: Path) -> Path:
    """Case ``c``'s reference folder at ``out`` from its finished runs in ``work``
    (:func:`reference_runs`): the bounds, the tolerances, ``reference.json``; ``out`` is
    replaced only once the whole folder is staged."""
    if c.kind == "drag-curve":
        return _generate_drag(c, out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{out.name}.stage-", dir=out.parent) as stage:
        if c.finite:
            return _generate_finite(c, out, work, Path(stage))
        return _generate_exact(c, out, work, Path(stage))


def _generate_exact(c: SuiteCase, out: Path, work: Path, staging: Path) -> Path:
    """An exact (or FEM–BEM pair) case: the default run's CSVs, bounded by the refined run."""
    from ridge.verification.format import default_tolerance

    base = work / "default"
    if not c.pair:   # the infinite layer must stand for the case's finite one
        from ridge.verification.format import load_result
        from ridge.verification.verifier import EXACT_END_LIMIT, exact_applies
        applies, ratio = exact_applies(load_result(base))
        if not applies:
            raise ConfigError(f"suite case {c.name!r}: the clamped ends move the ridge by "
                              f"{ratio:.2g} of its height (> {EXACT_END_LIMIT:g}): lengthen "
                              "its layer, or the exact solution is not its reference")
    fine = work / "refined"
    bounds = _bounds(base, fine)
    stage = _stage(c, base, staging)
    tolerances = {}
    for key in bounds:
        r, a = default_tolerance(key)
        if c.pair:   # the FEM's gate bound and the pair's measured disagreement added
            from ridge.verification.verifier import solver_bound
            b = solver_bound(c.pair[0], key)
            r, a = r + b.rtol, a + b.atol + bounds[key]["abs"]
        tolerances[key] = {"rtol": r, "atol": a}
    if c.pair:
        method = (f"largest difference between our {c.pair[0].upper()} and our "
                  f"{c.pair[1].upper()} on this case (two independent discretisations; no "
                  "exact solution), per column; relative to the column's largest magnitude")
        what = (f"our {c.pair[0].upper()} (default discretisation; no exact solution "
                "exists), with the measured FEM–BEM disagreement as its error bound")
    else:
        method = (f"largest difference between the exact solver's quadrature "
                  f"({c.quadrature or 'the defaults'}) and a refined one "
                  f"({c.refined or REFINED}), per column; relative to the column's largest "
                  "magnitude")
        what = _exact_method(base)
    meta = {
        "name": c.name, "title": c.title, "checks": c.checks, "format_version": 2,
        "config": c.run_config(),
        "reference": what,
        "error_bound": bounds,
        "error_bound_method": method,
        **_digits_and_rule(bounds, tolerances),
        "provenance": (f"{c.pair[0].upper()} and {c.pair[1].upper()} agree to the error "
                       "bound above on this case; ridge verify checks a result against both, "
                       "each with its gate bound and their point-by-point disagreement"
                       if c.pair else
                       "exact: this folder (the error bound above). Independent methods: our "
                       "FEM and BEM agree with the exact solution to their gate tolerances on "
                       "the paper's cases (FEM 1e-4, BEM 1e-3 on uy_max; "
                       "ridge/verification/gate/*.toml, docs/guide/measured.md); for this case "
                       "their agreement is not measured by the suite"),
        "command": "python scripts/make_suite.py " + c.name,
        "git_commit": _git_commit(),
    }
    _install(stage, out, meta)
    return out


def _stage(c: SuiteCase, base: Path, tmp: Path) -> Path:
    """A reference folder being made: the run ``base``'s CSVs, the case file (and path)."""
    from ridge.runner.output import atomic_write_text

    stage = tmp / "reference"
    stage.mkdir()
    for name in ("history.csv", "profiles.csv"):
        if (base / name).exists():
            shutil.copy(base / name, stage / name)
    atomic_write_text(stage / "run.toml", _case_file(c))
    if c.path:
        atomic_write_text(stage / "path.csv", _path_csv(c))
    return stage


def _generate_finite(c: SuiteCase, out: Path, tmp: Path, staging: Path) -> Path:
    """A finite-strain case: our FEM at the three :attr:`SuiteCase.mesh_levels`; the finest
    written, its bound ``FINITE_SAFETY`` × its difference from the level before (the two-grid
    convergence index at order one, ridge.verification.verifier) or, where the three levels
    show slower convergence, larger (the comments below); the observed order beside it."""
    from ridge.verification.format import default_tolerance
    from ridge.verification.verifier import FINITE_SAFETY

    runs = [tmp / f"level-{f:g}" for f in c.mesh_levels]
    base = runs[-1]
    fine, coarse = _bounds(base, runs[-2]), _bounds(runs[-2], runs[-3])
    ratio = c.mesh_levels[-1] / c.mesh_levels[-2]
    bounds = {}
    for key, b in fine.items():
        # the two-grid index at order one, FINITE_SAFETY |f4 − f2|, holds for every order ≥ 1;
        # a column converging slower (observed 0 < p < 1) gets Richardson's estimate at its
        # order, |f4 − f2|/(r^p − 1), if larger; one not converging (p ≤ 0) the larger step
        d_fine, d_coarse = b["abs"], coarse.get(key, {}).get("abs", math.nan)
        p = (math.log(d_coarse / d_fine) / math.log(ratio)
             if d_fine > 0 and d_coarse > 0 else None)
        if p is None or p >= 1.0:
            diff = FINITE_SAFETY * d_fine
        elif p > 0.0:
            diff = max(FINITE_SAFETY, 1.0 / (ratio ** p - 1.0)) * d_fine
        else:
            diff = FINITE_SAFETY * max(d_fine, d_coarse)
        bounds[key] = {**_bound(diff, b["scale"]), "observed_order": p}
    stage = _stage(c, base, staging)
    from ridge.problem.columns import SOLVER_COLUMNS

    tolerances = {}
    for key in bounds:   # a solver column (tip_alpha): no format tolerance, its bound alone
        r, a = (0.0, 0.0) if key in SOLVER_COLUMNS else default_tolerance(key)
        tolerances[key] = {"rtol": r, "atol": a + bounds[key]["abs"]}
    levels = ", ".join(f"{f:g}x" for f in c.mesh_levels)
    meta = {
        "name": c.name, "title": c.title, "checks": c.checks, "format_version": 2,
        "config": c.run_config(),
        "reference": (f"our finite-strain FEM (incompressible neo-Hookean, Taylor–Hood P2–P1, the "
                      f"line force on the deformed surface) on its mesh with a load zone (h = m/5 "
                      f"within 3m) refined {c.mesh_levels[-1]:g}x (no exact solution exists)"),
        "error_bound": bounds,
        "error_bound_method": (f"{FINITE_SAFETY:g} x the largest difference between the FEM on its "
                               f"mesh refined {c.mesh_levels[-1]:g}x and {c.mesh_levels[-2]:g}x, per "
                               "column (Roache's two-grid convergence index at order one, "
                               "conservative for every order >= 1; observed_order from the levels "
                               f"{levels}); a column observed to converge slower (0 < p < 1): "
                               "the difference / (2^p - 1) if larger; one not converging (p <= 0): "
                               f"{FINITE_SAFETY:g} x the larger of its two differences; relative to "
                               "the column's largest magnitude"),
        "mesh_levels": list(c.mesh_levels),
        **_digits_and_rule(bounds, tolerances),
        "provenance": ("one code refined: our finite-strain FEM at three meshes; ridge verify "
                       "checks a finite-strain result against the same FEM on the same base mesh "
                       "refined 2x, with 3x that run's difference from the base mesh added to "
                       "every point "
                       "(tip_alpha and neumann_residual, this FEM's own extrapolation to the tip, "
                       "are not verified there; here their tolerance is their bound alone)"),
        "command": "python scripts/make_suite.py " + c.name,
        "git_commit": _git_commit(),
    }
    _install(stage, out, meta)
    return out


def _install(stage: Path, out: Path, meta: dict) -> None:
    """``meta`` as the staged reference's ``reference.json``, then the stage in place of ``out``
    (whatever ``out`` held is replaced only once the stage is complete)."""
    from ridge.runner.output import atomic_write_text

    atomic_write_text(stage / "reference.json", json.dumps(meta, indent=1, ensure_ascii=False)
                      + "\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    new = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    shutil.copytree(stage, new, dirs_exist_ok=True)
    os.chmod(new, 0o755)   # mkdtemp's 0700 is not a committed folder's mode
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.exists():
        os.replace(out, old)
    os.replace(new, out)   # renames: a reader never sees half a folder (for an instant none)
    shutil.rmtree(old, ignore_errors=True)


def _generate_drag(c: SuiteCase, out: Path) -> Path:
    from ridge.runner.output import atomic_write_text
    from ridge.suite import drag

    with tempfile.TemporaryDirectory() as tmp:
        stage = Path(tmp) / "reference"
        fields = drag.generate(c, stage, REFINED, _git_commit())
        atomic_write_text(stage / "run.toml", _case_file(c))
        bounds = fields["error_bound"]
        meta = {"name": c.name, "title": c.title, "checks": c.checks, "format_version": 2,
                "kind": "drag-curve", "config": c.run_config(), "speeds": list(drag.SPEEDS),
                "v_star": fields["v_star"], "drag_star": fields["drag_star"],
                "reference": "the exact steady travelling ridge's drag (1/pi) int f^ k Im U^ dk "
                             "(ridge.exact.moving.MovingLayer; v* by Brent in log v)",
                "error_bound": bounds,
                "error_bound_method": f"the default quadrature against a refined one ({REFINED}); "
                                      "and the modal drag against the real-space -int f du_y/dxi "
                                      "dxi (modal_vs_direct_rel)",
                "digits": min(b["digits"] for b in bounds.values()),
                "digits_of_values": min(b["digits"] for k, b in bounds.items() if k != "v_star"),
                "written_digits": 17, "tolerances": fields["tolerances"],
                "tolerance_rule": "|value - reference| <= atol + rtol * |reference|",
                "provenance": "exact (the error bound above); the FEM's and BEM's steady drag "
                              "agree with it to 1e-3 (scripts/bench_moving.py, results/moving/)",
                "command": "python scripts/make_suite.py " + c.name, "git_commit": _git_commit()}
        _install(stage, out, meta)
    return out


def reference_folder(name: str) -> Path:
    c = case(name)
    if not c.has_reference:
        raise ConfigError(f"suite case {name!r}: no reference: {c.refused}")
    folder = DATA / name
    if not (folder / "reference.json").exists():
        raise ConfigError(f"suite case {name!r}: its reference is not generated "
                          f"(python scripts/make_suite.py {name})")
    return folder


def load_reference(name: str) -> dict:
    return json.loads((reference_folder(name) / "reference.json").read_text())


def show(name: str) -> str:
    """What ``ridge suite show NAME`` prints."""
    c = case(name)
    lines = [f"{c.name}: {c.title}", f"checks: {c.checks}", f"models: {c.models}",
             f"why it is hard: {c.hard}"]
    if not c.has_reference:
        lines.append(f"reference: none ({c.refused})")
        return "\n".join(lines) + "\n"
    meta = load_reference(name)
    lines.append(f"reference: {meta['reference']}; {meta['digits']} significant digits "
                 "(measured error bound, per column below)")
    lines.append("config: " + json.dumps(meta["config"]))
    lines += [f"  {k}: error bound {b['rel']:.1e} relative ({b['digits']} digits), tolerance "
              f"rtol {meta['tolerances'][k]['rtol']:g}, atol {meta['tolerances'][k]['atol']:g}"
              for k, b in meta["error_bound"].items()]
    lines.append(f"files: {reference_folder(name)}")
    return "\n".join(lines) + "\n"


def list_table() -> str:
    rows = ["| case | checks | reference digits (values; with positions of extrema) |",
            "|---|---|---|"]
    for c in CASES:
        if c.has_reference and (DATA / c.name / "reference.json").exists():
            m = load_reference(c.name)
            d = f"{m['digits_of_values']}; {m['digits']}"
        else:
            d = "no reference: " + c.refused
        rows.append(f"| {c.name} | {c.checks} | {d} |")
    return "\n".join(rows) + "\n"


COMPARE_SCRIPT = Path(__file__).with_name("compare_with_reference.py")


def export(name: str, out: str | Path) -> Path:
    """Copy case ``name``'s reference to ``out`` (new or empty) with a README and the
    standalone ``compare_with_reference.py``: plain CSV/JSON, usable without ridge."""
    src = reference_folder(name)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"{out}: must be a new or empty folder")
    with tempfile.TemporaryDirectory(dir=out.parent if out.parent.exists() else None) as tmp:
        stage = Path(tmp) / "export"
        shutil.copytree(src, stage)
        shutil.copy(COMPARE_SCRIPT, stage / COMPARE_SCRIPT.name)
        (stage / "README.md").write_text(_readme(case(name), load_reference(name)))
        out.mkdir(parents=True, exist_ok=True)
        for f in sorted(stage.iterdir()):
            shutil.move(str(f), out / f.name)
    return out


def _readme(c: SuiteCase, meta: dict) -> str:
    return f"""# ridge benchmark suite: {c.name}

{c.title}. {c.models}

Why it is hard: {c.hard}

## Files

- `run.toml`: the case (the ridge result format, version 2: the same keys as a ridge config).
- `history.csv`: `t` and the observables, one row per time (`inf`: the relaxed or steady state).
- `profiles.csv`: `t, x` and the surface fields `ux, uy, slope` at the snapshot times.
- `path.csv` (a moving path only): the line's path, knots `t, x0`.
- `reference.json`: the error bound of each column (`error_bound`), the digits it gives, the
  tolerances a result is held to (`tolerances`), the provenance and the command that made it.

Units: lengths of the layer thickness H, stresses of the solid tension gamma_s/H, time of eta/G.
Every value is written to 17 significant digits; the reference is good to {meta['digits']}
(the measured error bound). Plain CSV: `csv.reader` (or any spreadsheet) reads it.

## Comparing your result

Write your result as the same CSV columns (any subset; the history at the times of
`history.csv`, the profiles at its snapshot times and any x), then

    python compare_with_reference.py . YOUR_RESULT_FOLDER

(standard library only). It interpolates your history linearly in t onto the reference's times
inside your range (give the reference's times to compare without interpolation) and your
profiles linearly in x, and applies `|yours - reference| <= atol + rtol*scale` with the
tolerances of `reference.json`. Exit 0: pass; 1: a tolerance exceeded (the first failure is
printed). With ridge installed, `ridge suite verify {c.name} YOUR_RESULT_FOLDER` checks a folder
in the ridge result format against {"our finite-strain FEM on a refined mesh" if c.finite
else "the exact solution"} at your own times and points.
"""


def declared_differences(c: SuiteCase, data) -> list[str]:
    """The keys in which the result ``data`` (:class:`ridge.verification.format.ResultData`)
    declares another case than the suite's ``c`` (empty: the same case)."""
    from ridge.runner.config import parse_config

    with tempfile.TemporaryDirectory() as tmp:
        path_file = None
        if c.path:
            path_file = Path(tmp) / "path.csv"
            path_file.write_text(_path_csv(c))
        want = parse_config(c.run_config(str(path_file) if path_file else None))
        got = data.run_config
        diffs = []
        if got.case is not want.case:
            diffs.append(f"case = {got.case.value!r} (the suite's: {want.case.value!r})")
        for part in ("params", "rheology", "surface"):
            a, b = getattr(got, part), getattr(want, part)
            for k in a.__dataclass_fields__:
                if k == "L":
                    continue   # the layer's length: any long layer (verify decides)
                if getattr(a, k) != getattr(b, k):
                    diffs.append(f"{k} = {getattr(a, k)!r} (the suite's: {getattr(b, k)!r})")
        for k in ("theta", "drop_R", "velocity"):
            if getattr(got.loading, k) != getattr(want.loading, k):
                diffs.append(f"[load] {k} = {getattr(got.loading, k)!r} (the suite's: "
                             f"{getattr(want.loading, k)!r})")
        if want.case.value == "moving" and (got.load.path.t, got.load.path.x) != \
                (want.load.path.t, want.load.path.x):
            diffs.append("[load] path: another path than the suite's")
        kinematics = data.declared.kinematics if data.declared else "small_strain"
        if kinematics != ("finite" if c.finite else "small_strain"):
            diffs.append(f"kinematics = {kinematics!r} (the suite's: "
                         f"{'finite' if c.finite else 'small_strain'!r})")
        if bool(data.declared and data.declared.steady) != c.steady:
            diffs.append(f"steady = {not c.steady} (the suite's: {c.steady})")
        return diffs


def verify(name: str, result, **kwargs):
    """``ridge suite verify NAME DIR``: DIR must declare the suite case ``name`` (else a
    one-line ConfigError naming the first difference), then ``ridge verify`` checks it."""
    from ridge.verification.format import load_result
    from ridge.verification.verifier import verify as ridge_verify

    c = case(name)
    if not c.has_reference:
        raise ConfigError(f"suite case {name!r}: no reference: {c.refused}")
    path = getattr(result, "path", result)
    if c.kind == "drag-curve":
        from ridge.suite import drag
        report = drag.verify(c, path)
        if kwargs.get("out"):
            from ridge.runner.output import atomic_write_text, report_folder
            with report_folder(Path(kwargs["out"])) as tmp:
                atomic_write_text(Path(tmp) / "verify.md", report.table())
        return report
    data = load_result(path)
    diffs = declared_differences(c, data)
    if diffs:
        raise ConfigError(f"{path}: declares another case than the suite's {name!r}: {diffs[0]}")
    return ridge_verify(path, **kwargs)


# --- the book ---------------------------------------------------------------------------------
SENSITIVITY = ROOT / "results" / "suite" / "sensitivity.csv"


def _sensitivity(path: Path = SENSITIVITY) -> dict[str, list[dict]]:
    """The rows of ``path`` by case; ``{}`` where it is absent (an installed ridge has no
    results/: give the checkout's file)."""
    import csv

    if not path.exists():
        return {}
    out: dict[str, list[dict]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["case"], []).append(row)
    return out


def page(c: SuiteCase, sensitivity: Path = SENSITIVITY) -> str:
    """The book page of a suite case (docs/suite/<name>.md), from its definition, its
    reference.json and results/suite/sensitivity.csv (or the file ``sensitivity``)."""
    lines = [f"# {c.name}: {c.title}", "", f"**Checks:** {c.checks}.", "",
             "## What it models", "", c.models, "", "## Why it is hard", "", c.hard, ""]
    if not c.has_reference:
        lines += ["## Reference", "", f"None: {c.refused}. `ridge suite export {c.name}` and "
                  f"`ridge suite verify {c.name}` refuse in one line.", ""]
        return "\n".join(lines)
    meta = load_reference(c.name)
    # a path's case file names path.csv beside it: a display here (the book checks a toml
    # block by reading it, and the path is not beside the page)
    lines += ["## Parameters", "", "```text" if c.path else "```toml", _case_file(c).rstrip(),
              "```", ""]
    if c.path:
        lines += ["The path (`path.csv`):", "", "```text", _path_csv(c).rstrip(), "```", ""]
    lines += ["## Reference", "",
              f"{meta['reference']}; {meta['digits']} significant digits (the smallest over the "
              f"columns; {meta['digits_of_values']} without the positions of extrema), written "
              f"to 17. The error bound is measured: {meta['error_bound_method']}.",
              "", "| column | error bound (relative) | digits | tolerance |", "|---|---|---|---|"]
    for k, b in meta["error_bound"].items():
        t = meta["tolerances"][k]
        lines.append(f"| `{k}` | {b['rel']:.1e} | {b['digits']} | rtol {t['rtol']:g}, atol "
                     f"{t['atol']:g} |")
    if c.kind == "drag-curve":
        lines += ["", f"The peak: v* = {meta['v_star']!r}, F_d(v*) = {meta['drag_star']!r} "
                  f"(speeds of `drag_curve.csv`: {len(meta['speeds'])} from "
                  f"{meta['speeds'][0]:g} to {meta['speeds'][-1]:g}, log-spaced). A result is a "
                  "folder with `drag_curve.csv` (`v, drag`) and optionally `peak.json`."]
    lines += ["", f"Provenance: {meta['provenance']}.", ""]
    sens = _sensitivity(Path(sensitivity)).get(c.name)
    lines += ["## Sensitivity: what passing means", ""]
    if sens:
        lines += [f"Each row: our {'finite-strain FEM' if c.finite else 'exact'} run with one "
                  "change, verified against this case "
                  "(`scripts/bench_suite.py`, results/suite/sensitivity.csv). "
                  "`max diff/allowed` is the largest over the value checks (not the positions "
                  "of extrema nor x0, whose response is not linear); `detected` is ridge verify's "
                  "verdict on every check (exit 1, or 2: refused as cannot be right); for a "
                  "parameter the smallest detected change is 1 % divided by the ratio (the "
                  "response is linear at this size).", "",
                  "| change | max diff/allowed | detected | smallest detected change |",
                  "|---|---|---|---|"]
        def cell(v):   # a "|" inside a cell would split it
            return str(v).replace("|", "\\|")

        for r in sens:
            lines.append(f"| {cell(r['change'])} | {float(r['ratio']):.3g} | {r['detected']} | "
                         f"{cell(r['smallest'])} |")
    else:
        lines.append("Not measured yet (`python scripts/bench_suite.py`).")
    lines += ["", "## Use it", "",
              "Export it (plain CSV and JSON, a README, `compare_with_reference.py`), and compare "
              "a result with it without ridge — here the reference itself, which passes; "
              f"`ridge suite verify {c.name} YOURS` checks a folder in the ridge result format "
              + ("against our finite-strain FEM on a refined mesh at its own points:" if c.finite
                 else "against the exact solution at its own times:"), "",
              "```sh", f"ridge suite show {c.name} > /dev/null",
              f"ridge suite export {c.name} exported --quiet",
              "python3 -I -S exported/compare_with_reference.py exported exported",
              "```", ""]
    return "\n".join(lines)


def index_page() -> str:
    lines = ["# The benchmark suite", "",
             "Named canonical cases of soft wetting with committed reference data: "
             "each a result folder in the [ridge result format](../format.md), version 2, made by "
             "the exact solution with a measured error bound (`ridge/suite/build.py`). "
             "`ridge suite list`, `ridge suite show NAME`, `ridge suite export NAME DIR` (plain CSV "
             "and JSON, a README and `compare_with_reference.py`, which needs no ridge), "
             "`ridge suite verify NAME DIR`. The pages are generated from the suite's definitions "
             "(`python -m ridge.suite --pages`). Verifying a folder against a suite case "
             "(here the committed reference itself, exported):", "", "```sh",
             "ridge suite list",
             "ridge suite export paper-growth exported --quiet",
             "ridge suite verify paper-growth exported --quiet",
             "```", "", list_table().rstrip(), "", "```{toctree}",
             ":maxdepth: 1", ""]
    lines += [c.name for c in CASES]
    lines += ["```", ""]
    return "\n".join(lines)


def write_pages(folder: Path | None = None, sensitivity: Path = SENSITIVITY) -> list[Path]:
    """The book's suite pages into ``folder`` (default docs/suite/), the sensitivity tables
    from the file ``sensitivity``."""
    folder = Path(folder) if folder is not None else ROOT / "docs" / "suite"
    folder.mkdir(parents=True, exist_ok=True)
    out = [folder / "index.md"]
    out[0].write_text(index_page())
    for c in CASES:
        p = folder / f"{c.name}.md"
        p.write_text(page(c, sensitivity))
        out.append(p)
    return out
