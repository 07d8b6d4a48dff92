"""Studies on Dask (issue 31; ridge.runner.executor): a sweep on two local workers, or on a
``dask scheduler`` with two ``dask worker`` processes, writes byte for byte what the serial sweep
writes; a worker killed mid-run has its run resumed from the checkpoint elsewhere; a bad point
is a row of the table, run once; SIGINT leaves a study that ``--resume`` finishes.

The runs are the exact solver's growth on a short history (t_end = 0.5: 40-odd steps, a
second each on this loaded machine); ``checkpoint_every = 5`` so a killed run has a checkpoint.
"""

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ridge.cli import main

ROOT = Path(__file__).resolve().parent.parent
RIDGE = str(Path(sys.executable).parent / "ridge")
SWEEP = ('case = "growth"\nsolver = "fourier"\n[material]\nG1 = 100.0\n[load]\ngamma = 0.2\n'
         'm = 1e-4\n[time]\nt_end = 0.5\n[output]\nprobes = [0.01]\nsnapshots = [0.0, 0.5]\n'
         'checkpoint_every = 5\n[sweep]\nG = [0.1, 0.2, 0.3, 0.5]\n')
POINTS = ["G=0.1", "G=0.2", "G=0.3", "G=0.5"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def write_sweep(tmp_path, body=SWEEP) -> Path:
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(body)
    return cfg


def files(folder: Path, names=("history.csv", "profiles.csv")) -> dict:
    """Every point's output files, as bytes, keyed by point/file."""
    return {f"{p.name}/{n}": (p / n).read_bytes() for p in sorted(folder.iterdir()) if p.is_dir()
            for n in names}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The serial sweep: the reference every parallel sweep must reproduce byte for byte."""
    tmp = tmp_path_factory.mktemp("serial")
    assert main(["run", str(write_sweep(tmp)), "--out", str(tmp / "sw"), "--quiet"]) == 0
    return tmp / "sw"


def test_two_local_workers_write_what_the_serial_sweep_writes(serial, tmp_path):
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 "--workers", "2"]) == 0
    got = files(tmp_path / "sw")
    assert sorted({k.split("/")[0] for k in got}) == POINTS
    assert got == files(serial)
    assert (tmp_path / "sw" / "sweep.csv").read_bytes() == (serial / "sweep.csv").read_bytes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], env=ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def test_a_running_scheduler_with_two_workers_gives_the_same_results(serial, tmp_path):
    """``dask scheduler`` + two ``dask worker`` on 127.0.0.1, free ports; all end with the test.
    ridge is given the scheduler's file (``--scheduler-file``, as dask-mpi and a batch script
    pass it on; the bad-point test below gives the address)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched_file = tmp_path / "scheduler.json"
    procs = [_dask("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--no-dashboard", "--scheduler-file", str(sched_file))]
    try:
        for _ in range(2):
            procs.append(_dask("distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"))
        from distributed import Client
        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
        assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"),
                     "--quiet", "--scheduler", str(sched_file)]) == 0
        assert files(tmp_path / "sw") == files(serial)
        assert (tmp_path / "sw" / "sweep.csv").read_bytes() == (serial / "sweep.csv").read_bytes()
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
    assert all(p.poll() is not None for p in procs)


def test_a_worker_killed_mid_run_is_resumed_elsewhere_and_the_sweep_completes(serial, tmp_path,
                                                                               monkeypatch, capsys):
    """The worker running G=0.2 dies by SIGKILL at step 12 (after the checkpoint of step 10);
    the scheduler runs it again on a live worker, which resumes it from that checkpoint; the
    study says so in one line (Dask's retry would otherwise leave no trace)."""
    monkeypatch.setenv("RIDGE_INJECT_KILL", "G=0.2:12")  # inherited by the worker processes
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 "--workers", "2"]) == 0
    summary = json.loads((tmp_path / "sw" / "G=0.2" / "summary.json").read_text())
    assert summary["resumed_from_step"] == 10
    assert files(tmp_path / "sw") == files(serial)
    assert (tmp_path / "sw" / "sweep.csv").read_bytes() == (serial / "sweep.csv").read_bytes()
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "was run" in ln]
    assert len(warned) == 1 and warned[0].startswith("ridge: warning: G=0.2 was run 2 times "
                                                     "(attempt 1 lost its worker (pid ")
    again = json.loads((tmp_path / "sw" / "retries.json").read_text())  # kept with the table
    assert [(r["point"], r["attempts"], len(r["earlier"])) for r in again] == [("G=0.2", 2, 1)]
    assert again[0]["earlier"][0].startswith("lost its worker (pid ")
    assert not (serial / "retries.json").exists()  # a sweep run once each has none
    monkeypatch.delenv("RIDGE_INJECT_KILL")  # resumed, the record of how G=0.2 came stays
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 "--resume"]) == 0
    assert json.loads((tmp_path / "sw" / "retries.json").read_text()) == again


def test_a_run_that_raises_once_is_retried_and_the_study_says_so(serial, tmp_path, monkeypatch,
                                                                  capsys):
    """G=0.3 raises at step 12 on its first attempt only (a transient fault, as the mesh cache's
    HDF5 lock was when two workers built one mesh at once): Dask runs it again, it resumes from
    its checkpoint and the sweep ends as the serial one; the warning says which run, how often
    and the first attempt's error, and the outcome keeps it."""
    from ridge.runner.config import load_config
    from ridge.runner.driver import sweep_points
    from ridge.runner.executor import Executor, Task

    monkeypatch.setenv("RIDGE_INJECT_RAISE", "G=0.3:12")
    config = load_config(write_sweep(tmp_path))
    tasks = [Task(name, cfg, tmp_path / "sw" / name) for name, _, cfg in sweep_points(config)]
    outcomes = Executor(2).map(tasks, progress=False)
    assert [o.status for o in outcomes] == ["ok"] * 4
    assert [o.retried for o in outcomes] == [
        [], [], ["raised RuntimeError: injected transient fault in G=0.3 at step 12"], []]
    assert outcomes[2].summary["resumed_from_step"] == 10
    assert files(tmp_path / "sw") == files(serial)
    err = capsys.readouterr().err.strip()
    assert err == ("ridge: warning: G=0.3 was run 2 times (attempt 1 raised RuntimeError: "
                   "injected transient fault in G=0.3 at step 12); its result is attempt 2's")


BAD = ('case = "static"\nsolver = "bem"\n[geometry]\nL = 100.0\n[output]\nprobes = [0.01]\n'
       '[sweep]\nG = [0.1, 0.0001, 0.3]\n')


def test_a_bad_point_is_a_row_of_the_table_and_runs_once(tmp_path):
    """G = 1e-4 at L = 100: the BEM refuses its layout at set-up (outside its measured reach),
    a deterministic failure: reported as ``refused`` in sweep.csv and failures.json, the other
    points finished, exit 1; the scheduler ran each task exactly once (its task stream)."""
    from distributed import Client, LocalCluster, get_task_stream

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        with get_task_stream(client) as ts:
            rc = main(["run", str(write_sweep(tmp_path, BAD)), "--out", str(tmp_path / "sw"),
                       "--quiet", "--scheduler", cluster.scheduler_address])
        attempts = [t["key"] for t in ts.data if str(t["key"]).startswith("ridge-")]
    assert rc == 1
    assert len(attempts) == 3 and len(set(attempts)) == 3
    with open(tmp_path / "sw" / "sweep.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [(r["G"], r["status"]) for r in table] == [("0.1", "ok"), ("0.0001", "refused"),
                                                     ("0.3", "ok")]
    assert table[1]["uy_max"] == "nan" and float(table[2]["uy_max"]) > 0
    fails = json.loads((tmp_path / "sw" / "failures.json").read_text())
    assert [(f["point"], f["status"]) for f in fails] == [("G=0.0001", "refused")]
    assert "[material] G = 0.0001" in fails[0]["error"]


def test_sigint_leaves_a_study_that_resume_finishes(serial, tmp_path):
    """SIGINT once the first point has finished: exit 130, no table, the finished points kept;
    ``--resume`` runs only the rest (the finished ones untouched) and ends as the serial sweep."""
    cfg = write_sweep(tmp_path)
    out = tmp_path / "sw"
    proc = subprocess.Popen([RIDGE, "run", str(cfg), "--out", str(out), "--quiet",
                             "--workers", "2"], env=ENV, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while not any(out.glob("*/summary.json")) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "continue the study with --resume" in err
    done = sorted(p.parent.name for p in out.glob("*/summary.json"))
    assert 1 <= len(done) < len(POINTS), done
    assert not (out / "sweep.csv").exists()
    stamps = {p: (out / p / "summary.json").stat().st_mtime_ns for p in done}
    assert main(["run", str(cfg), "--out", str(out), "--quiet", "--resume"]) == 0
    assert {p: (out / p / "summary.json").stat().st_mtime_ns for p in done} == stamps
    assert files(out) == files(serial)
    assert (out / "sweep.csv").read_bytes() == (serial / "sweep.csv").read_bytes()


def test_resume_refuses_a_folder_that_holds_no_sweep(tmp_path, capsys):
    (tmp_path / "sw").mkdir()
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "study.json missing" in err


@pytest.mark.parametrize("name", ["sweep.csv", "retries.json"])
def test_resume_refuses_a_folder_where_the_study_writes_a_table(serial, tmp_path, capsys, name):
    """A finished sweep whose sweep.csv (or retries.json) is a folder: --resume refuses in one
    line, exit 2, and removes nothing (it had raised IsADirectoryError, a traceback)."""
    import shutil

    out = tmp_path / "sw"
    shutil.copytree(serial, out)
    (out / name).unlink(missing_ok=True)
    (out / name).mkdir()
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(out), "--quiet",
                 "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{name} is not a file ridge wrote (a folder)" in err, err
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


@pytest.mark.parametrize("args, words", [
    (["--workers", "0"], ["--workers 0", ">= 1"]),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], ["--workers 2", "--scheduler"]),
])
def test_bad_executor_options_refuse_in_one_line(tmp_path, capsys, args, words):
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and all(w in err for w in words), err
    assert not (tmp_path / "sw").exists()


@pytest.mark.parametrize("args, words", [
    (["--workers", "-3"], ["--workers -3", ">= 1"]),
    (["--workers", "2"], ["--workers 2", "[sweep]", "mpirun"]),
    (["--scheduler", "tcp://127.0.0.1:1"], ["--scheduler tcp://127.0.0.1:1", "[sweep]"]),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], ["--workers 2", "--scheduler"]),
])
def test_executor_options_on_a_single_run_refuse_in_one_line(tmp_path, capsys, args, words):
    """A config without a [sweep] is one run: workers or a scheduler asked for would be
    ignored (they were, silently, even ``--workers -3``), so they are refused like any bad
    option, before anything is written."""
    config = tmp_path / "one.toml"
    config.write_text('case = "static"\nsolver = "fourier"\n')
    assert main(["run", str(config), "--out", str(tmp_path / "r"), "--quiet", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and all(w in err for w in words), err
    assert not (tmp_path / "r").exists()


def test_workers_without_dask_refuse_in_one_line_saying_how_to_get_it(tmp_path, capsys,
                                                                      monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed → ImportError
    assert main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                 "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "python3-distributed" in err and "ridge-toolkit[dask]" in err
    assert not (tmp_path / "sw").exists()


def test_a_converge_study_on_two_workers_gives_the_serial_errors(tmp_path, monkeypatch):
    """``ridge converge --workers 2``: the levels and the exact reference as one study; the
    error table and the observed orders equal the serial study's exactly (wall_s aside), with
    a level that raised once and was run again, which ``orders.json`` records."""
    study = tmp_path / "dt.toml"
    study.write_text(
        '[study]\nbase = "configs/growth.toml"\n'
        'set = ["fourier.time=recursion", "time.t_end=0.5", "output.snapshots=[0.0]"]\n'
        'vary = "time.steps_per_block"\nvalues = [8, 16, 32]\nh = "inverse"\n')
    assert main(["converge", str(study), "--out", str(tmp_path / "s"), "--quiet"]) == 0
    monkeypatch.setenv("RIDGE_INJECT_RAISE", "level1:2")  # the workers inherit it
    assert main(["converge", str(study), "--out", str(tmp_path / "p"), "--quiet",
                 "--workers", "2"]) == 0

    def table(folder):
        with open(folder / "errors.csv") as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == 3
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert table(tmp_path / "p") == table(tmp_path / "s")
    orders = [json.loads((tmp_path / f / "orders.json").read_text())["observed_order"]
              for f in ("s", "p")]
    assert orders[0] == orders[1]
    assert "retried" not in json.loads((tmp_path / "s" / "orders.json").read_text())
    assert json.loads((tmp_path / "p" / "orders.json").read_text())["retried"] == {
        "level1": ["raised RuntimeError: injected transient fault in level1 at step 2"]}


RANK_SCRIPT = """
import sys
from pathlib import Path
from mpi4py import MPI
from ridge.runner.config import load_config
from ridge.runner.executor import Task, run_task
cfg = load_config(sys.argv[1], sys.argv[3:])
me = MPI.COMM_WORLD.rank
o = run_task(Task(f"r{me}", cfg, Path(sys.argv[2]) / f"r{me}"), alone=True)
print(me, o.status, o.error, flush=True)
"""
FEM = ["--set", "solver=fem", "--set", "time.t_end=0.02", "--set", "output.snapshots=[0.0, 0.02]",
       "--set", "output.fields=false", "--set", "mesh.rate=0.4"]


@pytest.mark.mpi
@pytest.mark.fem
def test_a_worker_that_is_an_mpi_rank_runs_whole_runs(tmp_path):
    """dask-mpi's workers are the ranks of one ``mpirun``: each of two ranks runs its own FEM
    run (a study's task) on its own, not a share of one run with the other rank — both write
    the serial run's history.csv (before, the two ranks' runs met in collectives: a hang)."""
    import shutil
    assert main(["run", str(ROOT / "configs" / "growth.toml"), "--out", str(tmp_path / "ref"),
                 "--quiet", *FEM]) == 0
    script = tmp_path / "ranks.py"
    script.write_text(RANK_SCRIPT)
    env = {**ENV, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    r = subprocess.run([shutil.which("mpirun") or "mpirun", "-n", "2", sys.executable, str(script),
                        str(ROOT / "configs" / "growth.toml"), str(tmp_path), *FEM[1::2]],
                       env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(r.stdout.split("\n")[:2]) == ["0 ok None", "1 ok None"], r.stdout
    ref = (tmp_path / "ref" / "history.csv").read_bytes()
    assert (tmp_path / "r0" / "history.csv").read_bytes() == ref
    assert (tmp_path / "r1" / "history.csv").read_bytes() == ref


def test_a_cluster_without_workers_ends_the_study_in_one_line(tmp_path, monkeypatch, capsys):
    """A scheduler with no worker (here: none ever started; in the suite, workers gone under
    load) would have the study wait for ever: after NO_WORKERS_S with no worker it stops, exit
    1, one line saying so; the study folder stays for --resume, no table is written."""
    from ridge.runner import executor

    monkeypatch.setattr(executor, "NO_WORKERS_S", 3.0)
    monkeypatch.setattr(executor, "POLL_S", 0.5)
    port = _free_port()
    sched = _dask("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                  "--no-dashboard")
    try:
        t0 = time.monotonic()
        rc = main(["run", str(write_sweep(tmp_path)), "--out", str(tmp_path / "sw"), "--quiet",
                   "--scheduler", f"tcp://127.0.0.1:{port}"])
        waited = time.monotonic() - t0
    finally:
        os.killpg(sched.pid, signal.SIGKILL)
        sched.wait(timeout=30)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert err == ["ridge: error: the Dask cluster has had no worker for 3 s with 4 of 4 runs "
                   "unfinished; the finished runs are kept: continue the study with --resume"]
    assert 3.0 <= waited < 90  # the scheduler's start (a loaded machine) and the 3 s
    assert (tmp_path / "sw" / "study.json").is_file() and not (tmp_path / "sw" / "sweep.csv").exists()


def _churn(keep: list) -> None:
    """195 MB freed but held by glibc: 2000 blocks of 100 KB, below the mmap threshold, the
    last one kept so the arena cannot shrink from its top."""
    blocks = [bytearray(b"\x01") * (100 << 10) for _ in range(2000)]
    keep.append(blocks[-1])
    del blocks


def test_a_worker_with_arenas_per_thread_gives_a_run_s_freed_memory_back(monkeypatch):
    """A worker whose task thread has its own arena (no ``MALLOC_ARENA_MAX=1``: a cluster this
    package did not start) calls ``release_heap`` after every run: the 195 MB of
    :func:`_churn` in a thread go back to the system. Measured: 243 MB resident before, 48
    after, 48 at the start; the bound, within 60 MB of the start, fails if nothing is
    released (about 195 MB above it)."""
    import threading

    from ridge.runner.executor import _worker_facts

    monkeypatch.delenv("MALLOC_ARENA_MAX", raising=False)
    start = _worker_facts(True)["rss_mb"]
    keep = []
    thread = threading.Thread(target=_churn, args=(keep,))
    thread.start()
    thread.join()
    held = _worker_facts(False)["rss_mb"]
    released = _worker_facts(True)["rss_mb"]
    assert held - start > 150, (start, held)   # the test's premise: glibc held the memory
    assert released - start < 60, (start, held, released)


def test_the_heap_in_use_counts_what_is_allocated_and_not_what_glibc_keeps(monkeypatch):
    """``heap_mb`` (glibc's ``mallinfo2``) rises by the 2000 blocks of 100 KB while they are
    held (195 MB: within 10 MB) and falls back when they are freed, although glibc keeps the
    pages resident (the one-arena worker's heap, next test): the worker's measure of what a
    run did not free."""
    from ridge.runner.executor import _worker_facts, heap_in_use_mb, release_heap

    monkeypatch.setenv("MALLOC_ARENA_MAX", "1")
    release_heap()
    start = heap_in_use_mb()
    blocks = [bytearray(b"\x01") * (100 << 10) for _ in range(2000)]
    held = heap_in_use_mb()
    keep = blocks[-1]
    del blocks
    facts = _worker_facts(True)
    assert abs(held - start - 2000 * 100 / 1024) < 10, (start, held)
    assert facts["heap_mb"] - start < 5, (start, held, facts)
    assert facts["rss_mb"] > 0 and len(keep) == 100 << 10


def test_a_worker_in_one_arena_keeps_the_heap_for_the_next_run(monkeypatch):
    """In one arena (the embedded cluster's workers) the worker keeps what a run freed, for the
    next run to reuse (trimming it made each run fault it in again: ``_worker_facts``): the
    same 195 MB stay resident (the bound fails if they are released, as above), and a second
    churn reuses them instead of growing by as much again: it grows by less than 40 % of them
    (measured a few MB, once 38 MB on Debian 13 under pytest-xdist, where the tests before had
    fragmented the arena; without reuse it would grow by the whole 195 MB)."""
    from ridge.runner.executor import _worker_facts, release_heap

    monkeypatch.setenv("MALLOC_ARENA_MAX", "1")
    release_heap()
    start = _worker_facts(True)["rss_mb"]
    keep = []
    _churn(keep)
    kept = _worker_facts(True)["rss_mb"]
    _churn(keep)
    again = _worker_facts(True)["rss_mb"]
    assert kept - start > 150, (start, kept)
    assert again - kept < 0.4 * (kept - start), (start, kept, again)


def test_a_worker_in_one_arena_gives_back_what_it_would_keep_beyond_its_bound(monkeypatch):
    """Beyond ``KEEP_FREED_MB`` of freed heap the one-arena worker gives it back: with the
    bound at 100 MB, the 195 MB freed by :func:`_churn` are released (within 60 MB of the
    start; the bound fails if they stay, as in the test before)."""
    import ridge.runner.executor as executor

    monkeypatch.setenv("MALLOC_ARENA_MAX", "1")
    monkeypatch.setattr(executor, "KEEP_FREED_MB", 100.0)
    executor.release_heap()
    start = executor._worker_facts(True)["rss_mb"]
    keep = []
    _churn(keep)
    released = executor._worker_facts(True)["rss_mb"]
    assert released - start < 60, (start, released)


def _environ():
    return {k: os.environ.get(k) for k in ("MALLOC_ARENA_MAX", "OMP_NUM_THREADS", "OMPI_MCA_pml",
                                           "OMPI_MCA_ess_singleton_isolated")}


def test_the_embedded_cluster_s_workers_use_one_thread_and_one_malloc_arena(caplog):
    """One BLAS thread (Dask's default, which the byte-identical results rely on) and one glibc
    arena (a run in a task thread's own arena measured 4-9 % slower; scripts/bench_dask.py).
    And the session says nothing below an error where the root logger takes INFO (as after
    ffcx's ``logging.basicConfig()``): its scheduler's start and close logged 30 INFO lines."""
    import logging

    from ridge.runner.executor import Executor

    ex = Executor(2)
    with caplog.at_level(logging.INFO), ex.session():
        client, _ = ex._open
        seen = client.run(_environ)
    chatter = [r.getMessage() for r in caplog.records
               if r.name.startswith("distributed") and r.levelno < logging.ERROR]
    assert chatter == []
    assert len(seen) == 2
    assert all(v == {"MALLOC_ARENA_MAX": "1", "OMP_NUM_THREADS": "1", "OMPI_MCA_pml": "ob1",
                     "OMPI_MCA_ess_singleton_isolated": "1"} for v in seen.values()), seen


FORKED = """
import json, os, sys
from multiprocessing import forkserver

from ridge.runner.executor import Executor

def facts():
    return {"ppid": os.getppid(), "pml": os.environ.get("OMPI_MCA_pml"),
            "arena": os.environ.get("MALLOC_ARENA_MAX"), "probe": os.environ.get("RIDGE_PROBE"),
            "ufl": "ufl" in sys.modules, "mpi": "mpi4py.MPI" in sys.modules}

if __name__ == "__main__":
    ex = Executor(2)                      # starts the workers' server
    if sys.argv[1] == "changed":
        os.environ["RIDGE_PROBE"] = "set after the server started"
    with ex.session():
        seen = list(ex._open[0].run(facts).values())
    print(json.dumps({"server": forkserver._forkserver._forkserver_pid, "main": os.getpid(),
                      "workers": seen}))
"""


@pytest.mark.parametrize("when", ["unchanged", "changed"])
def test_workers_fork_from_a_preloaded_server_unless_the_environment_changed(tmp_path, when):
    """The embedded cluster's workers are forked from the server :class:`Executor` started
    (ridge.runner.workers.start_worker_server): the study's Python imported (``ufl``), not
    MPI, and the worker environment. A variable set since the server started must reach them
    as it reaches spawned workers: then they are spawned (children of this process)."""
    script = tmp_path / "forked.py"
    script.write_text(FORKED)
    r = subprocess.run([sys.executable, str(script), when], env=ENV, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert len(got["workers"]) == 2
    for w in got["workers"]:
        assert (w["pml"], w["arena"], w["mpi"]) == ("ob1", "1", False), w
        if when == "unchanged":
            assert (w["ppid"], w["ufl"], w["probe"]) == (got["server"], True, None), got
        else:
            assert (w["ppid"], w["probe"]) == (got["main"], "set after the server started"), got


@pytest.mark.parametrize("argv, wanted", [
    (["run", "s.toml", "--workers", "2"], True),
    (["run", "s.toml", "--workers=3", "--out", "d"], True),
    (["run", "s.toml", "--workers", "1"], False),
    (["run", "s.toml"], False),
    (["run", "s.toml", "--workers", "two"], False),
    (["run", "s.toml", "--workers", "2", "--scheduler", "tcp://h:8786"], False),
    (["run", "s.toml", "--scheduler=f.json", "--workers", "2"], False),
    (["run", "--", "--workers", "2"], False),
    (["run", "s.toml", "--workers"], False),
])
def test_the_command_guesses_from_its_arguments_whether_to_start_the_workers_server(
        argv, wanted, monkeypatch):
    """``ridge`` starts the workers' server before it has parsed its command line
    (ridge.__main__, ridge.runner.workers.wants_workers): for ``--workers N > 1`` without a
    scheduler; never under an MPI launcher (a study refuses mpirun)."""
    from ridge.runner import mpi
    from ridge.runner.workers import wants_workers

    for var in mpi._LAUNCH_VARS:
        monkeypatch.delenv(var, raising=False)
    assert wants_workers(argv) is wanted
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    assert wants_workers(argv) is False


def test_the_workers_server_starts_before_numpy_is_imported():
    """The ``ridge`` command's first step imports only the standard library and
    ridge.runner.mpi (ridge.runner.workers; ``import ridge`` offers its API lazily), so the
    server's imports run beside the command's own from the start, not after the 0.26 s of
    ``import ridge.cli``."""
    code = ("import sys, ridge.runner.workers, ridge.__main__\n"
            "heavy = sorted(m for m in ('numpy', 'scipy', 'ridge.api', 'ridge.cli') if m in sys.modules)\n"
            "import ridge\n"
            "print(heavy, ridge.Case.GROWTH.value, 'ridge.api' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["[]", "growth", "False"], r.stdout


def test_a_lone_process_skips_the_network_probes_of_mpi_init(monkeypatch):
    """``ridge`` commands set Open MPI's ``ob1`` layer and isolated singleton where no launcher
    started them and MPI has not started (ridge.runner.mpi.quick_singleton), keep a value the
    user set, and leave mpirun's ranks to the launcher."""
    from ridge.runner import mpi

    monkeypatch.delitem(sys.modules, "mpi4py.MPI", raising=False)
    for var in mpi._LAUNCH_VARS:
        monkeypatch.delenv(var, raising=False)
    for var in mpi.SINGLETON_ENVIRON:
        monkeypatch.delenv(var, raising=False)
    assert mpi.quick_singleton() and os.environ["OMPI_MCA_pml"] == "ob1"
    assert os.environ["OMPI_MCA_ess_singleton_isolated"] == "1"
    monkeypatch.setenv("OMPI_MCA_pml", "ucx")
    assert mpi.quick_singleton() and os.environ["OMPI_MCA_pml"] == "ucx"
    for var in mpi.SINGLETON_ENVIRON:
        monkeypatch.delenv(var)
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    assert not mpi.quick_singleton() and not set(mpi.SINGLETON_ENVIRON) & set(os.environ)


def test_a_lone_process_starts_mpi_without_a_daemon():
    """Debian 12's Open MPI 4.1 starts an ``orted`` daemon beside every singleton (0.16 s of its
    ``MPI_Init``), needed only to spawn processes; in ridge.runner.mpi.SINGLETON_ENVIRON it
    starts none, and MPI works (a barrier, a reduction). Open MPI 5 starts none either way."""
    code = ("import os\nfrom ridge.runner import mpi\nassert mpi.quick_singleton()\n"
            "from mpi4py import MPI\nMPI.COMM_WORLD.Barrier()\n"
            "total = MPI.COMM_WORLD.allreduce(3)\n"
            "kids = [k for t in os.listdir('/proc/self/task')\n"
            "        for k in open(f'/proc/self/task/{t}/children').read().split()]\n"
            "print(total, [open(f'/proc/{k}/comm').read().strip() for k in kids])")
    env = {k: v for k, v in ENV.items() if k not in ("OMPI_MCA_pml", "OMPI_MCA_ess_singleton_isolated")}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["3", "[]"], r.stdout


@pytest.mark.parametrize("script, refused_at", [
    ("from ridge.runner.executor import Executor\nExecutor(2)\nprint('started')\n", 2),
    ("from ridge.runner.executor import Executor\n\ndef study():\n    Executor(2)\n\n"
     "study()\nprint('started')\n", 6),
    ("from ridge.runner.executor import Executor\n\ndef study():\n    Executor(2)\n\n"
     "if __name__ == '__main__':\n    study()\n    print('started')\n", None),
    ("import runpy, sys\nif __name__ == '__main__':\n    runpy.run_path(sys.argv[0] + '.inner', "
     "run_name='__main__')\n", None),
])
def test_a_study_started_outside_the_main_guard_is_refused_in_one_line(tmp_path, script,
                                                                      refused_at):
    """Unguarded, every worker would import the script again and start the study again: Dask's
    nanny restarted such workers without bound (630 times in 40 s, the study never ending).
    ``Executor(N > 1)`` refuses, naming the line (ridge.runner.executor.unguarded_study); a
    guarded study starts."""
    path = tmp_path / "study.py"
    path.write_text(script)
    # the last case's program runs a guarded study with runpy: its own frame is above the study's
    (tmp_path / "study.py.inner").write_text(
        "from ridge.runner.executor import Executor\n\n\n\n\nif __name__ == '__main__':\n"
        "    Executor(2)\n    print('started')\n")  # the guard below the program's line 3
    r = subprocess.run([sys.executable, str(path)], env=ENV, capture_output=True, text=True,
                       timeout=120)
    if refused_at is None:
        assert (r.returncode, r.stdout) == (0, "started\n"), r.stderr
    else:
        assert r.returncode == 1 and r.stdout == ""
        assert (f"ConfigError: --workers 2: {path}:{refused_at} starts the study outside "
                "`if __name__ == \"__main__\":`") in r.stderr.splitlines()[-1]


def test_a_cluster_starts_no_more_workers_than_runs_and_says_when_they_outnumber_the_cores(
        tmp_path, monkeypatch, capsys):
    """``--workers 3`` for a sweep of two runs starts two workers (a third would only start,
    import and stop); more workers than this process's cores is allowed (Dask allows it) and
    said in one line, as the runs then share the cores and each worker holds its run's memory."""
    import distributed

    from ridge.runner import executor

    started = []

    class Counting(distributed.LocalCluster):
        def __init__(self, *args, **kw):
            started.append(kw["n_workers"])
            super().__init__(*args, **kw)

    monkeypatch.setattr(distributed, "LocalCluster", Counting)
    monkeypatch.setattr(executor, "cores", lambda: 2)
    two = SWEEP.replace("G = [0.1, 0.2, 0.3, 0.5]", "G = [0.1, 0.2]")
    assert main(["run", str(write_sweep(tmp_path, two)), "--out", str(tmp_path / "sw"),
                 "--quiet", "--workers", "3"]) == 0
    assert started == [2]
    err = capsys.readouterr().err
    assert "ridge: warning: --workers 3 on a machine of 2 cores" in err
    assert len(list((tmp_path / "sw").glob("G=*/summary.json"))) == 2
    assert main(["run", str(write_sweep(tmp_path, two)), "--out", str(tmp_path / "sw2"),
                 "--quiet", "--workers", "2"]) == 0
    assert started == [2, 2] and "warning" not in capsys.readouterr().err


def test_clear_stale_keeps_only_runs_a_resumed_study_can_continue(tmp_path):
    """The suite scripts' --runs (ridge.runner.executor.clear_stale): afresh every folder goes;
    resumed, a finished run of the task's config stays and one of another config (the case
    changed), a folder of other files and a file in the run's place go; an empty folder stays."""
    from ridge.runner.config import parse_config
    from ridge.runner.executor import Task, _normal, clear_stale

    cfg = parse_config({"case": "static", "solver": "fourier"})
    other = parse_config({"case": "static", "solver": "fourier", "material": {"G": 2.0}})
    names = ("same", "another", "junk", "empty", "file")
    tasks = [Task(n, cfg, tmp_path / n) for n in names]

    def lay_out():
        for n in names:
            folder = tmp_path / n
            if n == "file":
                folder.write_text("not a run\n")
                continue
            folder.mkdir()
            if n in ("same", "another"):
                summary = {"status": "ok", "config": _normal(cfg if n == "same" else other)}
                (folder / "summary.json").write_text(json.dumps(summary))
            elif n == "junk":
                (folder / "notes.txt").write_text("x\n")

    lay_out()
    clear_stale(tasks, resume=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "same"]
    assert (tmp_path / "same" / "summary.json").is_file()
    for p in tmp_path.iterdir():
        import shutil
        shutil.rmtree(p)
    lay_out()
    clear_stale(tasks, resume=False)
    assert list(tmp_path.iterdir()) == []


def test_a_worker_is_sent_one_run_at_a_time():
    """The embedded cluster's scheduler sends each single-threaded worker one run at a time
    (Dask's worker-saturation 1.0; at its default 1.1 each worker held ceil(1.1) = 2, and a
    run queued behind a long one waited while the other worker took later runs: the suite's
    references on two workers, 452 s against 386 s; ridge/runner/executor.py)."""
    from ridge.runner.executor import Executor

    ex = Executor(2)
    with ex.session():
        client, _ = ex._open
        saturation = client.run_on_scheduler(lambda dask_scheduler:
                                             dask_scheduler.WORKER_SATURATION)
    assert saturation == 1.0


def test_a_stop_a_run_swallowed_ends_a_serial_study_when_that_run_ends(tmp_path, monkeypatch):
    """Serially, SIGINT during a run whose code swallows the KeyboardInterrupt (as petsc4py
    3.22 did inside a SNES solve) still stops the study: after that run, before the next, with
    the handler given back (ridge.runner.stops.watched)."""
    import os

    from ridge.runner import executor as ex

    ran = []

    def run_task(task, alone=False):
        ran.append(task.name)
        if len(ran) == 1:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.5)   # the handler runs here and raises
            except KeyboardInterrupt:
                pass   # swallowed, as foreign code did
        return ex.Outcome(task.name, "ok", {}, None, {})

    monkeypatch.setattr(ex, "run_task", run_task)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        tasks = [ex.Task(n, None, tmp_path / n) for n in ("a", "b")]
        with pytest.raises(KeyboardInterrupt):
            ex.Executor().map(tasks, progress=False)
        assert ran == ["a"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert [o.name for o in ex.Executor().map(tasks, progress=False)] == ["a", "b"]
        assert ran == ["a", "a", "b"]   # the next study: no stop left over
    finally:
        signal.signal(signal.SIGINT, previous)
