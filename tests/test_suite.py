"""The benchmark suite (issue 26) and ``ridge verify`` over every case it can reference.

- The property: for every suite case with a reference, ``ridge verify`` passes our exact run of
  it (the committed reference folder is that run) and fails our exact run of every other case
  declared as it. The other run keeps the columns the declared case has and a dozen of its rows
  (the exact reference is evaluated at a result's own times, so its times need not be the
  declared case's); where no column or no time is shared, or a static row meets a timed case,
  the refusal is exit 2, otherwise the values fail, exit 1.
- The committed references are what the code makes (two cheap cases regenerated here, to the
  last digit of the exact solver's run: 1e-12 relative, the repeatability of its quadrature).
- ``ridge suite export`` writes plain CSV that ``csv.reader`` reads, and the exported script (run
  by a python without ridge: ``-I -S`` isolates it from the venv's site packages) passes the
  reference itself and fails a 1 % change.
"""

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ridge.cli import main
from ridge.suite import build
from ridge.suite.cases import CASES

ROOT = Path(__file__).resolve().parent.parent
REFERENCED = [c.name for c in CASES if c.has_reference and c.kind == "folder"]
REFUSED = [c.name for c in CASES if not c.has_reference]
STATIC_LIKE = {c.name for c in CASES if c.has_reference
               and (c.config.get("case") == "static" or c.steady)}


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _columns(name):
    header, _ = _read(build.DATA / name / "history.csv")
    return header


def _other_declared_as(made, declared, dst):
    """``made``'s reference values in a folder declaring ``declared`` (its run.toml, path.csv),
    keeping the columns ``declared`` has and at most 12 rows, without profiles."""
    src, dec = build.DATA / made, build.DATA / declared
    dst.mkdir(parents=True)
    for name in ("run.toml", "path.csv"):
        if (dec / name).exists():
            shutil.copy(dec / name, dst / name)
    header, rows = _read(src / "history.csv")
    keep = [j for j, c in enumerate(header) if c in set(_columns(declared))]
    rows = rows[:: max(1, len(rows) // 12)][:12]
    _write(dst / "history.csv", [header[j] for j in keep], [[r[j] for j in keep] for r in rows])
    return dst, len(keep)


@pytest.mark.parametrize("declared", REFERENCED)
def test_verify_passes_exactly_the_declared_case(tmp_path, declared):
    import ridge

    report = ridge.verify(build.DATA / declared)
    assert report.ok
    # the references are the suite's: the exact solution, or the FEM–BEM pair where none exists,
    # or (finite strain) our FEM on a refined mesh
    c = build.case(declared)
    kinds = [r.kind for r in report.references]
    assert kinds == (["fem", "bem"] if c.pair else ["fem-refined"] if c.finite else ["exact"]), kinds
    assert main(["suite", "verify", declared, str(build.DATA / declared), "--quiet"]) == 0
    for made in REFERENCED:
        if made == declared:
            continue
        res, kept = _other_declared_as(made, declared, tmp_path / made)
        code = main(["verify", str(res), "--quiet"])
        refused = kept <= 1 or ((made in STATIC_LIKE) != (declared in STATIC_LIKE))
        assert code == (2 if refused else 1), (made, declared, code)


def test_the_property_compares_values_for_most_pairs(tmp_path):
    """The property above is not carried by refusals: most pairs share columns and
    kind, so that their values must fail."""
    pairs = [(a, b) for a in REFERENCED for b in REFERENCED if a != b]
    valued = [p for p in pairs if (p[0] in STATIC_LIKE) == (p[1] in STATIC_LIKE)
              and len(set(_columns(p[0])) & set(_columns(p[1]))) > 1]
    assert len(valued) > 0.5 * len(pairs), (len(valued), len(pairs))


@pytest.mark.parametrize("name", ["paper-static", "steady-ridge"])
def test_the_committed_reference_is_what_the_code_makes(tmp_path, name):
    out = build.generate(name, tmp_path / name)
    for f in ("history.csv", "profiles.csv"):
        h1, r1 = _read(out / f)
        h2, r2 = _read(build.DATA / name / f)
        assert h1 == h2
        a, b = np.array(r1, float), np.array(r2, float)
        fin = np.isfinite(b)
        assert np.array_equal(np.isfinite(a), fin)
        # to 1e-12 of each column's largest value: another numpy/scipy (Debian 13) rounds the
        # same sums otherwise, and a value that is round-off of zero (u_x at the line) has no
        # relative digits at all; the reference's own error bound is far above 1e-12
        scale = np.max(np.where(fin, np.abs(b), 0.0), axis=0)   # a column of NaN: scale 0
        diff = np.abs(np.where(fin, a, 0.0) - np.where(fin, b, 0.0))
        assert np.all(diff <= 1e-12 * scale), f
    meta = json.loads((build.DATA / name / "reference.json").read_text())
    assert meta["digits"] >= 8 and meta["format_version"] == 2


#: a study of the suite's cheapest cases: two exact runs each (seconds), a drag curve no run
STUDY = ["paper-static", "steady-ridge", "drag-curve"]


def _bytes(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_the_suite_made_on_two_workers_is_the_serial_suite_byte_for_byte(tmp_path):
    """scripts/make_suite.py --workers 2: the references' runs on a local Dask cluster give
    every file of every reference byte for byte as the serial study (issue 31: the same code on
    the same config in a fresh process), and leave no work or staging folder behind."""
    from ridge.runner.executor import Executor

    made = {w: build.generate_many(STUDY, {n: tmp_path / f"w{w}" / n for n in STUDY},
                                   Executor(w)) for w in (1, 2)}
    for name in STUDY:
        serial, parallel = _bytes(made[1][name]), _bytes(made[2][name])
        assert list(serial) == list(parallel) and "reference.json" in serial, name
        assert serial == parallel, name
    for w in (1, 2):
        assert sorted(p.name for p in (tmp_path / f"w{w}").iterdir()) == sorted(STUDY)


def test_a_case_whose_run_fails_keeps_its_reference_and_the_others_are_made(tmp_path,
                                                                             monkeypatch):
    """A failing solve keeps what it had and says where it failed: the case whose refined run
    failed keeps its old folder and is named with that run; the other case is written."""
    from ridge.runner import executor

    real = executor.run_task

    def run_task(task, alone=False):
        if task.name == "steady-ridge/refined":
            return executor.Outcome(task.name, "failed", None, "injected: the solver failed")
        return real(task, alone)

    monkeypatch.setattr(executor, "run_task", run_task)
    old = tmp_path / "steady-ridge"
    old.mkdir()
    (old / "reference.json").write_text("the old reference\n")
    with pytest.raises(build.SuiteFailed) as info:
        build.generate_many(["steady-ridge", "paper-static"],
                            {n: tmp_path / n for n in ("steady-ridge", "paper-static")})
    assert list(info.value.failures) == ["steady-ridge"]
    assert "run steady-ridge/refined failed: injected: the solver failed" in str(info.value)
    assert _bytes(old) == {"reference.json": b"the old reference\n"}
    assert list(info.value.made) == ["paper-static"]
    assert (tmp_path / "paper-static" / "reference.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper-static", "steady-ridge"]


def _signal_masks(pid: int) -> list[str]:
    """Each thread of ``pid``: its name and signal masks (``/proc/PID/task/*/status``), for the
    message of a stop that was lost: on a loaded fresh Debian 12 the SIGINT never reached
    Python's handler (closing note of 2026-12-25); a thread that does not block SIGINT and
    takes it itself (sigwait) would show here."""
    out = []
    for task in sorted(Path(f"/proc/{pid}/task").glob("*")):
        try:
            fields = dict(line.split(":", 1) for line in (task / "status").read_text().splitlines()
                          if ":" in line)
        except OSError:
            continue
        out.append(" ".join(f"{k}={fields.get(k, '').strip()}"
                            for k in ("Name", "SigBlk", "SigIgn", "SigCgt", "SigPnd", "ShdPnd")))
    return out


def _with_ctrl_c(cmd: list[str]) -> list[str]:
    """``cmd`` (a Python script's) with SIGINT raising KeyboardInterrupt, as a terminal's
    foreground process has it, whatever this process's disposition: a process keeps an ignored
    SIGINT ignored, and on fresh Debian 12 machines the make_suite this test started had it
    ignored (SigIgn bit 2 in its /proc status, three times in three; which earlier test leaves
    the pytest worker so was not found), so the stop was never seen and it exited 0."""
    start = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler);"
             " sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name='__main__')")
    return [cmd[0], "-c", start, *cmd[1:]]


def test_a_stopped_suite_keeps_its_finished_runs_and_resumes(tmp_path):
    """Ctrl-C (SIGINT) during make_suite's runs: one line, exit 130, no reference written, the
    finished runs kept in --runs; --resume then keeps them (the same files, not run again) and
    makes the reference; a command without --resume makes its runs afresh."""
    import signal
    import time

    runs, out = tmp_path / "runs", tmp_path / "out"
    cmd = [sys.executable, str(ROOT / "scripts" / "make_suite.py"), "paper-static",
           "de-pascalis", "--runs", str(runs), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(_with_ctrl_c(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    # paper-static's runs done, de-pascalis's first FEM run started: a static run stops at its
    # step's end, so the stop waits for that solve (seconds; a minute on a loaded machine)
    started = runs / "de-pascalis" / "level-1" / "run.json"
    deadline = time.monotonic() + 300
    while not started.is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert started.is_file(), proc.communicate()
    proc.send_signal(signal.SIGINT)
    threads = _signal_masks(proc.pid)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, (err, threads)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "continue with --resume" in lines[0], err
    assert not out.exists()
    finished = {p: p.stat().st_mtime_ns for p in (runs / "paper-static").glob("*/summary.json")}
    assert len(finished) == 2 and not (runs / "de-pascalis" / "level-4").exists()
    resumed = [*cmd[:2], "paper-static", *cmd[4:], "--resume"]
    p = subprocess.run(resumed, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert {f: f.stat().st_mtime_ns for f in finished} == finished   # kept, not run again
    assert _bytes(out / "paper-static") == _bytes(_made_serially(tmp_path, "paper-static"))
    p = subprocess.run(resumed[:-1], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert all(f.stat().st_mtime_ns != t for f, t in finished.items())   # afresh


@pytest.mark.parametrize("script", ["make_suite.py", "bench_suite.py"])
def test_a_second_study_in_the_same_runs_folder_is_refused(tmp_path, script):
    """Two suite commands on one --runs at once: the second would clear the first's runs; it
    refuses in one line naming --runs (exit 2) and touches nothing."""
    from ridge.runner import rundir

    runs = tmp_path / "runs"
    with rundir.locked(runs, "--runs"):
        (runs / "paper-static").mkdir()
        p = subprocess.run([sys.executable, str(ROOT / "scripts" / script), "paper-static",
                            "--runs", str(runs), "--out", str(tmp_path / "out"), "--quiet"],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, (p.stdout, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and f"--runs {runs}: another ridge run is writing into it" \
            in lines[0], p.stderr
        assert sorted(f.name for f in runs.iterdir()) == [rundir.LOCK, "paper-static"]
        assert not any((runs / "paper-static").iterdir())


def test_a_path_case_run_in_a_relative_runs_folder_reads_its_path(tmp_path, monkeypatch):
    """make_suite's default --runs is relative (out/suite-runs): the stick-slip path's file is
    named absolutely in the run's config (a relative name was read relative to the run's own
    folder, and every path case failed: found by scripts/bench_dask_suite.py)."""
    from ridge.runner.config import load_config
    from ridge.suite.cases import case

    monkeypatch.chdir(tmp_path)
    task = build.case_task(case("stick-slip"), Path("out/suite-runs/stick-slip/default"))
    path = Path(task.config.as_dict()["load"]["path"])
    assert path.is_absolute() and path.is_file()
    assert path == tmp_path / "out" / "suite-runs" / "stick-slip" / "default-path.csv"


def _made_serially(tmp_path: Path, name: str) -> Path:
    return build.generate(name, tmp_path / "serial" / name)


@pytest.mark.parametrize("script", ["make_suite.py", "bench_suite.py"])
@pytest.mark.parametrize("args, says", [
    (["no-such-case"], "suite case 'no-such-case': unknown; allowed: "),
    (["paper-static", "--workers", "0"], "--workers 0: must be an integer >= 1"),
    (["paper-static", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "--workers 2 with --scheduler tcp://127.0.0.1:1: give one of them"),
    (["paper-static", "--runs", "{file}"], "--runs {file}: must be a folder"),
])
def test_the_suite_scripts_refuse_bad_input_in_one_line(tmp_path, script, args, says):
    (tmp_path / "a-file").write_text("not a folder\n")
    args = [a.replace("{file}", str(tmp_path / "a-file")) for a in args]
    says = says.replace("{file}", str(tmp_path / "a-file"))
    extra = ([] if "--runs" in args else ["--runs", str(tmp_path / "runs")]) + (
        ["--out", str(tmp_path / "out")] if script == "bench_suite.py" else [])
    before = _bytes(build.DATA / "paper-static")
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / script), *args, *extra],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], p.stderr
    assert _bytes(build.DATA / "paper-static") == before
    assert not (tmp_path / "out").exists() and not (tmp_path / "runs").exists()


def test_the_sensitivity_scan_on_two_workers_writes_the_serial_table(tmp_path):
    """scripts/bench_suite.py --workers 2 writes the serial scan's table byte for byte, whose
    rows are the committed ones: the verdicts exactly, each ratio to 1e-6 (another numpy
    rounds the exact solver's sums otherwise; a detection is a ratio > 1 at a 1 % change)."""
    tables = {}
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        p = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_suite.py"),
                            "paper-static", "--out", str(out), "--runs", str(tmp_path / "runs"),
                            "--quiet", "--workers", str(w)],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        tables[w] = (out / "sensitivity.csv").read_bytes()
        assert sorted(f.name for f in out.iterdir()) == ["sensitivity.csv", "sensitivity.json",
                                                         "sensitivity.png"]
    assert tables[1] == tables[2]
    with open(tmp_path / "w1" / "sensitivity.csv", newline="") as fh:
        made = list(csv.DictReader(fh))
    with open(ROOT / "results" / "suite" / "sensitivity.csv", newline="") as fh:
        committed = [r for r in csv.DictReader(fh) if r["case"] == "paper-static"]
    assert len(made) == len(committed) > 5
    for a, b in zip(made, committed):
        assert {k: v for k, v in a.items() if k != "ratio"} == \
            {k: v for k, v in b.items() if k != "ratio"}
        ra, rb = float(a["ratio"]), float(b["ratio"])
        # the reference against itself is round-off (1e-12 here, 5e-13 with Debian 13's numpy):
        # a ratio far below 1e-6 has no digits, and a detection is a ratio above 1
        assert (math.isnan(ra) and math.isnan(rb)) or \
            math.isclose(ra, rb, rel_tol=1e-6, abs_tol=1e-6), a


@pytest.mark.parametrize("name", REFERENCED)
def test_each_reference_carries_its_bound_and_provenance(name):
    meta = build.load_reference(name)
    _, rows = _read(build.DATA / name / "history.csv")
    header = _columns(name)
    values = {c for j, c in enumerate(header) if c != "t"
              and any(r[j] != "nan" for r in rows)}   # x0 of the steady ridge is NaN
    assert set(meta["error_bound"]) >= values
    assert all(k in meta for k in ("provenance", "command", "git_commit", "tolerances"))
    # 17 significant digits written: every value reads back as itself
    for r in rows[:5]:
        for v in r:
            assert repr(float(v)) == v or v in ("inf", "nan", "-inf"), v


@pytest.mark.parametrize("name", REFERENCED)
def test_export_is_plain_csv_and_the_standalone_script_compares(tmp_path, name):
    out = tmp_path / "exp"
    assert main(["suite", "export", name, str(out), "--quiet"]) == 0
    with open(out / "history.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) >= 2 and all(len(r) == len(rows[0]) for r in rows)
    float(rows[1][1])
    assert "import ridge" not in (out / "compare_with_reference.py").read_text()
    script = [sys.executable, "-I", "-S", str(out / "compare_with_reference.py"), str(out)]
    same = subprocess.run(script + [str(out)], capture_output=True, text=True)
    assert same.returncode == 0 and "PASS" in same.stdout, same.stdout + same.stderr
    # a 1 % change of the second column fails it
    bad = tmp_path / "bad"
    bad.mkdir()
    header, rows = _read(out / "history.csv")
    # the first column with a value well above its atol (x0 is 0 in a line at rest's first row)
    j = next(j for j in range(1, len(header)) if any(
        math.isfinite(float(r[j])) and abs(float(r[j])) > 1e-3 for r in rows))
    rows = [r[:j] + [repr(float(r[j]) * 1.01)] + r[j + 1:] for r in rows]
    _write(bad / "history.csv", header, rows)
    p = subprocess.run(script + [str(bad)], capture_output=True, text=True)
    assert p.returncode == 1 and "FAIL" in p.stdout, p.stdout + p.stderr


def test_every_case_has_a_reference():
    """Issue 26's "verify refuses nothing that ridge run can compute": since the finite-strain
    cases are referenced by our FEM on refined meshes, no suite case is without a reference."""
    assert REFUSED == []


def test_a_case_without_reference_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    """The refusal a case without reference would get (none has one today: a made-up case)."""
    from ridge.suite import cases

    name = "no-reference"
    monkeypatch.setattr(cases, "CASES", (*cases.CASES, cases.SuiteCase(
        name, "A case without reference", "nothing", "nothing", "nothing",
        refused="made up for this test")))
    for argv in (["suite", "export", name, str(tmp_path / "x")],
                 ["suite", "verify", name, str(build.DATA / "paper-static")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no reference" in err[0], err
    assert not (tmp_path / "x").exists()
    assert main(["suite", "show", name]) == 0


def test_suite_verify_refuses_another_declared_case(capsys):
    assert main(["suite", "verify", "paper-growth", str(build.DATA / "soft-layer")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "G = 0.01" in err[0] and "the suite's: 0.1" in err[0], err


def test_unknown_suite_case_is_refused(capsys):
    assert main(["suite", "show", "no-such-case"]) == 2
    assert "allowed: paper-static" in capsys.readouterr().err


def test_book_pages_are_generated_from_the_definitions(tmp_path):
    # the checkout's sensitivity table: an installed ridge (the pip stage) has no results/
    written = build.write_pages(tmp_path, ROOT / "results" / "suite" / "sensitivity.csv")
    for p in written:
        committed = ROOT / "docs" / "suite" / p.name
        assert committed.read_text() == p.read_text(), f"{p.name}: python -m ridge.suite --pages"


# --- the drag curve -------------------------------------------------------------------------
def test_drag_curve_passes_its_reference_and_fails_a_one_percent_modulus(tmp_path):
    """The committed curve and peak pass ``ridge suite verify drag-curve``; the exact curve of
    the layer with G 1 % stiffer fails it (the drag moves by ~1 %, the tolerance is 2e-3); the
    modal drag is checked against the real-space one in the reference (to 1e-12)."""
    from ridge.suite import drag

    meta = build.load_reference("drag-curve")
    assert meta["error_bound"]["drag"]["modal_vs_direct_rel"] < 1e-12
    assert meta["digits"] >= 8
    c = build.case("drag-curve")
    _, rows = _read(build.DATA / "drag-curve" / "drag_curve.csv")
    v = [float(r[0]) for r in rows]
    ok = drag.write_result(tmp_path / "ok", v, [float(r[1]) for r in rows], meta["v_star"],
                           meta["drag_star"])
    assert main(["suite", "verify", "drag-curve", str(ok), "--quiet"]) == 0
    raw = c.run_config()
    raw["material"] = {**raw["material"], "G": raw["material"]["G"] * 1.01}
    bad = drag.write_result(tmp_path / "bad", v[::4], drag.curve(raw, v[::4]))
    assert main(["suite", "verify", "drag-curve", str(bad), "--quiet"]) == 1
    # the standalone script: the export against itself passes, the stiffer curve fails
    out = tmp_path / "exp"
    assert main(["suite", "export", "drag-curve", str(out), "--quiet"]) == 0
    script = [sys.executable, "-I", "-S", str(out / "compare_with_reference.py"), str(out)]
    assert subprocess.run(script + [str(ok)], capture_output=True).returncode == 0
    assert subprocess.run(script + [str(bad)], capture_output=True).returncode == 1
