"""The graded gmsh mesh of the layer ``(−L/2, L/2) × (−1, 0)``, cached as ``.msh``.

Geometry: the rectangle with an extra corner point at the contact point ``(0, 0)`` on the top
line, so a mesh node sits exactly there and the top is two lines meeting at it. Physical groups
(looked up by name by the solver): ``top`` (``y = 0``), ``base`` (``y = −1``), ``ends``
(``x = ±L/2``), ``layer`` (the surface).

Element size: :meth:`MeshOptions.size` — ``min(h_min + rate·d, h_max)`` with ``d`` the distance
to ``(0, 0)`` (faster growth ``tip_rate`` inside ``tip_radius``),
imposed through a gmsh size callback (no size from points, curvature or boundary extension), so
it is honoured the same way along the top line and in the bulk. ``Geometry.Tolerance`` is set
far below ``h_min`` so that ``h_min`` down to ``1e−9`` works.

A layered strip (``[mesh] top_h > 0``, a drained poroelastic top, docs/theory/poroelastic.md):
the top over ``|x| ≤ top_extent`` gets two more corner points at ``±top_extent`` and its lines
there are extruded into structured layers (:meth:`MeshOptions.top_layers`: the first ``top_h``
thick, growing geometrically to ``top_depth``), so the boundary layer ``√(D t)`` is resolved
across its thickness from the first step on, while the columns keep the top's own widths
(:meth:`MeshOptions.top_size`: graded from the tip, widening with ``|x|``) — an isotropic mesh
that thin along 20 H of top would need ~10⁶ cells.

gmsh runs on rank 0 only; the file is cached in ``CACHE_DIR/<hash of the parameters>.msh``
(and exported with meshio to ``.xdmf`` for ParaView); the other ranks wait at a barrier and
receive their part of the mesh from dolfinx's distributor.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import io
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ridge.problem.schema import ConfigError, number
from ridge.runner.output import cache_dir

from .options import MeshOptions

__all__ = ["CACHE_DIR", "GROUPS", "cache_path", "build_msh", "load_mesh", "mesh_quality"]

#: the mesh cache (:func:`ridge.runner.output.cache_dir`: ``$RIDGE_CACHE_DIR/meshes``, else the
#: user's cache folder)
CACHE_DIR = cache_dir("meshes")
BUILDER_VERSION = 1
#: physical group name -> tag written to the .msh
GROUPS = {"top": 1, "base": 2, "ends": 3, "axis": 4, "layer": 10}
ALGORITHMS = {"meshadapt": 1, "delaunay": 5, "frontal": 6}
#: optional modules the mesh code imports -> (Debian package providing it, what needs it)
OPTIONAL = {"h5py": ("python3-h5py", "[mesh] export_xdmf = true (meshio's XDMF writer)")}


def require(module: str) -> None:
    """Fail loudly, in one line, when an optional module the run will use is missing (a fresh
    machine without Debian's *recommended* packages): name it and the package that provides it."""
    try:
        importlib.import_module(module)
    except ImportError:
        package, user = OPTIONAL[module]
        raise ConfigError(f"{user} needs the Python module {module}, which is missing: install "
                          f"the Debian package {package} (scripts/bootstrap.sh does), or set "
                          f"[mesh] export_xdmf = false") from None


def initialize_gmsh(gmsh, **kwargs) -> None:
    """``gmsh.initialize`` that keeps the process's SIGTERM and SIGINT handlers: the gmsh library
    installs its own C-level handlers (SIGTERM then killed the run with rc 143, no message, no
    clean stop) and, when ``interruptible``, sets SIGINT to the default. Re-installing the Python
    handlers afterwards gives the FEM the clean path of the other solvers (``ridge.cli``)."""
    import signal
    import threading

    saved = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    gmsh.initialize(interruptible=False, **kwargs)
    if threading.current_thread() is not threading.main_thread():
        return  # Python handlers can only be set from the main thread
    for sig, handler in saved.items():
        if handler is not None:  # None: installed outside Python, cannot be restored
            signal.signal(sig, handler)


def _centres(centres) -> tuple[float, ...]:
    """The contact points on the top, sorted, ``0`` always among them (the paper's point)."""
    return tuple(sorted({0.0, *(float(c) + 0.0 for c in centres)}))


def cache_path(options: MeshOptions, L: float, directory: Path | None = None,
               centres=(0.0,), axis: bool = False) -> Path:
    import gmsh

    key = {**options.key(L), "builder": BUILDER_VERSION, "gmsh": gmsh.__version__}
    if _centres(centres) != (0.0,):  # a drop's lines (the paper's meshes keep their key)
        key["centres"] = list(_centres(centres))
    if axis:  # the axisymmetric half (0, L/2): its own file
        key["axis"] = True
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    return Path(directory or CACHE_DIR) / f"layer-{digest}.msh"


def _layered_strip(gmsh, l_tops: list[int], X: float, depths: np.ndarray):
    """Extrude the top's lines over ``|x| ≤ X`` down to ``−depths[-1]`` in one structured layer
    per entry of ``depths`` (gmsh's ``extrude`` with ``numElements``/``heights``: each column
    of the strip is the top's own element there, split in two triangles per layer). Returns
    ``(rim, strips)``: the curve loop of the rest of the top boundary, right to left (the top
    beyond ``X``, down the strip's right side, along its bottom, up its left side, the top
    beyond ``−X``), and the strip's surfaces."""
    geo = gmsh.model.geo
    bottom = -float(depths[-1])
    geo.synchronize()

    def ends(t):   # the coordinates of a line's two end points, in its direction
        return [gmsh.model.getValue(0, abs(q[1]), [])
                for q in gmsh.model.getBoundary([(1, t)], combined=False)]

    def at(t, x, y):   # the line t oriented to start at (x, y)
        return t if np.allclose(ends(t)[0][:2], (x, y), atol=1e-12) else -t

    xs = {t: (ends(t)[0][0], ends(t)[1][0]) for t in l_tops}   # right to left
    inside = [t for t in l_tops if max(map(abs, xs[t])) <= X + 1e-12]
    out = geo.extrude([(1, t) for t in inside], 0.0, bottom, 0.0,
                      numElements=[1] * len(depths), heights=[float(y / depths[-1]) for y in depths])
    geo.synchronize()
    pieces = [out[4 * k:4 * k + 4] for k in range(len(inside))]   # copy, surface, two sides
    sides = {abs(t) for piece in pieces for _, t in piece[2:]}
    side = {sx: next(t for t in sides if any(np.allclose(e[:2], (sx, 0.0), atol=1e-12) for e in ends(t)))
            for sx in (X, -X)}
    rim = [t for t in l_tops if xs[t][0] >= X - 1e-12 and t not in inside]
    rim.append(at(side[X], X, 0.0))
    rim += [at(abs(piece[0][1]), xs[t][0], bottom) for piece, t in zip(pieces, inside)]
    rim.append(at(side[-X], -X, bottom))
    rim += [t for t in l_tops if xs[t][1] <= -X + 1e-12 and t not in inside]
    return rim, [abs(piece[1][1]) for piece in pieces]


def build_msh(options: MeshOptions, L: float, path: Path, verbose: bool = False,
              centres=(0.0,), axis: bool = False) -> dict:
    """Mesh the layer with gmsh and write ``path`` (call on one rank only). Returns stats.

    ``centres``: the contact points on the top (a drop's lines, docs/theory/drops.md); each is a
    corner point of the top line and the size law grades from the nearest one. ``axis``: the
    meridian half ``(0, L/2) × (−1, 0)`` of an axisymmetric layer (docs/theory/axisymmetric.md),
    its left side the physical group ``axis``; the size law grades from the axis's top corner
    ``(0, 0)`` as from a contact point, and from the lines ``centres > 0``."""
    import gmsh

    t0 = time.perf_counter()
    half = 0.5 * L
    h_min, rate, h_max = options.h_min, options.rate, options.h_max
    initialized = gmsh.isInitialized()
    if not initialized:
        initialize_gmsh(gmsh, readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        gmsh.option.setNumber("General.Verbosity", 2 if verbose else 0)
        gmsh.model.add("layer")
        gmsh.option.setNumber("Geometry.Tolerance", min(1e-10, 1e-3 * h_min))
        gmsh.option.setNumber("Geometry.ToleranceBoolean", min(1e-10, 1e-3 * h_min))
        geo = gmsh.model.geo
        p_bl = geo.addPoint(0.0 if axis else -half, -1.0, 0.0)
        p_br = geo.addPoint(half, -1.0, 0.0)
        p_tr = geo.addPoint(half, 0.0, 0.0)
        cs = _centres(centres)
        if any(abs(c) >= half for c in cs):
            raise ConfigError(f"[load] contact points {cs} must lie inside (-L/2, L/2)")
        X = options.top_extent if options.top_h else None
        if axis and X:
            raise ConfigError(f"[mesh] top_h = {number(options.top_h)}: the layered strip is "
                              "plane strain only (the axisymmetric layer has no poroelastic "
                              "model); allowed: 0")
        if axis:  # the left side is the axis r = 0; its top corner is the point 0 of cs
            if any(c < 0.0 for c in cs):
                raise ConfigError(f"[load] contact points {cs} must lie in [0, L/2) (axisymmetric)")
            p_cs = [geo.addPoint(c, 0.0, 0.0) for c in reversed(cs) if c > 0.0]
            p_tl = geo.addPoint(0.0, 0.0, 0.0)
        else:
            xs = sorted({*cs, *((X, -X) if X else ())}, reverse=True)
            p_cs = [geo.addPoint(c, 0.0, 0.0) for c in xs]   # right to left
            p_tl = geo.addPoint(-half, 0.0, 0.0)
        l_base = geo.addLine(p_bl, p_br)
        l_right = geo.addLine(p_br, p_tr)
        chain = [p_tr, *p_cs, p_tl]
        l_tops = [geo.addLine(a, b) for a, b in zip(chain[:-1], chain[1:])]
        l_left = geo.addLine(p_tl, p_bl)
        rim, layered = (list(l_tops), []) if not X else _layered_strip(gmsh, l_tops, X, options.top_layers())
        loop = geo.addCurveLoop([l_base, l_right, *rim, l_left])
        surf = geo.addPlaneSurface([loop])
        geo.synchronize()
        sides = ((("ends", 1, [l_right]), ("axis", 1, [l_left])) if axis else
                 (("ends", 1, [l_left, l_right]),))
        for name, dim, ents in (("top", 1, l_tops), ("base", 1, [l_base]), *sides,
                                ("layer", 2, [surf, *layered])):
            gmsh.model.addPhysicalGroup(dim, ents, GROUPS[name])
            gmsh.model.setPhysicalName(dim, GROUPS[name], name)

        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * h_min)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h_max)
        gmsh.option.setNumber("Mesh.Algorithm", ALGORITHMS[options.algorithm])
        gmsh.option.setNumber("Mesh.ElementOrder", 1)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)

        def size(dim, tag, x, y, z, lc):
            return min(options.size(min(options.distance(x - c, y) for c in cs)),
                       options.top_size(x, y))

        gmsh.model.mesh.setSizeCallback(size)
        gmsh.model.mesh.generate(2)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.part.msh")
        gmsh.write(str(tmp))
        os.replace(tmp, path)
        stats = _gmsh_stats(gmsh)
    finally:
        gmsh.model.remove() if gmsh.isInitialized() else None
        if not initialized:
            gmsh.finalize()
    stats["build_seconds"] = time.perf_counter() - t0
    return stats


def _gmsh_stats(gmsh) -> dict:
    types, tags, nodes = gmsh.model.mesh.getElements(2)
    n_cells = sum(len(t) for t in tags)
    return {"cells": int(n_cells)}


def mesh_quality(points: np.ndarray, triangles: np.ndarray) -> dict:
    """Minimum interior angle (degrees) and smallest/largest edge of a triangulation."""
    p = points[:, :2][triangles]  # (n, 3, 2)
    e = np.roll(p, -1, axis=1) - p  # edges i -> i+1
    lengths = np.linalg.norm(e, axis=2)
    angles = []
    for i in range(3):
        a, b = -e[:, i - 1], e[:, i]  # edges leaving vertex i
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return {"min_angle_deg": float(np.min(angles)), "h_smallest": float(lengths.min()),
            "h_largest": float(lengths.max())}


def export_xdmf(msh: Path) -> Path:
    """Write the triangles of ``msh`` with their physical tags to ``.xdmf`` (meshio) and its
    ``.h5``, atomically: both are written into a folder of this process's beside them, then moved
    into place, the ``.h5`` first (the ``.xdmf`` names it by its basename, so it is whole by the
    time a reader finds the ``.xdmf``). Two runs building one cold-cached mesh at once (a sweep on
    two workers) had both written the ``.h5`` in place, and HDF5's file lock failed one of them
    (``BlockingIOError: unable to lock file``)."""
    import meshio

    out = msh.with_suffix(".xdmf")
    part = msh.parent / f".{msh.stem}.{os.getpid()}.part"
    part.mkdir(exist_ok=True)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshio's msh reader prints a blank line
            m = meshio.read(msh)
        tri = m.get_cells_type("triangle")
        layer = meshio.Mesh(points=m.points[:, :2], cells=[("triangle", tri)])
        meshio.write(part / out.name, layer)
        os.replace(part / out.with_suffix(".h5").name, out.with_suffix(".h5"))
        os.replace(part / out.name, out)
    finally:
        for left in part.iterdir():
            left.unlink()
        part.rmdir()
    return out


def load_mesh(comm, options: MeshOptions, L: float, directory: Path | None = None,
              centres=(0.0,), axis: bool = False):
    """Build (rank 0, unless cached) and distribute the mesh.

    Returns ``(mesh, cell_tags, facet_tags, groups, info)`` with ``groups`` the name -> tag map
    read from the file's physical names (on rank 0, broadcast) and ``info`` the mesh metadata
    (cells, minimum angle, build/load seconds, cache file).
    """
    import gmsh

    from ridge.fem.compat import geometry_dofmap, mesh_from_gmsh

    rank = comm.rank
    if options.export_xdmf:  # every rank, before anything is built: one line, exit 2
        require("h5py")
    path = cache_path(options, L, directory, centres, axis) if rank == 0 else None
    path = comm.bcast(path, root=0)
    info: dict = {"file": str(path)}
    error = None
    if rank == 0:
        try:
            if options.cache and path.exists():
                info["cached"] = True
            else:
                info["cached"] = False
                info.update(build_msh(options, L, path, centres=centres, axis=axis))
                if options.export_xdmf:
                    info["xdmf"] = str(export_xdmf(path))
        except Exception as exc:
            error = f"mesh generation failed: {type(exc).__name__}: {exc}"
    error = comm.bcast(error, root=0)
    if error:
        raise RuntimeError(error)
    if rank == 0:  # what the run actually used, for summary.json: the file's content hash
        import hashlib
        info["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    info["sha256"] = comm.bcast(info.get("sha256"), root=0)

    t0 = time.perf_counter()
    groups = None
    if rank == 0:
        init = not gmsh.isInitialized()
        if init:
            initialize_gmsh(gmsh)
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("layer-from-file")  # physical names are read from the file here
        gmsh.merge(str(path))
        groups = {gmsh.model.getPhysicalName(d, t): t for d, t in gmsh.model.getPhysicalGroups()}
        mesh, cell_tags, facet_tags = mesh_from_gmsh(gmsh.model, comm, 0, gdim=2)
        gmsh.model.remove()
        if init:
            gmsh.finalize()
    else:
        mesh, cell_tags, facet_tags = mesh_from_gmsh(None, comm, 0, gdim=2)
    groups = comm.bcast(groups, root=0)
    missing = [g for g in ("top", "base", "ends") if g not in groups]
    if missing:
        raise RuntimeError(f"{path}: physical groups {missing} missing (found {sorted(groups)})")
    info["load_seconds"] = time.perf_counter() - t0

    # global statistics
    tdim = mesh.topology.dim
    n_local = mesh.topology.index_map(tdim).size_local
    tri = geometry_dofmap(mesh)[:n_local]
    q = mesh_quality(mesh.geometry.x, tri) if n_local else {
        "min_angle_deg": 180.0, "h_smallest": math.inf, "h_largest": 0.0}
    from mpi4py import MPI

    info["cells"] = int(comm.allreduce(n_local, op=MPI.SUM))
    info["vertices"] = int(mesh.topology.index_map(0).size_global)
    info["min_angle_deg"] = float(comm.allreduce(q["min_angle_deg"], op=MPI.MIN))
    info["h_smallest"] = float(comm.allreduce(q["h_smallest"], op=MPI.MIN))
    info["h_largest"] = float(comm.allreduce(q["h_largest"], op=MPI.MAX))
    return mesh, cell_tags, facet_tags, groups, info
