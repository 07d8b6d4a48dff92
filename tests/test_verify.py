"""``ridge verify``: passes on our own FEM and BEM outputs; fails (exit 1) on a 1 % change of any
parameter, a sign flip of ``ux``, a time shift by one step; refuses (exit 2, nothing written)
malformed input; names the first time and place where the curves part; falls back on our FEM
(with its error bound) when the case has no exact solution.

The perturbed results are the exact solution's own run (error 1e-14, docs/guide/measured.md), so a failure can
only come from the perturbation; the default tolerances are the format's
(ridge/problem/result_format.json), 1e-3 on the ridge height."""

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from ridge.cli import main
from ridge.verification.format import HISTORY_OBSERVABLES, load_result, markdown, write_result

ROOT = Path(__file__).resolve().parent.parent
GROWTH = ROOT / "configs" / "growth.toml"
REDUCED = ["--set", "time.t_end=0.5", "--set", "output.snapshots=[0.0, 0.1, 0.5]",
           "--set", "output.fields=false", "--quiet"]
PARAMS = {"G": 0.1, "G1": 100.0, "gamma": 0.2, "m": 1e-4, "L": 50.0}   # configs/growth.toml


def _run(out, solver, case, *extra):
    assert main(["run", str(GROWTH), "--out", str(out), "--set", f"solver={solver}",
                 "--set", f"case={case}", *REDUCED, *extra]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("verify")
    return {(s, c): _run(base / f"{s}-{c}", s, c) for s in ("fourier", "fem", "bem")
            for c in ("growth", "static", "decay") if s != "fourier" or c != "decay"}


def _read(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], [list(map(float, r)) for r in rows[1:]]


def _write(path, header, rows):
    path.write_text("\n".join([",".join(header)] + [",".join(repr(v) for v in r) for r in rows]) + "\n")


def _declared(src, dst, case="growth", params=PARAMS, t_end=0.5, code="test code"):
    """Copy a run's CSVs into a result folder whose run.toml declares ``params``."""
    dst.mkdir(parents=True)
    for name in ("history.csv", "profiles.csv"):
        if (src / name).exists():
            shutil.copy(src / name, dst / name)
    lines = [f'code = "{code}"', f'case = "{case}"',
             f'[material]\nG = {params["G"]!r}\nG1 = {params["G1"]!r}',
             f'[load]\ngamma = {params["gamma"]!r}\nm = {params["m"]!r}', f'[geometry]\nL = {params["L"]!r}']
    if case != "static" and t_end is not None:
        lines.append(f"[time]\nt_end = {t_end!r}")
    (dst / "run.toml").write_text("\n".join(lines) + "\n")
    return dst


# --- passes on our own solvers --------------------------------------------------------------
@pytest.mark.fem
@pytest.mark.parametrize("case", ["growth", "static", "decay"])
@pytest.mark.parametrize("solver", ["fem", "bem"])
def test_passes_on_our_solvers(runs, tmp_path, solver, case):
    out = tmp_path / "report"
    assert main(["verify", str(runs[solver, case]), "--out", str(out), "--quiet"]) == 0
    text = (out / "verify.md").read_text()
    assert "PASS" in text and "**FAIL**" not in text
    # every observable and every profile field was checked, with points
    with open(out / "verify.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["observable"] for r in rows} >= {*HISTORY_OBSERVABLES, "slope_at_0.01", "slope_at_1",
                                              "profile.uy", "profile.ux", "profile.slope"}
    assert all(int(r["points"]) > 0 and int(r["failed_points"]) == 0 for r in rows)


# --- fails on a wrong result ----------------------------------------------------------------
@pytest.mark.parametrize("param", ["G", "G1", "gamma", "m"])
def test_fails_on_a_one_percent_parameter_change(runs, tmp_path, param):
    """The result was computed with ``param`` 1 % off what its run.toml declares."""
    src = _run(tmp_path / "off", "fourier", "growth", "--set", f"{param}={PARAMS[param] * 1.01!r}")
    res = _declared(src, tmp_path / "declared")
    out = tmp_path / "report"
    assert main(["verify", str(res), "--out", str(out), "--quiet"]) == 1
    assert "**FAIL**" in (out / "verify.md").read_text()
    # and the same folder passes when it declares what it computed (the failure is the 1 %)
    ok = _declared(src, tmp_path / "honest", params={**PARAMS, param: PARAMS[param] * 1.01})
    assert main(["verify", str(ok), "--quiet"]) == 0


def test_fails_on_a_sign_flip_of_ux(runs, tmp_path):
    res = _declared(runs["fourier", "growth"], tmp_path / "flip")
    for name, col in (("history.csv", "ux_max"), ("profiles.csv", "ux")):
        header, rows = _read(res / name)
        j = header.index(col)
        for r in rows:
            r[j] = -r[j]
        _write(res / name, header, rows)
    out = tmp_path / "report"
    assert main(["verify", str(res), "--out", str(out), "--quiet"]) == 1
    fails = {r["observable"] for r in csv.DictReader((out / "verify.csv").read_text().splitlines()) if r["failed_points"] != "0"}
    assert fails == {"ux_max", "profile.ux"}   # only what was flipped


def test_fails_on_a_time_shift_by_one_step(runs, tmp_path):
    """Each row's values reported at the next step's time (profiles left out: history only)."""
    res = _declared(runs["fourier", "growth"], tmp_path / "shift")
    (res / "profiles.csv").unlink()
    header, rows = _read(res / "history.csv")
    shifted = [[b[0], *a[1:]] for a, b in zip(rows[:-1], rows[1:])]
    _write(res / "history.csv", header, shifted)
    assert main(["verify", str(res), "--quiet"]) == 1
    _write(res / "history.csv", header, rows)   # unshifted, the same folder passes
    assert main(["verify", str(res), "--quiet"]) == 0


def test_names_the_first_time_and_place_the_curves_part(runs, tmp_path):
    """A 1 % bump of the ridge height from step k on: the report must name t_k and x = 0."""
    import ridge

    res = _declared(runs["fourier", "growth"], tmp_path / "bump")
    (res / "profiles.csv").unlink()
    header, rows = _read(res / "history.csv")
    k = 40
    j = header.index("uy_max")
    for r in rows[k:]:
        r[j] *= 1.01
    _write(res / "history.csv", header, rows)
    report = ridge.verify(res, out=tmp_path / "report")
    assert not report.ok
    p = report.parting()
    assert p["t"] == rows[k][0] and p["x"] == 0.0 and p["observable"] == "uy_max"
    assert [c.key for c in report.failed] == ["uy_max"]
    assert f"t = {rows[k][0]:g}" in report.summary_line()
    png = (tmp_path / "report" / "parting.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


# --- the reference is the declared case's, exactly --------------------------------------------
MOVING = ROOT / "configs" / "moving.toml"
MOVING_PARAMS = {"G": 0.3, "G1": 30.0, "gamma": 0.2, "m": 1e-3, "L": 50.0}   # configs/moving.toml
#: every case verify accepts (format version 1: the paper's line, so a moving line at rest)
ACCEPTED = ("static", "growth", "decay", "moving")


@pytest.fixture(scope="module")
def case_runs(tmp_path_factory):
    """Our exact run of each accepted case, same layer, load, probes and times (short)."""
    base = tmp_path_factory.mktemp("cases")
    return {c: _run_config(base / c, MOVING, "--set", f"case={c}", "--set", "load.velocity=0",
                           "--set", "time.t_end=0.2", "--set", "output.snapshots=[0.0, 0.2]",
                           "--set", "output.fields=false", "--quiet") for c in ACCEPTED}


def _run_config(out, config, *args):
    assert main(["run", str(config), "--out", str(out), *args]) == 0
    return out


@pytest.mark.parametrize("declared", ACCEPTED)
def test_the_reference_is_exactly_the_declared_case(case_runs, tmp_path, declared):
    """A property over the accepted cases: our exact run of the declared case passes; our exact
    run of every other case, declared as this one, does not. The moving line at rest is the
    relaxed ridge at every time: a decay declared "moving" was checked against the decay
    solution and passed, and the true moving run failed 7 of 7 checks.

    Another case's run keeps only the columns every time-dependent case has (``t``, the probe
    slopes) and its profiles, so that between growth, decay and moving the values themselves
    fail (exit 1), not a column the declared case lacks; a static run (one row at t = inf) and
    a history declared static are refused (exit 2)."""
    timed = ("growth", "decay", "moving")
    for made, src in case_runs.items():
        res = _declared(src, tmp_path / made, case=declared, params=MOVING_PARAMS, t_end=0.2)
        if made != declared:
            _edit_csv("history.csv", lambda h, r: (
                [c for c in h if c == "t" or c.startswith("slope_at_")],
                [[v for c, v in zip(h, x) if c == "t" or c.startswith("slope_at_")] for x in r]))(res)
        code = main(["verify", str(res), "--quiet"])
        expected = 0 if made == declared else 1 if made in timed and declared in timed else 2
        assert code == expected, (made, declared, code)


# --- refuses malformed input ----------------------------------------------------------------
def _edit_csv(name, fn):
    def edit(res):
        header, rows = _read(res / name)
        header, rows = fn(header, rows)
        _write(res / name, header, rows)
    return edit


def _set_col(col, fn, name="history.csv"):
    def f(header, rows):
        j = header.index(col)
        for i, r in enumerate(rows):
            r[j] = fn(r[j], i)
        return header, rows
    return _edit_csv(name, f)


def _toml(old, new):
    def edit(res):
        text = (res / "run.toml").read_text()
        assert old in text
        (res / "run.toml").write_text(text.replace(old, new))
    return edit


MALFORMED = {
    "missing case key G1": (_toml("G1 = 100.0\n", ""), "G1 missing"),
    "missing case": (_toml('case = "growth"\n', ""), "case missing"),
    "a Zener key on another material": (_toml("G1 = 100.0\n", 'G1 = 100.0\nmodel = "prony"\n'),
                                        "not a key of model = 'prony'"),
    "a version-2 key in a version-1 case file": (
        _toml('case = "growth"', 'kinematics = "finite"\ncase = "growth"'), "declare format = 2"),
    "an unknown format version": (_toml('case = "growth"', 'format = 3\ncase = "growth"'),
                                  "must be 1 or 2"),
    "steady, not moving": (_toml('case = "growth"', 'format = 2\nsteady = true\ncase = "growth"'),
                           "only with case"),
    "unknown key in run.toml": (_toml('code = "test code"', 'code = "x"\nsolvr = "fem"'), "solvr"),
    "negative time": (_set_col("t", lambda v, i: v - 1e-3 if i == 0 else v), "t = -0.001"),
    "time after t_end": (_toml("t_end = 0.5", "t_end = 0.25"), "t_end"),
    "static case with finite times": (_toml('case = "growth"', 'case = "static"'), "static case"),
    "times not increasing": (_set_col("t", lambda v, i: 0.3 if i == 5 else v), "increase"),
    "slope in degrees": (_set_col("slope_at_0.01", lambda v, i: math.degrees(math.atan(v))), "degrees"),
    "reversed x axis": (_set_col("x_min", lambda v, i: -v), "x_min"),
    "profile x outside the layer (micrometres)": (_set_col("x", lambda v, i: v * 10, "profiles.csv"), "L/2"),
    "not a number": (lambda res: (res / "history.csv").write_text(
        (res / "history.csv").read_text().replace("\n0.0,", "\nzero,", 1)), "not a number"),
    "duplicate column": (_edit_csv("history.csv", lambda h, r: (h + ["uy_max"], [x + [x[1]] for x in r])),
                         "columns 2 and 9 have the same name"),
    "malformed probe column": (_edit_csv("history.csv", lambda h, r: ([c.replace("slope_at_1", "slope_at_one")
                                                                       for c in h], r)),
                               "line 1, column 8: a slope_at_ column must be named"),
    "no observable": (_edit_csv("history.csv", lambda h, r: (["t", "height"], [x[:2] for x in r])),
                      "no observable"),
    "profile time not in history": (_set_col("t", lambda v, i: 0.123 if v == 0.1 else v, "profiles.csv"),
                                    "not a time"),
    "no history": (lambda res: (res / "history.csv").unlink(), "no history.csv"),
}


@pytest.mark.parametrize("name", list(MALFORMED))
def test_refuses_malformed_input(runs, tmp_path, capsys, name):
    edit, needle = MALFORMED[name]
    res = _declared(runs["fourier", "growth"], tmp_path / "bad")
    edit(res)
    out = tmp_path / "report"
    assert main(["verify", str(res), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not out.exists()   # nothing written


SECRET = "hunter2-SECRET"


@pytest.mark.parametrize("where", ["history.csv", "profiles.csv", "run.toml"])
def test_a_symlinked_input_is_refused_unread(runs, tmp_path, capsys, where):
    """An input file that is a link (to /etc/passwd, or to a file beside the folder holding a
    secret) is refused in one line, before it is read: nothing of it is echoed."""
    res = _declared(runs["fourier", "growth"], tmp_path / "bad")
    target = tmp_path / "outside.txt"
    target.write_text(f"{SECRET}:x:0:0:root:/root:/bin/bash\n")
    (res / where).unlink()
    (res / where).symlink_to(target)
    assert main(["verify", str(res), "--out", str(tmp_path / "report")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "symbolic link" in err[0] and where in err[0], err
    assert SECRET not in err[0] and not (tmp_path / "report").exists()
    if where != "run.toml":   # /etc/passwd itself: the same refusal
        (res / where).unlink()
        (res / where).symlink_to("/etc/passwd")
        assert main(["verify", str(res)]) == 2
        assert "symbolic link" in capsys.readouterr().err


@pytest.mark.parametrize("edit", ["cell", "header"])
def test_an_error_names_the_place_never_the_text(runs, tmp_path, capsys, edit):
    """A bad cell, or a header without ``t`` (a text file that is no history): the line and
    column by number and what was expected; the file's text is not echoed."""
    res = _declared(runs["fourier", "growth"], tmp_path / "bad")
    lines = (res / "history.csv").read_text().splitlines()
    if edit == "cell":
        cells = lines[3].split(",")
        cells[2] = SECRET
        lines[3] = ",".join(cells)
        needle = "line 4, column 3: not a number"
    else:
        lines[0] = f"{SECRET}:x:0:0:root" + lines[0][1:]
        needle = "line 1: no 't' column"
    (res / "history.csv").write_text("\n".join(lines) + "\n")
    assert main(["verify", str(res)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and SECRET not in err[0], err


def test_unknown_columns_are_noted_and_ignored(runs, tmp_path, capsys):
    res = _declared(runs["fourier", "growth"], tmp_path / "extra")
    _edit_csv("history.csv", lambda h, r: (h + ["wall_time"], [x + [1.0] for x in r]))(res)
    assert main(["verify", str(res)]) == 0
    assert "column 'wall_time' is not in the format (version 2): ignored" in capsys.readouterr().out


# --- no exact solution: a short layer ---------------------------------------------------------
@pytest.mark.fem
def test_a_short_layer_is_verified_against_our_fem_with_its_bound(tmp_path):
    """L = 3: the ends are felt (the exact static displacement at |x| = L/2 is 0.73 of the
    height), so the FEM is the reference, its gate bound (ridge/verification/gate/fem.toml) added; a result
    made with L 1 % longer than declared (the ridge height moves 0.9 %) fails."""
    import ridge

    short = ["--set", "output.fields=false", "--quiet", "--set", "case=static", "--set", "solver=bem"]
    keep = ["t", "uy_max", "uy_min", "slope_at_0.01"]   # what the BEM resolves at L = 3

    def bem_result(L, name):
        src = tmp_path / f"bem-{name}"
        assert main(["run", str(GROWTH), "--out", str(src), "--set", f"L={L!r}", *short]) == 0
        res = _declared(src, tmp_path / name, case="static", params={**PARAMS, "L": 3.0})
        (res / "profiles.csv").unlink()
        _edit_csv("history.csv", lambda h, r: (keep, [[x[h.index(c)] for c in keep] for x in r]))(res)
        return res

    # BEM's uy_max differs from the FEM's by 1.3e-3 at L = 3 (its markers are laid out for L = 50)
    report = ridge.verify(bem_result(3.0, "same"), rtol=3e-3)
    assert [r.name for r in report.references] == ["ridge FEM"]
    assert any("no exact solution" in n for n in report.notes)
    assert "ridge/verification/gate/fem.toml" in report.table() and "uy_max rtol 0.0001" in report.table()
    assert report.ok, report
    report = ridge.verify(bem_result(3.03, "longer"), rtol=3e-3)
    assert not report.ok and [c.key for c in report.failed] == ["uy_max", "uy_min"], report


# --- the report: --out, a full disk --------------------------------------------------------------
def test_out_naming_a_file_is_refused_in_one_line(runs, tmp_path, capsys):
    """Was a traceback and exit 1 (the code for "tolerance exceeded")."""
    target = tmp_path / "a-file"
    target.write_text("mine\n")
    assert main(["verify", str(runs["fourier", "growth"]), "--out", str(target), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "not a folder" in err[0], err
    assert target.read_text() == "mine\n"


@pytest.mark.parametrize("existing", [False, True])
def test_a_full_disk_writes_nothing_and_says_what_to_do(runs, tmp_path, capsys, monkeypatch,
                                                        existing):
    """The plot, the last file, fails with ENOSPC: exit 74, the advice of verify (not run's
    "continue with --resume", which verify has not), and no verify.md, verify.csv left: a new
    folder is not made, an existing one keeps its earlier report."""
    import errno

    import ridge.verification.verifier

    out = tmp_path / "report"
    if existing:
        assert main(["verify", str(runs["fourier", "growth"]), "--out", str(out), "--quiet"]) == 0
        before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(ridge.verification.verifier, "plot_parting", full)
    assert main(["verify", str(runs["fourier", "growth"]), "--out", str(out), "--quiet"]) == 74
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left" in err[0] and "nothing was written" in err[0], err
    assert "--resume" not in err[0]
    if existing:
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    else:
        assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []   # no temp left


# --- memory: flat in the rows -------------------------------------------------------------------
MEMORY_CHILD = """
import resource, sys
from pathlib import Path
import numpy as np
from ridge.cli import main
from ridge.verification.format import write_result

rows, base = int(sys.argv[1]), Path(sys.argv[2])
t = np.concatenate([[0.0], np.geomspace(1e-5, 0.5, rows - 1)])
write_result(base / "result", {"case": "growth", "material": {"G": 0.1, "G1": 100.0},
                               "load": {"gamma": 0.2, "m": 1e-4}, "geometry": {"L": 50.0},
                               "time": {"t_end": 0.5}},
             {"t": t, "uy_max": np.full(rows, 0.05), "slope_at_0.01": np.full(rows, -0.2)})
assert main(["verify", str(base / "result"), "--out", str(base / "report"), "--quiet"]) == 1
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)   # KiB
"""


def test_memory_does_not_grow_with_the_rows(tmp_path):
    """Peak memory of ridge verify (report and plot written) for 3000 and 12000 rows, each in a
    fresh process: it may rise by at most 25 MB (2.8 KB a row). The old reference held the four
    fields on every sample point at every time, 34 KB a row (1e4 rows: 438 MB against 97 MB for
    1e3; a 1e6-row history reached 24 GB): +300 MB here. Now the exact solution is evaluated in
    blocks of times (both sizes use several), the history costs ~0.2 KB a row and the plot is
    thinned: measured 145 and 155 MB (scripts/verify_memory.py gives the numbers to 1e6 rows)."""
    import subprocess
    import sys

    peak = {}
    for rows in (3000, 12000):
        (tmp_path / str(rows)).mkdir()
        p = subprocess.run([sys.executable, "-c", MEMORY_CHILD, str(rows), str(tmp_path / str(rows))],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        peak[rows] = int(p.stdout.split()[-1])
    assert peak[12000] - peak[3000] < 25 * 1024, peak


# --- the format -------------------------------------------------------------------------------
def test_format_doc_is_generated_from_the_schema():
    """docs/format.md carries the schema's tables verbatim (one place defines the columns)."""
    assert markdown() in (ROOT / "docs" / "format.md").read_text()


def test_our_outputs_are_instances_of_the_format(runs):
    from ridge.runner.config import load_config
    from ridge.runner.driver import history_columns

    header = (runs["fem", "growth"] / "history.csv").read_text().splitlines()[0].split(",")
    assert header == history_columns(load_config(GROWTH)) == ["t", *HISTORY_OBSERVABLES,
                                                               "slope_at_0.01", "slope_at_1"]
    data = load_result(runs["fem", "growth"])
    assert data.notes == [] and data.probes == (0.01, 1.0) and sorted(data.profiles) == [0.0, 0.1, 0.5]


def test_write_result_round_trips(tmp_path):
    x = np.array([-1.0, 0.0, 1.0])
    write_result(tmp_path / "r", {"case": "static", "material": {"G": 1.0, "G1": 100.0},
                                  "load": {"gamma": 0.2, "m": 0.01}, "geometry": {"L": 20.0}},
                 {"t": [math.inf], "uy_max": [0.04]}, {math.inf: {"x": x, "uy": [0.0, 0.04, 0.0]}},
                 code="round trip")
    data = load_result(tmp_path / "r")
    assert data.code == "round trip" and data.params["m"] == 0.01 and data.history["uy_max"][0] == 0.04
    np.testing.assert_array_equal(data.profiles[math.inf]["x"], x)


def test_with_our_bem_as_a_further_reference(runs, tmp_path):
    """--with bem: the BEM run on the declared case is a second reference, aligned onto the
    result's times; the exact run passes it within BEM's bound (ridge/verification/gate/bem.toml) + the default."""
    out = tmp_path / "report"
    assert main(["verify", str(runs["fourier", "growth"]), "--with", "bem", "--out", str(out),
                 "--quiet"]) == 0
    with open(out / "verify.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["reference"] for r in rows} == {"exact (Fourier, L = ∞)", "ridge BEM"}
    bem = {r["observable"]: r for r in rows if r["reference"] == "ridge BEM"}
    assert float(bem["uy_max"]["rtol"]) == pytest.approx(2e-3)   # 1e-3 default + 1e-3 bound
    # the default BEM (quadratic elements, modal under [time] method = "auto": no time error) is
    # 4.3e-7 off: ratio 2.1e-4 of the 2e-3 (measured); below 5e-3 = issue 17's 1e-5 BEM target,
    # above 1e-5 it is really compared (an unread reference gives 0)
    assert 1e-5 < float(bem["uy_max"]["max_ratio"]) < 5e-3
    assert main(["verify", str(runs["fourier", "growth"]), "--with", "comsol", "--quiet"]) == 2


BASE = {"material": {"G": "1.0", "G1": "100.0"}, "load": {"gamma": "0.2", "m": "1e-3"},
        "geometry": {"L": "50.0"}}


def _case_toml(case: str, **sections) -> str:
    tables = {k: dict(v) for k, v in BASE.items()}
    for name, table in sections.items():
        tables.setdefault(name, {}).update(table)
    return f'case = "{case}"\n' + "".join(
        f"[{name}]\n" + "".join(f"{k} = {v}\n" for k, v in t.items() if v is not None)
        for name, t in tables.items())


def test_verify_refuses_a_driven_line_in_one_line(tmp_path, capsys):
    """A driven line's path is the solution of its force balance stepped in time: our exact
    solver's answer on the result's steps is a scheme's, not the case's, so verify refuses it
    (one line, exit 2) rather than checking it against another case."""
    folder = tmp_path / "r"
    folder.mkdir()
    (folder / "run.toml").write_text(_case_toml("driven", load={"friction": "1.0", "drive": "0.1"}))
    (folder / "history.csv").write_text("t,uy_max\n0.0,0.1\n")
    assert main(["verify", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and 'case = "driven"' in err, err


#: the suite's moderate finite-strain case (G = 1, γ = 0.2, m = 1e-2, static): 2 s a run
FINITE = ["run", str(GROWTH), "--set", "solver=fem", "--set", "case=static", "--set", "G=1", "--set",
          "gamma=0.2", "--set", "m=1e-2", "--set", 'fem.kinematics="finite"', "--set",
          "output.fields=false", "--quiet"]


def test_finite_strain_is_verified_against_our_fem_on_a_refined_mesh(tmp_path, capsys):
    """No exact solution and no second solver: the reference is our finite-strain FEM on a
    mesh with a load zone refined 2x, the bound 3x its difference from the unrefined one
    (measured on this case: 3e-6 of uy_max = 1e-4 relative). Our own run (the FEM's default
    mesh) passes; the same run with u_y scaled by 1.005 — what a 1 % softer layer would
    roughly give at this load — fails in the heights; another finite-strain load of a ridge
    run is refused in one line, and so is ``--with``."""
    import ridge

    out = tmp_path / "finite"
    assert main([*FINITE, "--out", str(out)]) == 0
    report = ridge.verify(out)
    assert report.ok, report
    assert [r.kind for r in report.references] == ["fem-refined"]
    assert any("no exact solution for finite strain" in n for n in report.notes)
    bound = report.references[0].extra["uy_max"]
    assert 0 < float(bound[0]) < 1e-3 * abs(float(report.references[0].history["uy_max"][0]))
    scaled = tmp_path / "scaled"
    shutil.copytree(out, scaled)
    for name in ("history.csv", "profiles.csv"):
        _edit_csv(name, lambda h, rows: (h, [[v * 1.005 if h[j] in ("uy_max", "uy")
                                              else v for j, v in enumerate(r)] for r in rows]))(scaled)
    report = ridge.verify(scaled)
    assert not report.ok and {"uy_max", "profile.uy"} <= {c.key for c in report.failed}, report
    assert main(["verify", str(out), "--with", "bem", "--quiet"]) == 2
    assert "--with bem" in capsys.readouterr().err
    point = tmp_path / "point"
    assert main([*FINITE, "--set", 'finite.load="point"', "--out", str(point)]) == 0
    capsys.readouterr()
    assert main(["verify", str(point), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "[finite] load = 'point'" in err, err


#: the new physics the exact solver covers, each beside its neighbour: the same layer and load
#: without it (what verify would have checked it against had it ignored the key)
NEW_PHYSICS = {
    # Λ = 1 on L = 50: the exact static displacement at the ends 1.5e-7 of the height (Λ = 5
    # spreads it to 1.7e-5 > EXACT_END_LIMIT, and our FEM would be the reference)
    "shuttleworth": ("static", {"surface": {"stiffness": "1.0", "stiffness_inside": "1.0"}}, {}),
    "axisymmetric": ("static", {"geometry": {"axisymmetric": "true"}, "load": {"drop_R": "2.0"}},
                     {"load": {"drop_R": "2.0"}}),
    "poroelastic": ("growth", {"material": {"model": '"poroelastic"', "nu": "0.3", "D": "1.0"},
                               "time": {"t_end": "0.2"}, "output": {"snapshots": "[0.0, 0.2]"}},
                    {"time": {"t_end": "0.2"}, "output": {"snapshots": "[0.0, 0.2]"}}),
}


def _physics_run(tmp_path, name, solver, which):
    case, physics, neighbour = NEW_PHYSICS[name]
    sections = {k: dict(v) for k, v in (physics if which == "physics" else neighbour).items()}
    if "poroelastic" in sections.get("material", {}).get("model", ""):
        sections["material"]["G1"] = None   # not a poroelastic key
    toml = _case_toml(case, **sections)
    cfg = tmp_path / f"{name}-{which}-{solver}.toml"
    cfg.write_text(f'solver = "{solver}"\n' + toml)
    out = tmp_path / f"{name}-{which}-{solver}"
    assert main(["run", str(cfg), "--out", str(out), "--set", "output.fields=false",
                 "--quiet"]) == 0
    return out


@pytest.mark.parametrize("name", sorted(NEW_PHYSICS))
def test_verify_references_the_new_physics_by_the_exact_solution(tmp_path, name, capsys):
    """A Shuttleworth stiffness, an axisymmetric drop and a poroelastic layer have exact
    solutions, and verify computes exactly the declared one: our exact run of the case passes,
    and the exact run of its neighbour (the same layer and load without the physics), declared
    as the case, fails (exit 1): had verify ignored the key it would pass."""
    own = _physics_run(tmp_path, name, "fourier", "physics")
    assert main(["verify", str(own)]) == 0
    assert "against exact" in capsys.readouterr().out
    other = _physics_run(tmp_path, name, "fourier", "neighbour")
    shutil.copy(own / "summary.json", other / "summary.json")   # the case it declares
    assert main(["verify", str(other), "--quiet"]) == 1


@pytest.mark.fem
@pytest.mark.parametrize("name", ["shuttleworth", "axisymmetric"])
def test_verify_passes_our_fem_on_the_new_physics(tmp_path, name, capsys):
    """An independent code on the same case: our FEM's static ridge of a Shuttleworth surface
    and of an axisymmetric drop passes against the exact solution with the format's default
    tolerances: its largest difference is 5 % of the allowed (the profile's slope; measured, the
    default mesh), so a sign or a factor wrong in either code's new term would fail it."""
    fem = _physics_run(tmp_path, name, "fem", "physics")
    assert main(["verify", str(fem), "--out", str(tmp_path / "v")]) == 0
    assert "against exact" in capsys.readouterr().out


def test_verify_refuses_unequal_tensions_where_there_is_no_fem_bem_pair(tmp_path, capsys):
    """No exact solution (unequal tensions) and no BEM (axisymmetric): no pair bounds the FEM's
    error, so verify refuses in one line naming both keys."""
    folder = tmp_path / "r"
    folder.mkdir()
    (folder / "run.toml").write_text(
        "format = 2\n" + _case_toml("static", geometry={"axisymmetric": "true"},
                                     load={"drop_R": "2.0"}, surface={"gamma_inside": "0.8"}))
    (folder / "history.csv").write_text("t,uy_max\ninf,0.1\n")
    assert main(["verify", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "gamma_inside = 0.8" in err and "axisymmetric" in err, err


@pytest.mark.fem
def test_unequal_stiffnesses_are_verified_against_our_fem_bem_pair(tmp_path, capsys):
    """No exact solution (a Shuttleworth stiffness on the dry side only): the references are
    our FEM and BEM with their disagreement added. Our FEM's run passes; the exact run with the
    stiffness on both sides, declared as this case, fails (the wetted side's Λ is read)."""
    sections = {"surface": {"stiffness": "1.0", "stiffness_inside": "0.0"}}
    cfg = tmp_path / "fem.toml"
    cfg.write_text('solver = "fem"\n' + _case_toml("static", **sections))
    fem = tmp_path / "fem"
    assert main(["run", str(cfg), "--out", str(fem), "--set", "output.fields=false",
                 "--quiet"]) == 0
    assert main(["verify", str(fem)]) == 0
    out = capsys.readouterr().out
    assert "against ridge FEM, ridge BEM: PASS" in out and "stiffness_inside = 0" in out, out
    both = _physics_run(tmp_path, "shuttleworth", "fourier", "physics")   # Λ = 1 on both sides
    shutil.copy(fem / "summary.json", both / "summary.json")
    assert main(["verify", str(both), "--quiet"]) == 1
