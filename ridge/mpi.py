"""The few MPI facts the shared core needs, without requiring mpi4py for serial solvers."""

from __future__ import annotations

import sys

__all__ = ["comm", "rank", "size", "is_root", "abort_all"]


def comm():
    """``MPI.COMM_WORLD`` when mpi4py is importable, else ``None``."""
    try:
        from mpi4py import MPI
    except ImportError:  # pragma: no cover - Debian's stack always has it
        return None
    return MPI.COMM_WORLD


def rank() -> int:
    c = comm() if "mpi4py" in sys.modules else None
    return 0 if c is None else c.rank


def size() -> int:
    c = comm() if "mpi4py" in sys.modules else None
    return 1 if c is None else c.size


def is_root() -> bool:
    return rank() == 0


def abort_all(code: int) -> None:
    """End every rank (an error on one rank must not leave the others waiting forever)."""
    if size() > 1:
        comm().Abort(code)
