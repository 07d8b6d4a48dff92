"""``ridge run``: drive one solver through one case and write its outputs.

The driver owns everything that is the same for every solver: the sample points, the time grid,
the observables, the output files, the progress bar and the failure policy. A solver only turns
a :class:`~ridge.runner.config.RunConfig` into a sequence of surface profiles (:mod:`ridge.runner.solvers`).

Nothing is written before the config, the grids and the solver have been set up without error,
so bad input leaves no output folder behind.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ridge.runner import budget, mpi, rundir
from ridge.runner.config import RunConfig
from ridge.problem.observables import Profile, late_time_rate, observe, rescaled_height
from ridge.runner.runkind import run_kind
from ridge.runner.blas import blas_info
from ridge.runner.output import CsvStream, software_versions, write_json
from ridge.problem.parameters import Case
from ridge.runner.progress import Progress
from ridge.problem.schema import ConfigError
from ridge.runner.solvers import SolverError, create_solver, exclusive, close as close_solver
from ridge.time.timegrid import TimeGrid

__all__ = ["run_single", "sample_points", "time_grid", "history_columns", "prepare_out_dir",
           "sweep_points", "sweep_value_name"]


def sample_points(config: RunConfig) -> np.ndarray:
    return run_kind(config).sample_points()


def time_grid(config: RunConfig) -> TimeGrid | None:
    return run_kind(config).time_grid()


def history_columns(config: RunConfig) -> list[str]:
    return run_kind(config).history_columns()


def prepare_out_dir(out: Path, force: bool) -> None:
    """Refuse a non-empty folder unless ``force``, and with ``force`` one holding a file ridge did
    not write (:func:`ridge.runner.rundir.clear` removes the rest later, just before the run writes).
    Writes nothing; the caller holds the folder's lock (which made the folder)."""
    out = Path(out)
    if not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if mpi.is_root() and not rundir.is_empty(out):
        if not force:
            raise ConfigError(f"--out {out}: folder exists and is not empty; pass --force to "
                              "overwrite it")
        bad = rundir.foreign(out)
        if bad is not None:
            raise ConfigError(f"--out {out}: --force removes only ridge's run files, and {bad} is "
                              "not one; move it away or choose another folder")


def _make_dir(out: Path) -> None:
    if mpi.is_root():
        out.mkdir(parents=True, exist_ok=True)
    if mpi.size() > 1:
        mpi.comm().barrier()


def sweep_points(config: RunConfig) -> list[tuple[str, tuple, RunConfig]]:
    """``(folder name, values, config)`` of every point of ``config``'s ``[sweep]``; the
    configs passed the cross-checks in :func:`ridge.runner.config.parse_config` already."""
    keys = list(config.sweep)
    out = []
    for values in itertools.product(*(config.sweep[k] for k in keys)):
        name = ",".join(f"{k}={sweep_value_name(v)}" for k, v in zip(keys, values))
        out.append((name, values, config.replace(sweep={}).with_params(**dict(zip(keys, values)))))
    return out


def sweep_value_name(v: float) -> str:
    """``format(v, 'g')`` when it reads back as ``v`` (``G=0.1``, ``G=10``), else ``repr``
    (``G=0.1000001``): two different values never share a folder."""
    short = format(v, "g")
    return short if float(short) == v else repr(float(v))


def preflight(config: RunConfig) -> None:
    """What a run checks before it writes anything: the grids and the size of its output."""
    kind = run_kind(config)
    kind.check()
    budget.check(config, kind.sample_points(), kind.time_grid())


RUN_FILE = "run.json"
CHECKPOINT = "checkpoint.npz"


def _checkpoint_path(out: Path) -> Path:
    return out / CHECKPOINT


def _write_checkpoint(out: Path, step: int, t: float, profile, state: dict, fp: dict,
                      streams: dict) -> None:
    """The solver state after ``step`` — global, the same on every rank (the solver's
    ``state()`` contract) — with what it belongs to (``fp``: config, mesh, code) and the rows
    and sha256 of each stream it covers; written by rank 0, atomically."""
    if not mpi.is_root():
        return
    path = _checkpoint_path(out)
    tmp = path.with_name(f".{path.name}.tmp.npz")
    extra = {f"_fp_{k}": np.array(v) for k, v in fp.items()}
    for name, stream in streams.items():
        d = stream.digest()
        extra[f"_rows_{name}"] = np.array(d["rows"])
        extra[f"_sha_{name}"] = np.array(d["sha256"])
    buf = io.BytesIO()  # built in memory: a full disk then fails one plain write, not zipfile
    np.savez(buf, _step=step, _t=t, _x=profile.x, _ux=profile.ux, _uy=profile.uy,
             _slope=profile.slope, _dux=profile.dux, **extra, **state)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            view = memoryview(buf.getbuffer())
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise


def _fault_injection(step: int, out: Path, resumed: bool) -> None:
    """``RIDGE_INJECT_FAULT=rank:step`` raises on that rank at that step (hardening tests);
    ``RIDGE_INJECT_KILL=folder:step`` SIGKILLs the process running the run in a folder of that
    name at that step, unless the run was resumed (a study's worker dying mid-run, once);
    ``RIDGE_INJECT_RAISE=folder:step`` raises there instead, unless resumed (a transient
    failure, once)."""
    spec = os.environ.get("RIDGE_INJECT_FAULT")
    if spec:
        rank, at = (int(v) for v in spec.split(":"))
        if rank == mpi.rank() and at == step:
            raise RuntimeError(f"injected fault on rank {rank} at step {step}")
    if _armed("RIDGE_INJECT_RAISE", step, out, resumed):
        raise RuntimeError(f"injected transient fault in {out.name} at step {step}")
    if _armed("RIDGE_INJECT_KILL", step, out, resumed):
        import signal
        os.kill(os.getpid(), signal.SIGKILL)


def _armed(variable: str, step: int, out: Path, resumed: bool) -> bool:
    """Whether ``variable`` (``folder:step``) names this run's folder and step, on a run that
    was not resumed (a fault of the first attempt only)."""
    spec = os.environ.get(variable)
    if not spec or resumed:
        return False
    name, at = spec.rsplit(":", 1)
    return name == out.name and int(at) == step


def check_started_with(out: Path, file_name: str, what: str, config: RunConfig) -> None:
    """``--resume`` of a ``what`` (a run, a sweep): ``out`` holds one started with this very
    config (its ``file_name`` records it); else one line naming what differs, exit 2."""
    path = out / file_name
    if not path.is_file():
        raise ConfigError(f"--resume: {out} holds no started {what} ({file_name} missing)")
    try:
        started = json.loads(path.read_text()).get("config")
    except (OSError, ValueError, UnicodeDecodeError, AttributeError):
        raise ConfigError(f"--resume: {path} is corrupt; rerun with --force") from None
    if started != json.loads(json.dumps(config.as_dict())):
        raise ConfigError(f"--resume: the config differs from the one {out} was started with "
                          f"(see {path})")


def _resume_state(config: RunConfig, out: Path) -> str:
    """What ``--resume`` finds in ``out``: ``"finishing"`` (killed during its finish) or
    ``"running"`` (killed while stepping); a finished, foreign or empty folder is refused."""
    check_started_with(out, RUN_FILE, "run", config)
    if (out / "summary.json").exists():
        raise ConfigError(f"--resume: {out} holds a finished run; nothing to resume")
    return "finishing" if (out / "summary.json.part").exists() else "running"


def _resume_point(out: Path, fp: dict):
    """Where a killed run stopped: its checkpoint, checked against this run's fingerprint, and
    the rows of each stream it covers; ``None`` when there is no checkpoint (start over)."""
    ckpt = _checkpoint_path(out)
    if not ckpt.is_file():
        return None
    try:
        # our own handle: np.load leaves the file it opened open when it is not a zip
        with open(ckpt, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        got = {k: str(data.pop(f"_fp_{k}")) for k in fp}
        step = int(data.pop("_step"))
        covered = {name: (int(data.pop(f"_rows_{name}")), str(data.pop(f"_sha_{name}")))
                   for name in ("history", "profiles")}
        for key in ("_t", "_x", "_ux", "_uy", "_slope", "_dux"):
            data[key] = data[key]
    except Exception:  # a truncated or foreign file: zip, npy or key errors of every kind
        raise ConfigError(f"--resume: {ckpt} is corrupt or not a ridge checkpoint; rerun with "
                          "--force") from None
    for key in ("config", "mesh", "code"):
        if got[key] != fp[key]:
            raise ConfigError(f"--resume: {ckpt} belongs to another {key} (checkpoint "
                              f"{got[key][:12]}, this run {fp[key][:12]}); rerun with --force")
    if covered["history"][0] != step + 1:
        raise ConfigError(f"--resume: {ckpt} is corrupt (step {step}, "
                          f"{covered['history'][0]} rows); rerun with --force")
    return step, data, covered


def _rows_of(part: Path, columns: list[str], n: int) -> list[dict]:
    lines = part.read_text().splitlines()[1: n + 1]
    try:
        return [dict(zip(columns, map(float, line.split(",")))) for line in lines]
    except ValueError:
        raise ConfigError(f"--resume: {part} is corrupt; rerun with --force") from None


def run_single(config: RunConfig, out: Path, force: bool = False, progress: bool = True,
               resume: bool = False) -> dict:
    """One case, one solver: write ``history.csv``, ``profiles.csv``, ``summary.json`` to ``out``.

    Holds ``out``'s lock throughout (:mod:`ridge.runner.rundir`). Time-dependent runs write a


    Holds ``out``'s lock throughout (:mod:`ridge.runner.rundir`), and for a solver that cannot share the
    process with another thread (the FEM) the process's lock of such solvers
    (:func:`ridge.runner.solvers.exclusive`: a second thread's FEM run waits). Time-dependent runs write a
    checkpoint every ``[output] checkpoint_every`` steps (when the solver can give its state);
    ``resume=True`` continues a killed run from its last checkpoint and ends with the same files
    as an uninterrupted run.
    """
    out = Path(out)
    preflight(config)
    with rundir.locked(out):
        if not resume:
            prepare_out_dir(out, force)
        with exclusive(config):
            return _run_single(config, out, progress, resume)


def _run_single(config: RunConfig, out: Path, progress: bool, resume: bool) -> dict:
    wall0 = time.perf_counter()
    kind = run_kind(config)
    x = kind.sample_points()
    grid = kind.time_grid()
    warnings = list(config.params.physics_warnings())
    fields_dir = out / "fields" if config.output.fields else None
    columns = kind.history_columns()
    if resume and _resume_state(config, out) == "finishing":
        return rundir.complete_finish(out, config)
    solver = create_solver(config, x, grid, fields_dir)  # may reject its own settings
    try:
        summary = _drive(config, out, progress, resume, solver, kind, x, grid, warnings,
                         columns, wall0)
    except BaseException:
        # freeing PETSc objects is collective: under MPI a rank on its way out with an error
        # must not wait in it for ranks that are elsewhere (it ends them: mpi.abort_all)
        if mpi.size() == 1:
            close_solver(solver)
        raise
    close_solver(solver)  # its PETSc objects now: left to the collector they leaked
    return summary


def _drive(config: RunConfig, out: Path, progress: bool, resume: bool, solver, kind, x, grid,
           warnings: list, columns: list, wall0: float) -> dict:
    columns += list(getattr(solver, "history_columns", ()))  # its Profile.extra (format.py)
    fp = rundir.fingerprint(config, getattr(solver, "info", {}))
    start = _resume_point(out, fp) if resume else None
    can_checkpoint = (grid is not None and callable(getattr(solver, "state", None))
                      and config.output.checkpoint_every > 0)

    if not resume:
        rundir.clear(out)  # --force: the old run's files go only now, when this one can start
    _make_dir(out)
    if not resume:
        write_json(out / RUN_FILE, {"config": config.as_dict(), "mpi_ranks": mpi.size()})
    snaps = sorted(config.output.snapshots) if grid is not None else [math.inf]
    covered = start[2] if start else {}
    history = CsvStream(out / "history.csv", columns, resume=covered.get("history"))
    try:  # a refused resume (a .part that does not match) closes what it opened
        profiles = CsvStream(out / "profiles.csv", ["t", "x", "ux", "uy", "slope"],
                             resume=covered.get("profiles"))
    except BaseException:
        history.abandon()
        raise
    try:
        rows = _rows_of(history.part, columns, covered["history"][0]) if start else []
    except BaseException:
        history.abandon()
        profiles.abandon()
        raise
    bar = Progress(grid.t_end if grid else math.inf, f"{config.solver} {config.case}", progress)
    last, error = None, None
    validity = ValidityWatch(config)
    if start is not None:
        d = start[1]
        last = Profile(d.pop("_x"), d.pop("_ux"), d.pop("_uy"), d.pop("_slope"), d.pop("_dux"))
        d.pop("_t")
    t_observe = t_output = 0.0
    see = kind.observer()
    try:
        stream = solver.run(start={"step": start[0], **start[1]}) if start else solver.run()
        step0 = start[0] + 1 if start else 0
        for step, (t, profile) in enumerate(stream, start=step0):
            _fault_injection(step, out, resume)
            if not profile.finite():
                raise SolverError("non-finite displacement", step=step, t=t)
            t0 = time.perf_counter()
            obs = see(t, profile)
            t1 = time.perf_counter()
            row = {"t": t, **obs, **profile.extra}
            history.write(row)
            rows.append(row)
            if any(t == s or abs(t - s) <= 1e-12 * max(1.0, abs(s)) for s in snaps):
                profiles.write_many({"t": t, "x": xi, "ux": a, "uy": b, "slope": c}
                                    for xi, a, b, c in zip(profile.x, profile.ux, profile.uy,
                                                           profile.slope))
            last = profile
            validity.see(t, profile)
            if can_checkpoint and step > 0 and step % config.output.checkpoint_every == 0:
                _write_checkpoint(out, step, t, profile, solver.state(), fp,
                                  {"history": history, "profiles": profiles})
            t_observe += t1 - t0
            t_output += time.perf_counter() - t1
            bar.update(t)
    except SolverError as exc:
        error = exc
    except BaseException:  # interrupted or crashed: keep the .part files and the checkpoint
        bar.close()
        history.abandon()
        profiles.abandon()
        raise
    bar.close()
    if mpi.size() > 1:
        # every rank meets here before the finish: a rank that crashed in the loop never does,
        # and its abort ends the others here with their .part files kept. Without it a history
        # with no collective per step (the modal one) let rank 0 finish alone and commit a
        # result the job then reported as failed (seen on Open MPI 5)
        failed = mpi.comm().allreduce(0 if error is None else 1)
        if failed and error is None:
            error = SolverError("another MPI rank failed", step=len(rows))

    summary = {
        "status": "ok" if error is None else "failed",
        "case": config.case.value,
        "solver": config.solver,
        "parameters": {k: getattr(config.params, k) for k in ("G", "G1", "gamma", "m", "L")},
        "material": config.material.summary(),  # ridge.problem.material: model, arms, a fit's error
        "config": config.as_dict(),
        "source": config.source,
        "versions": software_versions(),
        "blas": blas_info(),  # ridge.runner.blas: the BLAS/LAPACK numpy and scipy call, its threads
        "fingerprint": fp,
        "mpi_ranks": mpi.size(),
        "samples": len(x),
        "steps": len(rows),
        "blocks": len(grid.blocks) if grid else 0,
        "resumed_from_step": start[0] if start else None,
    }
    if error is not None:
        good = rows[-1]["t"] if rows else None
        summary["error"] = str(error)
        summary["last_good_t"] = good
    if last is not None:
        final = dict(rows[-1])
        final.update(observe(last, (), config.output.xgamma_rtol, config.params.neumann_slope))
        summary["final"] = {k: final[k] for k in columns + ["theta_s", "x_gamma"]}
    if error is None:
        summary.update(kind.summary(rows, x, lambda c, r, xs: _rescaled(c, r, xs, solver)))
    summary["solver_info"] = getattr(solver, "info", {})
    summary["warnings"] = warnings + list(summary["solver_info"].get("warnings", [])) + validity.warnings()
    summary["validity"] = validity.as_dict()
    summary["driver_seconds"] = {"observables": t_observe, "output_and_checkpoints": t_output}
    summary["wall_seconds"] = time.perf_counter() - wall0
    try:
        rundir.finish(out, summary, (profiles, history), _checkpoint_path(out))
    except BaseException:
        history.abandon()
        profiles.abandon()
        raise
    if error is not None:
        raise error
    return summary


class ValidityWatch:
    """Physical-validity checks over a run, each reported once (docs/theory/layer.md's assumptions).

    - small slopes: the curvature ``∂²u_y/∂x²`` and the Neumann balance assume ``|slope| ≪ 1``;
      warn past ``SLOPE_LIMIT``;
    - a long enough layer: the deformation within one thickness of the clamped ends, relative to
      the ridge height, above ``END_LIMIT`` means the ends are felt.
    """

    SLOPE_LIMIT = 0.3
    END_LIMIT = 1e-3

    def __init__(self, config: RunConfig):
        self.half = 0.5 * config.params.L
        self.max_slope, self.at_slope = 0.0, None
        self.end_ratio, self.at_end = 0.0, None

    def see(self, t: float, profile: Profile) -> None:
        s = float(np.max(np.abs(profile.slope)))
        if s > self.max_slope:
            self.max_slope, self.at_slope = s, t
        near = (np.abs(profile.x) >= self.half - 1.0) & (np.abs(profile.x) < self.half)
        h = abs(float(profile.uy[profile.at(0.0)]))
        if near.any() and h > 0:
            r = float(max(np.max(np.abs(profile.uy[near])), np.max(np.abs(profile.ux[near]))) / h)
            if r > self.end_ratio:
                self.end_ratio, self.at_end = r, t

    def warnings(self) -> list[str]:
        out = []
        if self.max_slope > self.SLOPE_LIMIT:
            out.append(f"surface slope reaches {self.max_slope:.3g} (t = {self.at_slope:g}) > "
                       f"{self.SLOPE_LIMIT:g}: beyond the small-slope theory")
        if self.end_ratio > self.END_LIMIT:
            out.append(f"displacement within one thickness of the ends is {self.end_ratio:.2g} of "
                       f"the ridge height (t = {self.at_end:g}) > {self.END_LIMIT:g}: the layer is "
                       "too short for this deformation")
        return out

    def as_dict(self) -> dict:
        return {"max_abs_slope": self.max_slope, "end_displacement_over_height": self.end_ratio}


def _rescaled(config: RunConfig, rows: list[dict], x: np.ndarray, solver=None) -> dict:
    """Late-time rate of ``ũ = (h − h∞)/(h(0⁺) − h∞)``: ``h∞`` for growth from the solver's own
    relaxed state when it has one (``solver.relaxed()``: a modal run's ``t → ∞`` profile,
    :meth:`ridge.fem.modal.FemModal.relaxed`), else from a static solve of the same solver; ``0``
    for decay (the load is gone)."""
    t = np.array([r["t"] for r in rows])
    h = np.array([r["uy_max"] for r in rows])
    if config.case is Case.GROWTH:
        relaxed = getattr(solver, "relaxed", None)
        profile = relaxed() if callable(relaxed) else None
        if profile is None:
            static = create_solver(config.replace(case=Case.STATIC), x, None)
            try:
                _, profile = next(iter(static.run()))
            finally:
                close_solver(static)
        h_inf = observe(profile)["uy_max"]
    else:
        h_inf = 0.0
    u = rescaled_height(h, h[0], h_inf)
    t_from = config.output.late_rate_from
    return {"uy_max_relaxed": h_inf, "late_time_rate": late_time_rate(t, u, t_from),
            "late_time_window": [t_from, float(t[-1])]}
