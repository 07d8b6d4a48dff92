"""The process the embedded cluster's workers are forked from (*the workers' server*), and the
environment they start with.

A study on ``--workers N`` (:mod:`ridge.runner.executor`) starts N Dask worker processes. Each
fresh interpreter would import the study's Python again (``distributed``, NumPy, SciPy, UFL,
ridge: 0.9-1.2 s on this project's 2-core machine) before its first run, so the workers are
forked instead from one server process that has imported it (Python's *forkserver*, which Dask
uses when ``distributed.worker.multiprocessing-method`` says so). The server imports while the
command that started it goes on: the ``ridge`` command starts it as its very first step
(:mod:`ridge.__main__`, before it has imported anything of its own), so its imports run on the
second core beside the command's; this module is light on purpose (the standard library and
:mod:`ridge.runner.mpi`).
"""

from __future__ import annotations

import os
import sys
import threading

from ridge.runner import mpi

__all__ = ["WORKER_ENVIRON", "WORKER_PRELOAD", "start_worker_server", "forked", "wants_workers"]

#: the environment every worker of the embedded cluster starts with: Dask's
#: (``distributed.nanny.pre-spawn-environ``'s defaults: BLAS on one thread, which makes the
#: results byte-identical to a serial study run with ``OMP_NUM_THREADS=1``; glibc trimming
#: freed memory), glibc in one arena (:func:`ridge.runner.executor.one_arena`), and a lone MPI
#: process's settings (a worker's runs are on ``MPI.COMM_SELF``:
#: :data:`ridge.runner.mpi.SINGLETON_ENVIRON`)
WORKER_ENVIRON = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                  "MALLOC_TRIM_THRESHOLD_": "65536", "MALLOC_ARENA_MAX": "1",
                  **mpi.SINGLETON_ENVIRON}
#: what the workers' server imports before it forks them (:func:`start_worker_server`): the
#: study's Python, not its MPI — ``mpi4py``, PETSc and DOLFINx start MPI when imported, and a
#: process must not fork after ``MPI_Init``
WORKER_PRELOAD = ("distributed", "numpy", "scipy.sparse", "scipy.linalg", "ufl", "basix",
                  "ridge.runner.executor", "ridge.runner.driver", "ridge.runner.solvers")

#: the environment the workers' server started with (None: not started)
_SERVER_ENVIRON: dict | None = None
_SERVER_LOCK = threading.Lock()


def start_worker_server() -> bool:
    """Start, once per process, the workers' server (:mod:`multiprocessing`'s *forkserver*) in
    this process's environment with :data:`WORKER_ENVIRON`, importing :data:`WORKER_PRELOAD`;
    it returns at once, the server importing on its own. The ``ridge`` command calls it first
    thing when its command line asks for workers (:func:`wants_workers`), ``ridge.cli`` again
    once it has parsed it, and :class:`ridge.runner.executor.Executor` for ``N > 1`` (the
    calls after the first do nothing). False where there is no forkserver (not Linux): the
    workers are spawned. A server that dies is started again by :mod:`multiprocessing` (in
    this process's environment, which the cluster's nannies have set to Dask's and
    :data:`WORKER_ENVIRON`)."""
    import multiprocessing

    if not sys.platform.startswith("linux") or \
            "forkserver" not in multiprocessing.get_all_start_methods():
        return False
    from multiprocessing import forkserver

    global _SERVER_ENVIRON
    with _SERVER_LOCK:  # two threads starting studies: one server, this environment restored
        if _SERVER_ENVIRON is not None:
            return True
        saved = dict(os.environ)
        os.environ.update(WORKER_ENVIRON)
        try:
            forkserver.set_forkserver_preload(list(WORKER_PRELOAD))
            forkserver.ensure_running()
            _SERVER_ENVIRON = dict(os.environ)
        finally:
            os.environ.clear()
            os.environ.update(saved)
    return True


def forked(environ: dict) -> bool:
    """Whether workers started now with ``environ`` added to this process's environment can
    be forked from the server: it was started in that very environment. Otherwise (a variable
    set or changed since, a ``pre-spawn-environ`` of the user's, which Dask's documentation
    says a forkserver does not pass on) they are spawned, as Dask does by default."""
    return _SERVER_ENVIRON == {**os.environ, **{k: str(v) for k, v in environ.items()}}


def wants_workers(argv: list[str]) -> bool:
    """Whether the ``ridge`` command line ``argv`` (without the program) runs a study on an
    embedded cluster: ``--workers N`` (or ``--workers=N``) with N > 1, no ``--scheduler``, no
    MPI launcher. A guess made before anything is parsed, so that the server starts at once;
    a wrong guess costs an idle server (or a later start), never a result: ``ridge.cli``
    parses and checks the command line itself."""
    if mpi.launched():
        return False
    workers = None
    for i, arg in enumerate(argv):
        if arg == "--":
            break
        if arg == "--scheduler" or arg.startswith("--scheduler="):
            return False
        if arg == "--workers" and i + 1 < len(argv):
            value = argv[i + 1]
        elif arg.startswith("--workers="):
            value = arg.partition("=")[2]
        else:
            continue
        try:
            workers = int(value)
        except ValueError:
            return False
    return workers is not None and workers > 1
