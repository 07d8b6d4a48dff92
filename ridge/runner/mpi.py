"""The few MPI facts the shared core needs, without requiring mpi4py for serial solvers."""

from __future__ import annotations

import contextlib
import os
import sys

__all__ = ["comm", "rank", "size", "is_root", "abort_all", "launched", "solo", "quick_singleton",
           "SINGLETON_ENVIRON"]

#: environment variables an MPI launcher (OpenMPI, MPICH/Hydra, PMIx) sets in every rank
_LAUNCH_VARS = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS")


#: Open MPI's settings for a process that is an MPI world of its own (no launcher started it):
#: the ``ob1`` messaging layer, without which ``MPI_Init`` spends 0.2 s of its 0.38 s probing
#: for the UCX and OFI networks of a cluster, which a lone process never uses, and an isolated
#: singleton (``ess_singleton_isolated``), which does not start the ``orted`` daemon a
#: singleton needs only to spawn processes (ridge never spawns): measured with
#: ``python3 -c "from mpi4py import MPI; MPI.COMM_WORLD.Barrier()"``, Debian 12's Open MPI
#: 4.1: 0.38 -> 0.18 s with ``ob1``, 0.24 -> 0.08 s with both (a busier hour); Debian 13's 5.0
#: takes 0.18-0.24 s with or without them (it starts no daemon for a singleton); MPICH
#: ignores them
SINGLETON_ENVIRON = {"OMPI_MCA_pml": "ob1", "OMPI_MCA_ess_singleton_isolated": "1"}


def quick_singleton() -> bool:
    """Give this process :data:`SINGLETON_ENVIRON`, where it is unset, when no launcher started
    it and MPI has not started yet (``ridge`` commands, a study's workers); True if it did.
    Under mpirun the launcher's choice stands."""
    if launched() or "mpi4py.MPI" in sys.modules:
        return False
    for key, value in SINGLETON_ENVIRON.items():
        os.environ.setdefault(key, value)
    return True


def launched() -> bool:
    """True under mpirun/mpiexec: then mpi4py must be imported before asking for the rank."""
    return any(v in os.environ for v in _LAUNCH_VARS)


_SOLO = 0


@contextlib.contextmanager
def solo():
    """Within: this process's runs are its own — :func:`comm` is ``MPI.COMM_SELF``, rank 0 of
    1 — however it was launched. A study's Dask worker runs whole runs; when the worker is an
    MPI rank itself (dask-mpi, or ``srun``/``mpirun`` starting ``dask worker``: the launcher's
    variables are set) a run must not take the allocation's other ranks, which are workers
    busy with other runs, for a share of it (ridge.runner.executor)."""
    global _SOLO
    _SOLO += 1
    try:
        yield
    finally:
        _SOLO -= 1


def comm():
    """The communicator of a run: ``MPI.COMM_WORLD`` (``MPI.COMM_SELF`` inside :func:`solo`)
    when mpi4py is importable, else ``None``."""
    try:
        from mpi4py import MPI
    except ImportError:  # pragma: no cover - Debian's stack always has it
        return None
    return MPI.COMM_SELF if _SOLO else MPI.COMM_WORLD


def _world():
    # a serial run never pays for MPI_Init; a launched one must not guess its rank
    if _SOLO:
        return None
    return comm() if ("mpi4py" in sys.modules or launched()) else None


def rank() -> int:
    c = _world()
    return 0 if c is None else c.rank


def size() -> int:
    c = _world()
    return 1 if c is None else c.size


def is_root() -> bool:
    return rank() == 0


def abort_all(code: int) -> None:
    """End every rank (an error on one rank must not leave the others waiting forever)."""
    if size() > 1:
        comm().Abort(code)
