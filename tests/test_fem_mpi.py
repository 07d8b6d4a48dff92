"""Serial = ``mpirun -n 2``: the FEM profiles agree to solver round-off on every rank.

Run directly (``python tests/test_fem_mpi.py OUT.npy [--set ...]``) it solves a short growth
case and saves ``[t, ux, uy, slope, dux]`` per step; under MPI it also checks that every rank
yields the identical, complete profile. The test runs it serially and with ``mpirun -n 2``.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CASE = ['solver="fem"', "time.t_end=0.01", "output.snapshots=[0.0, 0.01]",
        "mesh.h_min=2e-5", "mesh.rate=0.4", "fem.degree=2"]  # P3: tests/test_fem_degree.py


def _main(out, overrides):
    from mpi4py import MPI

    from ridge.fem.factory import create
    from ridge.runner.config import load_config
    from ridge.problem.observables import surface_grid
    from ridge.time.timegrid import TimeGrid

    cfg = load_config(None, CASE + overrides)
    x = surface_grid(cfg.params.L, cfg.params.m, cfg.output.probes, 10, cfg.x_lo)
    grid = None if cfg.case.value == "static" else TimeGrid.build(cfg.time, cfg.output.snapshots)
    solver = create(cfg, x, grid)
    res = np.array([np.concatenate([[t], p.ux, p.uy, p.slope, p.dux]) for t, p in solver.run()])
    everyone = MPI.COMM_WORLD.gather(res)
    if MPI.COMM_WORLD.rank == 0:
        for other in everyone[1:]:
            if not np.array_equal(other, everyone[0]):
                raise SystemExit("ranks yielded different profiles")
        np.save(out, res)


def _run(tmp_path, n, overrides=()):
    out = tmp_path / f"np{n}.npy"
    cmd = [sys.executable, __file__, str(out), *overrides]
    if n > 1:
        mpirun = shutil.which("mpirun")
        assert mpirun is not None, "mpirun not found (OpenMPI comes with python3-dolfinx)"
        cmd = [mpirun, "-n", str(n), *cmd]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


@pytest.mark.mpi
@pytest.mark.fem
@pytest.mark.parametrize("case", ["growth", "decay"])
def test_serial_equals_two_ranks(tmp_path, case):
    serial = _run(tmp_path, 1, [f'case="{case}"'])
    parallel = _run(tmp_path, 2, [f'case="{case}"'])
    assert serial.shape == parallel.shape
    assert np.array_equal(serial[:, 0], parallel[:, 0])  # the same times
    # MUMPS on 2 ranks orders the elimination differently: round-off only. Measured (issue 17,
    # decay): u_x, u_y 6e-12; the slope columns 5.2e-11 to 6.3e-11 with the two-edge recovery
    # and 8.4e-11 to 1.0e-10 with the load-zone patch of ridge.fem.sampling (one run over 1e-9 of
    # the scale, 0.089): 3e-9 keeps a factor 3 over round-off; a wrong sampler is O(1) off
    scale = np.max(np.abs(serial[:, 1:]))
    assert np.max(np.abs(serial[:, 1:] - parallel[:, 1:])) < 3e-9 * scale


#: the run-to-run bound of a parallel FEM run: MUMPS's parallel factorisation and PETSc's
#: reductions are not bit-reproducible between runs on 2 ranks (measured 1e-13 to 8e-11 of the
#: field scale over three runs of the paper's growth case); docs/guide/runs.md
PARALLEL_RUN_TO_RUN = 1e-9


@pytest.mark.mpi
@pytest.mark.fem
def test_two_identical_parallel_runs_agree_to_the_stated_bound(tmp_path):
    """Byte-identity cannot hold under MPI; the bound that does is stated and checked here."""
    runs = []
    for name in ("first", "second"):
        (tmp_path / name).mkdir()
        runs.append(_run(tmp_path / name, 2))
    first, second = runs
    assert np.array_equal(first[:, 0], second[:, 0])
    scale = np.max(np.abs(first[:, 1:]))
    assert scale > 0
    assert np.max(np.abs(first[:, 1:] - second[:, 1:])) <= PARALLEL_RUN_TO_RUN * scale


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    _main(sys.argv[1], sys.argv[2:])


@pytest.mark.mpi
@pytest.mark.fem
def test_the_scale_study_runs_and_its_ranks_agree(tmp_path):
    """``scripts/scale_fem.py`` (results/bench/scale.json) at a small size: it runs (its
    default mesh once tripped the runs' ``max_cells`` guard, unnoticed while the result was
    pending), writes its JSON there and nothing else, and the two ranks' histories agree to the
    direct solver's round-off (1e-9 relative: MUMPS serial and distributed, measured ~1e-12)."""
    import json

    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "scale_fem.py"), "--h-max", "0.5",
                        "--steps", "3", "--out", str(tmp_path)], capture_output=True, text=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert p.returncode == 0, p.stderr[-2000:]
    assert sorted(q.name for q in tmp_path.iterdir()) == ["scale.json"]
    result = json.loads((tmp_path / "scale.json").read_text())
    assert result["np1"]["dofs"] == result["np2"]["dofs"] > 0
    assert result["max_rel_difference_np1_np2"] < 1e-9, result["max_rel_difference_np1_np2"]
