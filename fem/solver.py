"""Taylor–Hood P3–P2 (default) or P2–P1 (``[fem] degree``) solver of the incompressible Zener
layer with solid surface tension; the default mesh sizes come from the physics
(:mod:`ridge.meshes.defaults`).

Strong form (docs/theory/layer.md, dimensionless, ``γs = 1``): on ``Ω = (−L/2, L/2) × (−1, 0)``::

    div σ = 0,  div u = 0,  σ = −p I + 2G ε(u) + 2h,  dh/dt = G1 dε/dt − h/τ  (τ = G/G1)
    u = 0 on the base y = −1 and the ends x = ±L/2;
    σ_xy = 0,  σ_yy = f(x, t) + γs ∂²u_y/∂x²  on the top y = 0,  f = Γ(t) e^{−x²/m²}/(√π m).

Weak form (docs/theory/fem.md): find ``(u, p)`` with ``u = 0`` on base and ends such that for all ``(v, q)``::

    ∫ 2G ε(u):ε(v) + 2h:ε(v) − p div v − q div u dx + γs ∫_top ∂x u_y ∂x v_y ds = ∫_top f v_y ds

Time stepping: the recursive form of the hereditary integral (Simo & Hughes, *Computational
Inelasticity*, Springer 1998, ch. 10, DOI 10.1007/b98904), with the coefficients of
:func:`ridge.time.zener.zener_step` shared by every solver of the project::

    h_{n+1} = e h_n + G1 [b_new (ε_{n+1} − ε_n) + b_old (ε_n − ε_{n−1})],   e = e^{−Δt/τ}

``[time] order = 1`` is docs/theory/materials.md#time-recursion (``b_new = β = (τ/Δt)(1 − e)``, ``b_old = 0``: strain
linear over a step); ``order = 2`` (default) interpolates the strain quadratically through
three steps, second order for every ``Δt/τ`` (see :mod:`ridge.time.zener`).

Storage of ``h``: because ``ε`` is linear in ``u`` and the recursion is linear,
``h_n = ε(w_n)`` exactly for the displacement-space vector ``w`` obeying the same recursion,
``w_{n+1} = e w_n + G1 [b_new (u_{n+1} − u_n) + b_old (u_n − u_{n−1})]``. This *is* the DG(k−1) tensor storage of ``h``
(``ε`` of a P_k field is exactly DG(k−1): DG1 for P2, DG2 for P3; the recursion is exact for
either degree) without its cost: with ``K`` the assembled
``∫ 2 ε(u):ε(v)`` matrix the history load ``∫ 2h_n:ε(v)`` is ``K w_n`` — one SpMV per step, no
per-step form assembly, one extra vector of memory. Quadrature storage would need a per-step
assembly of the history form and ``O(cells × points × 3)`` memory for the same numbers.

Each step solves, with ``μ = G + G1 b_new`` (constant within a block of constant ``Δt``,
except at its first step under ``order = 2``, whose step ratio differs)::

    [μ K + B + S] x_{n+1} = Γ(t_{n+1}) F₁ − K (e w_n − G1 b_new u_n + G1 b_old (u_n − u_{n−1}))

``B`` the pressure coupling, ``S`` the surface tension, ``F₁`` the unit-strength load. The
matrix ``μ K + B + S`` is formed from assembled PETSc matrices (``axpy`` on one fixed
nonzero pattern, so MUMPS reuses its symbolic analysis); it is symmetric indefinite and MUMPS
factorises it as ``LDLᵀ`` (half the work of LU) once per block, and only back-substitutes
inside it. Under ``order = 2`` a block's first step has its own ``μ`` (its step ratio is not
1); it is solved by GMRES preconditioned with the block's factorisation (``[fem] block_start =
"iterate"``: the preconditioned operator is ``I + (μ − μ_f) A_f⁻¹ K``, ~6 back-substitutions
to ``rtol = 1e−12``; measured 18 % faster than a second factorisation per block, histories
equal to 1.5e−10 relative), or by its own factorisation (``"factorise"``). ``0⁺`` is the limit ``Δt → 0``
(``e = b_new = 1``, :data:`ridge.time.zener.JUMP`): ``μ = G + G1``.

Several arms (a Prony material, docs/theory/materials.md; a power law through its Prony fit,
:mod:`ridge.problem.material`): one history vector ``w_i`` per arm (``h_i = ε(w_i)``), each marched
with its own ``τ_i`` (:func:`ridge.time.zener.arms_step`); the matrix modulus is
``μ = G∞ + Σ_i G_i b_new,i`` and the history load ``K Σ_i (e_i w_i,n − G_i b_new,i u_n +
G_i b_old,i (u_n − u_{n−1}))``: still one SpMV per step; each extra arm adds vector updates
only — one ``axpy`` into the history sum and its own ``w_i ← e_i w_i + G_i b_new,i Δu_{n+1}``
(``axpby``; plus one ``axpy`` for the ``b_old`` term under ``order = 2``) — no SpMV, no
factorisation, no assembly.

Cases: ``static`` solves ``μ = G``, no history. ``growth`` starts from rest (``u = w = 0``),
``Γ = γ`` for ``t ≥ 0⁺``. ``decay`` starts from the relaxed static state (``u = u_s``,
``w = 0``: the Maxwell arm has relaxed under the constant load) and ``Γ = 0`` for ``t ≥ 0⁺``;
it is integrated directly, not by superposition.

Output: the top-surface profile from :class:`ridge.fem.sampling.TopSampler` (the P2 trace gathered on
every rank, derivatives recovered from the five nearest top nodes), identical on all ranks;
ParaView fields (``u`` P2, ``p`` P1, the Maxwell-arm stress ``2h = 2ε(w)`` in DG1) at the
snapshot times, through VTX/ADIOS2 (``.bp``) where dolfinx has ADIOS2, else ``VTKFile``
(``.pvd``). The differences between dolfinx releases live in :mod:`ridge.fem.compat`.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import time
import warnings
from pathlib import Path
from typing import Iterator

import numpy as np

from ridge.runner.config import RunConfig
from ridge.problem.loads import switch
from ridge.problem.observables import Profile
from ridge.problem.parameters import Case
from ridge.runner.solvers import SolverError
from ridge.time.timegrid import TimeGrid
from ridge.time.zener import arms_jump, arms_step

from ridge.meshes import defaults as mesh_defaults

from . import compat
from .compat import petsc_vec
from .loading import load_form, unit_integrals
from .surface import tension_form

__all__ = ["create", "FemSolver"]



_COLLECT_AT_EXIT = False


def _collect_petsc_garbage_at_exit() -> None:
    """Collect the cycles holding PETSc objects (the marching generator, the GMRES solver's
    python preconditioner) while PETSc is alive. Left to interpreter shutdown, petsc4py
    destroyed them after PETSc had finalised: the process segfaulted at exit (rc 139) after a
    solver failure instead of exiting 1. ``atexit`` runs handlers last-in first-out, so one
    registered after petsc4py's initialisation runs before its finalisation."""
    global _COLLECT_AT_EXIT
    if not _COLLECT_AT_EXIT:
        import atexit
        import gc

        atexit.register(gc.collect)
        _COLLECT_AT_EXIT = True


def clamped_bcs(W, V, facet_tags, groups):
    """``u = 0`` on the bonded base and the clamped ends (docs/theory/layer.md), on the displacement
    block of the mixed space ``W`` (``V`` its collapsed sub-space)."""
    from dolfinx import fem

    fdim = W.mesh.topology.dim - 1
    clamped = np.concatenate([facet_tags.indices[facet_tags.values == groups[g]]
                              for g in ("base", "ends")])
    dofs = fem.locate_dofs_topological((W.sub(0), V), fdim, clamped)
    return [fem.dirichletbc(fem.Function(V), dofs, W.sub(0))]


def checked_mesh(mesh_options, params, comm=None, degree: int = 2):
    """``(comm, mesh warnings)`` for a solver's mesh: bad mesh input fails here, in one line,
    before gmsh runs; the warnings are issued once, by rank 0 (shared by the linear and the
    finite-strain FEM)."""
    from ridge.meshes.options import check_against_load
    from ridge.runner import mpi

    mesh_warnings = check_against_load(mesh_options, params.m, params.L, degree)
    comm = comm if comm is not None else mpi.comm()  # COMM_WORLD; a study's worker: COMM_SELF
    if comm.rank == 0:
        for msg in mesh_warnings:
            warnings.warn(msg, stacklevel=3)
    return comm, mesh_warnings


def release_petsc(*owners) -> None:
    """Destroy now every PETSc object (KSP, PC, Mat, Vec, SNES: any ``petsc4py.PETSc.Object``)
    that ``owners`` hold — in an attribute, in a list, tuple, set or dict there, as the PETSc
    vector of a dolfinx Function (:func:`ridge.fem.compat.release_function`), or through another
    object of this package (a sampler, a basis, a factorisation) — and leave them unusable.

    Left to the garbage collector, they were not freed at all: petsc4py (PETSc ≥ 3.18) defers
    the destruction of an object on a communicator other than ``PETSC_COMM_SELF`` to
    ``PetscGarbageCleanup`` of that communicator, and the mesh's communicator (a duplicate)
    dies with the mesh first. Repeated FEM runs in one process grew by ~20 MB a call (P2 test
    mesh, 173 → 392 MB in 12 calls, scripts/fem_memory.py); destroyed here, they stay flat."""
    from petsc4py import PETSc

    seen: set[int] = set()

    def visit(v) -> None:
        if id(v) in seen:
            return
        seen.add(id(v))
        if isinstance(v, PETSc.Object):
            if isinstance(v, (PETSc.KSP, PETSc.SNES)) and v.handle:
                forget_options(v.getOptionsPrefix())
            v.destroy()
        elif isinstance(v, (list, tuple, set, frozenset)):
            for item in v:
                visit(item)
        elif isinstance(v, dict):
            for item in v.values():
                visit(item)
        elif compat.is_function(v):
            compat.release_function(v)
        elif type(v).__module__.split(".")[0] == _PACKAGE and hasattr(v, "__dict__"):
            for item in list(vars(v).values()):
                visit(item)

    for owner in owners:
        visit(owner)


def forget_options(prefix: str | None) -> None:
    """Delete the options database entries under ``prefix`` (a destroyed solver's MUMPS
    controls, :func:`options_prefix`): each run added its own and none went, so the database
    grew with every run of the process and PETSc 3.22 listed them all at exit ("Option left")."""
    from petsc4py import PETSc

    if not prefix:
        return
    opts = PETSc.Options()
    for name in list(opts.getAll()):
        if name.lstrip("-").startswith(prefix):
            opts.delValue(name if name.startswith("-") else f"-{name}")


def collect_petsc_garbage(*comms) -> None:
    """Free the PETSc objects a run dropped on the way (a vector of a solve, a retired
    factorisation) and the collector has since deleted: petsc4py keeps those of a communicator
    other than ``PETSC_COMM_SELF`` until ``PetscGarbageCleanup`` on it (PETSc ≥ 3.18; collective:
    every rank calls it, at the end of a run). Before the mesh and its communicator go."""
    import gc

    from petsc4py import PETSc

    cleanup = getattr(PETSc, "garbage_cleanup", None)
    if cleanup is None:  # PETSc < 3.18 destroys them when they are collected
        return
    gc.collect()
    for comm in {id(c): c for c in comms if c is not None}.values():
        cleanup(comm)


#: the package whose objects :func:`release_petsc` walks into (this one: ``fem``)
_PACKAGE = __name__.split(".")[0]

_PREFIXES = itertools.count()


def options_prefix(kind: str) -> str:
    """A PETSc options prefix no other solver object of this process has used:
    ``ridge_<kind>_<n>_``. It was ``id()`` of the owner, which Python reuses once an object is
    collected, so a new solver could read options a dead one left in the database (MUMPS
    ordering, work space) where it set none of its own."""
    return f"ridge_{kind}_{next(_PREFIXES)}_"


@contextlib.contextmanager
def petsc_options(prefix: str, values: dict):
    """``values`` in PETSc's options database under ``prefix`` for the one call inside the
    ``with`` that reads them, then taken out again. MUMPS controls (``mat_mumps_icntl_*``) reach
    a factor only through the database, read when the factor is made (``KSP.setUp``, or a SNES's
    first linear solve); set at the solver's creation, they stayed there unread whenever no
    factor was made (the linear solver behind a modal run), and PETSc reported them at exit,
    ``Option left: name:-ridge_fem_0_200_mat_mumps_icntl_14`` — read by users as an error."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    for key, value in values.items():
        opts[f"{prefix}{key}"] = value
    try:
        yield
    finally:
        for key in values:
            opts.delValue(f"{prefix}{key}")


MUMPS_ORDERINGS = {"amd": 0, "amf": 2, "scotch": 3, "pord": 4, "metis": 5, "qamd": 6}


def mumps_options(workspace: int, ordering: str) -> dict:
    """The MUMPS controls of ``[fem]``: ICNTL(14) (extra work space, %) and ICNTL(7) (ordering;
    ``"auto"`` leaves MUMPS's choice)."""
    out = {"mat_mumps_icntl_14": int(workspace)}
    if ordering != "auto":
        out["mat_mumps_icntl_7"] = MUMPS_ORDERINGS[ordering]
    return out


class FemSolver:
    """Builds the mesh, the spaces, the matrices and the sampler; :meth:`run` steps in time."""

    #: times MUMPS's work space (ICNTL(14)) is doubled after an out-of-work-space factorisation
    WORKSPACE_RETRIES = 6

    def __init__(self, config: RunConfig, x: np.ndarray, grid: TimeGrid | None,
                 fields_dir: Path | None = None, comm=None):
        t_start = time.perf_counter()
        self.config = config
        self.params = p = config.params
        self.case = Case(config.case)
        self.grid = grid
        if self.case is not Case.STATIC and grid is None:
            raise ValueError(f"case {self.case}: a TimeGrid is required")
        self.mesh_options = mesh_defaults.for_config(config)  # [mesh] zeros from the physics
        self.options = config.section("fem")
        k = self.options.element_degree
        self.comm, mesh_warnings = checked_mesh(self.mesh_options, p, comm, k)
        self.x = np.asarray(x, dtype=float)
        self.fields_dir = Path(fields_dir) if fields_dir is not None else None
        self.info: dict = {"solver": "fem", "element": f"Taylor-Hood P{k}-P{k - 1}",
                           "history_storage": f"displacement-space vector w, h = eps(w) "
                                              f"(= DG{k - 1})",
                           "warnings": list(mesh_warnings), "timings": {}}
        self.info["mpi_ranks"] = self.comm.size
        self.info["arms"] = len(config.material.arms)
        self.info["mesh_sizes"] = mesh_defaults.sizes_used(self.mesh_options)  # 0s resolved
        self._setup()
        self.info["timings"]["setup"] = time.perf_counter() - t_start

    # --- building ---------------------------------------------------------------------------
    def _setup(self):
        import dolfinx.fem.petsc as fpetsc
        import ufl
        from dolfinx import fem
        from petsc4py import PETSc

        from ridge.meshes.builder import load_mesh

        _collect_petsc_garbage_at_exit()

        from .sampling import TopSampler, far_field

        # before PETSc reads the options (at its first Krylov work vectors): a resumed run
        # equals the uninterrupted one bit for bit
        compat.reproducible_krylov()
        p, T = self.params, self.info["timings"]
        t0 = time.perf_counter()
        lines = self.config.tension.total_load(self.config.load).lines  # refined around each
        axi = self.axisymmetric = self.config.load.axisymmetric  # fem/axisymmetric.py
        if axi:
            from . import axisymmetric as axisym
        centres = axisym.line_centres(self.config.load) if axi else [ln.at for ln in lines]
        mesh, _cell_tags, facet_tags, groups, minfo = load_mesh(self.comm, self.mesh_options, p.L,
                                                                centres=centres, axis=axi)
        T["mesh"] = time.perf_counter() - t0
        self.mesh = mesh
        self._facet_tags, self._groups = facet_tags, groups
        self.info["mesh"] = minfo
        self.info["cells"] = minfo["cells"]
        self.info["min_angle_deg"] = minfo["min_angle_deg"]

        t0 = time.perf_counter()
        k = self.options.element_degree
        W = compat.taylor_hood_space(mesh, k)  # P_k vector × P_(k−1)
        self.W = W
        V, _ = compat.collapse(W.sub(0))
        self.V = V
        self.info["dofs"] = int(W.dofmap.index_map.size_global * W.dofmap.index_map_bs)

        self.bcs = clamped_bcs(W, V, facet_tags, groups)
        if axi:
            self.bcs.append(axisym.axis_bc(W, facet_tags, groups))

        u, pr = ufl.TrialFunctions(W)
        v, q = ufl.TestFunctions(W)
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)
        ds_top = ds(groups["top"])
        eps = ufl.sym
        k_form = ufl.inner(2 * eps(ufl.grad(u)), eps(ufl.grad(v))) * ufl.dx
        xc = ufl.SpatialCoordinate(mesh)
        deg = self.options.load_quadrature
        ds_load = ds(groups["top"], metadata={"quadrature_degree": deg})
        # pressure coupling and surface tension ∫ γs ∂x u_y ∂x v_y (γs = 1 in these units, or
        # γs(x) with its jump forces in the load: fem/surface.py)
        b_form = (-pr * ufl.div(v) - q * ufl.div(u)) * ufl.dx \
            + tension_form(self.config.tension, xc, u, v, ds_top, ds_load)
        load = self.config.tension.total_load(self.config.load)
        if axi:  # the r-weighted forms with the hoop strain (fem/axisymmetric.py)
            k_form, b_form, f_form, units = axisym.forms(self.config.tension, load, xc, u, pr,
                                                         v, q, ds_top, ds_load)
            self.load_scale = 1.0
        else:
            f_form, self.load_scale = load_form(load, xc, v, ds_load)
            units = unit_integrals(load, xc, ds_load)

        a_pattern = fem.form(k_form + b_form)
        self._k_form, self._b_form = fem.form(k_form), fem.form(b_form)
        f_compiled = fem.form(f_form)
        T["forms"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self.K = fpetsc.create_matrix(a_pattern)
        self.A_base = self.K.duplicate()   # the same pattern, zeros: one sparsity build, not two
        compat.assemble_matrix(self.K, self._k_form, bcs=self.bcs, diagonal=0.0)
        self.K.assemble()
        compat.assemble_matrix(self.A_base, self._b_form, bcs=self.bcs, diagonal=1.0)
        self.A_base.assemble()
        self.A = self.A_base.duplicate(copy=True)
        self.F1 = compat.create_vector(W)
        with self.F1.localForm() as loc:
            loc.set(0.0)
        fpetsc.assemble_vector(self.F1, f_compiled)
        self.F1.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(self.F1, self.bcs)
        errors = [self.comm.allreduce(fem.assemble_scalar(fem.form(f))) - 1.0
                  for f in units]
        self.info["load_integral_error"] = float(max(errors, key=abs))
        T["assembly"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        if axi:  # the top sampled at r = |x|, the meridian's x < 0 its mirror image
            radii, inverse = axisym.sample_radii(self.x)
            self.sampler = axisym.MirroredSampler(
                TopSampler(W, facet_tags, groups["top"], radii, self.options.slope), self.x,
                inverse)
        else:
            self.sampler = TopSampler(W, facet_tags, groups["top"], self.x, self.options.slope,
                                      far=far_field(self.config, self.mesh_options))
        T["sampler"] = time.perf_counter() - t0

        self._workspace = self.options.mumps_workspace_percent
        self._ksp_iter = None
        self._make_direct_solver()
        self._mu = None
        self._march = None
        self.info["factorisations"] = 0
        self.info["solves"] = 0
        T["factorise"] = 0.0
        T["solve"] = 0.0
        T["sample"] = 0.0

    # --- linear algebra ---------------------------------------------------------------------
    def _make_direct_solver(self):
        """The MUMPS direct solver (``self.ksp``) for ``self.A``; its analysis is done at its
        first factorisation."""
        from petsc4py import PETSc

        ksp = PETSc.KSP().create(self.comm)
        ksp.setType("preonly")
        pc = ksp.getPC()
        if self.options.factorisation == "cholesky":
            # symmetric indefinite: MUMPS LDLᵀ with pivoting (SYM = 2), never flagged SPD
            self.A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
            self.A.setOption(PETSc.Mat.Option.SPD, False)
            pc.setType("cholesky")
        else:
            pc.setType("lu")
        pc.setFactorSolverType("mumps")
        ksp.setOperators(self.A)
        # MUMPS controls reach the factor only through the options database, set for the
        # factorisation that reads them (petsc_options, in _factorise)
        prefix = f"{options_prefix('fem')}{self._workspace}_"
        ksp.setOptionsPrefix(prefix)
        # ICNTL(14): extra work space over the analysis' estimate. The analysis is done once,
        # for the first matrix; LDLᵀ pivoting of later ones (μ from G + G1 down to G) can need
        # more: MUMPS failed with INFOG(1) = −9 at G = 0.01 with its default 20 %.
        self._prefix = prefix
        self._set_workspace(self._workspace)
        self._analysis = None  # (μ, ICNTL(14)) of the matrix MUMPS analysed: checkpointed
        ksp.setFromOptions()
        self.ksp = ksp
        self._pc = pc
        if self._ksp_iter is not None:  # the iterated block starts precondition with it
            self._ksp_iter.getPC().getPythonContext().direct = ksp

    def _factor_info(self) -> int:
        """MUMPS's INFOG(1) for the last numeric factorisation: ``< 0`` failed, ``−8``/``−9``
        its work space was too small."""
        return self._pc.getFactorMatrix().getMumpsInfog(1)

    def _factorise(self, mu: float, step: int, t: float):
        """``A = μ K + B + S`` on the fixed pattern, then a MUMPS numeric factorisation."""
        from petsc4py import PETSc

        t0 = time.perf_counter()
        same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
        if self._analysis is None:  # this matrix is the one MUMPS analyses
            self._analysis = (mu, self._workspace)
        for attempt in range(self.WORKSPACE_RETRIES + 1):
            self.A_base.copy(self.A, structure=same)
            self.A.axpy(mu, self.K, structure=same)
            try:
                self.ksp.setOperators(self.A)
                with petsc_options(self._prefix, mumps_options(self._workspace,
                                                               self.options.mumps_ordering)):
                    self.ksp.setUp()
            except PETSc.Error as exc:
                raise SolverError(f"MUMPS factorisation failed ({self._mumps_info()}; {exc})",
                                  step, t) from None
            info = self._factor_info()
            if info >= 0:
                break
            # PETSc does not raise on a failed MUMPS factor (the next solve gave NaN: GMRES
            # reason −9) and never refactorises after one. INFOG(1) = −8/−9: work space too
            # small. The analysis was made for an earlier matrix (first μ = G + G1); LDLᵀ
            # pivoting of a much softer one can need more (G = 1e−3: 151868 entries short at
            # 200 %). Analyse this matrix afresh with twice the work space.
            if info not in (-8, -9) or attempt == self.WORKSPACE_RETRIES:
                raise SolverError(f"MUMPS factorisation failed ({self._mumps_info()}, "
                                  f"ICNTL(14) = {self._workspace})", step, t)
            self._set_workspace(2 * self._workspace)
            self.ksp.reset()
            self._analysis = (mu, self._workspace)
        self._mu = mu
        self.info["factorisations"] += 1
        self.info["timings"]["factorise"] += time.perf_counter() - t0

    def _set_workspace(self, percent: int) -> None:
        """ICNTL(14), read by MUMPS at its next analysis (given by _factorise)."""
        self._workspace = int(percent)
        self.info["mumps_workspace_percent"] = self._workspace

    def _mumps_info(self) -> str:
        try:
            F = self._pc.getFactorMatrix()
            return f"INFOG(1) = {F.getMumpsInfog(1)}, INFOG(2) = {F.getMumpsInfog(2)}"
        except Exception:
            return "no MUMPS info"

    def _solve(self, rhs, out, step: int, t: float):
        from petsc4py import PETSc

        t0 = time.perf_counter()
        try:
            self.ksp.solve(rhs, petsc_vec(out))
        except PETSc.Error as exc:
            raise SolverError(f"MUMPS solve failed ({self._mumps_info()}; {exc})", step, t) from None
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise SolverError(f"MUMPS solve failed (KSP reason {reason}, {self._mumps_info()})",
                              step, t)
        out.x.scatter_forward()
        self.info["solves"] += 1
        self.info["timings"]["solve"] += time.perf_counter() - t0

    def solve_modulus(self, mu: float, rhs, out, t: float = math.nan) -> None:
        """``(μ K + B + S) out = rhs`` by MUMPS, factorising only when ``μ`` changes: the
        hook of the modal time method (:mod:`ridge.fem.modal`), which has no steps (step 0)."""
        if mu != self._mu:
            self._factorise(mu, 0, t)
        self._solve(rhs, out, 0, t)

    def _solve_iterated(self, mu: float, rhs, out, step: int, t: float):
        """Solve ``(μ K + B + S) x = rhs`` by GMRES preconditioned with the current
        factorisation of ``(μ_f K + B + S)``: the preconditioned operator is
        ``I + (μ − μ_f) A_f⁻¹ K``, its spectrum within ``|μ − μ_f|/μ_f ≤ 0.12`` of 1 for the
        order-2 block starts (step ratio 2), so a few back-substitutions reach ``rtol``."""
        from petsc4py import PETSc

        t0 = time.perf_counter()
        if self._ksp_iter is None:
            self.A_iter = self.A_base.duplicate(copy=True)
            self._ksp_iter = factorisation_gmres(self.comm, self.ksp, self.options.block_start_rtol)
        same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
        self.A_base.copy(self.A_iter, structure=same)
        self.A_iter.axpy(mu, self.K, structure=same)
        ksp = self._ksp_iter
        ksp.setOperators(self.A_iter)
        try:
            ksp.solve(rhs, petsc_vec(out))
        except PETSc.Error as exc:
            raise SolverError(f"MUMPS solve failed ({self._mumps_info()}; {exc})", step, t) from None
        reason = ksp.getConvergedReason()
        if reason < 0:
            raise SolverError(f"GMRES on the block factorisation did not converge (reason "
                              f"{reason}, {ksp.getIterationNumber()} iterations; set "
                              "[fem] block_start = \"factorise\")", step, t)
        out.x.scatter_forward()
        its = ksp.getIterationNumber()
        self.info["solves"] += 1
        self.info["iterated_steps"] = self.info.get("iterated_steps", 0) + 1
        self.info["iterated_back_substitutions"] = \
            self.info.get("iterated_back_substitutions", 0) + its
        self.info["timings"]["solve_iterated"] = \
            self.info["timings"].get("solve_iterated", 0.0) + time.perf_counter() - t0

    def _carry_history(self, t_next: float, functions) -> None:
        """Before the step to ``t_next``: carry the states the recursion reads at a material
        point to that step's mesh; nothing here (a mesh that travels: :mod:`ridge.fem.travel`)."""

    def _load_vector(self, t: float) -> None:
        """Update ``self.F1`` for time ``t``: fixed here; a moving load re-assembles it
        (:mod:`ridge.fem.moving`)."""

    def _profile(self, state, step: int, t: float) -> Profile:
        from .sampling import top_profile

        return top_profile(self.sampler, self.x, state.x.array, self.info,
                           self.options.check_finite, step, t)

    # --- stepping ---------------------------------------------------------------------------
    def run(self, start: dict | None = None) -> Iterator[tuple[float, Profile]]:
        """``(inf, profile)`` for static; ``(0.0, profile at 0⁺)`` then one per grid step.

        ``start``: a checkpoint (``{"step": k, **self.state()}`` of the same run on the same
        ranks): continue after step ``k``, yielding only the later steps."""
        try:
            yield from self._run(start)
        finally:
            self._release_iteration()

    def close(self) -> None:
        """Free the PETSc objects of this solver now (:func:`release_petsc`); the driver calls
        it when the run ends (:func:`ridge.runner.solvers.close`). The solver is unusable after it."""
        self._release_iteration()
        release_petsc(self)
        collect_petsc_garbage(self.comm, self.mesh.comm)

    def state(self) -> dict:
        """The marching state after the last yielded step (checkpoints): ``u_n``, the history
        ``w_n``, ``u_n − u_{n−1}`` and the last step — global arrays, the same on every rank,
        keyed by the DOFs' (sub-space, x, y) so that a run resumes on another partition (the
        mesh partitioner is not deterministic across runs) or another number of ranks."""
        if self._march is None:
            raise RuntimeError("state(): no step has been taken")
        u, ws, du, dt_prev = self._march
        keys, local = self._dof_keys()
        imap = self.W.dofmap.index_map
        owned = local < imap.size_local * self.W.dofmap.index_map_bs  # ghosts may be stale
        values = np.column_stack([f.x.array[local[owned]] for f in (u, ws[0], du, *ws[1:])])
        all_keys = np.concatenate(self.comm.allgather(keys[owned]))
        all_values = np.concatenate(self.comm.allgather(values))
        order = np.lexsort(all_keys.T[::-1])
        all_keys, all_values = all_keys[order], all_values[order]
        out = {"dof_keys": all_keys, "u": all_values[:, 0], "w": all_values[:, 1],
               "du": all_values[:, 2], "dt_prev": np.array([0.0 if dt_prev is None else dt_prev]),
               "mumps_analysis": np.array(self._analysis, dtype=float)}
        for i in range(1, len(ws)):  # the other arms' histories (a Prony material)
            out[f"w_{i}"] = all_values[:, 2 + i]
        return out

    def _dof_keys(self):
        """``(sub-space id, x, y)`` of every local DOF of ``W`` (owned and ghost) and their local
        indices: a name for each DOF that no partition changes (the coordinates as tabulated:
        they are matched within a tolerance, never compared exactly)."""
        if getattr(self, "_keys", None) is None:
            keys, local = [], []
            for sid, sub in enumerate((self.W.sub(0).sub(0), self.W.sub(0).sub(1), self.W.sub(1))):
                S, to_W = compat.collapse(sub)
                xy = S.tabulate_dof_coordinates()[: len(to_W), :2]
                keys.append(np.column_stack([np.full(len(to_W), float(sid)), xy]))
                local.append(to_W)
            self._keys = (np.concatenate(keys), np.concatenate(local))
        return self._keys

    #: a saved DOF matches a local one within this fraction of the smallest mesh edge (two
    #: distinct P2 DOFs of one sub-space are at least half an edge apart); coordinates tabulated
    #: on another partition differ by round-off (rounding them to 12 decimals, as before, split
    #: a key across partitions and left the other rank waiting in MUMPS)
    MATCH_TOL = 1e-3

    def _restore(self, start: dict, functions) -> None:
        """Put a checkpoint's global arrays into this partition's local DOFs: each local DOF
        takes the saved DOF of its sub-space nearest to it (KD-tree), which must lie within
        ``MATCH_TOL`` of the smallest edge and be the only one that close. Any rank that cannot
        match every DOF makes every rank refuse, with the same line (ConfigError, exit 2)."""
        from scipy.spatial import cKDTree

        from ridge.problem.schema import ConfigError

        keys, local = self._dof_keys()
        saved = np.asarray(start["dof_keys"], dtype=float)
        tol = self.MATCH_TOL * float(self.info["mesh"]["h_smallest"])
        n_global = self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs
        rows = np.empty(len(keys), dtype=np.int64)
        problem = None
        if len(saved) != n_global:
            problem = f"it holds {len(saved)} DOFs, this mesh {n_global}"
        names = ("u_x", "u_y", "p")
        for sid in range(3):
            if problem:
                break
            mine = np.nonzero(keys[:, 0] == sid)[0]
            theirs = np.nonzero(saved[:, 0] == sid)[0]
            if len(mine) == 0:
                continue
            if len(theirs) < 2:
                problem = f"no saved DOFs of {names[sid]}"
                break
            dist, idx = cKDTree(saved[theirs, 1:]).query(keys[mine, 1:], k=2)
            bad = (dist[:, 0] > tol) | (dist[:, 1] <= tol)
            if bad.any():
                i = int(np.argmax(bad))
                x, y = keys[mine[i], 1:]
                problem = (f"the {names[sid]} DOF at ({x:.6g}, {y:.6g}) has "
                           + ("no saved DOF" if dist[i, 0] > tol else "two saved DOFs")
                           + f" within {tol:.2g}")
                break
            rows[mine] = theirs[idx[:, 0]]
        problems = [p for p in self.comm.allgather(problem) if p]
        if problems:
            raise ConfigError(f"--resume: the checkpoint does not match this mesh: {problems[0]}")
        arm_names = ("u", "w", "du") + tuple(f"w_{i}" for i in range(1, len(functions) - 2))
        for f, name in zip(functions, arm_names):
            f.x.array[local] = np.asarray(start[name])[rows]  # owned and ghost: all consistent

    def _release_iteration(self):
        """Destroy the GMRES solver and its python preconditioner now: left to interpreter
        shutdown, petsc4py would destroy them after PETSc is finalised (segfault at exit)."""
        if self._ksp_iter is not None:
            self._ksp_iter.destroy()
            self._ksp_iter = None

    def _run(self, start: dict | None) -> Iterator[tuple[float, Profile]]:
        from dolfinx import fem

        p = self.params
        material = self.config.material
        arms = material.arms
        G = material.G_inf
        W = self.W
        rhs = self.F1.duplicate()
        self._rhs = rhs  # attributes, all of the run's PETSc objects: close() destroys them
        t_run = time.perf_counter()
        writer = _FieldWriter(self, resume=start and (int(start["step"]),
                                                   self.grid.times[int(start["step"])])) \
            if self.fields_dir is not None and self.config.output.fields else None
        snapshots = sorted(set(float(s) for s in self.config.output.snapshots))

        def set_rhs(force, history=None):
            # rhs = Γ F₁ − K history   (K has zero rows on the clamped DOFs)
            self.F1.copy(rhs)
            rhs.scale(force)
            if history is not None:
                self.K.mult(history, self._Kh)
                rhs.axpy(-1.0, self._Kh)

        self._Kh = self.F1.duplicate()
        u_prev, u_new = fem.Function(W), fem.Function(W)
        # Maxwell-arm histories h_i = ε(w_i), one per arm (their pressure parts are unused)
        ws = [fem.Function(W) for _ in arms]
        w = ws[0]
        hist = self.F1.duplicate()
        self._work = [hist, u_prev, u_new, ws]

        if self.case is Case.STATIC:
            self._factorise(G, 0, math.inf)
            set_rhs(self.load_scale)
            self._solve(rhs, u_new, 0, math.inf)
            self.solution = u_new
            prof = self._profile(u_new, 0, math.inf)
            if writer:
                writer.write(u_new, None, math.inf)
                writer.close()
            self.info["timings"]["run"] = time.perf_counter() - t_run
            yield math.inf, prof
            return

        du_prev = fem.Function(W)  # u_n − u_{n−1} (the order-2 recursion's memory)
        du_new = fem.Function(W) if len(arms) > 1 else None  # u_{n+1} − u_n (other arms)
        self._work += [du_prev, du_new]
        dt_prev = None  # the step after 0⁺ has no smooth predecessor: order 1
        jump = arms_jump(arms)
        G1 = sum(a.G for a in arms)  # Σ G_i: the 0⁺ jump's extra modulus (one arm: G1)
        relaxed_start = self.case in (Case.DECAY, Case.MOVING, Case.DRIVEN)
        first_mu = G if relaxed_start else jump.modulus(G)
        if start is None:
            if relaxed_start:  # the relaxed state under the load: μ = G, h = 0
                self._factorise(G, 0, -0.0)
                set_rhs(self.load_scale)
                self._solve(rhs, u_prev, 0, -0.0)

            # 0⁺: Δt → 0, e = b_new = 1 (JUMP), μ = G + Σ G_i; history Σ w_i − Σ G_i u_prev
            self._factorise(jump.modulus(G), 0, 0.0)
            petsc_vec(w).copy(hist)
            hist.axpby(-G1, 1.0, petsc_vec(u_prev))
            for wi in ws[1:]:
                hist.axpy(1.0, petsc_vec(wi))
            set_rhs(self.load_scale * switch(self.case, 0.0), hist)
            self._solve(rhs, u_new, 0, 0.0)
            for a, wi in zip(arms, ws):
                petsc_vec(wi).axpy(a.G, petsc_vec(u_new))
                petsc_vec(wi).axpy(-a.G, petsc_vec(u_prev))
                wi.x.scatter_forward()
            u_prev, u_new = u_new, u_prev
            self._march = (u_prev, ws, du_prev, dt_prev)
            prof = self._profile(u_prev, 0, 0.0)
            if writer and 0.0 in snapshots:
                writer.write(u_prev, ws, 0.0)
            yield 0.0, prof
            done = 0
        else:
            done = int(start["step"])
            self._restore(start, (u_prev, w, du_prev, *ws[1:]))
            dt_prev = float(np.asarray(start["dt_prev"]).ravel()[0]) or None
            # MUMPS analyses the first matrix it factorises and reuses that analysis: analyse
            # the same matrix, with the same work space, as the uninterrupted run last did
            # (the first one, or the one re-analysed after a work-space failure), so every
            # later factor is the same
            mu_a, workspace = np.asarray(start.get("mumps_analysis", (first_mu, self._workspace)))
            self._set_workspace(int(workspace))
            self._factorise(float(mu_a), done, float("nan"))

        order = self.config.time.order
        iterate = self.options.block_start == "iterate"
        T = self.info["timings"]
        for key in ("rhs", "internal_variable", "fields_output"):
            T.setdefault(key, 0.0)
        for step in self.grid.steps():
            if step.index <= done:
                continue
            zs = arms_step(arms, step.dt, dt_prev, order)
            z = zs.steps[0]
            new, old = zs.new, zs.old  # G_i b_new,i and G_i b_old,i
            mu = zs.modulus(G)
            iterated = False
            if mu != self._mu:
                # the rest of the block (step ratio 1) fixes the factorised matrix; a first
                # step with another μ is then solved by GMRES on that factorisation
                mu_rest = arms_step(arms, step.dt, step.dt, order).modulus(G)
                if iterate and self.grid.blocks[step.block].n > 1 and mu_rest != mu:
                    if mu_rest != self._mu:
                        self._factorise(mu_rest, step.index, step.t)
                    iterated = True
                else:
                    self._factorise(mu, step.index, step.t)
            # the states the recursion reads at a material point, to t_{n+1}'s mesh (ridge.fem.travel)
            self._carry_history(step.t, (u_prev, *ws, du_prev))
            # history Σ_i [e_i w_i,n − G_i b_new,i u_n + G_i b_old,i (u_n − u_{n−1})]:
            # one vector update per extra arm, one SpMV (K hist) for all of them
            t_h = time.perf_counter()
            petsc_vec(w).copy(hist)
            hist.axpby(-sum(new), z.decay, petsc_vec(u_prev))
            for zi, wi in zip(zs.steps[1:], ws[1:]):
                hist.axpy(zi.decay, petsc_vec(wi))
            if any(o != 0.0 for o in old):
                hist.axpy(sum(old), petsc_vec(du_prev))
            self._load_vector(step.t)
            set_rhs(self.load_scale * switch(self.case, step.t), hist)
            T["rhs"] += time.perf_counter() - t_h
            if iterated:
                self._solve_iterated(mu, rhs, u_new, step.index, step.t)
            else:
                self._solve(rhs, u_new, step.index, step.t)
            # w_i,n+1 = e_i w_i,n + G_i [b_new,i (u_{n+1} − u_n) + b_old,i (u_n − u_{n−1})]
            t_h = time.perf_counter()
            if du_new is not None:  # the other arms: w_i ← e_i w_i + G_i b_new,i Δu (+ b_old)
                petsc_vec(u_new).copy(petsc_vec(du_new))
                petsc_vec(du_new).axpy(-1.0, petsc_vec(u_prev))
                for zi, n_i, o_i, wi in zip(zs.steps[1:], new[1:], old[1:], ws[1:]):
                    petsc_vec(wi).axpby(n_i, zi.decay, petsc_vec(du_new))
                    if o_i != 0.0:
                        petsc_vec(wi).axpy(o_i, petsc_vec(du_prev))
            petsc_vec(w).scale(z.decay)
            if z.b_old != 0.0:
                petsc_vec(w).axpy(old[0], petsc_vec(du_prev))
            petsc_vec(u_new).copy(petsc_vec(du_prev))
            petsc_vec(du_prev).axpy(-1.0, petsc_vec(u_prev))
            petsc_vec(w).axpy(new[0], petsc_vec(du_prev))
            T["internal_variable"] += time.perf_counter() - t_h
            u_prev, u_new = u_new, u_prev
            dt_prev = step.dt
            self.solution = u_prev
            self._march = (u_prev, ws, du_prev, dt_prev)
            prof = self._profile(u_prev, step.index, step.t)
            if writer and any(abs(step.t - s) <= 1e-9 * max(1.0, s) for s in snapshots):
                t_h = time.perf_counter()
                for wi in ws:
                    wi.x.scatter_forward()
                writer.write(u_prev, ws, step.t)
                T["fields_output"] += time.perf_counter() - t_h
            self.info["timings"]["run"] = time.perf_counter() - t_run
            yield step.t, prof
        self.info["timings"]["run"] = time.perf_counter() - t_run
        if writer:
            writer.close()


def factorisation_gmres(comm, direct_ksp, rtol: float):
    """GMRES to ``rtol`` (at most 60 iterations), preconditioned by one back-substitution with
    ``direct_ksp``'s factorisation (:class:`_FactorisationPC`): a matrix near the factorised one
    (a block start's ``A_f + μ K``, the poroelastic ``A₀ + θ A_κ``) in a few iterations."""
    from petsc4py import PETSc

    ksp = PETSc.KSP().create(comm)
    ksp.setType("gmres")
    ksp.setTolerances(rtol=rtol, atol=0.0, max_it=60)
    pc = ksp.getPC()
    pc.setType("python")
    pc.setPythonContext(_FactorisationPC(direct_ksp))
    return ksp


class _FactorisationPC:
    """petsc4py python PC: one back-substitution with the block's MUMPS factorisation."""

    def __init__(self, direct_ksp):
        self.direct = direct_ksp

    def apply(self, pc, x, y):
        self.direct.getPC().apply(x, y)


class _FieldWriter:
    """ParaView fields at the snapshots: ``u`` (P2, written as it is), ``p`` (P1) and the
    Maxwell-arm stress ``2h = 2ε(w)`` interpolated into DG1 (exact: ε of P2 is DG1); one
    file series each (:func:`ridge.fem.compat.field_writer`: VTX/ADIOS2 ``.bp`` where dolfinx has
    ADIOS2, else VTK ``.pvd``)."""

    NAMES = ("u", "p", "maxwell_stress")
    _KEYS = {"u": "u", "p": "p", "h": "maxwell_stress"}   # file key -> series name

    def __init__(self, solver: FemSolver, resume: tuple[int, float] | None = None):
        """``resume = (step, t)`` of the checkpoint: the snapshots up to ``t`` are kept, the
        new ones go to series of their own (``NAME_r<step>``). VTK: this writer keeps the
        collection ``NAME.pvd`` of the whole run itself, rewritten (atomically, rank 0) after
        every snapshot — dolfinx's ``VTKFile`` writes its ``.pvd`` only when it is closed, so
        a run killed by SIGKILL had none, and the resume's prune then took every earlier
        snapshot for a stray file and deleted it (fem/pvd.py)."""
        import ufl
        from dolfinx import fem

        from . import pvd

        self.solver = solver
        mesh, W = solver.mesh, solver.W
        d = solver.fields_dir
        d.mkdir(parents=True, exist_ok=True)
        self.tag = f"r{resume[0]}" if resume else None
        fmt = compat.field_format(solver.config.output.field_format)
        vtk = fmt == "vtk"
        if resume and vtk and mesh.comm.rank == 0:
            for n in self.NAMES:
                pvd.prune(d, n, resume[1])
        mesh.comm.barrier()
        # no '.' in a name: VTKFile cuts it at the first dot
        stem = {n: f"{n}_{self.tag}" if self.tag else n for n in self.NAMES}
        self.V, self._V_to_W = compat.collapse(W.sub(0))
        self.Q, self._Q_to_W = compat.collapse(W.sub(1))
        T = compat.tensor_dg_space(mesh, solver.options.element_degree - 1)  # ε of P_k is DG(k−1)
        self.u = fem.Function(self.V, name="u")
        self.p = fem.Function(self.Q, name="p")
        self.h2 = fem.Function(T, name="maxwell_stress_2h")
        self._wu = fem.Function(self.V)
        self._expr = fem.Expression(2 * ufl.sym(ufl.grad(self._wu)),
                                    compat.interpolation_points(T))
        comm = mesh.comm
        self.files = {key: compat.field_writer(comm, d, stem[name], [f], fmt)
                      for key, name, f in (("u", "u", self.u), ("p", "p", self.p),
                                           ("h", "maxwell_stress", self.h2))}
        # VTK: the collection of the whole run, the snapshots kept from before a checkpoint
        # first (prune left NAME.pvd with just those)
        self._vtk = vtk
        self._index = {key: pvd.datasets(d / f"{name}.pvd") if resume and vtk else []
                       for key, name in self._KEYS.items()}
        self.times: list[float] = [t for t, _ in self._index["u"]]
        files = {k: f"{self._KEYS[k]}.pvd" if vtk else f.path.name for k, f in self.files.items()}
        self.solver.info["fields"] = {"dir": str(d), "format": self.files["u"].format,
                                      "files": files, "times": self.times}

    def write(self, state, w, t: float):
        self.u.x.array[:] = state.x.array[self._V_to_W]
        self.p.x.array[:] = state.x.array[self._Q_to_W]
        self._write("u", t)
        self._write("p", t)
        if w is not None:  # the arms' total stress 2 Σ h_i = 2 ε(Σ w_i)
            self._wu.x.array[:] = w[0].x.array[self._V_to_W]
            for wi in w[1:]:
                self._wu.x.array[:] += wi.x.array[self._V_to_W]
            self.h2.interpolate(self._expr)
            self._write("h", t)
        self.times.append(t)

    def _write(self, key: str, t: float) -> None:
        tt, dataset = self.files[key].write(t)
        if self._vtk:
            self._index[key].append((tt, dataset))
            self._save_index(key)

    def _save_index(self, key: str) -> None:
        from . import pvd

        if self.solver.mesh.comm.rank == 0:
            pvd.write_collection(self.solver.fields_dir / f"{self._KEYS[key]}.pvd",
                                 self._index[key])

    def close(self):
        for f in self.files.values():
            f.close()
        self.solver.mesh.comm.barrier()
        if self._vtk:  # dolfinx's own NAME.pvd (an unresumed run) is rewritten: ours is the run
            for key in self.files:
                self._save_index(key)
