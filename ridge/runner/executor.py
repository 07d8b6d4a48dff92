"""Studies: many independent runs (the points of a ``[sweep]``, the levels of ``ridge converge``,
the runs of a scan script), one after another in this process or on a Dask cluster.

    ex = Executor.from_options(workers=2)            # or scheduler="tcp://host:8786"
    outcomes = ex.map([Task(name, config, folder), ...], desc="sweep")

- ``workers=1`` (the default) runs the tasks here, in order, and never imports Dask.
  ``workers=N > 1`` starts an embedded local cluster for the study and closes it after:
  ``distributed.LocalCluster(n_workers=N, threads_per_worker=1, processes=True)`` (one process
  per run: the solvers are not thread-safe, and each process's memory is its own).
  ``scheduler=ADDRESS`` (or the path of the JSON file a scheduler wrote with
  ``--scheduler-file``) submits to a running cluster (``distributed.Client(ADDRESS)``: a
  ``dask scheduler`` with its ``dask worker`` processes, dask-jobqueue, dask-mpi; see
  docs/guide/studies.md). Dask documents both: https://distributed.dask.org/en/stable/client.html
- **Each run is an ordinary run folder** (:mod:`ridge.runner.rundir`): its own lock, checkpoint
  and finish. :func:`run_task` continues what the folder holds — a finished run of the same
  config is kept, a started one is resumed from its checkpoint (``--resume``'s machinery), an
  empty one is run — so a task that runs again after its worker died picks up where the
  checkpoint left it, and a study rerun with ``--resume`` runs only what is missing.
  A fresh study clears its folders *before* submitting (the caller's ``--force``).
- **Faults.** A run that fails for a reason of its own — its input refused
  (:class:`ConfigError`: status ``refused``) or its solver failed (:class:`SolverError`:
  ``failed``, the run's own ``summary.json`` says where) — is returned as a value, not raised:
  it is deterministic, running it again would fail again. A worker that dies (SIGKILL, the
  out-of-memory killer) makes the scheduler run the task again on another worker, up to
  :data:`RETRIES` times (``distributed.scheduler.allowed-failures``); any other exception is
  retried :data:`RETRIES` times too (``Client.submit(..., retries=)``) and then reported as
  ``error``. A full disk ends the study (exit 74 from the command line). A cluster left with
  no worker at all (every worker gone, none back within :data:`NO_WORKERS_S`; Dask itself
  would wait for one for ever) ends the study with :class:`ClusterLost` (exit 1): the finished
  runs stay, ``--resume`` continues.
- **Stopping** (SIGINT): the pending runs are cancelled and the cluster closed; every finished
  run stays, the interrupted ones keep their checkpoint. Serially, a stop that the running run
  lost (:mod:`ridge.runner.stops`) ends the study when that run ends. On an external cluster
  the runs already running finish on their workers (Dask cannot interrupt a running task).

- **Workers start warm.** The embedded cluster's workers are forked from a server process
  that has imported the study's Python in the workers' environment (:mod:`ridge.runner.workers`);
  the ``ridge`` command starts it first thing, so its imports run beside the command's.

Results are the same as serial: each run is the same code on the same config in a fresh
process's state; the workers' BLAS use one thread (:data:`WORKER_ENVIRON`, Dask's
``distributed.nanny.pre-spawn-environ`` with ``MALLOC_ARENA_MAX=1``), so a serial study is
byte-identical to a parallel one when it runs with ``OMP_NUM_THREADS=1`` too (the Makefile's
setting).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import json
import os
import sys
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from ridge.problem.schema import ConfigError
from ridge.runner import mpi
from ridge.runner.config import RunConfig
from ridge.runner.solvers import SolverError
from ridge.runner.workers import WORKER_ENVIRON, WORKER_PRELOAD, forked, start_worker_server

__all__ = ["Task", "Outcome", "Executor", "run_task", "RETRIES", "STATUSES", "DASK_MISSING",
           "ClusterLost", "NO_WORKERS_S", "release_heap", "one_arena", "heap_in_use_mb",
           "heap_freed_mb", "KEEP_FREED_MB", "WORKER_ENVIRON", "WORKER_PRELOAD",
           "start_worker_server", "unguarded_study", "check_workers", "add_study_options",
           "clear_stale"]

#: how often a run is tried again after its worker died or it raised an unexpected exception
RETRIES = 3
#: how long a study waits for a worker when its cluster has none left, in seconds
NO_WORKERS_S = 120.0
#: how often the wait for results looks at the cluster, in seconds
POLL_S = 2.0


class ClusterLost(RuntimeError):
    """The cluster has had no worker for :data:`NO_WORKERS_S` with runs still to do."""
#: what a run of a study can end as
STATUSES = ("ok", "failed", "refused", "error")
DASK_MISSING = ("needs Dask's distributed scheduler, which is not installed; install it with "
                "`apt-get install python3-distributed` (Debian 12) or `pip install 'ridge-toolkit[dask]'`, "
                "or run serially with --workers 1")


@dataclass(frozen=True)
class Task:
    """One run of a study: its name in the study's table, its config and its folder."""
    name: str
    config: RunConfig
    out: Path


@dataclass
class Outcome:
    """What became of a :class:`Task`. ``summary`` is the run's ``summary.json`` when it wrote
    one (``ok``, ``failed``); ``worker`` says where it ran: pid, host, the resident memory of
    that process after the run (``rss_mb``) and its C heap still allocated (``heap_mb``,
    :func:`heap_in_use_mb`), in MB."""
    name: str
    status: str
    summary: dict | None = None
    error: str | None = None
    worker: dict = field(default_factory=dict)
    #: why each earlier attempt at this run ended, when the cluster ran it more than once (a
    #: worker lost, or an unexpected exception Dask retried): :func:`_earlier_attempts`
    retried: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def release_heap() -> bool:
    """Give the memory a finished run freed back to the operating system: ``gc.collect()``,
    then glibc's ``malloc_trim(0)`` (every arena; Dask's documentation recommends it for
    worker memory that is freed but not released,
    https://distributed.dask.org/en/stable/worker-memory.html#memory-not-released-back-to-the-os).
    A run's MUMPS factors and meshes are freed by then (the FEM's ``close``) but glibc keeps the
    pages, in a Dask worker in the arenas of its task threads: measured with
    ``scripts/bench_dask.py --set mesh.rate=0.1``, a worker with an arena per thread grew
    690 -> 1160 MB over four runs without it (a worker in one arena does not grow and does not
    call it: :func:`_worker_facts`). False where there is no glibc (the collection alone)."""
    gc.collect()
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
        return True
    except (OSError, AttributeError):
        return False


def one_arena() -> bool:
    """Whether glibc serves every thread of this process from one arena (``MALLOC_ARENA_MAX=1``
    in the environment it started with: the embedded cluster's workers)."""
    return os.environ.get("MALLOC_ARENA_MAX") == "1"


def cores() -> int:
    """The cores this process may run on (its affinity: a batch job's share, not the machine's)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _keep_freed_mb() -> float:
    """Half this machine's memory per core, in MB (1024 where the system does not say): what a
    one-arena worker may keep of the heap its runs freed (:data:`KEEP_FREED_MB`)."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1024.0
    return total / cores() / 2 / 2**20


#: the freed heap (:func:`heap_freed_mb`, MB) a one-arena worker keeps for its next run; above
#: it the worker gives it back (:func:`_worker_facts`). Half the memory per core (5.9 GB on this
#: project's 24 GB, 2-core machine); it was 1 GB, which the heaviest benchmarked runs
#: (``mesh.rate=0.05``: 3.4 GB freed, 2.5 GB resident) exceeded, and giving theirs back cost
#: every later run of each worker side by side: eight such runs on two workers took 75.8 s kept
#: against 82.1 s given back (medians of seven alternating pairs, in both orders; every pair
#: faster kept; scripts/bench_dask.py's by-hand split took 69 s the same day)
KEEP_FREED_MB = _keep_freed_mb()


def _resident_mb() -> float | None:
    try:
        with open("/proc/self/statm") as fh:  # resident pages (Linux); psutil is not needed
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return None


def _worker_facts(worker: bool = False) -> dict:
    """Where the run ran and the process's memory after it: resident (``rss_mb``) and the C
    heap still allocated (``heap_mb``). A Dask worker whose task threads have arenas of their
    own first gives the run's freed memory back (:func:`release_heap`). In one arena
    (:func:`one_arena`) the next run reuses the heap the last one freed, and giving it back
    made every run fault it in again (``mesh.rate=0.1``, one worker, eight runs of 5 s: 1.06
    million page faults and 4.2 s of system time, against 23 thousand and 0.4 s kept; the sweep
    5-8 % faster; ``mesh.rate=0.05``, eight runs on two workers side by side: 4-8 % faster):
    the worker keeps up to :data:`KEEP_FREED_MB` of it, and beyond that
    gives it back. Kept, glibc's heap fragments and grows to a plateau (``mesh.rate=0.05``:
    resident 2.5 -> 3.6 GB over four runs, 31 MB allocated after each)."""
    if worker:
        freed = heap_freed_mb()
        keep = one_arena() and freed is not None and freed <= KEEP_FREED_MB
        release_heap() if not keep else gc.collect()
    else:
        gc.collect()
    facts = {"pid": os.getpid(), "host": os.uname().nodename}
    rss = _resident_mb()
    if rss is not None:
        facts["rss_mb"] = rss
    heap = heap_in_use_mb()
    if heap is not None:
        facts["heap_mb"] = heap
    return facts


@functools.lru_cache(maxsize=None)
def _mallinfo2():
    """glibc's ``mallinfo2`` (glibc 2.33+) with its result type, looked up once; None without."""
    import ctypes

    class Mallinfo2(ctypes.Structure):
        _fields_ = [(name, ctypes.c_size_t) for name in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
            "uordblks", "fordblks", "keepcost")]

    try:
        mallinfo2 = ctypes.CDLL("libc.so.6").mallinfo2
    except (OSError, AttributeError):
        return None
    mallinfo2.restype = Mallinfo2
    return mallinfo2


def _mallinfo():
    """glibc's ``mallinfo2()`` now, or None."""
    mallinfo2 = _mallinfo2()
    return None if mallinfo2 is None else mallinfo2()


def heap_in_use_mb() -> float | None:
    """The memory this process's C heap holds allocated (glibc's ``mallinfo2``: ``uordblks``,
    the bytes in use in the arenas, plus ``hblkhd``, the blocks mapped on their own), in MB:
    what the runs so far have not freed, whatever glibc keeps for reuse (the resident size,
    ``rss_mb``, counts that too). None without glibc 2.33's ``mallinfo2``."""
    info = _mallinfo()
    return None if info is None else (info.uordblks + info.hblkhd) / 2**20


def heap_freed_mb() -> float | None:
    """The freed memory glibc keeps in this process's arenas for reuse (``mallinfo2``'s
    ``fordblks``), in MB; None without ``mallinfo2``."""
    info = _mallinfo()
    return None if info is None else info.fordblks / 2**20


def unguarded_study() -> str | None:
    """``FILE:LINE`` where this process's main script starts a study outside
    ``if __name__ == "__main__":``, or None (guarded, or no script a worker would import).

    A worker of the embedded cluster, spawned or forked from the server, imports the main
    script again as ``__mp_main__`` (Python's multiprocessing rule); unguarded, it starts the
    study again there, fails Python's bootstrapping check, and Dask's nanny restarts it without
    bound (measured: 630 restarts in 40 s, a traceback each). So the call is found on the
    stack (the script's own top-level frame) and looked up in the script's syntax tree. As multiprocessing does, a main module run by name
    (``python -m pkg``, whose ``pkg/__main__.py`` is not imported again) and one without a file
    (``python -c``, a notebook) are not imported again, so they are never unguarded."""
    import ast

    main = sys.modules.get("__main__")
    name = getattr(getattr(main, "__spec__", None), "name", None)
    path = getattr(main, "__file__", None)
    if name is not None:
        if name == "__main__" or name.endswith(".__main__"):
            return None
    if not path:
        return None
    frame, line, script = sys._getframe(1), None, os.path.realpath(path)
    while frame is not None:  # the outermost top-level frame of the script itself (a program
        # that runs it with runpy.run_path(..., run_name="__main__") has its own above it)
        if frame.f_code.co_name == "<module>" and \
                os.path.realpath(frame.f_code.co_filename) == script:
            line = frame.f_lineno
        frame = frame.f_back
    if line is None:
        return None
    try:
        tree = ast.parse(Path(path).read_text(), filename=path)
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return None

    def main_test(test) -> bool:
        parts = list(ast.walk(test))
        return (any(isinstance(n, ast.Name) and n.id == "__name__" for n in parts)
                and any(isinstance(n, ast.Constant) and n.value == "__main__" for n in parts))

    for node in tree.body:
        if isinstance(node, ast.If) and main_test(node.test) and \
                node.lineno <= line <= (node.end_lineno or node.lineno):
            return None
    return f"{path}:{line}"


def _normal(config: RunConfig) -> dict:
    return json.loads(json.dumps(config.as_dict()))


def _finished(task: Task) -> dict | None:
    """The summary of a finished run of ``task``'s config in its folder (None: not finished)."""
    path = Path(task.out) / "summary.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        raise ConfigError(f"{path} is corrupt; rerun the study with --force") from None
    if summary.get("config") != _normal(task.config):
        raise ConfigError(f"{task.out} holds a finished run of another config; rerun the study "
                          "with --force")
    return summary


def clear_stale(tasks: list[Task], resume: bool) -> None:
    """Ready the folders of a study whose runs are its own scratch (the suite scripts'
    ``--runs``): afresh (``resume`` False) every task's folder is removed; resumed, only a
    folder whose run cannot be continued — a finished or started run of another config (the
    case changed since), or files that are no run of ridge — so that :func:`run_task` keeps
    the finished runs and resumes the started ones."""
    import shutil

    from ridge.runner.driver import RUN_FILE, check_started_with

    for task in tasks:
        out = Path(task.out)
        if not out.exists():
            continue
        if resume:
            try:
                if _finished(task) is not None:
                    continue
                if (out / RUN_FILE).is_file():
                    check_started_with(out, RUN_FILE, "run", task.config)
                    continue
            except ConfigError:
                pass
            if out.is_dir() and not any(out.iterdir()):
                continue
        if out.is_dir() and not out.is_symlink():
            shutil.rmtree(out)
        else:
            out.unlink()


def run_task(task: Task, alone: bool = False) -> Outcome:
    """Run ``task`` where its folder stands (module docstring); deterministic failures are
    returned, anything else raises (the executor retries it). ``alone``: on one process, even
    when it is an MPI rank (a Dask worker: :func:`ridge.runner.mpi.solo`); a serial study under
    mpirun runs each run on all the ranks instead."""
    from ridge.runner.driver import RUN_FILE, run_single

    out = Path(task.out)
    if alone:  # a worker: ffcx's logging.basicConfig() (at its import) would print its INFO logs
        import logging
        logging.getLogger("distributed").propagate = False
        _tell_the_study(None)
    try:
        with warnings.catch_warnings(), (mpi.solo() if alone else contextlib.nullcontext()):
            warnings.simplefilter("ignore")
            summary = _finished(task)
            if summary is None:
                started = (out / RUN_FILE).is_file()
                summary = run_single(task.config, out, force=True, progress=False,
                                     resume=started)
        return Outcome(task.name, summary.get("status", "ok"), summary, None, _worker_facts(alone))
    except SolverError as exc:
        summary = None
        try:
            summary = json.loads((out / "summary.json").read_text())
        except (OSError, ValueError):
            pass
        return Outcome(task.name, "failed", summary, str(exc), _worker_facts(alone))
    except ConfigError as exc:
        return Outcome(task.name, "refused", None, str(exc), _worker_facts(alone))
    except Exception as exc:  # the executor retries it: say why first, Dask will not keep it
        if alone:
            _tell_the_study(f"raised {type(exc).__name__}: {exc}")
        raise


#: the topic of the structured events (``distributed.Worker.log_event``) a worker sends at the
#: start of each attempt at a run and when one raises
ATTEMPTS = "ridge-attempt"


def _tell_the_study(error: str | None) -> None:
    """In a Dask worker: the event (topic :data:`ATTEMPTS`) that an attempt at the task it is
    running started (``error`` None) or raised ``error``. Dask runs a task again after its worker
    died or it raised, up to :data:`RETRIES` times, and keeps neither fact once an attempt
    succeeds; a run that fails once and then passes (a race, a flaky file system) must not pass
    unseen: :func:`_earlier_attempts` reads these back. Outside a worker: nothing."""
    try:
        from distributed import get_worker

        worker = get_worker()
        worker.log_event(ATTEMPTS, {"key": worker.get_current_task(), "pid": os.getpid(),
                                    "error": error})
    except Exception:  # not in a worker's task (ValueError), or no distributed: no one to tell
        pass


def _earlier_attempts(client, keys: dict) -> dict[int, list[str]]:
    """``{task index: [why attempt 1 ended, ...]}`` for every task of ``keys`` (its Dask key ->
    its index) that was attempted more than once, from the workers' :data:`ATTEMPTS` events:
    an attempt followed by its error raised it, one followed by nothing lost its worker."""
    started: dict[int, list[dict]] = {}
    try:
        events = client.get_events(ATTEMPTS)
    except Exception:  # a courtesy, as the dashboard's address: never fail a study over it
        return {}
    for _, msg in events:
        i = keys.get(msg.get("key")) if isinstance(msg, dict) else None
        if i is None:
            continue
        if msg.get("error") is None:
            started.setdefault(i, []).append({"pid": msg.get("pid"), "error": None})
        elif started.get(i):
            started[i][-1]["error"] = msg["error"]
    return {i: [a["error"] or f"lost its worker (pid {a['pid']})" for a in tries[:-1]]
            for i, tries in started.items() if len(tries) > 1}


def check_workers(workers, scheduler) -> None:
    """The one rule for ``--workers`` and ``--scheduler`` (one line naming the bad value)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers {workers}: must be an integer >= 1 (1: serial, in this "
                          "process)")
    if scheduler is not None:
        if workers != 1:
            raise ConfigError(f"--workers {workers} with --scheduler {scheduler}: give one of "
                              "them (the scheduler's cluster has its own workers)")
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise ConfigError(f"--scheduler {scheduler!r}: must be a Dask scheduler address, "
                              "e.g. tcp://127.0.0.1:8786, or a scheduler file")
    if (workers > 1 or scheduler is not None) and mpi.size() > 1:
        raise ConfigError(f"--workers {workers}: not under mpirun (one run spreads over MPI "
                          "ranks; a study spreads its runs over Dask workers)")


def add_study_options(parser) -> None:
    """``--workers N`` and ``--scheduler ADDRESS`` on an :mod:`argparse` parser: the ``ridge``
    command's studies and the study scripts of scripts/ take the same two options (checked by
    :func:`check_workers` when the :class:`Executor` is made; docs/guide/studies.md)."""
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="run a study's runs on N local Dask worker processes (1: serially "
                             "here)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run a study's runs on a running Dask cluster: its address, e.g. "
                             "tcp://host:8786, or the JSON file its scheduler wrote "
                             "(--scheduler-file)")


def _import_distributed(flag: str):
    try:
        import distributed
    except ImportError:
        raise ConfigError(f"{flag}: {DASK_MISSING}") from None
    return distributed


class Executor:
    """Runs a study's tasks: serially here, on an embedded local cluster, or on a scheduler."""

    def __init__(self, workers: int = 1, scheduler: str | None = None):
        check_workers(workers, scheduler)
        self.workers, self.scheduler = workers, scheduler
        self.dashboard: str | None = None
        self._open = None  # (client, cluster) of a session
        if workers > 1:
            where = unguarded_study()
            if where is not None:
                raise ConfigError(
                    f"--workers {workers}: {where} starts the study outside `if __name__ == "
                    "\"__main__\":`; every worker imports the main script again and would start "
                    "it again: put the study under that guard (docs/guide/studies.md)")
            start_worker_server()  # the workers' server imports while this process goes on
            if scheduler is None and workers > cores():
                print(f"ridge: warning: --workers {workers} on a machine of {cores()} cores: the "
                      "runs share the cores (each slower than alone) and each worker holds its "
                      "run's memory", file=sys.stderr, flush=True)
        if self.parallel:  # refuse a missing Dask before the study writes anything
            _import_distributed(f"--scheduler {scheduler}" if scheduler else f"--workers {workers}")

    @classmethod
    def from_options(cls, workers: int | None = 1, scheduler: str | None = None) -> "Executor":
        return cls(1 if workers is None else workers, scheduler)

    @property
    def parallel(self) -> bool:
        return self.workers > 1 or self.scheduler is not None

    @contextlib.contextmanager
    def session(self):
        """Within: every :meth:`map` uses one cluster (a study of several rounds of runs, such
        as scripts/paper.py's), started here and closed at the end; serial: nothing."""
        if not self.parallel or self._open is not None:
            yield self
            return
        with _quiet_distributed():
            self._open = self._client()
            try:
                yield self
            finally:
                client, cluster = self._open
                self._open = None
                client.close()
                if cluster is not None:
                    cluster.close()

    def map(self, tasks: list[Task], desc: str = "runs", progress: bool = True) -> list[Outcome]:
        """Every task's :class:`Outcome`, in the order of ``tasks``. KeyboardInterrupt stops
        the study (module docstring); a full disk raises its OSError."""
        from ridge.runner.progress import RunCounter

        tasks = list(tasks)
        if not self.parallel:
            from ridge.runner import stops

            bar = RunCounter(len(tasks), desc, progress)
            outcomes = []
            try:
                with stops.watched() as check:   # a stop a run swallowed ends the study here
                    for t in tasks:
                        outcomes.append(self._serial(t, bar))
                        check()
                return outcomes
            finally:
                bar.close()
        return self._dask(tasks, desc, progress)

    @staticmethod
    def _serial(task: Task, bar) -> Outcome:
        from ridge.runner.output import disk_full

        try:
            outcome = run_task(task)
        except Exception as exc:  # what a worker would retry: here it is tried once
            if disk_full(exc):
                raise
            outcome = Outcome(task.name, "error", None, f"{type(exc).__name__}: {exc}",
                              _worker_facts())
        bar.update(outcome)
        return outcome

    def _client(self, runs: int | None = None):
        """``(client, cluster)``: connected to ``--scheduler``, or to a new local cluster of
        ``--workers`` workers, no more than ``runs`` (a worker without a run would only start,
        import and stop)."""
        import logging

        import dask
        distributed = _import_distributed("--workers")
        if self.scheduler is not None:  # an address, or the JSON file a scheduler wrote
            where = ({"scheduler_file": self.scheduler} if Path(self.scheduler).is_file()
                     else {"address": self.scheduler})
            try:
                return distributed.Client(**where, timeout="20s"), None
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"--scheduler {self.scheduler}: cannot connect ({exc})") from None
        # the workers' statistical profiler walks every thread's stack each 10 ms under the GIL
        # the run needs (5 % of a worker's samples in a py-spy profile of a sweep): off, as the
        # runs are whole solver calls, not Dask graphs worth profiling
        # a run in a worker's task thread allocates from a glibc arena of that thread: measured
        # 1.02x (70k DOFs) and 1.38x (238k) the same run's time in a main thread, 0.95x and
        # 1.08x with MALLOC_ARENA_MAX=1 (scripts/bench_dask_overhead.py, no Dask; the worker's
        # other threads allocate little); set, like Dask's own MALLOC_TRIM_THRESHOLD_, in the
        # environment each worker process starts with
        environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}),
                   **WORKER_ENVIRON}
        method = "forkserver" if forked(environ) else "spawn"
        # each worker is sent one run at a time (its one thread), not ceil(1.1 x 1) = 2 (Dask's
        # queueing, worker-saturation 1.1, the default): a run queued behind a long one on its
        # worker waited while the other worker took later runs. scripts/make_suite.py on two
        # workers: its longest run started at 136 s, behind the second longest on the same
        # worker, and the suite took 452 s; at 1.0 it starts at 41 s, the suite 386 s (each
        # run's start and end from its run.json and summary.json); a run now goes to the
        # first worker that is free. (A --scheduler cluster keeps its own setting.)
        with dask.config.set({"distributed.scheduler.worker-saturation": 1.0,
                              "distributed.scheduler.allowed-failures": RETRIES,
                              "distributed.worker.profile.enabled": False,
                              "distributed.worker.multiprocessing-method": method,
                              "distributed.nanny.pre-spawn-environ": environ}):
            n = self.workers if runs is None else max(1, min(self.workers, runs))
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1,
                                               processes=True, dashboard_address=":0",
                                               silence_logs=logging.CRITICAL)
        return distributed.Client(cluster), cluster

    def _dask(self, tasks: list[Task], desc: str, progress: bool) -> list[Outcome]:
        with _quiet_distributed():
            return self._submit(tasks, desc, progress)

    def _submit(self, tasks: list[Task], desc: str, progress: bool) -> list[Outcome]:
        from ridge.runner.progress import RunCounter
        from ridge.runner.output import disk_full

        mine = self._open is None
        client, cluster = self._client(len(tasks)) if mine else self._open
        self.dashboard = _dashboard(client)
        bar = RunCounter(len(tasks), desc, progress, self.dashboard)
        outcomes: list[Outcome | None] = [None] * len(tasks)
        futures = {}
        token = uuid.uuid4().hex[:8]
        try:
            for i, task in enumerate(tasks):
                fut = client.submit(run_task, task, True, key=f"ridge-{token}-{i}", pure=False,
                                    retries=RETRIES)
                futures[fut] = i
            for fut in _as_completed(client, list(futures), len(tasks)):
                i = futures[fut]
                if fut.status == "error":
                    exc = fut.exception()
                    if disk_full(exc):
                        raise exc
                    outcome = Outcome(tasks[i].name, "error", None,
                                      f"{type(exc).__name__}: {exc}")
                else:
                    outcome = fut.result()
                outcomes[i] = outcome
                bar.update(outcome)
            retried = _earlier_attempts(client, {fut.key: i for fut, i in futures.items()})
        except BaseException:
            client.cancel(list(futures))
            raise
        finally:
            bar.close()
            if mine:
                client.close()
                if cluster is not None:
                    cluster.close()
        for i, why in sorted(retried.items()):
            outcomes[i].retried = why
            print(f"ridge: warning: {tasks[i].name} was run {len(why) + 1} times (attempt "
                  + "; attempt ".join(f"{k} {w}" for k, w in enumerate(why, 1))
                  + f"); its result is attempt {len(why) + 1}'s", file=sys.stderr, flush=True)
        return outcomes


@contextlib.contextmanager
def _quiet_distributed():
    """Within: the embedded scheduler, which logs in this process, says only its errors (its
    INFO lines reached the terminal where something had configured the root logger, such as
    ffcx's ``logging.basicConfig()`` at its import in a script that also runs a solver)."""
    import logging

    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        yield
    finally:
        quiet.setLevel(level)


def _as_completed(client, futures: list, total: int):
    """The futures as they finish (as ``distributed.as_completed``), looking at the cluster
    every :data:`POLL_S` seconds meanwhile: when it has had no worker for :data:`NO_WORKERS_S`,
    :class:`ClusterLost` (Dask would wait for a worker for ever)."""
    import time

    from distributed import wait

    pending = set(futures)
    alone_since = None
    while pending:
        try:
            done = wait(list(pending), timeout=POLL_S, return_when="FIRST_COMPLETED").done
        except (TimeoutError, _dask_timeout()):
            done = set()
        for fut in [f for f in futures if f in done]:  # in submission order within a batch
            pending.discard(fut)
            yield fut
        if done:
            alone_since = None
            continue
        if _workers(client) > 0:
            alone_since = None
        elif alone_since is None:
            alone_since = time.monotonic()
        elif time.monotonic() - alone_since > NO_WORKERS_S:
            raise ClusterLost(f"the Dask cluster has had no worker for {NO_WORKERS_S:g} s with "
                              f"{len(pending)} of {total} runs unfinished; the finished runs are "
                              "kept: continue the study with --resume")


def _dask_timeout():
    try:
        from distributed import TimeoutError as DaskTimeout  # older distributed: its own class
    except ImportError:
        return TimeoutError
    return DaskTimeout


def _workers(client) -> int:
    """How many workers the scheduler knows now (-1 when it cannot say: not counted as none)."""
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:
        return -1


def _dashboard(client) -> str | None:
    """The dashboard's address when the scheduler serves one (it needs bokeh)."""
    try:
        info = client.scheduler_info()
        if "dashboard" in (info.get("services") or {}):
            return client.dashboard_link
    except Exception:  # the address is a courtesy: never fail a study over it
        pass
    return None
