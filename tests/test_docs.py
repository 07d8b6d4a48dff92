"""Every code block of the documentation is executed, so the documentation cannot drift.

The pages: ``README.md``, every ``.md`` under ``docs/`` (the book's MyST pages too) and under
``examples/``. Every fenced block is one test, by its language:

- ``sh``/``bash``/``console``: run by ``bash -e -o pipefail`` in a fresh folder holding links to
  the repository's ``configs/``, ``examples/``, ``scripts/`` and ``.venv``, with the venv's
  ``bin`` first on ``PATH`` (so ``ridge`` is the project's); a command ending in a comment
  ``# exit N`` must exit ``N`` (the output the block states), any other must exit 0, and
  none may throw its exit away (``|| true``);
- ``python``: run by the venv's python in a fresh folder; it must exit 0;
- ``toml``: parsed and validated as what it is: a result folder's ``run.toml`` (it has the
  format's ``code`` key; ``ridge.verification.format``'s case reader, then the config loader) or a run config
  (``ridge.runner.config.parse_config``);
- ``text``: a display (a layout, a folder listing), not run. A block without a language fails:
  it must say which it is;
- ``{toctree}``, ``{eval-rst}``: the book's MyST directives (a table of contents; autodoc and
  the CLI reference in reStructuredText), not code: Sphinx reads them and ``make docs`` (``-W``)
  fails on a broken one. Any other directive (``{code-block} sh``, say) is unknown and fails,
  so code cannot hide from this harness behind one.

A block that cannot run in a test — it installs system packages, runs the whole suite, needs
conda or docker, takes minutes, or is a synopsis with placeholders — carries a visible marker on
the line right before its fence, ``<!-- not-run: REASON -->``; ``test_not_run_markers`` lists
them, checks each has a reason and belongs to a block, and keeps them few.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted({ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "examples").rglob("*.md")})
MARKER = re.compile(r"^<!--\s*not-run:(.*?)-->\s*$")
FENCE = re.compile(r"^(```+)\s*(\{[\w-]+\}|[\w+-]*)[^\n]*$")
SHELLS = {"sh", "bash", "console", "shell"}
#: MyST directives that hold no code (read by Sphinx, checked by ``make docs``)
DIRECTIVES = {"{toctree}", "{eval-rst}", "{include}"}
LANGUAGES = SHELLS | {"python", "toml", "text"} | DIRECTIVES
#: the most not-run blocks the pages may hold (keep them few; raise it only with a reason): the
#: README's install and make blocks, the two verify synopses (format, guide), the resume synopsis,
#: make paper, the convergence studies, the conda/docker recipes — and, since the book, the
#: verify tutorial's two-line CI snippet, which names the reader's own result folder — and the
#: README's pip install, which downloads FEniCSx (CI's `make test-pip` runs exactly it) — and
#: the studies page's three cluster recipes (long-lived scheduler servers, SLURM with
#: dask-jobqueue, an MPI allocation with dask-mpi; the local and --scheduler paths it documents
#: run in tests/test_executor.py)
MAX_NOT_RUN = 13
#: the folders a shell block sees, linked from the repository
LINKED = ("configs", "examples", "scripts", ".venv")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int           #: line of the opening fence, 1-based
    lang: str
    text: str
    not_run: str | None  #: the marker's reason, None when the block runs

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}:{self.lang or 'none'}"


def blocks(page: Path) -> tuple[list[Block], list[tuple[int, str]]]:
    """The fenced blocks of a page, and its markers (line, reason) that precede no fence."""
    lines = page.read_text().splitlines()
    out, dangling, i = [], [], 0
    while i < len(lines):
        m = MARKER.match(lines[i])
        if m and not (i + 1 < len(lines) and FENCE.match(lines[i + 1])):
            dangling.append((i + 1, m.group(1).strip()))
        f = FENCE.match(lines[i])
        if f:
            fence, lang = f.group(1), f.group(2).lower()
            j = i + 1
            while j < len(lines) and not lines[j].startswith(fence):
                j += 1
            marker = MARKER.match(lines[i - 1]) if i > 0 else None
            out.append(Block(page, i + 1, lang, "\n".join(lines[i + 1:j]) + "\n",
                             marker.group(1).strip() if marker else None))
            i = j
        i += 1
    return out, dangling


ALL = [b for page in PAGES for b in blocks(page)[0]]
RUN = [b for b in ALL if b.not_run is None and b.lang != "text" and b.lang not in DIRECTIVES]


def _folder(tmp_path: Path) -> Path:
    work = tmp_path / "work"
    work.mkdir()
    for name in LINKED:
        if (ROOT / name).exists():
            (work / name).symlink_to(ROOT / name)
        elif name == ".venv":  # an install elsewhere (the pip stage): the pages' .venv/bin/… are its
            (work / name).symlink_to(Path(sys.executable).parent.parent)
    return work


def _env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env["MPLBACKEND"] = "Agg"
    return env


EXIT = re.compile(r"#\s*exit\s+(\d+)\b")
#: a command whose exit is thrown away (``|| true``, ``|| :``): it would pass whatever happened
MASKED = re.compile(r"\|\|\s*(true|:)\s*(;|$)")


#: the start of a here-document: ``<<WORD``, ``<<'WORD'``, ``<<"WORD"``, ``<<-WORD``
HEREDOC = re.compile(r"(?<!<)<<(?!<)(-?)\s*(['\"]?)([A-Za-z_]\w*)\2")   # not <<<, not 1<<2


def shell_script(text: str) -> str:
    """The block as a bash script: each command checked against its stated ``# exit N``
    (default 0), continuation lines joined first. A here-document's lines, up to its
    terminator, are the input of the command that opens it: they are passed through as they
    are (a ``#`` there is data, a TOML comment say), and the check follows the terminator."""
    lines, joined, buf = text.splitlines(), [], ""
    i = 0
    while i < len(lines):
        line = lines[i]
        i += 1
        if line.rstrip().endswith("\\"):
            buf += line.rstrip()[:-1] + " "
            continue
        line, buf = buf + line, ""
        cmd = line.split(" #", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if not cmd:
            continue
        assert not MASKED.search(cmd), (f"{cmd!r} throws its exit away: state it with '# exit N'")
        m = EXIT.search(line)
        want, shown = (int(m.group(1)) if m else 0), cmd
        h = HEREDOC.search(cmd)
        if h:
            strip = (lambda s: s.lstrip("\t")) if h.group(1) else (lambda s: s)
            body = []
            while i < len(lines) and strip(lines[i]) != h.group(3):
                body.append(lines[i])
                i += 1
            assert i < len(lines), f"here-document {h.group(3)} without its terminator"
            cmd = "\n".join([cmd, *body, lines[i]])
            i += 1
        quoted = shown.replace("'", "'\\''")
        joined.append(f"{cmd}\nrc=$?; if [ $rc -ne {want} ]; then echo 'docs: expected exit {want}, "
                      f"got '$rc': {quoted}' >&2; exit 1; fi")
    return "\n".join(["set -o pipefail", *joined]) + "\n"


def check_toml(text: str, tmp_path: Path) -> None:
    from ridge.runner.config import parse_config

    raw = tomllib.loads(text)
    if "code" in raw:   # a result folder's run.toml (docs/format.md)
        from ridge.verification.format import _read_case, parseable
        (tmp_path / "run.toml").write_text(text)
        raw, _, _, declared = _read_case(tmp_path)
        raw = parseable(raw, declared)
    parse_config(raw)


@pytest.mark.parametrize("block", RUN, ids=[b.id for b in RUN])
def test_block_runs(block, tmp_path):
    if block.lang == "toml":
        check_toml(block.text, tmp_path)
        return
    assert block.lang in SHELLS | {"python"}, (
        f"{block.id}: a block without a known language ({block.lang or 'none'}); tag it "
        f"{', '.join(sorted(LANGUAGES))} — text for a display")
    work = _folder(tmp_path)
    if block.lang == "python":
        cmd = [sys.executable, "-c", block.text]
    else:
        cmd = ["bash", "-c", shell_script(block.text)]
    proc = subprocess.run(cmd, cwd=work, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, (f"{block.id} failed (exit {proc.returncode}):\n{block.text}\n"
                                  f"--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n{proc.stderr[-3000:]}")


def test_not_run_markers():
    """Each marker has a reason and stands right before a block; they are few; every block has
    a language."""
    listed = [(b.id, b.not_run) for b in ALL if b.not_run is not None]
    print("\n".join(f"not run: {i}: {r}" for i, r in listed))
    assert all(r for _, r in listed), [i for i, r in listed if not r]
    for page in PAGES:
        _, dangling = blocks(page)
        assert not dangling, f"{page}: markers before no block at lines {dangling}"
    assert len(listed) <= MAX_NOT_RUN, listed
    untagged = [b.id for b in ALL if b.lang not in LANGUAGES]
    assert not untagged, f"blocks without a known language (tag them, text for a display): {untagged}"


def test_the_harness_finds_and_checks_blocks(tmp_path):
    """The extraction and the stated-exit rule themselves (so a page the harness misread cannot
    pass): a marked block, an unmarked one, a dangling marker, and a wrong stated exit."""
    page = tmp_path / "page.md"
    page.write_text("x\n<!-- not-run: needs a GPU -->\n```sh\nfalse\n```\n\n```python\nprint(1)\n```\n"
                    "<!-- not-run: nothing after -->\n")
    found, dangling = blocks(page)
    assert [(b.line, b.lang, b.not_run) for b in found] == [(3, "sh", "needs a GPU"), (7, "python", None)]
    assert dangling == [(10, "nothing after")]
    page.write_text("```{toctree}\n:maxdepth: 1\n\nfirst_run\n```\n\n```{code-block} sh\nfalse\n```\n")
    found, _ = blocks(page)
    assert [(b.line, b.lang) for b in found] == [(1, "{toctree}"), (7, "{code-block}")]
    assert found[0].lang in DIRECTIVES and found[1].lang not in LANGUAGES   # the second fails
    run = lambda text: subprocess.run(["bash", "-c", shell_script(text)], capture_output=True,
                                      text=True, cwd=tmp_path).returncode
    assert run("true\nfalse   # exit 1\n") == 0
    assert run("false\n") == 1 and run("true   # exit 1\n") == 1
    assert run("echo a \\\n  b | grep -q 'a b'\n") == 0
    # a here-document is data up to its terminator: its '#' lines and '# exit' text are not
    # commands (the convergence tutorial writes a TOML study file so)
    heredoc = "cat > f.toml <<'EOF'\n# a comment\nx = 1   # exit 3\nEOF\ntest -s f.toml\n"
    assert run(heredoc) == 0 and (tmp_path / "f.toml").read_text() == "# a comment\nx = 1   # exit 3\n"
    assert run("cat <<EOF\nfalse\nEOF\nfalse   # exit 1\n") == 0
    # a thrown-away exit is refused (the moving-line tutorial's compare, '|| true', hid a missing
    # run folder: exit 2), whatever the command did
    for masked in ("true || true\n", "ridge compare a b --quiet || :   # report\n"):
        with pytest.raises(AssertionError, match="throws its exit away"):
            shell_script(masked)


def test_every_example_is_run_by_the_tests():
    """examples/ promises each file is run by the test suite: every script and notebook there is
    named by tests/test_examples.py (which runs them) — a new example without a test fails."""
    ex = ROOT / "examples"
    files = sorted(p.name for p in ex.iterdir() if p.suffix in (".py", ".ipynb"))
    source = (ROOT / "tests" / "test_examples.py").read_text()
    assert files and [f for f in files if f not in source] == []


def test_readme_gets_git_make_and_the_code_before_its_first_make():
    """A minimal Debian has neither git nor make: the README installs both and clones the code
    in a block before the first block that runs ``make``."""
    readme = [b for b in blocks(ROOT / "README.md")[0] if b.lang in SHELLS]
    first_make = next(i for i, b in enumerate(readme) if re.search(r"^make ", b.text, re.M))
    before = "".join(b.text for b in readme[:first_make])
    assert re.search(r"apt-get update && apt-get install -y git make", before)
    assert re.search(r"^git clone \S+ ridge && cd ridge$", before, re.M)


#: a document the repository does not hold (the team's specification), spelled in two halves so
#: this file does not name it
ABSENT_DOCUMENT = "FORMUL" + "ATION"


#: what is not the project's own text: the venv, caches, built pages, the git store
NOT_SOURCE = {".git", ".venv", ".cache", "_build", "__pycache__", ".pytest_cache", "out"}
TEXT = {".py", ".md", ".toml", ".json", ".txt", ".rst", ".ipynb", ".cfg", ".sh", ".csv"}


def _text_files():
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if path.is_file() and path.suffix in TEXT and not NOT_SOURCE & set(rel.parts):
            yield str(rel), path


def test_no_reference_to_a_document_the_repository_lacks():
    """The theory the code cites is the book's (docs/theory/): no file the repository tracks
    names the team's specification, which a user who clones it cannot read."""
    assert sum(1 for _ in _text_files()) > 200
    hits = [f"{name}:{i}" for name, path in _text_files()
            for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
            if ABSENT_DOCUMENT in line]
    assert not hits, f"cite docs/theory/ instead: {hits}"


def test_the_book_speaks_of_physics_not_of_the_team():
    """The book, the README, the published results' pages and the configs are for users: no
    "issue N" (the team's tracker, which they cannot see); a page cites the theory, a test or a
    bench instead."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")),
             *sorted((ROOT / "results").rglob("*.md")), *sorted((ROOT / "configs").glob("*.toml")),
             *sorted(p for p in (ROOT / "examples").iterdir() if p.is_file())]
    pages = [p for p in pages if "_build" not in p.parts]
    assert len(pages) > 20
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in pages
            for i, line in enumerate(p.read_text().splitlines(), 1)
            if re.search(r"\b[Ii]ssues? \d+", line)]
    assert not hits, hits


def test_every_theory_page_says_what_verifies_it():
    """Each theory page ends in a section naming the tests and benches that check it."""
    pages = [p for p in sorted((ROOT / "docs" / "theory").glob("*.md")) if p.name != "index.md"]
    assert len(pages) >= 15
    missing = [p.name for p in pages
               if not re.search(r"^## .*verif.*$", p.read_text(), re.M | re.I)
               or not re.search(r"tests/test_\w+\.py", p.read_text())]
    assert not missing, missing
