"""`make paper` (scripts/paper.py, scripts/render_tip.py) and the committed results/ it writes.

- A failure anywhere in `make paper` leaves results/ as it was (everything is written to a
  scratch folder and moved in when every step succeeded).
- The tip renders without a display, on a machine with neither EGL nor OSMesa (VTK told to
  use its X window: without an X server it dies with SIGSEGV), from VTK fields the FEM writes
  on every dolfinx (also where dolfinx has ADIOS2 and writes VTX `.bp` by default).
- The committed three-way table (results/paper/agreement.json, REPORT.md) is today's:
  recomputed from the code and held to the tolerance the file states.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
import paper  # noqa: E402
import render_tip  # noqa: E402

from ridge.runner.config import load_config  # noqa: E402
from ridge.runner.driver import run_single  # noqa: E402
from ridge.problem.schema import ConfigError  # noqa: E402


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_failing_step_leaves_the_results_as_they_were(tmp_path, monkeypatch):
    out = tmp_path / "results"
    (out / "paper").mkdir(parents=True)
    (out / "paper" / "fig2a.csv").write_text("committed\n")
    (out / "REPORT.md").write_text("committed report\n")
    before = _tree(out)

    def fails(*args):
        raise RuntimeError("a solver failed")

    monkeypatch.setitem(paper.FIGURES, "3", fails)  # after Fig 2 has written its panels
    with pytest.raises(RuntimeError, match="a solver failed"):
        paper.main(["--solvers", "fourier", "--figures", "2,3", "--out", str(out), "--runs",
                    str(tmp_path / "runs"), "--quiet"])
    assert _tree(out) == before
    assert not list(out.glob(".paper.tmp-*"))  # the scratch folder is gone


def test_some_figures_refresh_their_panels_and_keep_the_others(tmp_path):
    out = tmp_path / "results"
    (out / "paper").mkdir(parents=True)
    (out / "paper" / "fig6a.csv").write_text("committed\n")
    (out / "REPORT.md").write_text("committed report\n")
    assert paper.main(["--solvers", "fourier", "--figures", "2", "--out", str(out), "--runs",
                       str(tmp_path / "runs"), "--quiet"]) == 0
    assert (out / "paper" / "fig6a.csv").read_text() == "committed\n"
    assert (out / "REPORT.md").read_text() == "committed report\n"
    assert (out / "paper" / "fig2c.csv").read_text().startswith("solver,series,x,y\nfourier,t=0+,")
    assert not list(out.glob(".paper.tmp-*"))


@pytest.mark.fem
def test_field_format_vtk_on_a_dolfinx_with_adios2():
    from ridge.fem import compat

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(compat, "has_adios2", lambda: True)  # Debian 13's dolfinx 0.9
        assert compat.field_format() == "vtx"
        assert compat.field_format("auto") == "vtx"
        assert compat.field_format("vtk") == "vtk"
    with pytest.raises(ConfigError, match=r"^\[output\] field_format = 'bp': must be one of auto, vtk$"):
        load_config(ROOT / "configs" / "growth.toml", ["output.field_format=bp"])


@pytest.fixture(scope="module")
def fem_run(tmp_path_factory):
    """The renderer's FEM run (the paper's growth case, fields at the render times), made where
    dolfinx writes VTX by default (has_adios2 True, as on Debian 13)."""
    from ridge.fem import compat

    out = tmp_path_factory.mktemp("render") / "run"
    cfg = load_config(ROOT / "configs" / "growth.toml",
                      ["solver=fem", "output.fields=true", "output.field_format=vtk",
                       f"output.snapshots={list(render_tip.TIMES)}"])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(compat, "has_adios2", lambda: True)
        run_single(cfg, out, force=True, progress=False)
    return out


@pytest.mark.fem
def test_the_fem_writes_the_vtk_fields_the_renderer_reads(fem_run):
    info = json.loads((fem_run / "summary.json").read_text())["solver_info"]["fields"]
    assert info["format"] == "vtk"
    files = render_tip.fields_of(fem_run)
    assert files is not None and files["u"].name == "u.pvd"
    assert sorted(render_tip.read_series(files["u"])) == list(render_tip.TIMES)


def _render(fem_run, out, **env_set):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "RIDGE_RENDER_CHILD",
                                                            "VTK_DEFAULT_OPENGL_WINDOW")}
    env.update(env_set)
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "render_tip.py"), "--run", str(fem_run),
                           "--out", str(out)], env=env, capture_output=True, text=True, timeout=180)
    try:
        render_tip.attempts([], env)
    except SystemExit as none:  # neither Mesa's EGL nor xvfb-run here (a pip install without
        # Debian's packages): the renderer says so in one line and writes nothing
        assert proc.returncode == 1 and proc.stderr.strip() == str(none), proc.stderr[-2000:]
        assert not (out / "ridge_tip.png").exists()
        return None
    assert proc.returncode == 0, proc.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(out / "ridge_tip.png")
    assert img.shape[0] == 460 and img.shape[1] == int(440 * (len(render_tip.TIMES) + 0.4))
    assert np.ptp(img[..., :3]) > 0.5  # drawn, not blank
    return img


@pytest.mark.fem
def test_the_tip_renders_without_a_display(fem_run, tmp_path):
    """No DISPLAY, VTK told nothing: the first way that works (EGL where Mesa's is installed,
    as bootstrap does; else a virtual X server)."""
    _render(fem_run, tmp_path / "render")


@pytest.mark.fem
def test_the_tip_renders_without_a_display_egl_or_osmesa(fem_run, tmp_path):
    # VTK's X window, as on a machine with neither EGL nor OSMesa: without an X server it
    # crashed (SIGSEGV) and `make paper` with it; now under xvfb-run
    _render(fem_run, tmp_path / "render", VTK_DEFAULT_OPENGL_WINDOW="vtkXOpenGLRenderWindow")


def test_the_ways_to_render_off_screen_in_order(monkeypatch):
    import ctypes.util
    import shutil

    monkeypatch.setattr(ctypes.util, "find_library", lambda name: "libEGL.so.1")
    monkeypatch.setattr(shutil, "which", lambda name: "/usr/bin/xvfb-run")
    assert render_tip.attempts([], {"DISPLAY": ":0"}) == []
    assert render_tip.attempts([], {"VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}) == []
    assert render_tip.attempts([], {"RIDGE_RENDER_CHILD": "1"}) == []
    ways = render_tip.attempts(["--out", "x"], {})
    assert [w[0].split()[0] for w in ways] == ["EGL", "xvfb-run", "xvfb-run"]
    assert ways[0][1]["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkEGLRenderWindow"
    assert all(w[1]["RIDGE_RENDER_CHILD"] == "1" and w[2][-2:] == ["--out", "x"] for w in ways)
    assert ways[1][2][3] != ways[2][2][3]  # the second Xvfb try searches from another display
    # a server that resets when pyvista's probe of the display leaves refuses VTK's window a
    # moment later (Debian 13: 1 to 7 renders of 10 failed; render_tip.XVFB_SERVER_ARGS)
    assert all("-noreset" in w[2][w[2].index("-s") + 1].split() for w in ways[1:])
    forced = render_tip.attempts([], {"VTK_DEFAULT_OPENGL_WINDOW": "vtkXOpenGLRenderWindow"})
    assert [w[0].split()[0] for w in forced] == ["xvfb-run", "xvfb-run"]
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(SystemExit, match=r"^render: no DISPLAY, no EGL and no xvfb-run: install"):
        render_tip.attempts([], {})


def test_a_failing_way_leaves_the_next_and_all_failing_say_why(monkeypatch, tmp_path, capsys):
    """A child that fails (here: says 'no shaders', or dies by a signal) is followed by the next
    way; when none works, one line names what each said."""
    monkeypatch.setattr(render_tip, "ensure_run", lambda run: {})
    fail = [sys.executable, "-c", "import sys; sys.exit('Could not create shader object.')"]
    crash = [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"]
    ok = [sys.executable, "-c", "print('render: wrote it')"]
    monkeypatch.setattr(render_tip, "attempts", lambda argv: [("A", dict(os.environ), fail),
                                                              ("B", dict(os.environ), ok)])
    assert render_tip.main(["--run", str(tmp_path)]) == 0
    assert capsys.readouterr().out == "render: wrote it\n"
    monkeypatch.setattr(render_tip, "attempts", lambda argv: [("A", dict(os.environ), fail),
                                                              ("B", dict(os.environ), crash)])
    with pytest.raises(SystemExit) as err:
        render_tip.main(["--run", str(tmp_path)])
    assert str(err.value) == ("render: no off-screen renderer worked: A: exit 1: Could not create "
                              "shader object.; B: signal 11")


def test_a_cached_run_of_other_code_is_made_again(tmp_path):
    """make paper's run folders (--runs) are reused only when this commit made them: a run of
    older code (here: its summary says another commit) would put stale numbers in results/."""
    study = paper.Study(["fourier"], tmp_path / "runs", quiet=True)
    run = study.get("fourier", "static")
    summary = run.path / "summary.json"
    data = json.loads(summary.read_text())
    data["versions"]["ridge_git"] = "0" * 40
    summary.write_text(json.dumps(data))
    later = paper.Study(["fourier"], tmp_path / "runs", quiet=True)  # the next make paper
    later.get("fourier", "static")
    assert json.loads(summary.read_text())["versions"].get("ridge_git") != "0" * 40
    assert later.count["fourier"] == 1
    study.get("fourier", "static")  # the process that made a run uses it, made by any tree
    assert study.count["fourier"] == 1


@pytest.mark.fem
def test_the_committed_three_way_table_is_todays(tmp_path):
    """Recompute results/paper/agreement.json (every row of REPORT.md's three-way table and the
    exact solver's values behind it) at today's defaults; each within its stated tolerance."""
    committed = json.loads((ROOT / "results" / "paper" / "agreement.json").read_text())
    study = paper.Study(["fourier", "fem", "bem"], tmp_path / "runs", quiet=True)
    rows = {(r["case"], r["pair"], r["observable"]): r["max_rel"] for r in paper.agreement(study)}
    assert len(rows) == len(committed["rows"]) == 18
    for r in committed["rows"]:
        now = rows[(r["case"], r["pair"], r["observable"])]
        assert abs(now - r["max_rel"]) <= r["tolerance"], (r, now)
    exact = {(r["case"], r["observable"]): r for r in paper.exact_headline(study)}
    assert len(committed["exact"]) == len(exact) == 6
    for r in committed["exact"]:
        now = exact[(r["case"], r["observable"])]
        assert now["t"] == float(r["t"])  # a static row: "inf"
        assert abs(now["value"] - r["value"]) <= r["rtol"] * abs(r["value"]), (r, now)
    report = (ROOT / "results" / "REPORT.md").read_text()
    for r in committed["rows"]:  # REPORT.md shows the same numbers
        assert f"| {r['case']} | {r['pair']} | {r['observable']} | {r['max_rel']:.2e} |" in report


def test_the_committed_paper_results_are_no_older_than_their_script():
    """results/paper/agreement.json names the clean commit `make paper` ran at (as the studies'
    provenance does, tests/test_results.py): that commit is in this branch's history and no
    later commit changed scripts/paper.py. The value check above holds numbers to 1e-8, which
    stale panels can meet: results/paper went unregenerated from d5c043e to e390bba across
    three changes of the script (the runs it plans, 45 a solver then 41)."""
    import re
    import shutil

    commit = json.loads((ROOT / "results" / "paper" / "agreement.json").read_text())["commit"]
    assert re.fullmatch(r"[0-9a-f]{40}", commit), f"made by {commit!r}, not a clean commit"

    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)

    if shutil.which("git") is None or not (ROOT / ".git").exists() or \
            git("rev-parse", "HEAD").returncode != 0:
        return  # a copy without its history (an sdist, a chroot's copy): the format only
    assert git("merge-base", "--is-ancestor", commit, "HEAD").returncode == 0, \
        f"results/paper was made by {commit[:10]}, not in this branch's history"
    later = git("log", "--format=%h %s", f"{commit}..HEAD", "--", "scripts/paper.py").stdout
    assert not later.strip(), ("results/paper is older than scripts/paper.py; rerun `make "
                               f"paper` (changed since by: {later.splitlines()[0]})")


def test_the_figures_on_dask_workers_are_the_serial_ones(tmp_path):
    """``--workers 2``: the runs a figure needs are planned (stand-ins), computed on the cluster,
    then the figure drawn; its panels' data are those of the serial script, byte for byte."""
    import distributed  # noqa: F401  (bootstrap installs Debian's python3-distributed)

    for name, extra in (("serial", []), ("dask", ["--workers", "2"])):
        rc = paper.main(["--solvers", "fourier", "--figures", "4", "--quiet", "--out",
                         str(tmp_path / name), "--runs", str(tmp_path / f"runs-{name}"), *extra])
        assert rc == 0
    serial = sorted((tmp_path / "serial" / "paper").glob("*.csv"))
    assert len(serial) >= 2
    for csv in serial:
        assert (tmp_path / "dask" / "paper" / csv.name).read_bytes() == csv.read_bytes(), csv.name
