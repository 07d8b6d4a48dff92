"""The committed study results (``results/<study>/*.json``) say which code made them, and that
code is today's as far as their script goes.

Every JSON a study script writes carries its :func:`ridge.runner.output.provenance`: the command,
a clean commit (no uncommitted changes took part), the versions and the machine's load. In a git
checkout the commit must be in today's history, and no later commit may have changed the script
that wrote the file: results older than their script are stale (rerun the command recorded). The
numbers themselves are checked against today's code where that is cheap: tests/test_paper.py
(the paper's three-way table) and the headline checks below.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: the folders of results/ that study scripts write (paper/ and convergence/ have their own
#: checks: tests/test_paper.py, and run folders with their summary.json)
STUDIES = ("axisymmetric", "bench", "bench_bem", "dask", "driven", "drops", "finite", "modal",
           "moving", "poroelastic", "rheology", "shuttleworth", "suite", "verify")


def study_files():
    return sorted(p for s in STUDIES for p in (ROOT / "results" / s).glob("*.json"))


def _git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def _in_git_checkout() -> bool:
    return shutil.which("git") is not None and (ROOT / ".git").exists() and \
        _git("rev-parse", "HEAD").returncode == 0


def test_every_study_folder_has_results():
    assert {p.parent.name for p in study_files()} == set(STUDIES)
    on_disk = {p.name for p in (ROOT / "results").iterdir() if p.is_dir()}
    assert on_disk - set(STUDIES) == {"paper", "convergence", "render"}, on_disk - set(STUDIES)


@pytest.mark.parametrize("path", study_files(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_study_result_says_which_code_made_it(path):
    data = json.loads(path.read_text())
    prov = data.get("provenance")
    assert isinstance(prov, dict), f"{path.relative_to(ROOT)}: no provenance (rerun its script)"
    assert re.fullmatch(r"[0-9a-f]{40}", prov["ridge_git"]), \
        f"{path.relative_to(ROOT)}: made by {prov['ridge_git']!r}, not a clean commit"
    script = prov["command"].split()[0]
    assert re.fullmatch(r"scripts/[a-z_]+\.py", script) and (ROOT / script).is_file(), prov["command"]
    assert prov["versions"]["ridge"] and prov["machine"]["cpus"] >= 1
    if not _in_git_checkout():  # a copy without its history (a chroot, an sdist): format only
        return
    commit = prov["ridge_git"]
    assert _git("merge-base", "--is-ancestor", commit, "HEAD").returncode == 0, \
        f"{path.relative_to(ROOT)}: made by {commit[:10]}, which is not in this branch's history"
    later = _git("log", "--format=%h %s", f"{commit}..HEAD", "--", script).stdout.strip()
    assert not later, (f"{path.relative_to(ROOT)} is older than its script; rerun "
                       f"`{prov['command']}` (changed since by: {later.splitlines()[0]})")


def test_provenance_names_one_commit(tmp_path, monkeypatch):
    """A study writes into results/ while it runs: that is not a change of the code, so the
    commit a study JSON records (and the one among its software versions) is the same, and
    clean when only results/ differs (here a file written there, left in place only for the
    test's duration)."""
    from ridge.runner.output import provenance
    probe = ROOT / "results" / "dask" / f".provenance-probe-{tmp_path.name}"
    before = provenance()["ridge_git"]
    probe.write_text("written by a study\n")
    try:
        p = provenance()
    finally:
        probe.unlink()
    assert p["ridge_git"] == before
    assert p["versions"].get("ridge_git", p["ridge_git"]) == p["ridge_git"]


def test_a_study_table_is_written_whole_with_its_floats_formatted(tmp_path, monkeypatch):
    """write_rows_csv (the study scripts' tables): the header from the first row, floats in the
    given format, other values as they are; written through a rename, so a failure leaves no
    half-written table."""
    import csv

    from ridge.runner import output

    path = tmp_path / "t.csv"
    output.write_rows_csv(path, [{"R": 0.1, "name": "a", "n": 3}, {"R": 1 / 3, "name": "b", "n": 4}])
    rows = list(csv.DictReader(path.read_text().splitlines()))
    assert rows == [{"R": "0.1", "name": "a", "n": "3"}, {"R": "0.3333333333", "name": "b", "n": "4"}]

    def broken(*args, **kw):
        raise OSError("disk full")
    monkeypatch.setattr(output.os, "replace", broken)
    with pytest.raises(OSError):
        output.write_rows_csv(path, [{"R": 2.0}])
    assert list(csv.DictReader(path.read_text().splitlines()))[0]["R"] == "0.1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def results_csvs():
    return sorted((ROOT / "results").rglob("*.csv"))


@pytest.mark.parametrize("path", results_csvs(), ids=lambda p: str(p.relative_to(ROOT / "results")))
def test_every_committed_table_has_as_many_fields_in_each_row_as_in_its_header(path):
    """Read as a CSV reader (or pandas) reads it: a label with a comma written bare (``G=1,m=1e-2
    (test mesh)``, ``ũ_y,max``) shifted every later column of its row — five committed tables
    did (results/finite, results/moving, results/paper); the writers now quote such fields
    (ridge.runner.output.csv_line)."""
    import csv

    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows, f"{path.relative_to(ROOT)} is empty"
    widths = {len(r) for r in rows[1:] if r}
    assert widths <= {len(rows[0])}, (f"{path.relative_to(ROOT)}: header of {len(rows[0])} "
                                      f"fields, rows of {sorted(widths)}")


def test_a_csv_field_with_a_comma_a_quote_or_a_line_break_is_quoted(tmp_path):
    """ridge.runner.output.csv_line and the tables written through it (CsvStream) read back as
    written by Python's csv reader; numbers are written as before (fmt), unquoted."""
    import csv

    from ridge.runner.output import CsvStream, csv_line

    values = ["G=1,m=1e-2 (test mesh)", 'say "ok"', "two\nlines", "plain", 0.1, float("nan"), 3]
    assert csv_line(values[3:]) == "plain,0.1,nan,3"
    table = CsvStream(tmp_path / "t.csv", ["label, with comma", "x"])
    table.write_many([{"label, with comma": v, "x": 1.5} for v in values[:4]])
    table.close()
    with open(tmp_path / "t.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows == [["label, with comma", "x"]] + [[v, "1.5"] for v in values[:4]]
