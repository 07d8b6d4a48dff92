"""A run folder's life: the lock, what ``--force`` clears, the checkpoint's fingerprint and the
finish — so that two runs, or a run and an old one, can never mix in one folder.

Rules (docs/guide/runs.md):

- **Lock.** A run holds ``fcntl.flock`` on ``DIR/.ridge.lock`` from before it looks at the folder
  until it has finished (under MPI rank 0 takes it and broadcasts the outcome). A second run
  into the folder — with or without ``--force`` or ``--resume`` — refuses in one line. The lock
  file is removed by the run that holds it; one left by a killed run is not content, and a lock
  taken on a file that has since been unlinked is retried (the inode check below).
- **--force** removes the files ridge writes into a run folder (:data:`RUN_FILES`, the
  ``fields/`` folder of ParaView files, the temporaries, the points of a sweep) and nothing
  else: a folder holding any other file is refused, naming it, and left as it is.
- **Fingerprint.** A checkpoint records the sha256 of the effective config, of the mesh (the
  solver's ``info['mesh']['sha256']``, when it has one) and of the code (every ``.py`` file of
  the packages), plus the number of rows and the sha256 of the bytes of ``history.csv.part``
  and ``profiles.csv.part`` it covers. ``--resume`` refuses a checkpoint that differs in any.
- **Finish** (:func:`finish`): ``summary.json.part`` (complete, with the sha256 of the final
  CSVs), then ``profiles.csv.part`` → ``profiles.csv``, ``history.csv.part`` → ``history.csv``,
  ``summary.json.part`` → ``summary.json`` (the commit), then the checkpoint goes. Before the
  summary is committed ``--resume`` completes the renames (after checking every file against the
  hashes the summary records); after it the folder is a finished run that ``compare`` reads.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
from pathlib import Path

from ridge.runner import mpi
from ridge.problem.schema import ConfigError

__all__ = ["LOCK", "RUN_FILES", "FINISH_STAGES", "InjectedKill", "locked", "clear", "foreign",
           "is_empty", "code_fingerprint", "fingerprint", "sha256_text", "finish",
           "complete_finish"]

LOCK = ".ridge.lock"
#: the files ridge writes at the top of a run folder (sweep.csv, study.json, failures.json,
#: retries.json: a sweep's table, what it was started with, its points that did not end ok and
#: those run more than once)
RUN_FILES = ("run.json", "summary.json", "summary.json.part", "history.csv", "history.csv.part",
             "profiles.csv", "profiles.csv.part", "checkpoint.npz", "sweep.csv", "sweep.csv.part",
             "study.json", "failures.json", "retries.json",
             LOCK)
#: temporaries of ridge's atomic writes: ``.NAME.XXXX.tmp``, ``.checkpoint.npz.tmp.npz``,
#: ``NAME.part.tmp``
_TEMP = re.compile(r"^(\..+\.tmp(\..+)?|.+\.part\.tmp)$")
#: dolfinx VTKFile output: NAME.pvd, NAME000003.pvtu, NAME_p0_000003.vtu (NAME may end _r<step>:
#: a resumed run's collection, fem/pvd.py)
_FIELD = re.compile(r"^[A-Za-z_]+(_r\d+)?(\.pvd|\d{6}\.pvtu|_p\d+_\d{6}\.vtu)$")
#: VTX (ADIOS2) output where dolfinx has it: a folder NAME.bp
_BP = re.compile(r"^[A-Za-z_]+(_r\d+)?\.bp$")
#: the folder of one sweep point: key=value[,key=value...]
_POINT = re.compile(r"^[A-Za-z0-9_]+=[^,/]+(,[A-Za-z0-9_]+=[^,/]+)*$")
FINISH_STAGES = ("start", "summary.json.part", "profiles.csv", "history.csv", "summary.json")


class InjectedKill(BaseException):
    """``RIDGE_INJECT_FINISH=<stage>``: stop dead after that stage of the finish (tests)."""


# --- the lock ---------------------------------------------------------------------------------

def _take(out: Path, flag: str = "--out") -> tuple[int | None, str | None, Path | None]:
    """Rank 0: make the folder if needed and hold its lock: ``(fd, error, created)``, with
    ``created`` the highest folder this call made (None: ``out`` existed)."""
    missing = [p for p in (out, *out.absolute().parents) if not p.exists()]
    created = missing[-1] if missing else None
    if out.exists() and not out.is_dir():
        return None, f"{flag} {out}: exists and is not a folder", None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        probe = next((a for a in out.absolute().parents if a.exists()), Path("/"))
        return None, f"{flag} {out}: {probe} is not a writable folder ({exc.strerror})", None
    path = out / LOCK
    for _ in range(10):  # the holder may unlink the file between our open and our flock
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            return None, f"{flag} {out}: {out} is not a writable folder ({exc.strerror})", created
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None, (f"{flag} {out}: another ridge run is writing into it (it holds {path}); "
                          "wait for it or choose another folder"), created
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd, None, created
        os.close(fd)
    return None, f"{flag} {out}: cannot take the lock {path}", created


@contextlib.contextmanager
def locked(out: Path, flag: str = "--out"):
    """Hold ``out``'s lock for the ``with`` body (rank 0 takes it, every rank learns the outcome);
    a refusal names ``out`` as the option ``flag`` (the command's name for the folder).

    A :class:`ConfigError` in the body (bad input: nothing was written) removes the folder again
    when this call created it and nothing else is in it."""
    out = Path(out)
    fd, err, created = _take(out, flag) if mpi.is_root() else (None, None, None)
    if mpi.size() > 1:
        err = mpi.comm().bcast(err, root=0)
    if err is not None:
        if created is not None and mpi.is_root():
            _remove_if_only_lock(out, created)
        raise ConfigError(err)
    try:
        yield
    except ConfigError:
        if created is not None and mpi.is_root():
            _remove_if_only_lock(out, created, fd)
            fd = None
        raise
    finally:
        if fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(out / LOCK)  # while held: see the inode check in _take
            os.close(fd)


def _remove_if_only_lock(out: Path, created: Path, fd: int | None = None) -> None:
    """Undo :func:`_take`: the lock file (only when this call holds it: ``fd``) and the folders
    it made, as long as they are empty. A call that lost the race for the lock must not unlink
    the winner's lock file: it did, and then removed the winner's new, still empty folder under
    it (the winner's ``--force`` clear failed on a missing folder, exit 1; seen three times in
    ``test_two_processes_started_at_once_one_refuses``)."""
    if fd is not None:
        with contextlib.suppress(OSError):
            os.unlink(out / LOCK)
        os.close(fd)
    for p in (out.absolute(), *out.absolute().parents):
        try:
            p.rmdir()  # only if empty
        except OSError:
            return
        if p == created.absolute():
            return


# --- what --force clears ----------------------------------------------------------------------

def foreign(out: Path, top: bool = True) -> Path | None:
    """The first entry of ``out`` that ridge did not write (None: all of them are ridge's)."""
    for p in sorted(out.iterdir()):
        if p.is_file() and not p.is_symlink() and (p.name in RUN_FILES or _TEMP.match(p.name)):
            continue
        if p.is_dir() and not p.is_symlink() and p.name == "fields":
            bad = next((q for q in sorted(p.iterdir())
                        if not ((q.is_file() and (_FIELD.match(q.name) or _TEMP.match(q.name)))
                                or (q.is_dir() and _BP.match(q.name)))), None)
            if bad is None:
                continue
            return bad
        if top and p.is_dir() and not p.is_symlink() and _POINT.match(p.name):
            bad = foreign(p, top=False)
            if bad is None:
                continue
            return bad
        return p
    return None


def is_empty(out: Path) -> bool:
    """No entries but a stale lock file."""
    return all(p.name == LOCK for p in out.iterdir())


def clear(out: Path) -> None:
    """``--force``: remove ridge's run files from ``out``; refuse if anything else is there."""
    if not mpi.is_root():
        return
    bad = foreign(out)
    if bad is not None:
        raise ConfigError(f"--out {out}: --force removes only ridge's run files, and {bad} is not "
                          "one; move it away or choose another folder")
    for p in out.iterdir():
        if p.name == LOCK:
            continue
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()


# --- fingerprints -----------------------------------------------------------------------------

_PACKAGES = ("ridge", "ridge.exact", "ridge.fem", "ridge.meshes", "ridge.bem")
_CODE: str | None = None


def code_fingerprint() -> str:
    """sha256 over the path (within its package) and bytes of every ``.py`` file of the
    project's packages, wherever they are installed (a source checkout or site-packages)."""
    global _CODE
    if _CODE is None:
        import importlib.util

        h = hashlib.sha256()
        for pkg in _PACKAGES:
            spec = importlib.util.find_spec(pkg)
            if spec is None:  # a copy without that solver (it cannot have run): hashed as absent
                h.update(f"{pkg}: absent".encode() + b"\0")
                continue
            folder = Path(spec.submodule_search_locations[0])
            for f in sorted(folder.rglob("*.py")):
                if pkg == "ridge" and f.relative_to(folder).parts[0] in ("exact", "fem", "meshes", "bem"):
                    continue   # an installed ridge holds the solvers' folders: hashed as their own
                h.update(f"{pkg}/{f.relative_to(folder)}".encode() + b"\0" + f.read_bytes() + b"\0")
        _CODE = h.hexdigest()
    return _CODE


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def fingerprint(config, solver_info: dict) -> dict[str, str]:
    """What a checkpoint belongs to: the config, the mesh and the code (sha256 each)."""
    mesh = (solver_info.get("mesh") or {}).get("sha256") if isinstance(solver_info, dict) else None
    return {"config": sha256_text(json.dumps(config.as_dict(), sort_keys=True)),
            "mesh": str(mesh or "none"), "code": code_fingerprint()}


# --- the finish -------------------------------------------------------------------------------

def _stage(name: str) -> None:
    if os.environ.get("RIDGE_INJECT_FINISH") == name:
        raise InjectedKill(f"killed after the finish stage {name!r}")


def finish(out: Path, summary: dict, streams, checkpoint: Path) -> None:
    """Commit a run: every intermediate state is one :func:`complete_finish` recognises."""
    from ridge.runner.output import write_json

    out = Path(out)
    _stage("start")
    summary = dict(summary)
    summary["files"] = {s.path.name: s.digest() for s in streams}
    write_json(out / "summary.json.part", summary)
    _stage("summary.json.part")
    for s in streams:
        s.close()
        _stage(s.path.name)
    if mpi.is_root():
        os.replace(out / "summary.json.part", out / "summary.json")
    _stage("summary.json")
    if mpi.size() > 1:
        mpi.comm().barrier()  # every rank has read the checkpoint before it goes
    if mpi.is_root() and checkpoint.exists():
        checkpoint.unlink()


def complete_finish(out: Path, config) -> dict:
    """``--resume`` of a run killed during its finish: check and complete the renames."""
    part = out / "summary.json.part"
    try:
        summary = json.loads(part.read_text())
        files = summary["files"]
        assert isinstance(files, dict)
    except (OSError, ValueError, KeyError, AssertionError, UnicodeDecodeError):
        raise ConfigError(f"--resume: {part} is corrupt; rerun with --force") from None
    if sha256_text(json.dumps(summary.get("config"), sort_keys=True)) != \
            sha256_text(json.dumps(json.loads(json.dumps(config.as_dict())), sort_keys=True)):
        raise ConfigError(f"--resume: {part} belongs to another config; rerun with --force")
    if (summary.get("fingerprint") or {}).get("code") != code_fingerprint():
        raise ConfigError(f"--resume: {part} belongs to another code version; rerun with --force")
    for name, want in files.items():
        final, tmp = out / name, out / f"{name}.part"
        src = tmp if tmp.exists() else final
        try:
            text = src.read_text()
        except (OSError, UnicodeDecodeError):
            raise ConfigError(f"--resume: {src} is missing or unreadable; rerun with --force") from None
        if sha256_text(text) != want.get("sha256"):
            raise ConfigError(f"--resume: {src} does not match {part} (sha256); rerun with --force")
    if mpi.is_root():
        for name in files:
            if (out / f"{name}.part").exists():
                os.replace(out / f"{name}.part", out / name)
        os.replace(part, out / "summary.json")
        ckpt = out / "checkpoint.npz"
        if ckpt.exists():
            ckpt.unlink()
    return summary
