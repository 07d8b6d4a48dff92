"""``ridge verify`` (module ridge.verification.verifier; ``ridge.verify`` is the function): is someone else's ridge right?

A result folder in the ridge result format (:mod:`ridge.verification.format`, ``docs/format.md``) is read and
checked; the exact Fourier solution (docs/theory/exact.md, :mod:`ridge.exact.solver`) is evaluated for
exactly the declared case — our exact solver run on the case file's configuration, every key it
reads (:func:`reference_config`), observed as ``ridge run`` observes — at the result's own times
and points — the history observables from a full surface
profile at each of its times (:func:`ridge.problem.observables.observe`), the profile fields at its own
``x`` — so nothing of the result is interpolated. With ``with_=("fem", "bem")`` our solvers are
run on the same case as further references and aligned onto the result's times and points the
way ``ridge compare`` aligns (:func:`ridge.verification.compare._align`: monotone cubic in ``log t``).

The exact solution is of the infinitely long layer. It is the reference only when the clamped
ends at ``x = ±L/2`` cannot matter: when its own static displacement at ``|x| = L/2`` is below
:data:`EXACT_END_LIMIT` of the ridge height (the FEM at ``L = 50`` differs from it by < 1e-6,
docs/format.md). Otherwise the case has no exact solution and our FEM (and BEM, if asked) are the
references; the report says so, and each such reference's own error bound (``ridge/verification/gate/*.toml``,
the gate's tolerances, set from each solver's measured error) is added to the tolerance.

The exact solver covers every material (Zener, Prony, power law, poroelastic), both geometries
(plane strain and the axisymmetric drop, whose profile ``x`` is the signed radius) and a
uniform Shuttleworth surface stiffness, so each of these is checked against it. Unequal solid
tensions or stiffnesses (``[surface] gamma_inside ≠ 1``, ``stiffness_inside ≠ stiffness``) have
no Fourier solution: the references are our FEM and our BEM, each with its gate bound and,
added to the allowed difference of every point, the pair's measured disagreement there
(:func:`pair_disagreement`); where the BEM cannot carry the case (axisymmetric, poroelastic) no
such pair exists and the case is refused in one line. Finite strain (``kinematics = "finite"``)
has no exact solution either, and no second solver of ours carries it: its reference is our
finite-strain FEM on its mesh with a load zone (:func:`ridge.meshes.defaults.finite_reference_base`)
refined :data:`FINITE_REFINEMENT` times (every size and grading halved,
:func:`ridge.meshes.defaults.refined`), and its error bound, added point by point,
:data:`FINITE_SAFETY` times that run's difference from the unrefined one (the
grid-convergence index of a two-grid study at order one, Roache, *J. Fluids Eng.* 116, 405
(1994), DOI 10.1115/1.2910291: conservative for every order ≥ 1; the suite's finite-strain
cases measured orders 1.7–5 on three levels, `scripts/make_suite.py`). A driven line is refused
in one line (its path is our time-stepping scheme's answer, not the case's:
:func:`ridge.verification.format.load_result`).

A point passes when ``|value − reference| ≤ atol + rtol·scale`` (``ridge compare``'s rule;
``scale`` is ``|reference|`` in a history, the largest ``|reference|`` of the profile at that time
in a profile). The default tolerances are the format's (``ridge/problem/result_format.json``);
``rtol`` replaces every ``rtol`` (each ``atol`` stays), a tolerance file
(``[tolerances.<observable>] rtol, atol``) sets single observables.

The report names where the curves part first: the earliest time with a failing point, and there
the failing point nearest the contact line; ``parting.png`` shows it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ridge.verification.compare import Tolerance, _align, load_run, load_tolerances
from ridge.verification.format import (PROFILE_FIELDS, ResultData, default_tolerance, load_result,
                                      probe_of)
from ridge.runner.output import atomic_write_text, check_report_folder, report_folder, save_figure
from ridge.problem.schema import ConfigError

__all__ = ["Reference", "Check", "Report", "verify", "exact_applies", "exact_reference",
           "exact_config", "exact_fields", "solver_reference", "EXACT_END_LIMIT", "solver_bound"]

ROOT = Path(__file__).resolve().parents[2]
#: largest exact static displacement at |x| = L/2, relative to the ridge height, for which the
#: infinite layer stands for the clamped one (100x below the tightest solver bound, FEM's 1e-4)
EXACT_END_LIMIT = 1e-6
REFERENCE_SOLVERS = ("fem", "bem")
#: finite strain: the reference's mesh is the finite-strain FEM's own refined this many times,
#: and its bound this many times the two meshes' difference (module docstring)
FINITE_REFINEMENT = 2.0
FINITE_SAFETY = 3.0


def solver_bound(solver: str, key: str) -> Tolerance:
    """Our solver's own error bound for one observable: the gate's tolerance
    (``ridge/verification/gate/<solver>.toml``, each set from the solver's measured error), or, for an
    observable the gate does not list, its largest ``rtol``/``atol`` (the conservative choice)."""
    _, per = load_tolerances(ROOT / "ridge" / "verification" / "gate" / f"{solver}.toml", None, None)
    if key in per:
        return per[key]
    return Tolerance(max(t.rtol for t in per.values()), max(t.atol for t in per.values()))


@dataclass
class Reference:
    name: str
    kind: str                                        #: "exact" or the solver's name
    history: dict[str, np.ndarray]                   #: at the result's times
    profiles: dict[float, dict[str, np.ndarray]]     #: at the result's snapshot times and x
    note: str = ""
    #: a measured error added to the allowed difference, point by point (history: per time;
    #: ``profile.<field>``: per point, the profile's largest at its time): the FEM–BEM pair's
    #: disagreement where the case has no exact solution (:func:`pair_disagreement`)
    extra: dict = field(default_factory=dict)

    def bound(self, key: str) -> Tolerance | None:
        """The solver's gate bound (``None``: the exact solution, or a reference whose measured
        bound is all in :attr:`extra`, the finite-strain FEM's refinement)."""
        return solver_bound(self.kind, key) if self.kind in REFERENCE_SOLVERS else None


@dataclass
class Check:
    """One observable (or profile field) of the result against one reference, point by point."""

    key: str
    reference: str
    where: str                 #: "history" or "profile"
    t: np.ndarray
    x: np.ndarray              #: position of each point (the observable's place in a history)
    value: np.ndarray
    ref: np.ndarray
    allowed: np.ndarray
    tolerance: Tolerance

    @property
    def diff(self) -> np.ndarray:
        return np.abs(self.value - self.ref)

    @property
    def passed(self) -> np.ndarray:
        both = np.isfinite(self.value) & np.isfinite(self.ref)
        neither = np.isnan(self.value) & np.isnan(self.ref)  # e.g. no dimple in either
        with np.errstate(invalid="ignore"):
            return neither | (both & (self.diff <= self.allowed))

    @property
    def points(self) -> int:
        return int(np.sum(np.isfinite(self.value) & np.isfinite(self.ref)))

    @property
    def failed(self) -> int:
        return int(np.sum(~self.passed))

    @property
    def ok(self) -> bool:
        return self.failed == 0

    @property
    def ratio(self) -> np.ndarray:
        """``|diff|/allowed`` (inf where one side is NaN, 0 where both are)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(self.allowed > 0, self.diff / self.allowed, np.inf * (self.diff > 0))
        r = np.where(np.isnan(self.value) & np.isnan(self.ref), 0.0, r)
        return np.where(np.isnan(r), np.inf, r)

    def first_failure(self) -> int | None:
        """Index of the earliest failing point; at the same time, the one nearest ``x = 0``."""
        bad = np.nonzero(~self.passed)[0]
        if not len(bad):
            return None
        return int(min(bad, key=lambda i: (self.t[i], abs(self.x[i]))))


@dataclass
class Report:
    """What ``ridge verify`` found; ``ok`` is the gate."""

    data: ResultData
    references: list[Reference]
    checks: list[Check]
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.ok]

    def parting(self) -> dict | None:
        """The first time and place where the result and a reference part (``None``: nowhere)."""
        firsts = [(c, i) for c in self.checks if (i := c.first_failure()) is not None]
        if not firsts:
            return None
        c, i = min(firsts, key=lambda ci: (ci[0].t[ci[1]], abs(ci[0].x[ci[1]]),
                                           ci[0].where != "history"))
        same_time = sorted({d.key for d, j in firsts if d.t[j] == c.t[i]})
        return {"t": float(c.t[i]), "x": float(c.x[i]), "observable": c.key, "where": c.where,
                "reference": c.reference, "value": float(c.value[i]), "expected": float(c.ref[i]),
                "difference": float(c.diff[i]), "allowed": float(c.allowed[i]),
                "also_failing_then": [k for k in same_time if k != c.key]}

    def summary_line(self) -> str:
        d = self.data
        model = d.params.get("model", "zener")
        mod = (f"G1 = {d.params['G1']:g}" if model == "zener" else f"model {model}")
        head = (f"ridge verify: {d.code}, {d.case} case (G = {d.params['G']:g}, "
                f"{mod}, gamma = {d.params['gamma']:g}, m = {d.params['m']:g}, "
                f"L = {d.params['L']:g}) against {', '.join(r.name for r in self.references)}: ")
        if self.ok:
            n = sum(c.points for c in self.checks)
            return head + f"PASS ({n} points in {len(self.checks)} checks)"
        p = self.parting()
        return head + (f"FAIL ({len(self.failed)} of {len(self.checks)} checks); the curves part "
                       f"first at t = {p['t']:g}, x = {p['x']:.4g} in {p['observable']}: "
                       f"{p['value']:.6g} against {p['expected']:.6g} (difference "
                       f"{p['difference']:.3g} > allowed {p['allowed']:.3g})")

    def table(self) -> str:
        lines = [self.summary_line(), ""]
        for r in self.references:
            if r.note:
                lines += [f"*{r.name}: {r.note}*", ""]
        lines += ["| observable | reference | points | max abs diff | at | max diff/allowed | "
                  "tolerance | first parting | verdict |", "|---|---|---|---|---|---|---|---|---|"]
        for c in self.checks:
            diff = np.where(np.isfinite(c.diff), c.diff, -1.0)
            j = int(np.argmax(diff)) if len(diff) else 0
            at = _where(c, j) if len(diff) and diff[j] >= 0 else "—"
            ratio = float(np.max(c.ratio)) if len(c.ratio) else math.nan
            i = c.first_failure()
            tol = f"rtol {c.tolerance.rtol:g}, atol {c.tolerance.atol:g}"
            lines.append(f"| {c.key} | {c.reference} | {c.points} | {_g(diff[j] if diff[j] >= 0 else math.nan)} "
                         f"| {at} | {_g(ratio)} | {tol} | {'—' if i is None else _where(c, i)} | "
                         f"{'ok' if c.ok else f'**FAIL** ({c.failed})'} |")
        if self.notes:
            lines += ["", "Notes:"] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def __str__(self) -> str:
        return self.table()

    def write(self, out: str | Path) -> list[Path]:
        """``verify.md``, ``verify.csv`` (one row per check) and ``parting.png`` in ``out``, all
        or none (:func:`ridge.runner.output.report_folder`)."""
        out = Path(out)
        with report_folder(out) as tmp:
            self._write(tmp)
        self.files = [out / name for name in ("verify.md", "verify.csv", "parting.png")]
        return self.files

    def _write(self, out: Path) -> None:
        atomic_write_text(out / "verify.md", self.table())
        import csv
        import io
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["observable", "reference", "where", "points", "failed_points", "max_abs",
                    "max_ratio", "rtol", "atol"])
        for c in self.checks:
            fin = c.diff[np.isfinite(c.diff)]
            w.writerow([c.key, c.reference, c.where, c.points, c.failed,
                        repr(float(fin.max())) if len(fin) else "nan",
                        repr(float(np.max(c.ratio))) if len(c.ratio) else "nan",
                        repr(c.tolerance.rtol), repr(c.tolerance.atol)])
        atomic_write_text(out / "verify.csv", buf.getvalue())
        plot_parting(self, out / "parting.png")


def _g(v) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"


def _where(c: Check, i: int) -> str:
    return f"t={c.t[i]:g}, x={c.x[i]:.3g}"


# --- references -----------------------------------------------------------------------------
#: numbers one block of the exact evaluation holds per array: times × (points + modes), 2^21
#: doubles = 16 MB; a longer history is evaluated in more blocks, so the reference's memory does
#: not grow with the result's rows (scripts/verify_memory.py measures it). Each block sets up the
#: solver's quadrature weights again (0.2 s for the 700 points of the paper's case): fewer,
#: larger blocks would be faster and hold more
BLOCK_NUMBERS = 2 ** 21
#: modes of the exact quadrature, a bound for the block size (710 for the paper's m = 1e-4)
MODES_BOUND = 1024
#: points of each curve in parting.png: a 15-inch figure at 100 dpi shows no more, and
#: matplotlib held 0.9 KB a point (1e5 rows: 90 MB); the parting point and each curve's largest
#: |difference|/allowed are always among them
PLOT_POINTS = 4000


@dataclass(frozen=True)
class _Times:
    """The times the exact solution is asked for, in the place of a :class:`TimeGrid`: its
    closed form (``[fourier] time = "exact"``, the reference's) reads only ``grid.times``."""

    times: np.ndarray

    @property
    def t_end(self) -> float:
        return float(self.times[-1])


def exact_config(config):
    """``config`` as our exact solver runs it (``solver = "fourier"``, the quadrature and the
    time method its defaults: the closed form), with the refusals the exact solver's own config
    and run get (a non-uniform tension, a load it cannot carry, a path too near the ends): a
    :class:`ConfigError` naming the key."""
    from ridge.problem.loads import check_load_reach
    from ridge.runner.runkind import run_kind
    from ridge.problem.surface import refuse_nonuniform, refuse_stiffness

    from ridge.problem.moving import is_steady

    steady = is_steady(config)
    sections = {}
    if steady:   # the steady travelling ridge: the exact solver's one option that is the case's
        from ridge.exact.options import FourierOptions
        sections = {"fourier": FourierOptions(steady=True)}
    config = config.replace(solver="fourier", sections=sections)
    refuse_nonuniform(config.tension, "fourier")
    refuse_stiffness(config.tension, "fourier", uniform_only=True)
    check_load_reach("fourier", config.loading, config.load)
    run_kind(config).check()
    return config


def reference_config(data: ResultData):
    """The declared case as our exact solver runs it (:func:`exact_config`): every key of the
    result's case file (:attr:`ResultData.run_config`), its probes the history's own."""
    import dataclasses

    config = data.run_config
    return exact_config(config.replace(output=dataclasses.replace(config.output,
                                                                  probes=data.probes)))


def exact_fields(config, times: np.ndarray, x: np.ndarray):
    """``(i, Profile)`` of the exact solver (``ridge run`` with ``solver = "fourier"``) on
    ``config`` at each ``times[i]`` and the points ``x``, in blocks of at most
    :data:`BLOCK_NUMBERS` per field (times × points, times × modes)."""
    from ridge.problem.moving import is_steady
    from ridge.problem.parameters import Case
    from ridge.runner.solvers import create_solver

    if config.case is Case.STATIC or is_steady(config):
        for _, prof in create_solver(config, x, None).run():
            yield 0, prof
        return
    per = max(1, BLOCK_NUMBERS // (len(x) + MODES_BOUND))
    for a in range(0, len(times), per):
        chunk = times[a:a + per]
        for j, (_, prof) in enumerate(create_solver(config, x, _Times(chunk)).run()):
            yield a + j, prof


def exact_applies(data: ResultData) -> tuple[bool, float]:
    """Whether the infinite layer stands for this case, and the ratio that decides it: the
    exact static displacement of the declared layer and load at the clamped ends ``|x| = L/2``
    relative to the ridge height."""
    from ridge.problem.moving import is_moving
    from ridge.problem.parameters import Case

    config = reference_config(data)
    half = 0.5 * data.params["L"]
    if is_moving(config):
        # the line at rest at x0 = 0 in its frame; in the lab frame the ends it comes nearest
        if config.loading.frame == "lab":
            half -= float(np.max(np.abs(config.load.path.x)))
        config = config.replace(loading=dataclasses.replace(config.loading, velocity=0.0,
                                                            path="", frame="line"))
    config = config.replace(case=Case.STATIC, sections={})
    # the ridge height: the largest |u_y| at x = 0 and at the lines (a drop's centre is a dip)
    lines = sorted({float(ln.at) for ln in config.load.lines} | {0.0})
    _, f = next(exact_fields(config, np.array([math.inf]), np.array([-half, *lines, half])))
    end = max(abs(f.uy[0]), abs(f.uy[-1]), abs(f.ux[0]), abs(f.ux[-1]))
    ratio = float(end / np.max(np.abs(f.uy[1:-1])))
    return ratio <= EXACT_END_LIMIT, ratio


def exact_reference(data: ResultData) -> Reference:
    """The exact solution of exactly the declared case (:func:`reference_config`: the same
    solver, load path and observables as ``ridge run`` with ``solver = "fourier"``), at the
    result's own times (history: the run's observables of a full profile on the run's sample
    points) and points (profiles). A column of the format that this case's run does not have
    (``uy_max`` of a moving line) is refused: it has no reference."""
    from ridge.problem.parameters import Case
    from ridge.runner.runkind import run_kind

    config = reference_config(data)
    kind = run_kind(config)
    has = kind.history_columns()
    lacking = [c for c in data.observables if c not in has]
    if lacking:
        raise ConfigError(f"{data.path / 'history.csv'}: column {lacking[0]!r}: a "
                          f"{config.case.value} case has no such observable (its columns: "
                          f"{', '.join(has[1:])})")
    times = data.times
    history = {"t": times.copy(), **{name: np.full(len(times), np.nan) for name in data.observables}}
    see = kind.observer()
    for i, prof in exact_fields(config, times, kind.sample_points()):
        row = see(float(times[i]), prof)
        for name in data.observables:
            history[name][i] = row[name]
    profiles = {}
    static = data.static_like
    snaps = sorted(data.profiles)
    if snaps:
        snap_t = np.array([math.inf if static else tt for tt in snaps])
        xs = np.unique(np.concatenate([p["x"] for p in data.profiles.values()]))
        fields = {tt: {k: np.empty(len(p["x"])) for k in PROFILE_FIELDS if k in p}
                  for tt, p in data.profiles.items()}
        per_x = max(1, BLOCK_NUMBERS // (8 * MODES_BOUND))   # 8 snapshot times a block
        for a in range(0, len(xs), per_x):   # blocks of points: the weights are points × modes
            xb = xs[a:a + per_x]
            for i, prof in exact_fields(config, snap_t, xb):
                tt = snaps[i]
                x = data.profiles[tt]["x"]
                sel = (x >= xb[0]) & (x <= xb[-1])
                at = np.searchsorted(xb, x[sel])
                for k, arr in fields[tt].items():
                    arr[sel] = getattr(prof, k)[at]
        profiles = {tt: {"x": data.profiles[tt]["x"], **fields[tt]} for tt in snaps}
    return Reference("exact (Fourier, L = ∞)", "exact", history, profiles)


#: our solvers' runs of a case in this process, by the case (the same case verified again —
#: a suite's property test, a sensitivity study — runs them once); the oldest dropped first
_RUNS: dict = {}
RUNS_KEPT = 8


def _case_raw(data: ResultData) -> dict:
    """The result's case as config sections (no solver, no output)."""
    return {k: v for k, v in data.config.items() if k in ("case", "material", "load", "geometry",
                                                          "surface", "time")}


def solver_reference(data: ResultData, solver: str, workdir: Path | None = None,
                     sections: dict | None = None) -> Reference:
    """Our ``solver`` on the result's case (its probes and snapshot times, profiles sampled at
    160 points per decade), aligned onto the result's times and points; ``sections``: solver
    sections added to the run (``[fem] kinematics``, ``[mesh]``)."""
    from ridge.runner.config import parse_config
    from ridge.runner.driver import run_single

    raw = {**_case_raw(data), "solver": solver, **(sections or {})}
    snaps = sorted(data.profiles) if data.case != "static" else []
    raw["output"] = {"probes": list(data.probes), "snapshots": snaps, "fields": False,
                     "points_per_decade": 160, "checkpoint_every": 0}
    if data.case != "static":
        raw["time"] = {**raw.get("time", {}), "t_end": float(data.times[-1])}
    config = parse_config(raw)
    key = json.dumps(raw, sort_keys=True, default=str)
    run = _RUNS.get(key)
    if run is None:
        with tempfile.TemporaryDirectory(dir=workdir) as tmp:
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run_single(config, Path(tmp) / solver, force=True, progress=False)
            run = load_run(Path(tmp) / solver)
        if len(_RUNS) >= RUNS_KEPT:
            _RUNS.pop(next(iter(_RUNS)))
        _RUNS[key] = run
    history = {"t": data.times.copy()}
    for name in data.observables:
        history[name] = _align(data.times, run.history["t"], run.history[name])
    profiles = {}
    for tt, prof in data.profiles.items():
        s = next((s for s in run.profiles if s == tt or math.isclose(s, tt, rel_tol=1e-12)), None)
        if s is None:
            continue
        rp = run.profiles[s]
        profiles[tt] = {"x": prof["x"], **{k: np.interp(prof["x"], rp["x"], rp[k], left=np.nan,
                                                        right=np.nan)
                                           for k in PROFILE_FIELDS if k in prof}}
    name = {"fem": "ridge FEM", "bem": "ridge BEM"}[solver]
    return Reference(name, solver, history, profiles)


def finite_reference(data: ResultData) -> Reference:
    """Finite strain (module docstring): our finite-strain FEM on its mesh with a load zone
    (:func:`ridge.meshes.defaults.finite_reference_base`) refined :data:`FINITE_REFINEMENT`
    times, with :data:`FINITE_SAFETY` × its difference from the run on that base mesh as the
    measured bound of every point (:attr:`Reference.extra`)."""
    from ridge.meshes.defaults import finite_reference_base, refined
    from ridge.meshes.options import MeshOptions

    finite = {"fem": {"kinematics": "finite"}}
    base = finite_reference_base(MeshOptions(), data.run_config.params.m)
    own = solver_reference(data, "fem", sections={**finite, "mesh": refined(base, 1.0)})
    ref = solver_reference(data, "fem", sections={**finite,
                                                  "mesh": refined(base, FINITE_REFINEMENT)})
    ref.kind = "fem-refined"
    ref.name = f"ridge FEM, finite strain, mesh refined {FINITE_REFINEMENT:g}x"
    ref.extra = {k: FINITE_SAFETY * v for k, v in pair_disagreement(ref, own).items()}
    largest = ", ".join(f"{k} {float(np.nanmax(v)):.2g}" for k, v in ref.extra.items()
                        if isinstance(k, str) and np.any(np.isfinite(v)))
    ref.note = (f"our finite-strain FEM (incompressible neo-Hookean, the line force on the deformed "
                f"surface: [finite] load = \"deformed\") on its mesh with a load zone (h = m/5 within "
                f"3m) refined {FINITE_REFINEMENT:g}x; its error bound, added to the allowed "
                f"difference of every point: {FINITE_SAFETY:g} x its difference from the FEM on "
                f"that mesh unrefined (largest: "
                f"{largest})")
    return ref


#: how a case without exact solution and with unequal tensions is referenced
PAIR_NOTE = ("each with its own error bound (ridge/verification/gate/*.toml) and, added to the "
             "allowed difference of every point, the measured |FEM − BEM| there (the profile's "
             "largest at its time): the pair's disagreement on this case is its error bound")


def pair_disagreement(fem: Reference, bem: Reference) -> dict[str, np.ndarray]:
    """``|FEM − BEM|`` per history column (per time) and per profile field (per point: the
    profile's largest at that time), NaN where either is NaN (no dimple)."""
    out = {k: np.abs(fem.history[k] - bem.history[k]) for k in fem.history if k != "t"
           and k in bem.history}
    for fname in PROFILE_FIELDS:
        for tt, prof in fem.profiles.items():
            if fname in prof and tt in bem.profiles:
                d = np.abs(prof[fname] - bem.profiles[tt][fname])
                out[f"profile.{fname}", tt] = np.array(np.nanmax(d) if np.any(np.isfinite(d))
                                                       else np.nan)
    return out


# --- the checks -----------------------------------------------------------------------------
def _place(data: ResultData, ref: Reference, key: str) -> np.ndarray:
    """Where on the surface a history observable lives, at each time (from the reference)."""
    n = len(data.times)
    if key == "uy_max":
        return np.zeros(n)
    if (p := probe_of(key)) is not None:
        return np.full(n, p)
    if key in ("uy_min", "x_min"):
        return ref.history.get("x_min", np.full(n, np.nan)) if "x_min" in ref.history else np.full(n, np.nan)
    return ref.history.get("x_max", np.full(n, np.nan)) if "x_max" in ref.history else np.full(n, np.nan)


def _tolerance(key: str, rtol: float | None, per: dict[str, Tolerance],
               bound: Tolerance | None) -> Tolerance:
    if key in per:
        tol = per[key]
    else:
        r, a = default_tolerance(key)
        tol = Tolerance(r if rtol is None else rtol, a)
    if bound is not None:
        tol = Tolerance(tol.rtol + bound.rtol, tol.atol + bound.atol)
    return tol


def _checks(data: ResultData, ref: Reference, rtol, per) -> list[Check]:
    out = []
    t = data.times
    for key in data.observables:
        tol = _tolerance(key, rtol, per, ref.bound(key))
        r = ref.history[key]
        allowed = tol.atol + tol.rtol * np.abs(r) + np.nan_to_num(ref.extra.get(key, 0.0))
        out.append(Check(key, ref.name, "history", t, _place(data, ref, key), data.history[key], r,
                         allowed, tol))
    for fname in PROFILE_FIELDS:
        ts, xs, vals, refs, allowed = [], [], [], [], []
        key = f"profile.{fname}"
        tol = _tolerance(key, rtol, per, ref.bound(key))
        for tt, prof in data.profiles.items():
            if fname not in prof or tt not in ref.profiles:
                continue
            r = ref.profiles[tt][fname]
            scale = np.nanmax(np.abs(r)) if np.any(np.isfinite(r)) else math.nan
            ts.append(np.full(len(r), tt))
            xs.append(prof["x"])
            vals.append(prof[fname])
            refs.append(r)
            allowed.append(np.full(len(r), tol.atol + tol.rtol * scale
                                   + float(np.nan_to_num(ref.extra.get((key, tt), 0.0)))))
        if ts:
            out.append(Check(key, ref.name, "profile", np.concatenate(ts), np.concatenate(xs),
                             np.concatenate(vals), np.concatenate(refs), np.concatenate(allowed), tol))
    return out


def _varying_surface(config) -> str | None:
    """The setting that makes the solid surface differ under the liquid (no Fourier solution:
    ``[surface] gamma_inside ≠ 1`` or ``stiffness_inside ≠ stiffness``), None when uniform."""
    t = config.tension
    if not t.uniform:
        return f"[surface] gamma_inside = {t.inside:g}"
    if not t.stiff_uniform:
        return f"[surface] stiffness_inside = {t.stiffness_inside:g} (stiffness = {t.stiffness:g})"
    return None


def _refuse_without_pair(data: ResultData, varying: str) -> None:
    """One line, exit 2: a case without exact solution that our BEM refuses too (its own
    reason, from its config checks: axisymmetric, poroelastic), so the FEM–BEM pair (the
    reference and its error bound) does not exist."""
    from ridge.runner.config import parse_config

    try:
        parse_config({**_case_raw(data), "solver": "bem"})
    except ConfigError as exc:
        raise ConfigError(f"{data.path}: {varying}: no exact solution and no FEM–BEM pair to "
                          f"bound the FEM's error (the BEM: {exc}); compare FEM refinements "
                          "with ridge converge") from None


def verify(result, rtol: float | None = None, tolerances: str | Path | None = None,
           with_: tuple[str, ...] | list[str] = (), out: str | Path | None = None) -> Report:
    """Check a result (a folder in the ridge result format, or a :class:`ridge.api.Result`)
    against the exact solution (and, with ``with_ = ("fem", "bem")``, our solvers).

    Returns a :class:`Report`; ``report.ok`` is the gate. Malformed input raises
    :class:`~ridge.problem.schema.ConfigError`. With ``out`` the report is written there
    (``verify.md``, ``verify.csv``, ``parting.png``).
    """
    if rtol is not None and not (isinstance(rtol, (int, float)) and rtol >= 0 and math.isfinite(rtol)):
        raise ConfigError(f"rtol = {rtol!r}: must be a number in [0, inf)")
    unknown = [s for s in with_ if s not in REFERENCE_SOLVERS]
    if unknown:
        raise ConfigError(f"--with {unknown[0]}: unknown solver; allowed: {', '.join(REFERENCE_SOLVERS)}")
    if out is not None:
        check_report_folder(out)
    path = getattr(result, "path", result)
    data = load_result(path)
    _, per = load_tolerances(tolerances, None, None)
    notes = list(data.notes)
    refs: list[Reference] = []
    finite = data.declared is not None and data.declared.kinematics == "finite"
    if finite and data.declared.finite_load != "deformed":
        raise ConfigError(f"{path}: [finite] load = {data.declared.finite_load!r}: the "
                          "finite-strain case of the format is the line force on the deformed "
                          "surface (\"deformed\"); compare two runs of this load with ridge compare")
    if finite and with_:
        raise ConfigError(f"--with {with_[0]}: a finite-strain result has one reference, our "
                          "finite-strain FEM at two meshes (drop --with)")
    varying = _varying_surface(data.run_config)
    uniform = varying is None
    applies, ratio = exact_applies(data) if uniform and not finite else (False, math.nan)
    solvers = list(dict.fromkeys(with_))
    if finite:
        refs.append(finite_reference(data))
        notes.append("no exact solution for finite strain (kinematics = \"finite\"); reference: "
                     + refs[-1].note)
        solvers, uniform = [], True
    elif applies:
        refs.append(exact_reference(data))
    elif not uniform:
        # unequal solid tensions or stiffnesses: no Fourier solution; the FEM and the BEM, each
        # with its gate bound plus their measured disagreement on this very case (PAIR_NOTE)
        _refuse_without_pair(data, varying)
        solvers = list(dict.fromkeys([*solvers, "fem", "bem"]))
        notes.append(f"no exact solution for this case ({varying}: the solid surface varies "
                     "along x); references: our FEM and BEM, " + PAIR_NOTE)
    else:
        if not solvers:
            solvers = ["fem"]
        notes.append(f"no exact solution for this case: the infinite layer's static displacement at "
                     f"the clamped ends |x| = L/2 is {ratio:.2g} of the ridge height (> "
                     f"{EXACT_END_LIMIT:g}); references: our {', '.join(s.upper() for s in solvers)}")
    for s in solvers:
        ref = solver_reference(data, s)
        bounds = ", ".join(f"{k} rtol {b.rtol:g} atol {b.atol:g}" for k in
                           dict.fromkeys(["uy_max", *data.observables])
                           if k in data.history for b in [solver_bound(s, k)])
        ref.note = (f"our {s.upper()} on the same case; its own error bound (ridge/verification/gate/{s}.toml, "
                    f"from its measured error), added to each tolerance: {bounds}")
        refs.append(ref)
    if not uniform:
        extra = pair_disagreement(*(next(r for r in refs if r.kind == k) for k in ("fem", "bem")))
        for r in refs:
            if r.kind in ("fem", "bem"):
                r.extra = extra
                r.note += ("; plus the FEM–BEM disagreement on this case, point by point (largest: "
                           + ", ".join(f"{k} {float(np.nanmax(v)):.2g}" for k, v in extra.items()
                                       if isinstance(k, str) and np.any(np.isfinite(v))) + ")")
    checks = [c for r in refs for c in _checks(data, r, rtol, per)]
    unused = sorted(set(per) - {c.key for c in checks})
    if unused:
        notes.append(f"tolerances for {', '.join(unused)}: no such observable in this result")
    if not any(c.points for c in checks):
        raise ConfigError(f"{path}: nothing to compare: every value is NaN")
    report = Report(data, refs, checks, notes)
    if out is not None:
        report.write(out)
    return report


# --- the plot -------------------------------------------------------------------------------
def _shown(c: Check, among: np.ndarray | None = None) -> np.ndarray:
    """Indices of ``c``'s points drawn (of ``among``, default all, in their order): every one up
    to :data:`PLOT_POINTS`, else that many evenly spaced plus the first failure and the largest
    ``|difference|/allowed`` (what the plot is for)."""
    among = np.arange(len(c.t)) if among is None else np.asarray(among)
    if len(among) <= PLOT_POINTS:
        return among
    keep = among[np.linspace(0, len(among) - 1, PLOT_POINTS).astype(int)]
    first = c.first_failure()
    extra = [among[int(np.argmax(c.ratio[among]))]] + ([first] if first in set(among.tolist()) else [])
    return np.unique(np.concatenate([keep, extra]))


def plot_parting(report: Report, path: Path) -> Path:
    """Three panels: the history that parts first (result, reference, allowed band); the profile
    where it parts first; ``|difference|/allowed`` of every check against time (or x)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = report.parting()
    hist = [c for c in report.checks if c.where == "history"]
    prof = [c for c in report.checks if c.where == "profile"]
    static = report.data.static_like
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    c = next((c for c in hist if p and c.key == p["observable"] and c.reference == p["reference"]),
             hist[0] if hist else None)
    if c is not None and not static:
        tpos = c.t[c.t > 0].min() if np.any(c.t > 0) else 1.0
        i = _shown(c)
        ax.fill_between(c.t[i], (c.ref - c.allowed)[i], (c.ref + c.allowed)[i], color="C0",
                        alpha=0.25, label="reference ± allowed")
        ax.plot(c.t[i], c.ref[i], "C0-", label=c.reference)
        ax.plot(c.t[i], c.value[i], "C3--", label=report.data.code)
        ax.set_xscale("symlog", linthresh=tpos)
        ax.set_xlabel("t̃ = t G/η (symlog; 0 = 0⁺)")
        ax.set_ylabel(c.key)
        if p and p["where"] == "history":
            ax.axvline(p["t"], color="k", lw=0.8, ls=":")
            ax.set_title(f"{c.key} parts at t = {p['t']:.3g}", fontsize=10)
        else:
            ax.set_title(f"{c.key}: within tolerance" if c.ok else c.key, fontsize=10)
        ax.legend(fontsize=7)
    elif hist:
        ratios = [float(np.max(h.ratio)) for h in hist]
        ax.bar(range(len(hist)), ratios, color=["C2" if h.ok else "C3" for h in hist])
        ax.set_xticks(range(len(hist)), [h.key for h in hist], rotation=30, fontsize=7)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylabel("|difference| / allowed")
        ax.set_title("static history: each observable", fontsize=10)
    ax = axes[1]
    pc = next((q for q in prof if p and p["where"] == "profile" and q.key == p["observable"]
               and q.reference == p["reference"]), prof[0] if prof else None)
    if pc is not None:
        tt = p["t"] if p and p["where"] == "profile" else pc.t[-1]
        sel = _shown(pc, np.flatnonzero(pc.t == tt))
        x = pc.x[sel]
        ax.fill_between(x, (pc.ref - pc.allowed)[sel], (pc.ref + pc.allowed)[sel], color="C0",
                        alpha=0.25, label="reference ± allowed")
        ax.plot(x, pc.ref[sel], "C0-", label=pc.reference)
        ax.plot(x, pc.value[sel], "C3--", label=report.data.code)
        ax.set_xscale("symlog", linthresh=max(report.data.params["m"], 1e-12))
        ax.set_xlabel("x̃ = x/H (symlog)")
        ax.set_ylabel(pc.key.split(".", 1)[1])
        if p and (p["where"] == "profile" or p["t"] == tt) and math.isfinite(p["x"]):
            ax.axvline(p["x"], color="k", lw=0.8, ls=":")
            ax.set_title(f"{pc.key} at t = {tt:g}; parts at x = {p['x']:.3g} ({p['observable']})",
                         fontsize=10)
        else:
            ax.set_title(f"{pc.key} at t = {tt:g}", fontsize=10)
        ax.legend(fontsize=7)
    else:
        ax.axis("off")
        ax.text(0.5, 0.5, "no profiles.csv", ha="center", transform=ax.transAxes)
    ax = axes[2]
    for k, q in enumerate(hist if not static else prof):
        i = _shown(q)
        coord = (q.t if not static else q.x)[i]
        r = np.clip(q.ratio[i], 1e-6, 1e6)
        order = np.argsort(coord, kind="stable")
        ax.plot(coord[order], r[order], ("-", "--", ":", "-.")[k % 4], label=f"{q.key} ({q.reference})")
    ax.axhline(1.0, color="k", lw=1)
    ax.set_yscale("log")
    if not static:
        lin = min((q.t[q.t > 0].min() for q in hist if np.any(q.t > 0)), default=1.0)
        ax.set_xscale("symlog", linthresh=lin)
        ax.set_xlabel("t̃ (symlog)")
    else:
        ax.set_xscale("symlog", linthresh=max(report.data.params["m"], 1e-12))
        ax.set_xlabel("x̃ (symlog)")
    ax.set_ylabel("|difference| / allowed (fails above 1)")
    ax.set_title("PASS" if report.ok else "FAIL", fontsize=10)
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
