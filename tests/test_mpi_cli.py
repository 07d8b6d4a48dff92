"""`mpirun -n 2 ridge run`: the same CSVs as serial, written once by rank 0; an error on one rank
ends both with its message instead of a hang."""

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
RIDGE = str(Path(sys.executable).parent / "ridge")
ARGS = ["run", str(ROOT / "configs" / "growth.toml"), "--quiet", "--set", "solver=fem",
        "--set", "time.t_end=0.02", "--set", "output.snapshots=[0.0, 0.02]",
        "--set", "output.fields=false", "--set", "mesh.rate=0.4"]
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")

pytestmark = [pytest.mark.mpi, pytest.mark.fem]


def mpirun(n, args, env=None, timeout=240):
    cmd = [RIDGE, *args] if n == 1 else [shutil.which("mpirun") or "mpirun", "-n", str(n), RIDGE, *args]
    return subprocess.run(cmd, env={**ENV, **(env or {})}, capture_output=True, text=True,
                          timeout=timeout)


def table(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_two_ranks_write_the_serial_csvs(tmp_path):
    serial, parallel = tmp_path / "np1", tmp_path / "np2"
    for n, out in ((1, serial), (2, parallel)):
        r = mpirun(n, ARGS + ["--out", str(out)])
        assert r.returncode == 0, r.stderr[-3000:]
    for name in ("history.csv", "profiles.csv"):
        h1, a = table(serial / name)
        h2, b = table(parallel / name)
        assert h1 == h2 and a.shape == b.shape  # one writer: no duplicated or interleaved rows
        # partitions sum in another order: agreement to the round-off of the solves, not
        # bitwise (measured 1.2e-12 absolute on fields of size 1e-1; atol 1e-10 leaves 100×)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-10)
    assert not list(parallel.glob("*.part")) and not list(parallel.glob("checkpoint*"))


def test_an_error_on_one_rank_ends_all_ranks(tmp_path):
    r = mpirun(2, ARGS + ["--out", str(tmp_path / "f")], env={"RIDGE_INJECT_FAULT": "1:3"},
               timeout=180)
    assert r.returncode != 0
    assert "injected fault on rank 1 at step 3" in r.stderr
    assert (tmp_path / "f" / "history.csv.part").exists()  # the finished steps are kept
    # ... and nothing is committed: the default (modal) history has no collective per step,
    # and rank 0 once finished alone and wrote summary.json for a job that failed (Open MPI 5)
    assert not (tmp_path / "f" / "summary.json").exists()
    assert not (tmp_path / "f" / "history.csv").exists()


def test_a_crashed_parallel_run_resumes_on_any_number_of_ranks(tmp_path):
    """The FEM checkpoint is global (keyed by DOF coordinates), so a run crashed on two ranks
    resumes on two (another partition: the partitioner is not deterministic) or on one, and
    ends with the uninterrupted numbers to solver round-off (measured 1e-12 absolute)."""
    args = ARGS + ["--set", "time.t_end=0.05", "--set", "output.snapshots=[0.0]",
                   "--set", "output.checkpoint_every=40", "--set", 'time.method="step"']
    ref = tmp_path / "ref"
    assert mpirun(2, args + ["--out", str(ref)]).returncode == 0
    _, b = table(ref / "history.csv")
    for n in (2, 1):
        cut = tmp_path / f"cut{n}"
        r = mpirun(2, args + ["--out", str(cut)], env={"RIDGE_INJECT_FAULT": "0:130"})
        assert r.returncode != 0 and (cut / "checkpoint.npz").exists()
        r = mpirun(n, args + ["--out", str(cut), "--resume"])
        assert r.returncode == 0, r.stderr[-3000:]
        _, a = table(cut / "history.csv")
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-10)


def test_under_mpi_a_held_folder_refuses_on_every_rank(tmp_path):
    """Rank 0 takes the lock and broadcasts the outcome: a folder another run holds ends both
    ranks with one message (rank 0's) and exit 2, before any mesh is built."""
    import fcntl

    out = tmp_path / "held"
    out.mkdir()
    with open(out / ".ridge.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        r = mpirun(2, ARGS + ["--out", str(out)], timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.count("ridge: error: ") == 1 and "another ridge run" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == [".ridge.lock"]
