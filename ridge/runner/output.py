"""Run outputs, written once, by rank 0, atomically.

- ``history.csv``: one row per time; streamed to ``history.csv.part`` and flushed each row, so a
  killed run keeps every finished step; renamed to ``history.csv`` when the run ends (also when
  it fails: the rows written are valid).
- ``profiles.csv``: ``t, x, ux, uy, slope`` at the snapshot times, streamed the same way.
- ``summary.json``: written whole to ``summary.json.part`` and renamed last (the commit of a run:
  :func:`ridge.runner.rundir.finish`).

Floats are written with ``repr`` (shortest round-trip), so CSVs are bit-reproducible.
"""

from __future__ import annotations

import errno
import hashlib
import importlib.metadata
import json
import math
import os
import platform
import shutil
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ridge.runner import mpi

__all__ = ["atomic_write_text", "write_rows_csv", "write_json", "write_study_json", "provenance", "save_figure", "CsvStream", "software_versions",
           "ridge_version", "git_commit", "fmt", "csv_line", "disk_full", "check_report_folder",
           "report_folder"]


def fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        # repr of the Python float: under numpy 2, repr(np.float64(x)) is "np.float64(x)"
        return repr(float(v)) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    return str(v)


def csv_line(values) -> str:
    """One CSV record (no line end): each value as :func:`fmt` writes it, quoted where it holds
    a comma, a double quote or a line break (RFC 4180; Python's ``csv.reader`` and pandas read
    it back). A label such as ``G=1,m=1e-2`` written bare shifted every column after it:
    ``tests/test_results.py`` reads every committed CSV for that."""
    fields = []
    for v in values:
        text = fmt(v)
        if not isinstance(v, (int, float)) and any(c in text for c in ',"\r\n'):
            text = '"' + text.replace('"', '""') + '"'  # a number never needs it
        fields.append(text)
    return ",".join(fields)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    if not mpi.is_root():
        return
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give it the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_rows_csv(path: Path, rows: list[dict], float_format: str = "{:.10g}") -> None:
    """A study's table (one dict per row, the first row's keys the columns) written atomically,
    floats in ``float_format`` (the study scripts' CSVs)."""
    import csv
    import io

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (float_format.format(v) if isinstance(v, float) else v)
                         for k, v in row.items()})
    atomic_write_text(path, buf.getvalue())


def disk_full(exc: BaseException) -> bool:
    """Is ``exc`` a full disk (or a full quota)?"""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def check_report_folder(out: Path, option: str = "--out") -> Path:
    """``out`` may hold a report: a folder, or nothing yet; anything else is a one-line
    :class:`~ridge.problem.schema.ConfigError` (checked before the work, so nothing is computed for
    nothing)."""
    from ridge.problem.schema import ConfigError

    out = Path(out)
    if (out.exists() or out.is_symlink()) and not out.is_dir():
        raise ConfigError(f"{option} {out}: exists and is not a folder; name a folder (new, or "
                          "one to add the report to)")
    return out


@contextmanager
def report_folder(out: Path, option: str = "--out") -> Iterator[Path]:
    """A temporary folder beside ``out`` to write a report's files into, moved into ``out``
    only once every one is written: nothing partial. A new ``out`` is the temporary folder
    renamed; an existing one gets each file renamed over its namesake (renames within one file
    system: they need no space). On any failure (a full disk) the temporary folder, and any
    parent folder made for it, is removed and ``out`` is as it was."""
    from ridge.problem.schema import ConfigError

    out = check_report_folder(out, option)
    made = [p for p in (out.absolute().parent, *out.absolute().parent.parents) if not p.exists()]
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    except OSError as exc:   # a folder not ours to write in: bad input (a full disk: not)
        _remove_empty(made)
        if disk_full(exc):
            raise
        raise ConfigError(f"{option} {out}: cannot write there: {exc.strerror}") from None
    try:
        yield tmp
        if out.is_dir():
            for f in sorted(tmp.iterdir()):
                os.replace(f, out / f.name)
            tmp.rmdir()
        else:
            os.rename(tmp, out)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(out, 0o777 & ~umask)   # mkdtemp makes 0700; give it the usual permissions
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders a failed write made, the deepest first, while they are empty."""
    for p in folders:
        try:
            p.rmdir()
        except OSError:
            break


def save_figure(fig, path: Path, dpi: int = 110) -> None:
    """``fig.savefig`` through a temporary name and a rename (rank 0 only)."""
    if not mpi.is_root():
        return
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=dpi)
    os.replace(tmp, path)


def _jsonable(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _jsonable(obj.item())
    return obj


def write_json(path: Path, obj) -> None:
    atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")


def provenance() -> dict:
    """Where a study's numbers came from, for the JSON a script writes into ``results/``: the
    command as run (from the checkout's top), when it finished, the commit (:func:`git_commit`,
    ``+dirty`` when uncommitted changes took part) and the software versions, and how loaded
    the machine was (its core count and 1-minute load average when the file is written:
    timings from a loaded machine are slower than the code). ``tests/test_results.py`` reads it
    to tell results of today's code from stale ones."""
    import datetime
    import sys

    root = Path(__file__).resolve().parents[2]
    argv = list(sys.argv)
    try:
        argv[0] = str(Path(argv[0]).resolve().relative_to(root))
    except (ValueError, IndexError):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    commit = git_commit(outputs_clean=True)
    versions = software_versions()
    if "ridge_git" in versions:  # one answer: results/ written by the study is not code
        versions["ridge_git"] = commit
    return {"command": " ".join(argv),
            "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "ridge_git": commit, "versions": versions,
            "machine": {"cpus": os.cpu_count(), "load_1min": load}}


def write_study_json(path: Path, obj: dict) -> None:
    """:func:`write_json` of a study's results with their :func:`provenance` (key ``provenance``)."""
    write_json(path, {**obj, "provenance": provenance()})


class CsvStream:
    """A CSV written row by row to ``<path>.part`` (flushed), renamed to ``path`` by :meth:`close`.

    :meth:`digest` is the number of rows and the sha256 of every byte written so far (a
    checkpoint stores it). ``resume=(rows, sha256)`` reopens an existing ``.part`` for
    appending, keeping its header and first ``rows`` rows, which must hash to ``sha256``
    (anything else is a :class:`~ridge.problem.schema.ConfigError`: the file is not the one the
    checkpoint saw).
    """

    def __init__(self, path: Path, columns: list[str], resume: tuple[int, str] | None = None):
        self.path, self.columns = Path(path), list(columns)
        self.part = self.path.with_name(self.path.name + ".part")
        self._fh = None
        self.rows = 0
        self._sha = hashlib.sha256()
        if not mpi.is_root():
            return
        if resume is not None:
            kept = self._verified(*resume)
            self._rewrite(kept)
            self._sha.update(kept.encode())
            self.rows = resume[0]
            self._fh = open(self.part, "a")
        else:
            self._fh = open(self.part, "w")
            self._emit(csv_line(self.columns) + "\n")

    def _verified(self, rows: int, sha256: str) -> str:
        from ridge.problem.schema import ConfigError

        try:
            lines = self.part.read_text().split("\n")
        except (OSError, UnicodeDecodeError):
            raise ConfigError(f"--resume: {self.part} is missing or unreadable; rerun with "
                              "--force") from None
        kept = "\n".join(lines[: rows + 1]) + "\n"
        if (len(lines) < rows + 2 or lines[0] != csv_line(self.columns)
                or hashlib.sha256(kept.encode()).hexdigest() != sha256):
            raise ConfigError(f"--resume: {self.part} does not match its checkpoint (its first "
                              f"{rows} rows changed); rerun with --force")
        return kept

    def _emit(self, text: str) -> None:
        self._fh.write(text)
        self._fh.flush()
        self._sha.update(text.encode())

    def _rewrite(self, text: str) -> None:
        tmp = self.part.with_name(self.part.name + ".tmp")
        try:
            tmp.write_text(text)
            os.replace(tmp, self.part)
        except BaseException:
            if tmp.exists():
                tmp.unlink()
            raise

    def digest(self) -> dict:
        return {"rows": self.rows, "sha256": self._sha.hexdigest()}

    def write(self, row: dict) -> None:
        if self._fh is not None:
            self.rows += 1
            self._emit(csv_line(row[c] for c in self.columns) + "\n")

    def write_many(self, rows) -> None:
        if self._fh is not None:
            lines = [csv_line(row[c] for c in self.columns) + "\n" for row in rows]
            self.rows += len(lines)
            self._emit("".join(lines))

    def close(self) -> None:
        """Finish: rename the ``.part`` to the final name."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
            os.replace(self.part, self.path)

    def abandon(self) -> None:
        """Stop without finishing: the ``.part`` stays for ``--resume`` (a close that fails —
        the disk is full — loses only the unflushed tail, which no checkpoint covers)."""
        if self._fh is not None:
            fh, self._fh = self._fh, None
            try:
                fh.close()
            except OSError:
                pass


#: the distributions whose versions a summary records (``dolfinx-solver-real``: PyPI's FEniCSx
#: wheel, which carries dolfinx and petsc4py inside it)
VERSIONED = ("numpy", "scipy", "fenics-dolfinx", "dolfinx-solver-real", "fenics-ufl", "petsc4py",
             "mpi4py", "gmsh", "meshio", "matplotlib", "pyvista")


def software_versions() -> dict[str, str]:
    """Versions of Python, the numerical stack and ridge (:func:`ridge_version`); ``ridge_git``
    is the commit when the code runs from a git checkout (absent otherwise)."""
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    out["ridge"] = ridge_version()
    commit = git_commit()
    if commit != "unknown":
        out["ridge_git"] = commit
    return out


def ridge_version() -> str:
    """The release: the installed distribution's metadata (``ridge-toolkit``, whose version
    pyproject.toml takes from ``ridge.__version__``), else ``ridge.__version__`` itself (a source
    tree that was never installed). Known without git: an unpacked release, a chroot."""
    try:
        return importlib.metadata.version("ridge-toolkit")
    except importlib.metadata.PackageNotFoundError:
        from ridge import __version__
        return __version__


def cache_dir(kind: str) -> Path:
    """Where ridge keeps what it can rebuild (``kind``: ``"meshes"``, ``"converge"``):
    ``$RIDGE_CACHE_DIR/kind``, else ``$XDG_CACHE_HOME/ridge/kind``, else ``~/.cache/ridge/kind``
    — never inside the installed package (site-packages may be read-only, and is shared)."""
    base = os.environ.get("RIDGE_CACHE_DIR")
    if not base:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ridge"
    return Path(base) / kind


def git_commit(outputs_clean: bool = False) -> str:
    """The project's commit, with ``+dirty`` when the work tree has uncommitted changes
    (``outputs_clean``: changes outside ``results/`` only, the studies' own outputs, which a
    study script changes as it runs); ``"unknown"`` without git or when the package is not the
    top of a checkout (a copy inside another repository must not report that repository's
    commit)."""
    root = Path(__file__).resolve().parents[2]
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"],
                             capture_output=True, text=True, timeout=5, check=True).stdout.strip()
        if Path(top).resolve() != root:
            return "unknown"
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=True).stdout.strip()
        spec = ["--", ".", ":(exclude)results"] if outputs_clean else []
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no",
                                *spec], capture_output=True, text=True, timeout=5).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
