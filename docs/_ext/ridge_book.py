"""The book's pages generated from the code, so they cannot drift from it.

When the build starts (``builder-inited``) this writes, under ``docs/`` (all ignored by git):

- ``reference/generated/config.md``: every configuration key with its type, default, allowed
  values and meaning, read from the frozen dataclasses that validate a config
  (:mod:`ridge.problem.schema`: the ``setting`` metadata of each field; :mod:`ridge.runner.config` says which
  class reads which section);
- ``reference/generated/exit_codes.md``: the exit codes, from :mod:`ridge.cli`'s docstring;
- ``guide/generated/dask_speedup.md``: the speed-up and memory of a sweep on two workers, from
  ``results/dask/{bench,heavy,heavier}.json`` (``scripts/bench_dask.py``), which
  ``guide/studies.md`` includes;
- ``gallery/img/*.png``: the figures under ``results/`` the gallery shows (copied, never kept
  twice in git);
- ``tutorials/growth_history.ipynb``: the executed example notebook of ``examples/``.

After the build, Debian's MathJax 2 (``libjs-mathjax``) is copied into ``_static/mathjax`` of
the output, so the equations render without a network.

:func:`config_keys` and :func:`config_markdown` are also what ``tests/test_book.py`` checks
against what :func:`ridge.runner.config.parse_config` accepts.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
import shutil
import typing
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
MATHJAX = Path("/usr/share/javascript/mathjax")
#: the parts of MathJax 2 the TeX-AMS_CHTML configuration loads
MATHJAX_PARTS = ("MathJax.js", "config", "extensions", "jax/input", "jax/element",
                 "jax/output/CommonHTML", "fonts/HTML-CSS/TeX/woff", "localization/en")

#: the gallery's figures (results/…): copied into docs/gallery/img/ under the name given
GALLERY = {
    **{f"paper/{p.name}": p.name for p in sorted((ROOT / "results" / "paper").glob("*.png"))},
    "render/ridge_tip.png": "ridge_tip.png",
    "moving/drag_vs_v.png": "moving_drag_vs_v.png",
    "moving/steady_ridge.png": "moving_steady_ridge.png",
    "moving/transient.png": "moving_transient.png",
    "moving/stick_slip.png": "moving_stick_slip.png",
    "rheology/approach.png": "rheology_approach.png",
    "rheology/tip_slope.png": "rheology_tip_slope.png",
    "drops/shape_vs_theta.png": "drops_shape_vs_theta.png",
    "drops/height_vs_R.png": "drops_height_vs_R.png",
    "drops/growth_two_ridges.png": "drops_growth_two_ridges.png",
    "finite/tip_alpha.png": "finite_tip_alpha.png",
    "driven/stick_slip.png": "driven_stick_slip.png",
    "driven/phase.png": "driven_phase.png",
    "driven/constant_drive.png": "driven_constant_drive.png",
    "axisymmetric/ridge_height.png": "axisymmetric_ridge_height.png",
    "axisymmetric/large_R.png": "axisymmetric_large_R.png",
    "axisymmetric/contact_angle.png": "axisymmetric_contact_angle.png",
    "poroelastic/findings.png": "poroelastic_findings.png",
    "bench/accuracy_cost.png": "bench_accuracy_cost.png",
    "modal/bench.png": "modal_bench.png",
}


# --- the configuration keys ----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Key:
    """One configuration key as the reference shows it."""

    section: str          # "" for the top-level keys
    name: str
    type: str
    default: str
    allowed: str
    doc: str

    @property
    def label(self) -> str:
        return f"[{self.section}] {self.name}" if self.section else self.name


def _type_name(tp) -> str:
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        return f"list of {args[0].__name__}" if args else "list"
    if tp is tuple:
        return "list"
    return {float: "number", int: "integer", str: "string", bool: "boolean"}.get(tp, str(tp))


def _default(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_default(v) for v in value) + "]"
    if isinstance(value, float):
        return format(value, "g")
    return str(value)


def _fields(cls, section: str, only=None) -> list[Key]:
    hints = typing.get_type_hints(cls)
    keys = []
    for f in dataclasses.fields(cls):
        if not f.init or (only is not None and f.name not in only):
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        meta = f.metadata
        allowed = meta.get("choices") or meta.get("range") or ""
        allowed = " · ".join(allowed) if isinstance(allowed, tuple) else str(allowed)
        if hints[f.name] in (str,) and not meta.get("choices"):
            allowed = "any string"
        if hints[f.name] is bool:
            allowed = "true · false"
        if hints[f.name] is float and not allowed:
            allowed = "any finite number"
        keys.append(Key(section, f.name, _type_name(hints[f.name]), _default(default), allowed,
                        meta.get("doc", "")))
    return keys


def config_keys() -> list[Key]:
    """Every key a config may set, section by section, from the classes that validate them."""
    from ridge.runner import config as cfg
    from ridge.problem.loads import LoadSettings
    from ridge.problem.material import MODEL_KEYS, MaterialSettings
    from ridge.problem.parameters import SECTION_OF, Case, Parameters
    from ridge.problem.surface import SurfaceSettings
    from ridge.time.timegrid import TimeSettings

    keys = [Key("", "case", "string", '"growth"', " · ".join(c.value for c in Case),
                "the load history: the relaxed ridge, growth from rest, decay after the load "
                "is removed, or a moving contact line"),
            Key("", "solver", "string", '"fourier"', " · ".join(cfg.SOLVERS),
                "the exact Fourier solution, the FEniCSx FEM or the BEM")]
    params = {k.name: k for k in _fields(Parameters, "")}
    for section in ("material", "load", "geometry"):
        for name, sec in SECTION_OF.items():
            if sec == section:
                keys.append(dataclasses.replace(params[name], section=section))
        if section == "material":
            for k in _fields(MaterialSettings, "material"):
                used = [m for m, ks in MODEL_KEYS.items() if k.name in ks]
                extra = f" (model {', '.join(used)})" if used and k.name != "model" else ""
                keys.append(dataclasses.replace(k, doc=k.doc + extra))
        if section == "load":
            keys += _fields(LoadSettings, "load")
        if section == "geometry":
            from ridge.problem.geometry import GeometrySettings
            keys += _fields(GeometrySettings, "geometry")
    keys += _fields(SurfaceSettings, "surface")
    keys += _fields(TimeSettings, "time")
    keys += _fields(cfg.OutputSettings, "output")
    for name in cfg.SWEEPABLE:
        keys.append(Key("sweep", name, "list of number", "—", params[name].allowed,
                        f"one run per value of {name} (each in DIR/{name}=<value>/)"))
    for section, spec in cfg.SECTION_CLASSES.items():
        module, cls = spec.split(":")
        keys += _fields(getattr(importlib.import_module(module), cls), section)
    return keys


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def config_markdown() -> str:
    """The reference page of the configuration keys (markdown)."""
    from ridge.runner import config as cfg

    readers = {s: ", ".join(sol for sol, secs in cfg.SOLVER_SECTIONS.items() if s in secs)
               for s in cfg.SECTION_CLASSES}
    lines = ["# Configuration keys", "",
             "<!-- generated by docs/_ext/ridge_book.py from the classes that validate a config; "
             "do not edit -->", "",
             "Every key is optional; the defaults are the paper's growth case. A value outside "
             "its range, of the wrong type, NaN or inf, or an unknown key is refused in one line "
             "naming the key, the value and the allowed range (exit 2, nothing written). Ranges: "
             "`(a, b)` open, `[a, b]` closed. `--set section.key=value` overrides any key "
             "(`--set G=0.5` for the five parameters, `--set case=decay` for the top-level ones).",
             ""]
    section = None
    for k in config_keys():
        if k.section != section:
            section = k.section
            title = "Top level" if not section else f"`[{section}]`"
            lines += ["", f"## {title}", ""]
            if section in readers:
                lines += [f"Read by the solver{'s' if ',' in readers[section] else ''} "
                          f"{readers[section]}.", ""]
            lines += ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
        lines.append(f"| `{k.label}` | {k.type} | `{_cell(k.default)}` | {_cell(k.allowed)} | "
                     f"{_cell(k.doc)} |")
    return "\n".join(lines) + "\n"


def exit_codes_markdown() -> str:
    """The exit codes of the ``ridge`` command, from :mod:`ridge.cli`'s docstring."""
    from ridge import cli

    doc = cli.__doc__
    text = doc[doc.index("Exit codes:"):].strip()
    text = " ".join(text.split())
    body = text[len("Exit codes:"):].strip().replace("``", "`")
    parts = re.split(r"(?:^|; )(\d+)(?= )", body)[1:]   # "0 done; 1 a solver failed …"
    rows = [f"| {code} | {_cell(what.strip())} |" for code, what in zip(parts[::2], parts[1::2])]
    return ("# Exit codes\n\n<!-- generated by docs/_ext/ridge_book.py from ridge/cli.py; "
            "do not edit -->\n\nEvery `ridge` command ends with one of these (from the "
            "docstring of `ridge/cli.py`, which its `main` implements):\n\n"
            "| code | meaning |\n|---|---|\n" + "\n".join(rows) + "\n")


# --- the studies' measurements ------------------------------------------------------------------
#: results/dask/<stem>.json (scripts/bench_dask.py) and what each sweep is
DASK_SWEEPS = (("bench", "default mesh"), ("heavy", "`mesh.rate=0.1`"),
               ("heavier", "`mesh.rate=0.05`"))


def dask_speedup_markdown(results: Path = ROOT / "results" / "dask") -> str:
    """The table of ``scripts/bench_dask.py``'s committed sweeps: for each, the medians of the
    serial sweep, two workers and the split by hand, their speed-ups, when the first run started,
    the Amdahl bound, whether every history was byte-identical, and the C heap a worker's runs
    left allocated; with the commit each was measured at."""
    import json
    import statistics

    def r(x, nd=2):
        return f"{x:.{nd}f}"

    rows, heaps, commits = [], [], set()
    for stem, what in DASK_SWEEPS:
        d = json.loads((results / f"{stem}.json").read_text())
        commits.add(d["provenance"]["ridge_git"][:7])
        runs = d["sweep"]["points"]
        rows.append(
            f"| {what} | {runs} × {r(d['median_run_wall_s'], 1)} s | {d['repeats']} | "
            f"{r(statistics.median(d['serial_s']), 1)} s | "
            f"{r(statistics.median(d['parallel_s']), 1)} s | "
            f"{r(statistics.median(d['by_hand_s']), 1)} s | **{r(d['speedup_of_medians'])}×** | "
            f"{r(d['by_hand_speedup_of_medians'])}× | {r(d['amdahl']['median_speedup'])}× | "
            f"{r(d['first_run_start_s']['serial'], 1)} / {r(d['first_run_start_s']['parallel'], 1)} s | "
            f"{'yes' if d['history_identical'] else '**no**'} |")
        per_run = [h for v in d["heap_mb_by_worker"].values() for h in v]
        heaps.append(f"{what} {r(min(per_run), 1)}–{r(max(per_run), 1)} MB (growth ≤ "
                     f"{r(max(d['heap_growth_mb_per_run'].values()), 3)} MB a run)")
    return ("<!-- generated by docs/_ext/ridge_book.py from results/dask/*.json; do not edit -->\n\n"
            "| sweep (8 FEM growth runs) | runs (median, side by side) | sweeps | serial | "
            "`--workers 2` | by hand | speed-up, workers | speed-up, by hand | Amdahl bound | first run starts "
            "(serial / workers) | histories identical |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n"
            f"Medians of the sweeps, alternating, measured at {', '.join(sorted(commits))} "
            "(`provenance` of each JSON; the target is 1.7×). The C heap a worker's runs left "
            "allocated after each run: " + "; ".join(heaps) + ".\n")


def dask_suite_markdown(path: Path = ROOT / "results" / "dask" / "suite.json") -> str:
    """The table of ``scripts/bench_dask_suite.py``'s committed measurement: the suite's
    references made serially and on the workers, the speed-up, the bound a perfect executor
    could reach on the measured runs, and whether every reference was byte-identical."""
    import json
    import statistics

    d = json.loads(path.read_text())
    runs = [r["seconds"] for r in d["runs"]]
    serial, parallel = statistics.median(d["serial_s"]), statistics.median(d["parallel_s"])
    b = d["bounds"]
    return ("<!-- generated by docs/_ext/ridge_book.py from results/dask/suite.json; do not "
            "edit -->\n\n"
            "| references | runs (sum, longest, alone) | commands | serial | "
            f"`--workers {d['workers']}` | speed-up | bound (longest-first schedule) | "
            "references identical |\n|---|---|---|---|---|---|---|---|\n"
            f"| {len(d['cases'])} | {len(runs)}: {sum(runs):.0f} s, {max(runs):.0f} s | "
            f"{d['repeats']} | {serial:.0f} s | {parallel:.0f} s | "
            f"**{d['speedup_of_medians']:.2f}×** | {d['bound_speedup']:.2f}× "
            f"({max(b.values()):.0f} s) | {'yes' if d['references_identical'] else '**no**'} |"
            "\n\n"
            f"Measured at {d['provenance']['ridge_git'][:7]} (`provenance` of the JSON); the "
            f"bound adds the serial command's {d['outside_runs_s']:.0f} s outside its runs "
            "(start, imports, the drag curve, each reference's assembly) to the best of the "
            "longest run, the runs' sum over the workers and their longest-first schedule.\n")


# --- the build hooks -----------------------------------------------------------------------------
def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:  # unchanged: Sphinx keeps its cache
        path.write_text(text)


def generate(srcdir: Path = DOCS) -> None:
    """Write the generated pages and copy the gallery's images and the notebook."""
    _write(srcdir / "reference" / "generated" / "config.md", config_markdown())
    _write(srcdir / "reference" / "generated" / "exit_codes.md", exit_codes_markdown())
    _write(srcdir / "guide" / "generated" / "dask_speedup.md", dask_speedup_markdown())
    _write(srcdir / "guide" / "generated" / "dask_suite.md", dask_suite_markdown())
    img = srcdir / "gallery" / "img"
    img.mkdir(parents=True, exist_ok=True)
    for src, name in GALLERY.items():
        shutil.copy2(ROOT / "results" / src, img / name)
    shutil.copy2(ROOT / "examples" / "growth_history.ipynb",
                 srcdir / "tutorials" / "growth_history.ipynb")


def _inited(app) -> None:
    generate(Path(app.srcdir))


def _finished(app, exc) -> None:
    if exc is not None or app.builder.format != "html":
        return
    dest = Path(app.outdir) / "_static" / "mathjax"
    for part in MATHJAX_PARTS:
        src = MATHJAX / part
        if src.is_dir():
            shutil.copytree(src, dest / part, dirs_exist_ok=True)
        else:
            (dest / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / part)


def setup(app):
    app.connect("builder-inited", _inited)
    app.connect("build-finished", _finished)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
