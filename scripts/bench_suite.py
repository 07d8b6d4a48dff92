"""Sensitivity of each benchmark-suite case: the smallest change it detects.

    python scripts/bench_suite.py [NAME ...] [--out DIR] [--runs DIR] [--resume]
                                  [--workers N | --scheduler ADDRESS]
                                        -> results/suite/sensitivity.csv, .json, .png

The changed runs of every case are one study (ridge.runner.executor: serially here, on N local
Dask workers or on a running cluster; the same rows either way), kept in --runs (a stopped scan
continues with --resume), then verified here.

For every suite case with a reference, our exact run with one change (a finite-strain case: our
FEM on the references' base mesh, whose unchanged run is then the baseline of each change) is
written into a
folder declaring the suite's case (its run.toml) and checked by ``ridge verify`` (exit 0 pass, 1
a tolerance exceeded, 2 refused as cannot be right). The changes:

- ``G``, ``G1``, ``gamma``, ``m`` +1 % (``G1`` of a Prony solid: every arm's modulus; a power law
  and a poroelastic gel have none), and each of the case's own parameters (``SuiteCase.own``:
  the surface stiffness, the drop's radius and angle, the Poisson ratio and the consolidation
  coefficient): ``max diff/allowed`` r; detected when r > 1; the smallest detected change is
  ``1 %/r`` (the response is linear at this size: a first-order perturbation);
- a time shift of one step: each history value reported one row later (static cases: none);
- the surface-tension term missing: the run with ``G, G1 (arms), gamma`` scaled by 1e8 — the
  displacement is homogeneous of degree 0 in (G, gamma) without tension, so this is the layer
  without the tension term to 1e-8 (``gamma_s/(G H)`` → 0);
- a sign error in ``u_x``: every ``u_x`` column (``ux_max``, ``ux_<line>``, the profile's ``ux``)
  negated.

The last column of the CSV says whether the change is detected (``ridge verify`` fails or
refuses it).
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ridge.runner.executor import Task, clear_stale  # noqa: E402
from ridge.runner import rundir  # noqa: E402
from ridge.suite import build, command  # noqa: E402
from ridge.suite.cases import CASES  # noqa: E402

OUT = ROOT / "results" / "suite"
SCALE_NO_TENSION = 1e8


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows([[repr(float(v)) for v in r] for r in rows])


def _scaled(cfg: dict, key: str, factor: float) -> dict:
    cfg = json.loads(json.dumps(cfg))
    mat, load = cfg["material"], cfg["load"]
    if key == "G":
        mat["G"] *= factor
    elif key == "G1":
        if mat.get("model", "zener") == "zener":
            mat["G1"] *= factor
        elif mat["model"] == "prony":
            mat["arms"] = [[g * factor, tau] for g, tau in mat["arms"]]
        else:
            return {}
    elif key in ("gamma", "m"):
        load[key] *= factor
    elif "." in key:   # a case's own parameters (SuiteCase.own): "section.key[&...]"
        for one in key.split("&"):
            section, name = one.split(".")
            cfg[section][name] *= factor
    elif key == "no tension":
        for k in ("G", "G1"):
            if k in mat:
                mat[k] *= SCALE_NO_TENSION
        if "arms" in mat:
            mat["arms"] = [[g * SCALE_NO_TENSION, tau] for g, tau in mat["arms"]]
        load["gamma"] *= SCALE_NO_TENSION
    return cfg


def changed_runs(c, work: Path) -> list[Task]:
    """The runs :func:`sensitivity` verifies, in folders ``work/run-<change>``: the unchanged
    run (finite strain), each parameter +1 % its solid has, the layer without tension. A drag
    curve has none (its curves are computed here)."""
    if c.kind == "drag-curve":
        return []
    base = c.run_config()
    tasks = [build.case_task(c, work / "run-none", base)] if c.finite else []
    for key in ("G", "G1", "gamma", "m", *c.own):
        cfg = _scaled(base, key, 1.01)
        if cfg:
            tasks.append(build.case_task(c, work / f"run-{key}", cfg))
    return tasks + [build.case_task(c, work / "run-nt", _scaled(base, "no tension", 1.0))]


def _declared(c, src: Path, dst: Path, edit=None) -> Path:
    """``src``'s CSVs (edited) in a folder declaring the suite case ``c``."""
    ref = build.DATA / c.name
    dst.mkdir(parents=True)
    for name in ("run.toml", "path.csv"):
        if (ref / name).exists():
            shutil.copy(ref / name, dst / name)
    for name in ("history.csv", "profiles.csv"):
        if (src / name).exists():
            header, rows = _read(src / name)
            if edit:
                header, rows = edit(name, header, rows)
            if rows:
                _write(dst / name, header, rows)
    return dst


#: left out of the linear estimate: positions of flat extrema (an O(e) change of the profile
#: moves them by O(sqrt e), or makes them jump), and the declared path x0 (exact by definition)
NONLINEAR = ("x_min", "x_max", "peak_offset", "x0")


def _verdict(folder: Path) -> tuple[float, int]:
    """(the largest finite |diff|/allowed over the value checks, ridge verify's exit code; 2
    when it refuses the result as cannot be right)."""
    from ridge.problem.schema import ConfigError
    from ridge.verification.verifier import verify

    try:
        report = verify(folder)
    except ConfigError:
        return math.nan, 2
    ratios = [c.ratio[np.isfinite(c.ratio)] for c in report.checks if c.key not in NONLINEAR]
    ratio = max((float(np.max(r)) for r in ratios if len(r)), default=math.nan)
    return ratio, (0 if report.ok else 1)


def _shift(name, header, rows):
    if name != "history.csv":
        return header, []   # no profiles: their times are the snapshots
    t = [r[0] for r in rows]
    return header, [[t[i + 1], *rows[i][1:]] for i in range(len(rows) - 1)]


def _flip_ux(name, header, rows):
    cols = [j for j, h in enumerate(header) if h == "ux" or h == "ux_max" or h.startswith("ux_")]
    return header, [[-v if j in cols else v for j, v in enumerate(r)] for r in rows]


def _drag_sensitivity(c) -> list[dict]:
    """The drag curve: the exact curve of the changed layer, verified against the suite's."""
    from ridge.suite import drag

    out = []
    speeds = list(drag.SPEEDS)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = c.run_config()

        def ratio(raw, name, force_scale=1.0):
            # a force of the scaled layer is force_scale times the one at the case's gamma
            vs, ds = drag.peak(raw)
            res = drag.write_result(tmp / name, speeds, drag.curve(raw, speeds) / force_scale,
                                    vs, ds / force_scale)
            rep = build.verify(c.name, res)
            return rep.ratio(), (0 if rep.ok else 1)

        r0, code0 = ratio(base, "none")
        out.append({"change": "none (the reference itself)", "ratio": repr(r0),
                    "detected": "yes" if code0 else "no", "smallest": "—", "exit": code0})
        for key in ("G", "G1", "gamma", "m"):
            r, code = ratio(_scaled(base, key, 1.01), key)
            out.append({"change": f"{key} +1 %", "ratio": repr(r), "detected": "yes" if code else "no",
                        "smallest": f"{(1.0 - r0) / (r - r0):.2g} %" if r - r0 > 1e-6 else
                        "none: the case does not depend on it", "exit": code})
        out.append({"change": "time shift of one step", "ratio": "nan", "detected": "n/a",
                    "smallest": "a steady state has no time", "exit": ""})
        r, code = ratio(_scaled(base, "no tension", 1.0), "nt", SCALE_NO_TENSION)
        out.append({"change": "surface-tension term missing", "ratio": repr(r),
                    "detected": "yes" if code else "no", "smallest": "—", "exit": code})
        out.append({"change": "sign of u_x", "ratio": "nan", "detected": "n/a",
                    "smallest": "the drag has no u_x", "exit": ""})
    for row in out:
        row["case"] = c.name
    return out


def sensitivity(c, runs: Path, tmp: Path) -> list[dict]:
    """The rows of case ``c``: its :func:`changed_runs`, finished in ``runs``, verified (the
    results declaring the case written in ``tmp``)."""
    if c.kind == "drag-curve":
        return _drag_sensitivity(c)
    out = []
    base = c.run_config()
    ref_run = build.DATA / c.name
    # the baseline: the committed reference itself (our run of the case; a FEM–BEM
    # referenced case passes with a margin, not with zero difference)
    r0, code0 = _verdict(_declared(c, ref_run, tmp / "res-none"))
    out.append({"change": "none (the reference itself)", "ratio": repr(r0),
                "detected": "yes" if code0 else "no", "smallest": "—", "exit": code0})
    if c.finite:   # the changed runs are our FEM on its own mesh, the reference a refined
        # one: the change's effect is measured from the unchanged run on the same mesh
        run = runs / "run-none"
        r0, code = _verdict(_declared(c, run, tmp / "res-own"))
        out.append({"change": "none (our FEM on the base mesh: the changes' baseline)",
                    "ratio": repr(r0), "detected": "yes" if code else "no", "smallest": "—",
                    "exit": code})
    for key in ("G", "G1", "gamma", "m", *c.own):
        cfg = _scaled(base, key, 1.01)
        if not cfg:
            out.append({"change": f"{key} +1 %", "ratio": "nan", "detected": "n/a",
                        "smallest": f"no {key} in a {base['material']['model']} solid",
                        "exit": ""})
            continue
        run = runs / f"run-{key}"
        r, code = _verdict(_declared(c, run, tmp / f"res-{key}"))
        out.append({"change": f"{key} +1 %", "ratio": repr(r), "detected": "yes" if code else "no",
                    # linear in the change: r(δ) = r0 + (r − r0) δ/1 %, detected at r(δ) = 1
                    "smallest": (f"{(1.0 - r0) / (r - r0):.2g} %" if r - r0 > 1e-6 and
                                 math.isfinite(r) else "none: the case does not depend on it"
                                 if r - r0 <= 1e-6 else "—")
                    + (" (detected by the positions or NaNs)" if code and not r > 1 else ""),
                    "exit": code})
    static = c.config.get("case") == "static" or c.steady
    if static:
        out.append({"change": "time shift of one step", "ratio": "nan", "detected": "n/a",
                    "smallest": "a static case has one row", "exit": ""})
    else:
        r, code = _verdict(_declared(c, ref_run, tmp / "res-shift", _shift))
        out.append({"change": "time shift of one step", "ratio": repr(r),
                    "detected": "yes" if code else "no", "smallest": "one step", "exit": code})
    run = runs / "run-nt"
    r, code = _verdict(_declared(c, run, tmp / "res-nt"))
    out.append({"change": "surface-tension term missing", "ratio": repr(r),
                "detected": "yes" if code else "no",
                "smallest": ("refused: |slope| > max(1, gamma), steeper than small-slope "
                             "theory" if code == 2 else "—"), "exit": code})
    r, code = _verdict(_declared(c, ref_run, tmp / "res-ux", _flip_ux))
    out.append({"change": "sign of u_x", "ratio": repr(r), "detected": "yes" if code else "no",
                "smallest": "refused: cannot be right" if code == 2 else "—", "exit": code})
    for row in out:
        row["case"] = c.name
    return out


def main(argv=None) -> int:
    from ridge.problem.schema import ConfigError
    from ridge.runner.output import atomic_write_text, git_commit, write_study_json

    args = command.parser("bench_suite.py", __doc__.splitlines()[0],
                          "where the table goes (default results/suite; the book's suite pages "
                          "are rewritten only from that one)", "out/suite-scan-runs",
                          OUT).parse_args(argv)
    out = args.out
    t0 = time.perf_counter()
    try:
        cases, executor = command.setup(args)
    except ConfigError as exc:
        print(f"bench_suite: error: {exc}", file=sys.stderr)
        return 2
    names = [c.name for c in cases]
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    # the changed runs of every case are one study, in --runs (a cluster's workers share that
    # file system, a node's /tmp they may not); the results verified are written beside
    try:
        with rundir.locked(args.runs, "--runs"):   # one scan at a time in a folder of runs
            tasks = [t for c in cases for t in changed_runs(c, args.runs / c.name)]
            clear_stale(tasks, args.resume)
            bad = [o for o in executor.map(tasks, "changed runs", not args.quiet) if not o.ok]
            for o in bad:
                print(f"bench_suite: run {o.name} {o.status}: {o.error}", file=sys.stderr)
            if bad:
                print("bench_suite: nothing written", file=sys.stderr)
                return 1
            with tempfile.TemporaryDirectory(prefix=".bench-suite-", dir=out) as work:
                for c in cases:
                    t1 = time.perf_counter()
                    rows += sensitivity(c, args.runs / c.name, Path(work) / c.name)
                    print(f"{c.name}: verified in {time.perf_counter() - t1:.1f} s", flush=True)
    except ConfigError as exc:
        print(f"bench_suite: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"bench_suite: stopped; nothing written, the finished runs are kept in "
              f"{args.runs}: continue with --resume", file=sys.stderr)
        return 130
    fields = ["case", "change", "ratio", "detected", "smallest", "exit"]
    if (out / "sensitivity.csv").exists():   # the other cases' rows are kept
        with open(out / "sensitivity.csv", newline="") as fh:
            old = [r for r in csv.DictReader(fh) if r["case"] not in names]
        order = [c.name for c in CASES]
        rows = sorted(old + rows, key=lambda r: order.index(r["case"]))
    lines = [",".join(fields)] + [",".join(f'"{r[f]}"' if "," in str(r[f]) else str(r[f])
                                           for f in fields) for r in rows]
    atomic_write_text(out / "sensitivity.csv", "\n".join(lines) + "\n")
    write_study_json(out / "sensitivity.json", {
        "command": "python scripts/bench_suite.py " + " ".join(args.names),
        "git_commit": git_commit(), "seconds": time.perf_counter() - t0, "cases": names,
        "note": "rows of other cases kept from earlier runs of this script",
        "method": __doc__.strip()})
    _plot(rows, out)
    if out.resolve() == OUT.resolve():
        build.write_pages()
    return 0


def _plot(rows, out: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ridge.runner.output import save_figure

    names = list(dict.fromkeys(r["case"] for r in rows))
    changes = list(dict.fromkeys(r["change"] for r in rows))
    grid = np.full((len(names), len(changes)), np.nan)
    for r in rows:
        v = float(r["ratio"])
        grid[names.index(r["case"]), changes.index(r["change"])] = min(v, 1e6)
    fig, ax = plt.subplots(figsize=(10, 0.45 * len(names) + 2))
    im = ax.imshow(np.log10(grid), cmap="viridis", aspect="auto", vmin=-1, vmax=6)
    ax.set_xticks(range(len(changes)), changes, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    fig.colorbar(im, label="log10 max |diff|/allowed (detected above 0; inf, refused: 6)")
    ax.set_title("ridge benchmark suite: what each case detects")
    fig.tight_layout()
    save_figure(fig, out / "sensitivity.png")
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
