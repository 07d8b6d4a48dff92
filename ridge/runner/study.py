"""A configuration with a ``[sweep]`` is a study: one run per point, each its own run folder, on
the executor (:mod:`ridge.runner.executor`: serially here, a local Dask cluster or a running
one), its table (``sweep.csv``) assembled from the finished points only. Without a sweep, one
run (:func:`ridge.runner.driver.run_single`). Above both the driver (which runs one point) and
the executor (which runs the points): neither imports this module.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ridge.problem.schema import ConfigError
from ridge.runner import rundir
from ridge.runner.config import RunConfig
from ridge.runner.driver import (check_started_with, preflight, prepare_out_dir, run_single,
                                 sweep_points)
from ridge.runner.executor import Executor, Task, check_workers
from ridge.runner.output import CsvStream, write_json

__all__ = ["run", "STUDY_FILE", "FAILURES", "RETRIES_FILE"]


def run(config: RunConfig, out: Path, force: bool = False, progress: bool = True,
        resume: bool = False, workers: int = 1, scheduler: str | None = None) -> list[dict]:
    """Run ``config`` (each point of its ``[sweep]``) into ``out``; return the summaries.

    A sweep is a study (:mod:`ridge.runner.executor`): its points run serially here
    (``workers=1``), on a local Dask cluster (``workers > 1``) or on ``scheduler``; each point
    is a run folder of its own. A point that fails on its own (its solver failed, or refused
    its input at set-up) is a row of ``sweep.csv`` with its status, and a line of
    ``failures.json``; its summary here is ``{"status", "error", ...}``. A point the cluster ran
    more than once (its worker died, or it raised and then passed) is a line of
    ``retries.json``, as it is of the study's stderr. ``resume=True``
    continues a stopped sweep: finished points are kept, started ones resumed, the rest run.
    """
    out = Path(out)
    if not config.sweep:  # (a sweep's Executor checks them)
        check_workers(workers, scheduler)
        if workers > 1 or scheduler is not None:  # asked for and ignored would mislead
            where = f"--scheduler {scheduler}" if scheduler is not None else f"--workers {workers}"
            raise ConfigError(f"{where}: a single run has no runs to spread over workers (a "
                              "config with a [sweep] has); one run spreads over MPI ranks: "
                              "mpirun -n N ridge run ...")
        return [run_single(config, out, force=force, progress=progress, resume=resume)]
    executor = Executor(workers, scheduler)  # a missing Dask is refused before anything
    points = sweep_points(config)
    for name, _, cfg in points:  # every point is checked before anything is written
        try:
            preflight(cfg)
        except ConfigError as exc:
            raise ConfigError(f"[sweep] point {name}: {exc}") from None
    with rundir.locked(out):
        earlier = {}  # the points an earlier run of this study ran more than once
        if resume:
            check_started_with(out, STUDY_FILE, "sweep", config)
            earlier = _read_retries(out)
            stale = [out / "sweep.csv", out / FAILURES, out / RETRIES_FILE]
            for path in stale:  # a folder or a device there is not ridge's: refused, kept
                if path.exists() and not path.is_file():
                    raise ConfigError(f"--resume: {path} is not a file ridge wrote (a "
                                      f"{'folder' if path.is_dir() else 'special file'}); "
                                      "move it away")
            for path in stale:
                path.unlink(missing_ok=True)
        else:
            prepare_out_dir(out, force)
            rundir.clear(out)
            write_json(out / STUDY_FILE, {"kind": "sweep", "config": config.as_dict(),
                                          "points": [name for name, _, _ in points]})
        tasks = [Task(name, cfg, out / name) for name, _, cfg in points]
        outcomes = executor.map(tasks, desc=f"sweep {out.name}", progress=progress)
        _write_sweep_table(out, list(config.sweep), [v for _, v, _ in points], outcomes, earlier)
    return [o.summary if o.summary is not None else {"status": o.status, "error": o.error}
            for o in outcomes]


STUDY_FILE = "study.json"


FAILURES = "failures.json"

#: the points a study's cluster ran more than once, and why each earlier attempt ended (only when
#: any): the stderr warning of :class:`ridge.runner.executor.Executor`, kept with the table
RETRIES_FILE = "retries.json"


def _read_retries(out: Path) -> dict[str, list[str]]:
    """``{point: [why each earlier attempt ended]}`` from an earlier run of the study, its
    ``retries.json`` (none, or unreadable: nothing, as it is only a record)."""
    try:
        records = json.loads((out / RETRIES_FILE).read_text())
        return {r["point"]: list(r["earlier"]) for r in records}
    except (OSError, ValueError, TypeError, KeyError):
        return {}


def _write_sweep_table(out: Path, keys, combos, outcomes, earlier: dict | None = None) -> None:
    """``sweep.csv``: one row per point, its final values (NaN where it has none) and its
    status; ``failures.json``: the points that did not end ``ok`` and why, ``retries.json``: the
    points run more than once and why (each only when any; a resumed study keeps what its
    earlier run recorded, ``earlier``)."""
    finals = [(o.summary or {}).get("final", {}) for o in outcomes]
    names = [k for k in next((f for f in finals if f), {}) if k != "t"]
    table = CsvStream(out / "sweep.csv", [*keys, *names, "status"])
    for values, o, final in zip(combos, outcomes, finals):
        table.write({**dict(zip(keys, values)), **{n: final.get(n, math.nan) for n in names},
                     "status": o.status})
    table.close()
    bad = [{"point": o.name, "status": o.status, "error": o.error} for o in outcomes if not o.ok]
    if bad:
        write_json(out / FAILURES, bad)
    earlier = earlier or {}
    again = [{"point": o.name, "attempts": len(why) + 1, "earlier": why} for o in outcomes
             if (why := earlier.get(o.name, []) + o.retried)]
    if again:
        write_json(out / RETRIES_FILE, again)

