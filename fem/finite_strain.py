"""Finite-strain FEM: the incompressible neo-Hookean layer with solid surface tension on the
deformed surface (docs/theory/finite_strain.md), beside the linear solver of :mod:`ridge.fem.solver`.

Chosen by ``[fem] kinematics = "finite"``; it shares the mesh (:mod:`meshes`), the top-surface
sampling (:class:`ridge.fem.sampling.TopSampler`), the driver and the outputs with the linear FEM.
Its own settings are the ``[finite]`` section (:mod:`ridge.fem.finite_options`).

Model (reference coordinates ``X`` on ``Ω₀ = (−L/2, L/2) × (−1, 0)``, units of docs/theory/layer.md: ``γs = 1``).
Plane strain, ``F = I + ∇u``, ``C = FᵀF``, ``J = det F``; the stationary point of::

    Π(u, p) = ∫Ω₀ [G/2 (tr C − 2 − 2 ln J) − p (J − 1)] dX  +  γs ∫_top (|F e_x| − 1) dX  −  W_load

— the incompressible neo-Hookean solid (Ogden, *Non-linear Elastic Deformations*, 1984;
plane strain: ``tr C − 3`` of the 3D law with ``F₃₃ = 1``) with the pressure ``p`` the multiplier
of ``J = 1`` and the solid surface energy on the **deformed** length ``|F e_x| dX``. On
``J = 1`` the term ``−G ln J`` vanishes: it only shifts ``p`` by ``G`` so that the unloaded
state is stress-free with ``p = 0`` (docs/theory/finite_strain.md's ``Π`` with ``p`` → ``p + G``, the same
solution). First Piola stress ``P = G (F − F⁻ᵀ) − p cof F``. Linearised about ``u = 0``:
``P ≈ 2G ε(u) − p I`` and ``δ|F e_x| ≈ ∂X v_x + ∂X u_y ∂X v_y`` — exactly the discrete weak form
of docs/theory/fem.md#weak-form on the same mesh (``∫_top ∂X v_x = 0`` between clamped ends). The
alternative ``−(p + G)(J − 1)`` differs in the linearisation by ``G ∫ div u div v``, which
Taylor–Hood makes small but not zero (measured: a relative 2e-4 offset from the linear FEM
that does not vanish as γ → 0); hence ``ln J``,
which `tests/test_finite_strain.py` checks (finite → linear with order 1 in γ).

Line force (``[finite] load``), vertical, of total ``Γ`` (the liquid pulls straight up):

- ``"reference"``: a dead load ``Γ g(X)`` per unit reference length, ``g`` the Gaussian of
  :func:`ridge.problem.loads.gaussian`;
- ``"deformed"`` (default): the Gaussian sits where the contact line **is**: a force
  ``Γ g(x)`` per unit deformed horizontal length at the deformed position ``x = X + u_x``, i.e.
  ``Γ g(X + u_x) (1 + ∂X u_x)`` per unit reference length (total exactly ``Γ`` while ``x(X)`` is
  monotone). Not conservative: the Newton matrix is the Gateaux derivative of the residual
  (``ufl.derivative``), nonsymmetric, factorised by MUMPS LU.

- ``"point"``: the ``m → 0`` limit itself, as de Pascalis et al. apply it in FreeFem++
  (*Soft Matter* 14, 2018; the contact line a point): a dead vertical force ``Γ`` on the
  ``u_y`` DOF of the contact-point vertex ``(0, 0)`` (the mesh has it). The surface tension
  then forms a true corner; ``m`` is unused and the tip angle converges with ``h_min``
  (measured, ``scripts/bench_finite.py``: the corner angle's error is ``O(h_min)``, −2.0e-2,
  −1.8e-3, −1.0e-4 of ``asin(γ/2)`` at ``h_min = 1e-2, 1e-3, 1e-4`` for ``G = 2.7,
  γ = 1.33``). In the continuum the point force meets the two surface tensions only (the
  elastic stress is integrable at the tip), which is the vector Neumann balance.

Quadrature: one rule (``[finite] quadrature_degree``, default 4) for the energy's residual and
its Jacobian. With UFL's per-form estimate (``ln J``, ``√·`` and ``exp`` are not polynomials) the
Jacobian was not the derivative of the residual: measured ``|J δ − (R(w+εδ) − R(w−εδ))/2ε|``
relative 4e-3 at ``G = 1, m = 1e−2, γ = 0.6`` and 1.1 at ``γ = 0.72``, where the line search
failed — the "fold at ``γ²/(8Gm) ≈ 6``" of the first attempt, which was no fold: the tangent
``du_y(0)/dΓ`` stays smooth (0.159 → 0.164) up to it and beyond it once the rule is shared.

Why it matters (issue 16): within the load width the surface tension turns from ``−α`` to
``+α``, and its horizontal components ``±γs (1 − cos α) ≈ ±γ²/8`` are not balanced by the
vertical load: they squeeze the tip horizontally with a strain ``~ γ²/(8 G m)``. Under a dead
load the load stays on the same material, which is squeezed into a spike; under the deformed
load the force stays spread over the width ``m`` of space, whichever material is there.

Newton: PETSc SNES (``newtonls``, line search ``[finite] line_search = "bt"``, MUMPS LU) on the
mixed Taylor–Hood P2–P1 space; continuation in the load ``Γ`` from 0 to ``γ``: a first
increment ``first_step·γ``, grown by ``grow`` after a step that took at most
``easy_iterations``, on a failed step the state restored and the increment just attempted
halved, and the secant predictor from the last two converged loads. A step converges at
``rtol`` times its first residual or ``rtol`` times the norm of the full load vector
(whichever is reached first; ``atol`` floors it), or once the full Newton correction (before
the line search) is at most ``step_tolerance`` of the state's norm — the error-oriented test of
Deuflhard (*Newton Methods for Nonlinear Problems*, Springer 2004, §2.1). The residual tests
alone are not enough: the residual's round-off floor grows with the tip refinement and the tip
strain while the load vector's norm shrinks as the mesh refines (measured at ``G = 0.3,
γ = 0.2, m = 1e−2``, dead load, ``h_min = 2e−5``: floor 3.5e−12 … 9e−12 against
``atol`` = 3.0e−12; steps whose corrections were already 1e−12 of the state ended with SNES
reason −6 (``bt``) or −5 (``basic``), and continuation stopped at γ = 0.175, 0.155 at
``L = 10``). Every step's iterations, SNES reason and residual norms go to
``summary.json`` (``solver_info.continuation``). A load increment below ``min_step·γ`` stops the
run: :class:`ridge.runner.solvers.SolverError` naming the last converged load (exit 1), the fields of
that state written, its tip angle in ``solver_info``.

Output, **in the deformed configuration**: the :class:`ridge.problem.observables.Profile` keeps the
reference abscissa ``x = X`` and the displacements ``u_x(X), u_y(X)`` (so the deformed profile is
``(X + u_x, u_y)``), but its ``slope`` is the slope ``dy/dx = ∂X u_y / (1 + ∂X u_x)`` of the
deformed surface; ``dux = ∂X u_x``. ``tip_alpha`` (degrees): the angle to the horizontal of
the deformed surface, ``atan |dy/dx|``, averaged over the two sides, **extrapolated to the
tip** from outside the load: sampled at the reference points ``X = ±k m``,
``k = 2.5, 5, 10, 20, 40, 80``, the first three whose deformed distance ``|X + u_x|`` is at least
``tip_distance·m`` (default 2.5 m: the Gaussian weight beyond is ``e^{−6.25}``; the tip region is
compressed, so reference and deformed distances differ by up to 3×) are fitted exactly by
``α(d) = α₀ + a d ln d + b d`` — the near-tip form of the slope of a layer with surface tension
under a line force (from ``û_y = f̂/(2G|k| + γs k²)`` at large ``k``: ``−γ/(2γs) + O(x ln x)``) —
and ``tip_alpha = α₀``. ``tip_alpha_raw`` is the plain angle at the first of those points.
For the point load the length ``m`` is replaced by ``h_min`` (the element size at the tip:
samples at ``X = ±k h_min``), and ``tip_alpha_corner`` is the corner itself: the mean of the
one-sided deformed slopes at ``X = 0∓`` (per-element derivatives; error ``O(h_min)``).
Both ``tip_alpha`` and ``neumann_residual`` are ``history.csv`` columns (one row per time).
Measured (``scripts/bench_finite.py``, ``G = 1, γ = 0.2``): the raw angle at 5m is 19 %, 7.8 %,
3.1 % below ``asin(γ/2)`` at ``m = 1e−2, 3e−3, 1e−3`` (the elastic bending ``O(G d ln d)``),
the extrapolated one 0.35 % and 0.76 % at the first two. The vector Neumann residual is
``γ − 2 γs sin(tip_alpha)``. ParaView
fields (``u``, ``p`` in P1) on the deformed mesh.

Pre-stretch (``[material] prestretch = λ``, Masurel et al., *PRL* 122, 248004 (2019),
DOI 10.1103/PhysRevLett.122.248004): the mesh is the layer after a uniform plane-strain stretch
``F₀ = diag(λ, 1/λ)`` along ``x`` (its length ``L`` and thickness 1 are the stretched ones), and
``F = (I + ∇u) F₀`` in the energy. That state is in equilibrium with a traction-free top when
``p₀ = G (λ⁻² − 1)`` (``σ = G(F₀F₀ᵀ − I) − p₀ I``: ``σ_yy = 0``, ``σ_xx = G(λ² − λ⁻²)`` held by the
clamped ends), Newton's starting point. The surface energy is ``γs`` per unit current length
(no Shuttleworth effect). The linear solvers refuse ``λ ≠ 1`` (:mod:`ridge.runner.config`).

Cases: ``static`` here; growth and decay are the finite-strain Zener of
:mod:`ridge.fem.finite_zener` (a subclass adding the arms' history term to this energy), which
:func:`create` picks for them.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Iterator

import numpy as np

from ridge.runner.config import RunConfig
from ridge.problem.observables import Profile
from ridge.problem.parameters import Case
from ridge.problem.schema import ConfigError, number
from ridge.runner.solvers import SolverError

from . import compat

__all__ = ["create", "FiniteStrainSolver", "tip_angles", "TIP_K"]

#: reference distances (units of m) at which the tip angle is sampled
TIP_K = (2.5, 5.0, 10.0, 20.0, 40.0, 80.0)

#: history columns added under a Shuttleworth surface (``[surface] stiffness``; measure)
STRESS_COLUMNS = ("tip_stretch_left", "tip_stretch_right", "stress_neumann_residual")


# --- version-dependent calls go through ridge.fem.compat; the residual assembly below uses only
# positional arguments of set_bc (its keyword names changed after 0.5) ----------------------
def _assemble_residual(b, form, jac_form, bcs, x):
    """``b = R(x)`` with the Dirichlet rows ``x − g`` (Newton on the full vector). No lifting:
    ``g = 0`` and every iterate has ``x = g`` on those DOFs (identity rows in the Jacobian), so
    the lifting term ``A (g − x)`` vanishes; it would cost one more assembly per residual."""
    import dolfinx.fem.petsc as fpetsc
    from petsc4py import PETSc

    with b.localForm() as loc:
        loc.set(0.0)
    fpetsc.assemble_vector(b, form)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fpetsc.set_bc(b, bcs, x, -1.0)


def _assemble_jacobian(A, form, bcs):
    from . import compat

    A.zeroEntries()
    compat.assemble_matrix(A, form, bcs=bcs, diagonal=1.0)
    A.assemble()


# --- measurement -----------------------------------------------------------------------------
def tip_angles(slope_left: float, slope_right: float) -> tuple[float, float, float]:
    """``(α_left, α_right, mean)`` in degrees from the deformed slopes ``dy/dx`` on the two
    sides of the tip (the left side rises towards the tip, the right side falls)."""
    a_l = math.degrees(math.atan(slope_left))
    a_r = math.degrees(math.atan(-slope_right))
    return a_l, a_r, 0.5 * (a_l + a_r)


class FiniteStrainSolver:
    """Mesh, spaces, forms, SNES; :meth:`run` continues the load to ``γ`` and yields the
    static ridge."""

    #: growth/decay: the subclass :class:`ridge.fem.finite_zener.FiniteZenerSolver`
    time_dependent = False

    def __init__(self, config: RunConfig, x: np.ndarray, grid=None,
                 fields_dir: Path | None = None, comm=None):
        from .solver import checked_mesh

        t_start = time.perf_counter()
        self.config = config
        self.params = p = config.params
        if Case(config.case) is not Case.STATIC and not self.time_dependent:
            raise ConfigError(f"case = {config.case.value!r}: this solver is the static one; "
                              "growth and decay are ridge.fem.finite_zener's")
        from ridge.meshes.defaults import finite_reference_base

        self.options = config.section("finite")
        self.fem_options = config.section("fem")
        point = self.options.load == "point"
        # [mesh] zeros from the fixed sizes this solver was verified on, with a zone resolving
        # the load's width (ridge.meshes.defaults.finite_reference_base)
        self.mesh_options = finite_reference_base(config.section("mesh"), None if point else p.m)
        if not point and TIP_K[-1] * p.m >= 0.5 * p.L:
            raise ConfigError(f"[load] m = {number(p.m)}: the finite-strain tip measurement samples up "
                              f"to {number(TIP_K[-1])} m; must be in (0, L/{number(2 * TIP_K[-1])}) = "
                              f"(0, {number(0.5 * p.L / TIP_K[-1])})")
        if point and TIP_K[-1] * self.mesh_options.h_min >= 0.5 * p.L:
            raise ConfigError(f"[mesh] h_min = {number(self.mesh_options.h_min)}: the point-load tip "
                              f"measurement samples up to {number(TIP_K[-1])} h_min; must be in "
                              f"(0, {number(0.5 * p.L / TIP_K[-1])})")
        # the point load has no width to resolve: the mesh is checked against the layer only
        self.comm, mesh_warnings = checked_mesh(self.mesh_options,
                                                p.replace(m=0.25 * p.L) if point else p, comm)
        self.x = np.asarray(x, dtype=float)
        self.fields_dir = Path(fields_dir) if fields_dir is not None else None
        o = self.options
        self.info: dict = {
            "solver": "fem", "kinematics": "finite",
            "model": "incompressible neo-Hookean, plane strain, surface energy on the deformed "
                     "length (docs/theory/finite_strain.md)",
            "element": "Taylor-Hood P2-P1", "load": o.load,
            "configuration": "deformed: profile (x + ux, uy); slope = dy/dx of the deformed "
                             "surface; x is the reference abscissa X",
            "tip_alpha_measured": "extrapolated to the tip from |x| >= tip_distance*m "
                                  "(ridge.fem.finite_strain docstring)",
            "warnings": list(mesh_warnings), "timings": {}, "mpi_ranks": self.comm.size}
        self._setup()
        self.info["timings"]["setup"] = time.perf_counter() - t_start

    # --- building ---------------------------------------------------------------------------
    def _setup(self):
        import dolfinx.fem.petsc as fpetsc
        import ufl
        from dolfinx import fem
        from petsc4py import PETSc

        from ridge.meshes.builder import load_mesh

        from .sampling import TopSampler

        p, o, T = self.params, self.options, self.info["timings"]
        t0 = time.perf_counter()
        mesh, _cells, facet_tags, groups, minfo = load_mesh(self.comm, self.mesh_options, p.L)
        T["mesh"] = time.perf_counter() - t0
        self.mesh, self.info["mesh"] = mesh, minfo
        self.info["cells"] = minfo["cells"]

        t0 = time.perf_counter()
        W = compat.taylor_hood_space(mesh, 2)
        self.W = W
        V, _ = compat.collapse(W.sub(0))
        self.info["dofs"] = int(W.dofmap.index_map.size_global * W.dofmap.index_map_bs)
        from .solver import clamped_bcs

        self.bcs = clamped_bcs(W, V, facet_tags, groups)

        w = fem.Function(W)
        self.w = w
        u, pr = ufl.split(w)
        v, q = ufl.TestFunctions(W)
        # one quadrature rule for the energy, the residual and the Jacobian: UFL would estimate
        # a degree per form (ln J, √·, exp are not polynomials), and the Jacobian of a residual
        # integrated by another rule is not its derivative (measured: a 1.1 relative mismatch
        # of J·δ against the central difference of R at G = 1, m = 1e-2, γ = 0.72, where the
        # line search then failed; 0.4 % at γ = 0.6)
        qd = int(self.options.quadrature_degree)
        dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": qd})
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags,
                         metadata={"quadrature_degree": qd})
        ds_top = ds(groups["top"])
        ds_load = ds(groups["top"], metadata={"quadrature_degree": self.fem_options.load_quadrature})
        I = ufl.Identity(2)
        lam = p.prestretch
        # the mesh is the pre-stretched layer; F maps the unstretched material to the current
        # state: F = (I + ∇u) F₀, F₀ = diag(λ, 1/λ) (det F₀ = 1: J = det(I + ∇u))
        F0 = ufl.as_matrix([[lam, 0.0], [0.0, 1.0 / lam]])
        Fu = I + ufl.grad(u)
        F = Fu * F0
        J = ufl.det(Fu)
        # the modulus of the elastic part: G (static), G∞ + Σ G_i b_new,i in a Zener step
        G = self.mu = fem.Constant(mesh, PETSc.ScalarType(p.G))
        Fx = Fu[:, 0]  # the deformed tangent of the top, per unit (stretched) mesh length
        # Π: neo-Hookean (−G ln J: zero stress at F = I) + multiplier of J = 1 + surface
        # energy (γs = 1)
        tension = self.config.tension
        if tension.stiff or not tension.uniform:
            # Shuttleworth (docs/theory/shuttleworth.md): W_s(λ) = Υ0 (λ − 1) + Λ (λ − 1)²/2
            # per unit *unstretched* length dX₀ = dX/λ₀, λ = λ₀ |F_u e_x| the stretch from the
            # unstretched material; each side its own Υ0, Λ, switched at the material point
            # X = 0 (unequal sides: the point load only, ridge.runner.config)
            lam_s = lam * ufl.sqrt(ufl.inner(Fx, Fx))
            X0 = ufl.SpatialCoordinate(mesh)
            wet = ufl.lt(X0[0], 0.0)
            Lam = tension.stiffness if tension.stiff_uniform else ufl.conditional(
                wet, tension.stiffness_inside, tension.stiffness)
            Ups = 1.0 if tension.uniform else ufl.conditional(wet, tension.inside, 1.0)
            surface = (Ups * (lam_s - 1) + 0.5 * Lam * (lam_s - 1) ** 2) / lam * ds_top
        else:  # γs per unit current length (today's form, kept as it was)
            surface = (ufl.sqrt(ufl.inner(Fx, Fx)) - 1) * ds_top
        energy = (0.5 * G * (ufl.tr(F.T * F) - 2 - 2 * ufl.ln(J)) - pr * (J - 1)) * dx + surface
        history = self._history_energy(mesh, F, dx)  # the Zener arms' known part (or none)
        if history is not None:
            energy = energy + history
        residual = ufl.derivative(energy, w, ufl.TestFunction(W))
        self.Gamma = fem.Constant(mesh, PETSc.ScalarType(0.0))
        X = ufl.SpatialCoordinate(mesh)
        norm = 1.0 / (math.sqrt(math.pi) * p.m)
        self._tip_dof = None
        if o.load == "point":
            # the m → 0 limit: Γ e_y on the u_y DOF of the contact-point vertex (a dead point
            # force on a material point; no Jacobian term). Owned on one rank only.
            Vy, _ = compat.collapse(W.sub(0).sub(1))
            tip = fem.locate_dofs_geometrical(
                (W.sub(0).sub(1), Vy),
                lambda xx: np.isclose(xx[0], 0.0, atol=1e-14) & np.isclose(xx[1], 0.0, atol=1e-14))
            owned = [int(d) for d in tip[0] if d < W.dofmap.index_map.size_local]
            n_tip = self.comm.allreduce(len(owned))
            if n_tip != 1:
                raise SolverError(f"point load: {n_tip} contact-point vertices on the top (need 1)")
            self._tip_dof = owned[0] if owned else None
            force = None
        elif o.load == "reference":
            force = self.Gamma * norm * ufl.exp(-(X[0] / p.m) ** 2)
        else:  # per deformed horizontal length at x = X + u_x
            xd = X[0] + u[0]
            force = self.Gamma * norm * ufl.exp(-(xd / p.m) ** 2) * (1 + ufl.Dx(u[0], 0))
        if force is not None:
            residual = residual - force * v[1] * ds_load
            self._load_form = fem.form(force * v[1] * ds_load)
        jacobian = ufl.derivative(residual, w, ufl.TrialFunction(W))
        self._R = fem.form(residual)
        self._J = fem.form(jacobian)
        # checks: area change ∫(J − 1) (q = 1 lies in P1, so Newton makes it vanish) and the
        # constraint residual ∫ q (J − 1) for every P1 q
        self._area_change = fem.form((J - 1) * dx)
        self._constraint = fem.form(ufl.inner(J - 1, q) * dx)
        self._load_total = fem.form(force * ds_load) if force is not None else None
        # the length that sets where the tip angle is sampled: the load width, or for the
        # point load the element size at the tip (the only length the discrete corner has)
        self.tip_scale = self.mesh_options.h_min if force is None else p.m
        T["forms"] = time.perf_counter() - t0

        # the pre-stretched state: σ = G (F₀F₀ᵀ − I) − p₀ I, traction-free top (σ_yy = 0)
        # gives p₀ = G (λ⁻² − 1); σ_xx = G (λ² − λ⁻²) is carried by the clamped ends
        self.p0 = p.G * (lam ** -2 - 1.0)
        _, Q_to_W = compat.collapse(W.sub(1))
        w.x.array[Q_to_W] = self.p0
        self.info["prestretch"] = {"lambda": lam, "p0": self.p0,
                                   "sigma_xx": p.G * (lam ** 2 - lam ** -2)}
        self.A = fpetsc.create_matrix(self._J)
        self.b = compat.create_vector(W)
        snes = PETSc.SNES().create(self.comm)
        from .solver import options_prefix, petsc_options

        prefix = options_prefix("finite")
        snes.setOptionsPrefix(prefix)
        snes.setType("newtonls")
        self._raised = None  # what a callback raised (_callback)
        snes.setFunction(self._callback(self._snes_residual), self.b)
        snes.setJacobian(self._callback(self._snes_jacobian), self.A)
        # the residual scale of the problem: the load vector at full γ (the residual of u = 0);
        # a step's Newton stops at rtol of its own first residual OR rtol of this scale (a small
        # increment starts near convergence: rtol of its first residual alone would sit below
        # round-off, measured: steps stalling at 2e-12 with rtol·r₀ = 1e-13)
        self.Gamma.value = p.gamma
        if force is None:
            self.load_norm = float(p.gamma)  # one entry Γ
        else:
            w0 = compat.petsc_vec(w).copy()
            compat.petsc_vec(w).set(0.0)  # the load vector: the load form at u = 0
            self.w.x.scatter_forward()
            lv = fpetsc.assemble_vector(self._load_form)
            lv.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            fpetsc.set_bc(lv, self.bcs)
            self.load_norm = float(lv.norm())
            lv.destroy()
            w0.copy(compat.petsc_vec(w))
            w0.destroy()
            self.w.x.scatter_forward()
        self.Gamma.value = 0.0
        atol = max(o.atol, o.rtol * self.load_norm)
        self.info["newton_tolerances"] = {"rtol": o.rtol, "atol": atol,
                                          "load_vector_norm": self.load_norm}
        snes.setTolerances(rtol=o.rtol, atol=atol, stol=0.0, max_it=o.max_iterations)
        self._atol = atol
        # the residual tests above, and the error-oriented one on the full Newton correction
        # (recorded before the line search scales it): _converged, _precheck
        snes.setConvergenceTest(self._callback(self._converged))
        snes.setLineSearchPreCheck(self._callback(self._precheck))
        self._correction = math.inf  # ||δw|| of the last Newton direction
        ksp = snes.getKSP()
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        # petsc4py 3.18: no getLineSearch; read by setFromOptions. The MUMPS work space is read
        # at the first Newton step's factorisation (given in _newton); neither is left behind
        with petsc_options(prefix, {"snes_linesearch_type": o.line_search}):
            snes.setFromOptions()
        ksp.setFromOptions()
        self._prefix = prefix
        self.snes = snes

        t0 = time.perf_counter()
        self.sampler = TopSampler(W, facet_tags, groups["top"], self.x, self.fem_options.slope)
        k = np.array(TIP_K) * self.tip_scale
        self._tip_x = np.concatenate([-k[::-1], k])
        # a point load makes a true corner at X = 0: one-sided (per-element) slopes there, as a
        # quartic through nodes on both sides of the corner would smooth it
        tip_slope = "element" if force is None else self.fem_options.slope
        self.tip_sampler = TopSampler(W, facet_tags, groups["top"], self._tip_x, tip_slope)
        if force is None:  # the one-sided slopes at the corner itself: X = 0∓ (1e-6 h_min in)
            eps = 1e-6 * self.tip_scale
            self.corner_sampler = TopSampler(W, facet_tags, groups["top"],
                                             np.array([-eps, eps]), "element")
        if self.config.tension.stiff or not self.config.tension.uniform:   # (measure)
            self.history_columns = self.history_columns + STRESS_COLUMNS
        T["sampler"] = time.perf_counter() - t0
        for key in ("newton", "sample"):
            T[key] = 0.0

    def _history_energy(self, mesh, F, dx):
        """An extra energy term of the time-dependent subclass (``None``: static)."""
        return None

    # --- SNES callbacks ---------------------------------------------------------------------
    def _callback(self, fn):
        """``fn`` as SNES calls it, keeping what it raises in ``self._raised``: petsc4py turns
        an exception in a callback into the solve's PETSc error (petsc4py 3.22 on Debian 13),
        which :meth:`_newton` would take for a Newton failure and retry with a smaller step: a
        fault in our own code went unseen. :meth:`_newton` raises it again. (A stop, SIGINT or
        SIGTERM, is held to the solve's end: :func:`ridge.runner.stops.held`.)"""
        def call(*args):
            try:
                return fn(*args)
            except BaseException as exc:
                if self._raised is None:
                    self._raised = exc
                raise
        return call

    def _snes_residual(self, snes, x, b):
        from petsc4py import PETSc

        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.petsc_vec(self.w))
        self.w.x.scatter_forward()
        _assemble_residual(b, self._R, self._J, self.bcs, x)
        if self._tip_dof is not None:  # the point load: R = R_int − Γ e_tip
            with b.localForm() as loc:
                loc.array[self._tip_dof] -= float(self.Gamma.value)

    def _snes_jacobian(self, snes, x, A, P):
        _assemble_jacobian(A, self._J, self.bcs)

    # --- when a Newton solve has converged --------------------------------------------------
    #: PETSc's default divergence tolerance (SNESSetDivergenceTolerance): ‖R‖ > 1e4 ‖R₀‖
    DIVTOL = 1e4

    def _precheck(self, x, y):
        """Before the line search: the norm of the full Newton correction ``y`` (the line
        search scales what it takes by λ; ``y`` itself estimates the error of ``x``)."""
        self._correction = y.norm()

    def _step_converged(self, xnorm: float) -> bool:
        """The error-oriented test (Deuflhard, *Newton Methods for Nonlinear Problems*, 2004,
        §2.1): the last full Newton correction is at most ``step_tolerance`` of the state.
        Near the solution the correction is the error of the iterate it was computed at, so
        that iterate (and every point the line search moves to from it) is that close."""
        tol = self.options.step_tolerance
        return tol > 0 and self._correction <= tol * xnorm

    def _converged(self, snes, it, norms):
        """SNES convergence test: the residual ‖R‖ at ``atol`` (``max(atol, rtol ×`` the full
        load vector's norm)) or at ``rtol`` of the step's first ‖R‖ — as PETSc's default test
        — or the error-oriented test of :meth:`_step_converged`. The residual alone cannot
        stop every solve: its round-off floor grows with the tip mesh and the tip strain while
        the load vector's norm shrinks with the mesh (measured, G = 0.3, γ = 0.2, m = 1e−2,
        dead load, h_min = 2e−5: floor 3.5e−12…9e−12 against atol = 3.0e−12, with corrections
        of 1e−12 of the state; steps that had converged ran into reasons −5 and −6)."""
        from petsc4py import PETSc

        R = PETSc.SNES.ConvergedReason
        xnorm, _, fnorm = norms
        if it == 0:
            self._fnorm0, self._correction = fnorm, math.inf
        if not math.isfinite(fnorm):
            return R.DIVERGED_FNORM_NAN
        if fnorm <= self._atol:
            return R.CONVERGED_FNORM_ABS
        if it == 0:
            return R.ITERATING
        if fnorm <= self.options.rtol * self._fnorm0:
            return R.CONVERGED_FNORM_RELATIVE
        if self._step_converged(xnorm):
            return R.CONVERGED_SNORM_RELATIVE
        if fnorm > self.DIVTOL * self._fnorm0:
            return R.DIVERGED_DTOL
        if it >= self.options.max_iterations:
            return R.DIVERGED_MAX_IT
        return R.ITERATING

    # --- measurements -----------------------------------------------------------------------
    #: history columns of :attr:`Profile.extra` (``ridge/problem/result_format.json``: solver_columns)
    history_columns = ("tip_alpha", "neumann_residual")

    def surface_stress(self, stretch) -> np.ndarray:
        """``Υ(λ) = Υ0 + Λ (λ − 1)`` of the left (wetted, ``X < 0``: ``Υ0 = gamma_inside``) and
        right (``Υ0 = 1``) sides at the stretches ``(λ⁻, λ⁺)`` (``Λ = 0``: ``Υ = Υ0``)."""
        t = self.config.tension
        lam = np.asarray(stretch, float)
        return np.array([t.inside, 1.0]) + np.array([t.stiffness_inside, t.stiffness]) * (lam - 1.0)

    def _profile(self, tip: dict | None = None) -> Profile:
        s = self.sampler.sample(self.w.x.array)
        extra = {} if tip is None else {k: tip[k] for k in self.history_columns}
        return Profile(x=self.x, ux=s["ux"], uy=s["uy"], slope=s["slope"] / (1.0 + s["dux"]),
                       dux=s["dux"], extra=extra)

    def measure(self) -> dict:
        """Tip angle, vector Neumann residual and incompressibility of the current state."""
        from dolfinx import fem
        import dolfinx.fem.petsc as fpetsc
        from petsc4py import PETSc

        s = self.tip_sampler.sample(self.w.x.array)
        n = len(TIP_K)
        dydx = s["slope"] / (1.0 + s["dux"])
        left, right = dydx[:n][::-1], dydx[n:]  # both ordered by k
        alpha = np.array([tip_angles(a, b)[2] for a, b in zip(left, right)])
        dist = np.abs(self._tip_x[n:] + s["ux"][n:])
        use = np.flatnonzero(dist >= self.options.tip_distance * self.tip_scale)[:3]
        if len(use) < 3:
            raise SolverError("tip_alpha: fewer than three sample points outside the load")
        d = dist[use]
        coef = np.linalg.solve(np.column_stack([np.ones(3), d * np.log(d), d]), alpha[use])
        a_l, a_r, raw = tip_angles(left[use[0]], right[use[0]])
        alpha = float(coef[0])
        gamma = float(self.Gamma.value)
        c = fpetsc.assemble_vector(self._constraint)
        c.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        area = self.comm.allreduce(fem.assemble_scalar(self._area_change))
        load = gamma if self._load_total is None else \
            self.comm.allreduce(fem.assemble_scalar(self._load_total))
        # only the pressure rows of c are the constraint; its u rows are zero (q-only form)
        out = {"load": gamma, "tip_alpha": alpha, "tip_alpha_raw": raw,
               "tip_alpha_raw_at": float(d[0]), "tip_alpha_left": a_l, "tip_alpha_right": a_r,
               "neumann_residual": gamma - 2.0 * math.sin(math.radians(alpha)),
               "neumann_alpha": math.degrees(math.asin(gamma / 2)) if gamma < 2 else math.nan,
               "linear_alpha": math.degrees(math.atan(gamma / 2)),
               "constraint_residual_max": float(c.norm(PETSc.NormType.NORM_INFINITY)),
               "area_change": float(area), "load_total_error": float(load - gamma),
               "dux_at_tip": float(self._profile().dux[np.argmin(np.abs(self.x))]),
               "tip_scale": self.tip_scale}
        if self._load_total is None:  # the corner: one-sided deformed slopes at X = 0∓
            c0 = self.corner_sampler.sample(self.w.x.array)
            cl, cr = c0["slope"] / (1.0 + c0["dux"])
            out["tip_alpha_corner"] = tip_angles(cl, cr)[2]
            # the surface stretch on each side at the corner, and the angles there
            lam_lr = self.params.prestretch * np.hypot(1.0 + c0["dux"], c0["slope"])
            al, ar = tip_angles(cl, cr)[:2]
        else:  # extrapolated to the tip from the same three points per side as tip_alpha
            lam_all = self.params.prestretch * np.hypot(1.0 + s["dux"], s["slope"])
            A3 = np.column_stack([np.ones(3), d * np.log(d), d])
            fit = lambda vals: float(np.linalg.solve(A3, vals)[0])  # noqa: E731
            lam_lr = np.array([fit(lam_all[n - 1 - use]), fit(lam_all[n + use])])
            al = fit(np.degrees(np.arctan(left[use])))
            ar = fit(np.degrees(np.arctan(-right[use])))
        stress = self.surface_stress(lam_lr)
        if self.config.tension.stiff:  # Υ(λ) > 0 on the computed top (the sampled points)
            prof = self._profile()
            lam_x = self.params.prestretch * np.hypot(1.0 + prof.dux, prof.slope * (1.0 + prof.dux))
            t = self.config.tension
            ups = np.where(self.x < 0, t.inside, 1.0) + np.where(
                self.x < 0, t.stiffness_inside, t.stiffness) * (lam_x - 1.0)
            bad = np.flatnonzero(~(ups > 0))
            if len(bad) or not np.all(stress > 0):
                where = (f"x = {self.x[bad[0]]:.6g} (stretch {lam_x[bad[0]]:.6g})" if len(bad)
                         else f"the tip (stretches {lam_lr[0]:.6g}, {lam_lr[1]:.6g})")
                raise SolverError(f"[surface] stiffness: the surface stress Upsilon(lambda) "
                                  f"<= 0 at {where} at load {gamma:g}: the linear law "
                                  "Upsilon0 + Lambda (lambda - 1) leaves its range there")
        out.update({"tip_stretch_left": float(lam_lr[0]), "tip_stretch_right": float(lam_lr[1]),
                    "tip_stress_left": float(stress[0]), "tip_stress_right": float(stress[1]),
                    "tip_alpha_side_left": float(al), "tip_alpha_side_right": float(ar),
                    "stress_neumann_residual": float(
                        gamma - stress[0] * math.sin(math.radians(al))
                        - stress[1] * math.sin(math.radians(ar)))})
        c.destroy()
        return out

    # --- continuation -----------------------------------------------------------------------
    def _newton(self, load: float) -> tuple[bool, dict]:
        from petsc4py import PETSc

        from ridge.runner import stops

        from .solver import petsc_options

        self.Gamma.value = load
        x = compat.petsc_vec(self.w).copy()
        self.snes.setConvergenceHistory(length=self.options.max_iterations + 1, reset=True)
        t0 = time.perf_counter()
        try:
            with stops.held(), petsc_options(self._prefix, {
                    "mat_mumps_icntl_14": self.fem_options.mumps_workspace_percent}):
                self.snes.solve(None, x)
            reason = self.snes.getConvergedReason()
        except PETSc.Error as exc:
            reason, err = -100, str(exc)
        else:
            err = None
        finally:
            raised, self._raised = self._raised, None
        if raised is not None:  # a fault in a callback: not a Newton failure
            x.destroy()
            raise raised
        self.info["timings"]["newton"] += time.perf_counter() - t0
        residuals = [float(r) for r in self.snes.getConvergenceHistory()[0]]
        its = self.snes.getIterationNumber()
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINE_SEARCH and \
                self._step_converged(x.norm()):
            # the line search failed from a state whose Newton correction is already within
            # step_tolerance (at the residual's floor no step decreases it): that state has
            # converged, and x is at most λ ≤ 1 of that correction away from it
            reason, floor = PETSc.SNES.ConvergedReason.CONVERGED_SNORM_RELATIVE, True
        else:
            floor = False
        ok = reason > 0 and all(math.isfinite(r) for r in residuals)
        if ok:
            x.copy(compat.petsc_vec(self.w))
            self.w.x.scatter_forward()
        x.destroy()
        # correction: the norm of the last full Newton correction (the error estimate)
        rec = {"load": load, "iterations": its, "reason": int(reason), "residuals": residuals,
               "correction": float(self._correction)}
        if floor:
            rec["line_search_failed_at_floor"] = True
        if err:
            rec["error"] = err.splitlines()[0][:200]
        return ok, rec

    def continuation(self, load_from: float = 0.0, load_to: float | None = None,
                     record: dict | None = None, where: str = "") -> list[dict]:
        """Load steps from ``load_from`` to ``load_to`` (default: 0 to ``γ``); raises
        :class:`SolverError` when the increment falls below ``min_step`` of the span (the last
        converged state is kept in ``self.w``). ``record``: the dict that gets the steps
        (default ``info["continuation"]``); ``where``: named in the error (a time step)."""
        o = self.options
        a = float(load_from)
        b = float(self.params.gamma if load_to is None else load_to)
        gamma = b - a  # the span: load(λ) = a + λ (b − a)
        steps: list[dict] = []
        rec_all = {"steps": steps, "failed_attempts": 0, "from": a, "to": b}
        if record is None:
            self.info["continuation"] = rec_all
        else:
            record.update(rec_all)
            rec_all = record
        lam, inc = 0.0, o.first_step
        prev = None  # (lam, vector) of the converged state before the current one
        cur = compat.petsc_vec(self.w).copy()
        while lam < 1.0:
            target = min(1.0, lam + inc)
            if prev is not None:  # secant predictor w = cur + (target − lam)/(lam − lam₀)(cur − w₀)
                s = (target - lam) / (lam - prev[0])
                vec = compat.petsc_vec(self.w)
                cur.copy(vec)
                vec.axpy(s, cur)
                vec.axpy(-s, prev[1])
                self.w.x.scatter_forward()
            ok, rec = self._newton(a + target * gamma)
            rec["from"] = a + lam * gamma  # the converged load it started from
            rec["increment"] = (target - lam) * gamma  # the one attempted (inc, clipped at 1)
            if ok:
                steps.append(rec)
                if prev is None:
                    prev = [lam, cur.copy()]
                else:
                    cur.copy(prev[1])
                    prev[0] = lam
                compat.petsc_vec(self.w).copy(cur)
                lam = target
                if rec["iterations"] <= o.easy_iterations:
                    inc = min(1.0, inc * o.grow)
            else:
                rec_all["failed_attempts"] += 1
                rec_all.setdefault("failures", []).append(rec)
                cur.copy(compat.petsc_vec(self.w))  # back to the last converged state
                self.w.x.scatter_forward()
                self.Gamma.value = a + lam * gamma
                # half the increment attempted: halving inc itself left the target at the end of
                # the span while inc ≥ 2 (1 − λ), the same Newton from the same state again
                inc = 0.5 * (target - lam)
                if inc < o.min_step:
                    rec_all["reached_load"] = a + lam * gamma
                    raise SolverError(
                        f"finite-strain continuation failed{where}: converged up to load step "
                        f"{len(steps)} (gamma = {a + lam * gamma:.6g} of {b:g}); the increment "
                        f"{abs(inc * gamma):.3g} fell below [finite] min_step*|span| = "
                        f"{abs(o.min_step * gamma):.3g} (last attempt: SNES reason "
                        f"{rec['reason']}, {rec['iterations']} iterations)", step=len(steps))
        cur.destroy()
        if prev is not None:
            prev[1].destroy()
        rec_all["reached_load"] = b
        rec_all["load_steps"] = len(steps)
        rec_all["newton_iterations"] = sum(s["iterations"] for s in steps)
        return steps

    def close(self) -> None:
        """Free the SNES, its matrix and vectors now (:func:`ridge.fem.solver.release_petsc`; the
        driver calls it when the run ends)."""
        from .solver import release_petsc

        release_petsc(self)

    def run(self, start: dict | None = None) -> Iterator[tuple[float, Profile]]:
        """``(inf, profile)`` of the static finite-strain ridge."""
        if start is not None:
            raise SolverError("the finite-strain static solve has no checkpoints to resume")
        t_run = time.perf_counter()
        writer = _DeformedFieldWriter(self) if self.fields_dir is not None and \
            self.config.output.fields else None
        try:
            self.continuation()
        except SolverError:
            try:
                self.info["at_failure"] = self.measure()
            except SolverError as exc:  # the state is kept; only its tip angle is undefined
                self.info["at_failure"] = {"error": str(exc)}
            if writer:
                writer.write(math.inf)
            raise
        finally:
            self.info["timings"]["run"] = time.perf_counter() - t_run
        t0 = time.perf_counter()
        self.info["tip"] = m = self.measure()
        prof = self._profile(m)
        self.info["tip_alpha"] = m["tip_alpha"]
        self.info["neumann_residual"] = m["neumann_residual"]
        self.info["timings"]["sample"] += time.perf_counter() - t0
        if self.fem_options.check_finite and not prof.finite():
            raise SolverError("non-finite displacement (NaN/inf) in the solution", 0, math.inf)
        if writer:
            writer.write(math.inf)
        self.info["timings"]["run"] = time.perf_counter() - t_run
        yield math.inf, prof


class _DeformedFieldWriter:
    """``u`` and ``p`` (P1) on the deformed mesh: the geometry is moved by the vertex values of
    ``u`` for the write and moved back after it (files through :func:`ridge.fem.compat.field_writer`:
    ``.pvd`` or ``.bp`` by what dolfinx has)."""

    def __init__(self, solver: FiniteStrainSolver):
        from dolfinx import fem

        self.solver = solver
        mesh, W = solver.mesh, solver.W
        self.V1 = compat.vector_space(mesh, "Lagrange", 1)
        self.Q, self._Q_to_W = compat.collapse(W.sub(1))
        self.V2, self._V_to_W = compat.collapse(W.sub(0))
        self.u2 = fem.Function(self.V2)
        self.u = fem.Function(self.V1, name="u")
        self.p = fem.Function(self.Q, name="p")
        solver.fields_dir.mkdir(parents=True, exist_ok=True)
        geom = compat.geometry_dofmap(mesh)
        dofs = np.array([self.V1.dofmap.cell_dofs(c) for c in range(len(geom))])
        self._geom, self._dofs = geom.ravel(), dofs.ravel()

    def write(self, t: float, tag: str = ""):
        s = self.solver
        mesh = s.mesh
        self.u2.x.array[:] = s.w.x.array[self._V_to_W]
        self.u.interpolate(self.u2)
        self.p.x.array[:] = s.w.x.array[self._Q_to_W]
        shift = np.zeros_like(mesh.geometry.x)
        shift[self._geom, :2] = self.u.x.array.reshape(-1, 2)[self._dofs]
        mesh.geometry.x[:] += shift
        files = []
        try:
            for name, f in ((f"u_deformed{tag}", self.u), (f"p_deformed{tag}", self.p)):
                w = compat.field_writer(mesh.comm, s.fields_dir, name, [f],
                                        compat.field_format(s.config.output.field_format))
                w.write(t)
                w.close()
                files.append(w.path.name)
        finally:
            mesh.geometry.x[:] -= shift
        fields = s.info.setdefault("fields", {"dir": str(s.fields_dir),
                                              "configuration": "deformed", "files": []})
        fields["files"] += files
