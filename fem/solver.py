"""Taylor–Hood P2–P1 solver of the incompressible Zener layer with solid surface tension.

Strong form (FORMULATION §1, dimensionless, ``γs = 1``): on ``Ω = (−L/2, L/2) × (−1, 0)``::

    div σ = 0,  div u = 0,  σ = −p I + 2G ε(u) + 2h,  dh/dt = G1 dε/dt − h/τ  (τ = G/G1)
    u = 0 on the base y = −1 and the ends x = ±L/2;
    σ_xy = 0,  σ_yy = f(x, t) + γs ∂²u_y/∂x²  on the top y = 0,  f = Γ(t) e^{−x²/m²}/(√π m).

Weak form (§3): find ``(u, p)`` with ``u = 0`` on base and ends such that for all ``(v, q)``::

    ∫ 2G ε(u):ε(v) + 2h:ε(v) − p div v − q div u dx + γs ∫_top ∂x u_y ∂x v_y ds = ∫_top f v_y ds

Time stepping: the recursive form of the hereditary integral (Simo & Hughes, *Computational
Inelasticity*, Springer 1998, ch. 10, DOI 10.1007/b98904), with the coefficients of
:func:`ridge.zener.zener_step` shared by every solver of the project::

    h_{n+1} = e h_n + G1 [b_new (ε_{n+1} − ε_n) + b_old (ε_n − ε_{n−1})],   e = e^{−Δt/τ}

``[time] order = 1`` is FORMULATION §3 (``b_new = β = (τ/Δt)(1 − e)``, ``b_old = 0``: strain
linear over a step); ``order = 2`` (default) interpolates the strain quadratically through
three steps, second order for every ``Δt/τ`` (see :mod:`ridge.zener`).

Storage of ``h``: because ``ε`` is linear in ``u`` and the recursion is linear,
``h_n = ε(w_n)`` exactly for the displacement-space vector ``w`` obeying the same recursion,
``w_{n+1} = e w_n + G1 [b_new (u_{n+1} − u_n) + b_old (u_n − u_{n−1})]``. This *is* the DG1 tensor storage of ``h``
(``ε`` of a P2 field is exactly DG1) without its cost: with ``K`` the assembled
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
(``e = b_new = 1``, :data:`ridge.zener.JUMP`): ``μ = G + G1``.

Cases: ``static`` solves ``μ = G``, no history. ``growth`` starts from rest (``u = w = 0``),
``Γ = γ`` for ``t ≥ 0⁺``. ``decay`` starts from the relaxed static state (``u = u_s``,
``w = 0``: the Maxwell arm has relaxed under the constant load) and ``Γ = 0`` for ``t ≥ 0⁺``;
it is integrated directly, not by superposition.

Output: the top-surface profile from :class:`fem.sampling.TopSampler` (the P2 trace gathered on
every rank, derivatives recovered from the five nearest top nodes), identical on all ranks;
ParaView fields (``u`` P2, ``p`` P1, the Maxwell-arm stress ``2h = 2ε(w)`` in DG1) at the
snapshot times, through VTX/ADIOS2 (``.bp``) where dolfinx has ADIOS2, else ``VTKFile``
(``.pvd``). The differences between dolfinx releases live in :mod:`fem.compat`.
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path
from typing import Iterator

import numpy as np

from ridge.config import RunConfig
from ridge.loads import line_force
from ridge.observables import Profile
from ridge.parameters import Case
from ridge.solvers import SolverError
from ridge.timegrid import TimeGrid
from ridge.zener import JUMP, zener_step

from . import compat
from .compat import petsc_vec

__all__ = ["create", "FemSolver"]


def create(config: RunConfig, x: np.ndarray, grid: TimeGrid | None,
           fields_dir: Path | None = None, comm=None) -> "FemSolver":
    """The :mod:`ridge.solvers` entry point."""
    return FemSolver(config, x, grid, fields_dir, comm)


class FemSolver:
    """Builds the mesh, the spaces, the matrices and the sampler; :meth:`run` steps in time."""

    def __init__(self, config: RunConfig, x: np.ndarray, grid: TimeGrid | None,
                 fields_dir: Path | None = None, comm=None):
        from meshes.options import check_against_load

        t_start = time.perf_counter()
        self.config = config
        self.params = p = config.params
        self.case = Case(config.case)
        self.grid = grid
        if self.case is not Case.STATIC and grid is None:
            raise ValueError(f"case {self.case}: a TimeGrid is required")
        self.mesh_options = config.section("mesh")
        self.options = config.section("fem")
        # Bad mesh input fails here, in one line, before gmsh runs.
        mesh_warnings = check_against_load(self.mesh_options, p.m, p.L)
        from mpi4py import MPI
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        if self.comm.rank == 0:
            for msg in mesh_warnings:
                warnings.warn(msg, stacklevel=2)
        self.x = np.asarray(x, dtype=float)
        self.fields_dir = Path(fields_dir) if fields_dir is not None else None
        self.info: dict = {"solver": "fem", "element": "Taylor-Hood P2-P1",
                           "history_storage": "displacement-space vector w, h = eps(w) (= DG1)",
                           "warnings": list(mesh_warnings), "timings": {}}
        self.info["mpi_ranks"] = self.comm.size
        self._setup()
        self.info["timings"]["setup"] = time.perf_counter() - t_start

    # --- building ---------------------------------------------------------------------------
    def _setup(self):
        import dolfinx.fem.petsc as fpetsc
        import ufl
        from dolfinx import fem
        from petsc4py import PETSc

        from meshes.builder import load_mesh

        from .sampling import TopSampler

        # before PETSc reads the options (at its first Krylov work vectors): a resumed run
        # equals the uninterrupted one bit for bit
        compat.reproducible_krylov()
        p, T = self.params, self.info["timings"]
        t0 = time.perf_counter()
        mesh, _cell_tags, facet_tags, groups, minfo = load_mesh(self.comm, self.mesh_options, p.L)
        T["mesh"] = time.perf_counter() - t0
        self.mesh = mesh
        self.info["mesh"] = minfo
        self.info["cells"] = minfo["cells"]
        self.info["min_angle_deg"] = minfo["min_angle_deg"]

        t0 = time.perf_counter()
        W = compat.taylor_hood_space(mesh, 2)  # P2 vector × P1
        self.W = W
        V, _ = compat.collapse(W.sub(0))
        self.V = V
        self.info["dofs"] = int(W.dofmap.index_map.size_global * W.dofmap.index_map_bs)

        fdim = mesh.topology.dim - 1
        clamped = np.concatenate([facet_tags.indices[facet_tags.values == groups[g]]
                                  for g in ("base", "ends")])
        zero = fem.Function(V)
        dofs = fem.locate_dofs_topological((W.sub(0), V), fdim, clamped)
        self.bcs = [fem.dirichletbc(zero, dofs, W.sub(0))]

        u, pr = ufl.TrialFunctions(W)
        v, q = ufl.TestFunctions(W)
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)
        ds_top = ds(groups["top"])
        eps = ufl.sym
        k_form = ufl.inner(2 * eps(ufl.grad(u)), eps(ufl.grad(v))) * ufl.dx
        # pressure coupling and surface tension γs ∫ ∂x u_y ∂x v_y (γs = 1 in these units)
        b_form = (-pr * ufl.div(v) - q * ufl.div(u)) * ufl.dx \
            + 1.0 * ufl.Dx(u[1], 0) * ufl.Dx(v[1], 0) * ds_top
        xc = ufl.SpatialCoordinate(mesh)
        gauss = ufl.exp(-(xc[0] / p.m) ** 2) / (math.sqrt(math.pi) * p.m)
        deg = self.options.load_quadrature
        f_form = gauss * v[1] * ds(groups["top"], metadata={"quadrature_degree": deg})
        load_check = gauss * ds(groups["top"], metadata={"quadrature_degree": deg})

        a_pattern = fem.form(k_form + b_form)
        self._k_form, self._b_form = fem.form(k_form), fem.form(b_form)
        f_compiled = fem.form(f_form)
        T["forms"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self.K = fpetsc.create_matrix(a_pattern)
        compat.assemble_matrix(self.K, self._k_form, bcs=self.bcs, diagonal=0.0)
        self.K.assemble()
        self.A_base = fpetsc.create_matrix(a_pattern)
        compat.assemble_matrix(self.A_base, self._b_form, bcs=self.bcs, diagonal=1.0)
        self.A_base.assemble()
        self.A = self.A_base.duplicate(copy=True)
        self.F1 = compat.create_vector(W)
        with self.F1.localForm() as loc:
            loc.set(0.0)
        fpetsc.assemble_vector(self.F1, f_compiled)
        self.F1.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(self.F1, self.bcs)
        integral = self.comm.allreduce(fem.assemble_scalar(fem.form(load_check)))
        self.info["load_integral_error"] = float(integral - 1.0)
        T["assembly"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self.sampler = TopSampler(W, facet_tags, groups["top"], self.x, self.options.slope)
        T["sampler"] = time.perf_counter() - t0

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
        # MUMPS controls reach the factor only through the options database
        prefix = f"ridge_fem_{id(self)}_"
        ksp.setOptionsPrefix(prefix)
        if self.options.mumps_ordering != "auto":
            orders = {"amd": 0, "amf": 2, "scotch": 3, "pord": 4, "metis": 5, "qamd": 6}
            PETSc.Options()[f"{prefix}mat_mumps_icntl_7"] = orders[self.options.mumps_ordering]
        # ICNTL(14): extra work space over the analysis' estimate. The analysis is done once,
        # for the first matrix; LDLᵀ pivoting of later ones (μ from G + G1 down to G) can need
        # more: MUMPS failed with INFOG(1) = −9 at G = 0.01 with its default 20 %.
        PETSc.Options()[f"{prefix}mat_mumps_icntl_14"] = self.options.mumps_workspace_percent
        ksp.setFromOptions()
        self.ksp = ksp
        self._pc = pc
        self._mu = None
        self._ksp_iter = None
        self._march = None
        self.info["factorisations"] = 0
        self.info["solves"] = 0
        T["factorise"] = 0.0
        T["solve"] = 0.0
        T["sample"] = 0.0

    # --- linear algebra ---------------------------------------------------------------------
    def _factorise(self, mu: float, step: int, t: float):
        """``A = μ K + B + S`` on the fixed pattern, then a MUMPS numeric factorisation."""
        from petsc4py import PETSc

        t0 = time.perf_counter()
        same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
        self.A_base.copy(self.A, structure=same)
        self.A.axpy(mu, self.K, structure=same)
        try:
            self.ksp.setOperators(self.A)
            self.ksp.setUp()
        except PETSc.Error as exc:
            raise SolverError(f"MUMPS factorisation failed ({self._mumps_info()}; {exc})",
                              step, t) from None
        self._mu = mu
        self.info["factorisations"] += 1
        self.info["timings"]["factorise"] += time.perf_counter() - t0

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

    def _solve_iterated(self, mu: float, rhs, out, step: int, t: float):
        """Solve ``(μ K + B + S) x = rhs`` by GMRES preconditioned with the current
        factorisation of ``(μ_f K + B + S)``: the preconditioned operator is
        ``I + (μ − μ_f) A_f⁻¹ K``, its spectrum within ``|μ − μ_f|/μ_f ≤ 0.12`` of 1 for the
        order-2 block starts (step ratio 2), so a few back-substitutions reach ``rtol``."""
        from petsc4py import PETSc

        t0 = time.perf_counter()
        if self._ksp_iter is None:
            self.A_iter = self.A_base.duplicate(copy=True)
            ksp = PETSc.KSP().create(self.comm)
            ksp.setType("gmres")
            ksp.setTolerances(rtol=self.options.block_start_rtol, atol=0.0, max_it=60)
            pc = ksp.getPC()
            pc.setType("python")
            pc.setPythonContext(_FactorisationPC(self.ksp))
            self._ksp_iter = ksp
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

    def _profile(self, state, step: int, t: float) -> Profile:
        t0 = time.perf_counter()
        s = self.sampler.sample(state.x.array)
        prof = Profile(x=self.x, ux=s["ux"], uy=s["uy"], slope=s["slope"], dux=s["dux"])
        self.info["timings"]["sample"] += time.perf_counter() - t0
        if self.options.check_finite and not prof.finite():
            raise SolverError("non-finite displacement (NaN/inf) in the solution", step, t)
        return prof

    # --- stepping ---------------------------------------------------------------------------
    def run(self, start: dict | None = None) -> Iterator[tuple[float, Profile]]:
        """``(inf, profile)`` for static; ``(0.0, profile at 0⁺)`` then one per grid step.

        ``start``: a checkpoint (``{"step": k, **self.state()}`` of the same run on the same
        ranks): continue after step ``k``, yielding only the later steps."""
        try:
            yield from self._run(start)
        finally:
            self._release_iteration()

    def state(self) -> dict:
        """The marching state after the last yielded step (checkpoints): ``u_n``, the history
        ``w_n``, ``u_n − u_{n−1}`` and the last step — global arrays, the same on every rank,
        keyed by the DOFs' (sub-space, x, y) so that a run resumes on another partition (the
        mesh partitioner is not deterministic across runs) or another number of ranks."""
        if self._march is None:
            raise RuntimeError("state(): no step has been taken")
        u, w, du, dt_prev = self._march
        keys, local = self._dof_keys()
        imap = self.W.dofmap.index_map
        owned = local < imap.size_local * self.W.dofmap.index_map_bs  # ghosts may be stale
        values = np.column_stack([f.x.array[local[owned]] for f in (u, w, du)])
        all_keys = np.concatenate(self.comm.allgather(keys[owned]))
        all_values = np.concatenate(self.comm.allgather(values))
        order = np.lexsort(all_keys.T[::-1])
        all_keys, all_values = all_keys[order], all_values[order]
        return {"dof_keys": all_keys, "u": all_values[:, 0], "w": all_values[:, 1],
                "du": all_values[:, 2], "dt_prev": np.array([0.0 if dt_prev is None else dt_prev])}

    def _dof_keys(self):
        """``(sub-space id, x, y)`` of every local DOF of ``W`` (owned and ghost), rounded to
        1e-12, and their local indices: a name for each DOF that no partition changes."""
        if getattr(self, "_keys", None) is None:
            keys, local = [], []
            for sid, sub in enumerate((self.W.sub(0).sub(0), self.W.sub(0).sub(1), self.W.sub(1))):
                S, to_W = compat.collapse(sub)
                xy = S.tabulate_dof_coordinates()[: len(to_W), :2]
                keys.append(np.column_stack([np.full(len(to_W), float(sid)), np.round(xy, 12)]))
                local.append(to_W)
            self._keys = (np.concatenate(keys), np.concatenate(local))
        return self._keys

    def _restore(self, start: dict, functions) -> None:
        """Put a checkpoint's global arrays into this partition's local DOFs."""
        keys, local = self._dof_keys()
        table = {tuple(k): i for i, k in enumerate(np.asarray(start["dof_keys"]))}
        try:
            rows = np.array([table[tuple(k)] for k in keys])
        except KeyError as exc:
            raise SolverError(f"checkpoint does not match this mesh (DOF at {exc} missing)") from None
        for f, name in zip(functions, ("u", "w", "du")):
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
        G, G1, tau = p.G, p.G1, p.tau
        W = self.W
        rhs = self.F1.duplicate()
        t_run = time.perf_counter()
        writer = _FieldWriter(self) if self.fields_dir is not None and \
            self.config.output.fields else None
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
        w = fem.Function(W)  # Maxwell-arm history: h = ε(w)   (its pressure part is unused)
        hist = self.F1.duplicate()

        if self.case is Case.STATIC:
            self._factorise(G, 0, math.inf)
            set_rhs(p.gamma)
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
        dt_prev = None  # the step after 0⁺ has no smooth predecessor: order 1
        first_mu = G if self.case is Case.DECAY else G + G1 * JUMP.b_new
        if start is None:
            if self.case is Case.DECAY:  # the relaxed state under the load: μ = G, h = 0
                self._factorise(G, 0, -0.0)
                set_rhs(p.gamma)
                self._solve(rhs, u_prev, 0, -0.0)

            # 0⁺: Δt → 0, e = b_new = 1 (JUMP), μ = G + G1; history e w − G1 u_prev = −G1 u_prev
            self._factorise(G + G1 * JUMP.b_new, 0, 0.0)
            petsc_vec(w).copy(hist)
            hist.axpby(-G1, 1.0, petsc_vec(u_prev))
            set_rhs(line_force(self.case, p.gamma, 0.0), hist)
            self._solve(rhs, u_new, 0, 0.0)
            petsc_vec(w).axpy(G1, petsc_vec(u_new))
            petsc_vec(w).axpy(-G1, petsc_vec(u_prev))
            w.x.scatter_forward()
            u_prev, u_new = u_new, u_prev
            self._march = (u_prev, w, du_prev, dt_prev)
            prof = self._profile(u_prev, 0, 0.0)
            if writer and 0.0 in snapshots:
                writer.write(u_prev, w, 0.0)
            yield 0.0, prof
            done = 0
        else:
            done = int(start["step"])
            self._restore(start, (u_prev, w, du_prev))
            dt_prev = float(np.asarray(start["dt_prev"]).ravel()[0]) or None
            # MUMPS analyses the first matrix it factorises and reuses that analysis: analyse
            # the same matrix as the uninterrupted run did, so every later factor is the same
            self._factorise(first_mu, done, float("nan"))

        order = self.config.time.order
        iterate = self.options.block_start == "iterate"
        T = self.info["timings"]
        for key in ("rhs", "internal_variable", "fields_output"):
            T.setdefault(key, 0.0)
        for step in self.grid.steps():
            if step.index <= done:
                continue
            z = zener_step(step.dt, tau, dt_prev, order)
            mu = G + G1 * z.b_new
            iterated = False
            if mu != self._mu:
                # the rest of the block (step ratio 1) fixes the factorised matrix; a first
                # step with another μ is then solved by GMRES on that factorisation
                mu_rest = G + G1 * zener_step(step.dt, tau, step.dt, order).b_new
                if iterate and self.grid.blocks[step.block].n > 1 and mu_rest != mu:
                    if mu_rest != self._mu:
                        self._factorise(mu_rest, step.index, step.t)
                    iterated = True
                else:
                    self._factorise(mu, step.index, step.t)
            # history e w_n − G1 b_new u_n + G1 b_old (u_n − u_{n−1})
            t_h = time.perf_counter()
            petsc_vec(w).copy(hist)
            hist.axpby(-G1 * z.b_new, z.decay, petsc_vec(u_prev))
            if z.b_old != 0.0:
                hist.axpy(G1 * z.b_old, petsc_vec(du_prev))
            set_rhs(line_force(self.case, p.gamma, step.t), hist)
            T["rhs"] += time.perf_counter() - t_h
            if iterated:
                self._solve_iterated(mu, rhs, u_new, step.index, step.t)
            else:
                self._solve(rhs, u_new, step.index, step.t)
            # w_{n+1} = e w_n + G1 [b_new (u_{n+1} − u_n) + b_old (u_n − u_{n−1})]
            t_h = time.perf_counter()
            petsc_vec(w).scale(z.decay)
            if z.b_old != 0.0:
                petsc_vec(w).axpy(G1 * z.b_old, petsc_vec(du_prev))
            petsc_vec(u_new).copy(petsc_vec(du_prev))
            petsc_vec(du_prev).axpy(-1.0, petsc_vec(u_prev))
            petsc_vec(w).axpy(G1 * z.b_new, petsc_vec(du_prev))
            T["internal_variable"] += time.perf_counter() - t_h
            u_prev, u_new = u_new, u_prev
            dt_prev = step.dt
            self.solution = u_prev
            self._march = (u_prev, w, du_prev, dt_prev)
            prof = self._profile(u_prev, step.index, step.t)
            if writer and any(abs(step.t - s) <= 1e-9 * max(1.0, s) for s in snapshots):
                t_h = time.perf_counter()
                w.x.scatter_forward()
                writer.write(u_prev, w, step.t)
                T["fields_output"] += time.perf_counter() - t_h
            self.info["timings"]["run"] = time.perf_counter() - t_run
            yield step.t, prof
        self.info["timings"]["run"] = time.perf_counter() - t_run
        if writer:
            writer.close()


class _FactorisationPC:
    """petsc4py python PC: one back-substitution with the block's MUMPS factorisation."""

    def __init__(self, direct_ksp):
        self.direct = direct_ksp

    def apply(self, pc, x, y):
        self.direct.getPC().apply(x, y)


class _FieldWriter:
    """ParaView fields at the snapshots: ``u`` (P2, written as it is), ``p`` (P1) and the
    Maxwell-arm stress ``2h = 2ε(w)`` interpolated into DG1 (exact: ε of P2 is DG1); one
    file series each (:func:`fem.compat.field_writer`: VTX/ADIOS2 ``.bp`` where dolfinx has
    ADIOS2, else VTK ``.pvd``)."""

    def __init__(self, solver: FemSolver):
        import ufl
        from dolfinx import fem

        self.solver = solver
        mesh, W = solver.mesh, solver.W
        d = solver.fields_dir
        d.mkdir(parents=True, exist_ok=True)
        self.V, self._V_to_W = compat.collapse(W.sub(0))
        self.Q, self._Q_to_W = compat.collapse(W.sub(1))
        T = compat.tensor_dg_space(mesh, 1)
        self.u = fem.Function(self.V, name="u")
        self.p = fem.Function(self.Q, name="p")
        self.h2 = fem.Function(T, name="maxwell_stress_2h")
        self._wu = fem.Function(self.V)
        self._expr = fem.Expression(2 * ufl.sym(ufl.grad(self._wu)),
                                    compat.interpolation_points(T))
        comm = mesh.comm
        self.files = {key: compat.field_writer(comm, d, name, [f])
                      for key, name, f in (("u", "u", self.u), ("p", "p", self.p),
                                           ("h", "maxwell_stress", self.h2))}
        self.times: list[float] = []
        self.solver.info["fields"] = {"dir": str(d), "format": self.files["u"].format,
                                      "files": {k: f.path.name for k, f in self.files.items()},
                                      "times": self.times}

    def write(self, state, w, t: float):
        self.u.x.array[:] = state.x.array[self._V_to_W]
        self.p.x.array[:] = state.x.array[self._Q_to_W]
        self.files["u"].write(t)
        self.files["p"].write(t)
        if w is not None:
            self._wu.x.array[:] = w.x.array[self._V_to_W]
            self.h2.interpolate(self._expr)
            self.files["h"].write(t)
        self.times.append(t)

    def close(self):
        for f in self.files.values():
            f.close()
