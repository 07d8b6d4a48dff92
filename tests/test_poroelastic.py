"""The poroelastic layer (ridge.problem.poroelastic): its surface compliance, the exact solver's
history, the FEM, and the refusals.

Tolerances and where they come from:
- the compliance's limits are two independent derivations of the same number (the 6-mode
  block solve against the incompressible kernel of exact/layer.py at s → ∞, against the
  literature's closed form of the compressible layer at s = 0): round-off of O(1) pieces whose
  sum is ~k² smaller at small k (conditioning ~1/k: measured 6e-11 at k = 1e-2), so 1e-9;
- the block solve against the whole 6×6 by LAPACK: the same system, 1e-10 for k ≥ 0.05
  (measured 1e-13 there; both lose ~1/k³ below, where the modes weigh nothing);
- the half-space closed form against the layer at k ≥ 40: the base's coupling
  e^{−2 min(k, Re n)} ≤ e^{−k} < 1e−17 for s in Talbot's sector (arg s ≤ 148°, Re n ≥ k/2);
- the approach to 0⁺ is a boundary layer √(D/s) thick: C − C(∞) ∝ s^{−1/2}, so the ratio of
  differences over a factor 100 in s is 10 (to the next order, s^{−1}: 1 %);
- the exact history at 0⁺ and t → ∞ is the incompressible ridge at G and the drained static
  ridge: the same quadrature of different amplitudes (Talbot error e^{−1.36·24} ≈ 7e-15 times
  the contour's amplification ~60), so 1e-10;
- the FEM's 0⁺ state is the Taylor–Hood solve of the incompressible layer on the same mesh
  (the three-field system reduces to it exactly): MUMPS round-off, 1e-9; its drained static
  state against an independent displacement-only solve of the compressible layer on the same
  mesh: two discretisations of one problem (mixed P3-P2 against P3 displacements) on the
  coarse mesh, 5e-5 (measured 1.0e-5 in u_y(0)).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from ridge.cli import main
from ridge.exact.layer import K, R
from ridge.exact.solver import FourierLayer
from ridge.problem.parameters import Case
from ridge.problem.poroelastic import (Poroelastic, compressible_layer_compliance,
                                       incompressible_compliance)
from ridge.problem.schema import ConfigError
from ridge.runner.config import load_config, parse_config

POROUS = {"model": "poroelastic", "G": 0.1, "nu": 0.3}
ROOT = Path(__file__).resolve().parent.parent


# --- the compliance ------------------------------------------------------------------------------
def test_instant_compliance_is_the_incompressible_kernel():
    k = np.geomspace(1e-2, 19.9, 80)
    Cy, Cx = incompressible_compliance(k, 0.3)
    ref = K(k) / (2 * 0.3 * k)
    assert np.max(np.abs(Cy / ref - 1)) < 1e-9
    kx = k[k < 10]   # R K decays as e^{-2k}: compared where it is not round-off of O(1/k)
    assert np.max(np.abs(Cx[k < 10] / (R(kx) * ref[k < 10]) - 1)) < 1e-9


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45])
@pytest.mark.parametrize("top", ["drained", "sealed"])
def test_drained_compliance_is_the_compressible_closed_form(nu, top):
    k = np.geomspace(1e-2, 60.0, 90)
    Cy, _ = Poroelastic(0.2, nu, 1.0, top).drained_compliance(k)
    assert np.max(np.abs(Cy / compressible_layer_compliance(k, 0.2, nu) - 1)) < 1e-9


def test_compressible_closed_form_limits():
    """ν = 1/2 is the incompressible kernel; q → 0 the uniaxial strain of a thin film."""
    k = np.geomspace(1e-3, 30.0, 50)
    assert np.max(np.abs(compressible_layer_compliance(k, 0.4, 0.5) / (K(k) / (0.8 * k)) - 1)) < 1e-12
    for nu in (0.0, 0.3):
        c = compressible_layer_compliance(np.array([1e-6]), 0.4, nu)[0]
        assert abs(c / ((1 - 2 * nu) / (2 * 0.4 * (1 - nu))) - 1) < 1e-10


@pytest.mark.parametrize("top", ["drained", "sealed"])
def test_block_solve_against_lapack_and_half_space(top):
    mat = Poroelastic(0.1, 0.3, 2.0, top)
    k = np.geomspace(0.05, 19.9, 40)
    s = np.concatenate([[0.0], (1 + 1j) * np.geomspace(1e-4, 1e8, 25),
                        np.geomspace(1e-3, 1e7, 20) * (-1 + 0.65j)])   # arg 147°: Talbot's
    a, b = mat._layer_compliance(k, s), mat._layer_compliance_lapack(k, s)
    assert np.max(np.abs(a[0] / b[0] - 1)) < 1e-10
    assert np.max(np.abs(a[1] - b[1]) / np.abs(b[0])) < 1e-10
    kh = np.array([40.0, 45.0, 60.0])
    a, b = mat._layer_compliance(kh, s), mat.half_space_compliance(kh, s)
    assert np.max(np.abs(a[0] / b[0] - 1)) < 1e-13


def test_approach_to_the_instant_response_is_a_boundary_layer():
    mat = Poroelastic(0.1, 0.3, 1.0)
    k = np.array([0.5, 2.0, 8.0])
    C0 = mat.instant_compliance(k)[0]
    s = np.array([1e8, 1e10])
    C = mat.surface_compliance(k, s)[0].real
    ratio = (C[:, 0] - C0) / (C[:, 1] - C0)
    assert np.all(np.abs(ratio / 10.0 - 1) < 1e-2)


# --- the exact history ---------------------------------------------------------------------------
def _layer(material=POROUS, talbot_nodes=24):
    cfg = parse_config({"material": material, "fourier": {"talbot_nodes": talbot_nodes}})
    return cfg, FourierLayer(cfg.params, cfg.section("fourier"), material=cfg.material)


def test_exact_limits_zero_plus_and_drained():
    cfg, layer = _layer()
    x = np.array([0.0, 0.05, 1.0])
    grow = layer.fields(Case.GROWTH, np.array([0.0, 1e-9, 400.0]), x)
    inc_cfg = parse_config({"material": {"G": 0.1}})
    inc = FourierLayer(inc_cfg.params).fields(Case.STATIC, None, x)    # the ridge at G
    for name in ("uy", "slope", "ux"):
        scale = np.max(np.abs(inc[name]))
        assert np.max(np.abs(grow[name][0] - inc[name][0])) < 1e-10 * scale, name
        # Talbot just after 0⁺ (t = 1e-9: the boundary layer √(Dt) = 3e-5 has drained little)
        assert np.max(np.abs(grow[name][1] - inc[name][0])) < 1e-3 * scale, name
    static = layer.fields(Case.STATIC, None, x)
    for name in ("uy", "slope", "ux"):
        scale = np.max(np.abs(static[name]))
        assert np.max(np.abs(grow[name][2] - static[name][0])) < 1e-10 * scale, name
    # the drained static ridge from the literature's closed form, on the same quadrature
    k = layer.modes.k
    C = compressible_layer_compliance(k, 0.1, 0.3)
    Wc, _ = layer.rule.weights(np.array([0.0]))
    uy0 = (Wc @ (layer.load_hat * C / (1 + k * k * C))) / math.pi
    assert abs(static["uy"][0, 0] / uy0[0] - 1) < 1e-10


def test_exact_decay_is_static_minus_growth_and_talbot_converged():
    cfg, layer = _layer()
    t = np.geomspace(1e-4, 10.0, 9)
    x = np.array([0.0, 0.05])
    g, d = layer.fields(Case.GROWTH, t, x), layer.fields(Case.DECAY, t, x)
    s = layer.fields(Case.STATIC, None, x)
    assert np.max(np.abs(g["uy"] + d["uy"] - s["uy"])) < 1e-14
    _, fine = _layer(talbot_nodes=36)
    gf = fine.fields(Case.GROWTH, t, x)
    for name in ("uy", "slope", "ux"):
        assert np.max(np.abs(g[name] - gf[name])) < 1e-10 * np.max(np.abs(gf[name])), name
    # growth is monotone from the incompressible to the drained ridge (ν = 0.3: softer)
    assert np.all(np.diff(g["uy"][:, 0]) > 0)


def test_sealed_top_grows_slower():
    """Sealed, the solvent leaves through no face near the tip: the same end, later."""
    t = np.array([0.01, 0.1])
    _, drained = _layer()
    _, sealed = _layer({**POROUS, "top": "sealed"})
    a = drained.fields(Case.GROWTH, t, (0.0,))["uy"][:, 0]
    b = sealed.fields(Case.GROWTH, t, (0.0,))["uy"][:, 0]
    assert np.all(b < a)


# --- input -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("material, where", [
    ({**POROUS, "nu": 0.5}, "[material] nu = 0.5: must be in [0, 0.5); nu = 0.5 (or above) is the incompressible"),
    ({**POROUS, "nu": 0.7}, "is the incompressible layer"),
    ({**POROUS, "nu": -0.1}, "[material] nu = -0.1: must be in [0, 0.5)"),
    ({**POROUS, "nu": float("nan")}, "[material] nu = nan"),
    ({**POROUS, "kappa": -1.0}, "[material] kappa = -1: must be in (0, inf)"),
    ({**POROUS, "D": 0.0}, "[material] D = 0: must be in (0, inf)"),
    ({**POROUS, "D": float("nan")}, "[material] D = nan"),
    ({**POROUS, "D": 1.0, "kappa": 1.0}, "give D or kappa, not both"),
    ({**POROUS, "top": "open"}, "[material] top = 'open': must be one of drained, sealed"),
    ({**POROUS, "G1": 100.0}, "[material] G1: not a key of model = 'poroelastic'"),
])
def test_bad_poroelastic_input_is_one_line(material, where):
    with pytest.raises(ConfigError) as err:
        parse_config({"material": material})
    assert where in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("raw, where", [
    ({"solver": "bem"}, "solver = 'bem' has no poroelastic form"),
    ({"case": "moving", "load": {"velocity": 0.1}}, "case = \"moving\""),
    # the other new physics of this turn, not in the poroelastic compliance or FEM
    ({"case": "driven", "load": {"friction": 1.0, "drive": 0.1}}, "case = \"driven\" is not carried"),
    ({"surface": {"stiffness": 5.0, "stiffness_inside": 5.0}},
     "[surface] stiffness = 5: the poroelastic layer carries a constant solid surface tension only"),
    ({"load": {"theta": 60.0}}, "the poroelastic layer carries the paper's one vertical line"),
    ({"fourier": {"time": "recursion"}}, "[fourier] time = \"recursion\""),
    ({"solver": "fem", "time": {"method": "modal"}}, "[time] method = \"modal\""),
])
def test_what_no_solver_carries_is_refused(raw, where):
    with pytest.raises(ConfigError) as err:
        parse_config({"material": POROUS, **raw})
    assert where in str(err.value) and "\n" not in str(err.value)


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    cfg = str(ROOT / "configs" / "poroelastic_growth.toml")
    code = main(["run", cfg, "--out", str(out), "--quiet", "--set", "material.nu=0.5"])
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err
    assert "incompressible" in err and len(err.strip().splitlines()) == 1
    code = main(["run", cfg, "--out", str(out), "--quiet", "--set", 'solver="bem"'])
    assert code == 2 and not out.exists()


def test_kappa_gives_D():
    cfg = parse_config({"material": {**POROUS, "kappa": 2.0}})
    assert cfg.material.D == pytest.approx(2 * 0.1 * 2.0 * 0.7 / 0.4, rel=1e-15)
    assert cfg.material.kappa == pytest.approx(2.0, rel=1e-15)
    assert cfg.as_dict()["material"]["kappa"] == 2.0


# --- FEM -------------------------------------------------------------------------------------------
fem = pytest.importorskip("dolfinx")   # the FEM tests need FEniCSx (as tests/test_fem.py)
MESH = ["mesh.h_max=0.5"]   # the default P3 size law, coarse bulk: ~9k DOFs


def _run_fem(overrides):
    from ridge.fem.factory import create
    from ridge.problem.observables import surface_grid
    from ridge.time.timegrid import TimeGrid

    cfg = load_config(None, ['solver="fem"'] + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    grid = None if cfg.case.value == "static" else TimeGrid.build(cfg.time, cfg.output.snapshots)
    solver = create(cfg, x, grid, None)
    try:
        return cfg, x, [(t, pr) for t, pr in solver.run()], solver.mesh_options
    finally:
        solver.close()


PORO = ['material.model="poroelastic"', "material.G=0.3", "material.nu=0.3"]


def test_fem_zero_plus_is_the_incompressible_solve():
    cfg, x, hist, mesh = _run_fem(PORO + MESH + ["time.t_end=1e-4", "time.steps_per_block=4"])
    same = [f"mesh.{k}={getattr(mesh, k)}" for k in ("h_min", "rate", "h_max", "tip_rate",
                                                       "tip_radius", "ec_rate", "ec_radius",
                                                       "load_radius", "h_load")]
    _, _, inc, _ = _run_fem(['case="static"', "material.G=0.3"] + same)
    a, b = hist[0][1], inc[0][1]
    for name in ("uy", "slope", "ux"):
        scale = np.max(np.abs(getattr(b, name)))
        assert np.max(np.abs(getattr(a, name) - getattr(b, name))) < 1e-9 * scale, name


def test_fem_drained_static_against_a_displacement_solve_and_exact():
    """The total-pressure form at p = 0 against a displacement-only P3 solve of the same
    compressible layer on the same mesh (assembled here, independent of fem/poroelastic.py)."""
    import dolfinx.fem.petsc as fpetsc
    import ufl
    from dolfinx import fem as dfem
    from petsc4py import PETSc

    from ridge.fem import compat
    from ridge.fem.factory import create
    from ridge.fem.loading import load_form
    from ridge.fem.sampling import TopSampler
    from ridge.problem.observables import surface_grid

    cfg = load_config(None, ['solver="fem"', 'case="static"'] + PORO + MESH)
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    solver = create(cfg, x, None, None)
    try:
        (_, prof), = list(solver.run())
        mesh, tags = solver.mesh, None
        from ridge.meshes.builder import load_mesh
        mesh, _, tags, groups, _ = load_mesh(solver.comm, solver.mesh_options, p.L)
        W = compat.function_space(mesh, compat.mixed_element([
            compat.element("Lagrange", mesh, 3, shape=(2,)), compat.element("Lagrange", mesh, 2)]))
        Vc, to_W = compat.collapse(W.sub(0))   # the sampler's ordering of the P3 displacements
        V = compat.vector_space(mesh, "Lagrange", 3)
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        mat = cfg.material
        eps = lambda w: ufl.sym(ufl.grad(w))
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
        a = (2 * mat.G * ufl.inner(eps(u), eps(v)) + mat.lam * ufl.div(u) * ufl.div(v)) * ufl.dx \
            + ufl.Dx(u[1], 0) * ufl.Dx(v[1], 0) * ds(groups["top"])
        xc = ufl.SpatialCoordinate(mesh)
        f, scale = load_form(cfg.load, xc, v, ds(groups["top"], metadata={"quadrature_degree": 12}))
        fdim = mesh.topology.dim - 1
        clamped = np.concatenate([tags.indices[tags.values == groups[g]] for g in ("base", "ends")])
        bc = dfem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType),
                              dfem.locate_dofs_topological(V, fdim, clamped), V)
        A = fpetsc.assemble_matrix(dfem.form(a), bcs=[bc])
        A.assemble()
        b = fpetsc.assemble_vector(dfem.form(f))
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(b, [bc])
        b.scale(scale)
        ksp = PETSc.KSP().create(mesh.comm)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        ksp.setOperators(A)
        w = dfem.Function(V)
        ksp.solve(b, w.vector if hasattr(w, "vector") else w.x.petsc_vec)
        w.x.scatter_forward()
        wc = dfem.Function(Vc)
        wc.interpolate(w)      # the same element: a copy in the collapsed ordering
        ww = dfem.Function(W)
        ww.x.array[to_W] = wc.x.array
        from ridge.fem.sampling import far_field
        direct = TopSampler(W, tags, groups["top"], x, cfg.section("fem").slope,
                            far=far_field(cfg, solver.mesh_options)).sample(ww.x.array)
        for A_, B_ in ((A, b),):
            A_.destroy(); B_.destroy()
        ksp.destroy()
    finally:
        solver.close()
    i0 = prof.at(0.0)
    assert abs(prof.uy[i0] / direct["uy"][i0] - 1) < 5e-5
    j = prof.at(0.01)
    assert abs(prof.slope[j] / direct["slope"][j] - 1) < 5e-5
    # and the exact drained ridge of the infinite layer (L = 50: the ends are far)
    ex = FourierLayer(cfg.params, material=cfg.material).fields(Case.STATIC, None, [0.0, 0.01])
    assert abs(prof.uy[i0] / ex["uy"][0, 0] - 1) < 1e-4


def test_fem_growth_follows_the_exact_history():
    """Coarse and short: the FEM's growth within 2e-3 of the exact one once the drained
    boundary layer √(Dt) is wider than the top's elements (t ≥ 0.01 here); the benchmark
    measures the converged numbers (scripts/bench_poroelastic.py)."""
    cfg, x, hist, _ = _run_fem(PORO + MESH + ["time.t_end=0.05"])
    t = np.array([h[0] for h in hist])
    uy = np.array([h[1].uy[h[1].at(0.0)] for h in hist])
    ex = FourierLayer(cfg.params, material=cfg.material).fields(Case.GROWTH, t, [0.0])["uy"][:, 0]
    late = t >= 0.01
    assert np.max(np.abs(uy[late] / ex[late] - 1)) < 2e-3
    assert abs(uy[0] / ex[0] - 1) < 1e-4


def test_fem_layered_top_resolves_the_first_steps():
    """A drained top's first steps need its boundary layer √(Dt) resolved across its thickness
    (docs/theory/poroelastic.md, "Meshes"): with a layered strip (``[mesh] top_h``, here a
    short, coarse one: 6 s) the FEM follows the exact history from the first step after 0⁺,
    t = 1e-6 … 1e-3, within 2e-4 (measured 7.5e-5: the backward-Euler first step over the √t
    start and the strip's columns; the same history on the default mesh is 1.3e-2 off: its top
    elements drain at once)."""
    strip = ["mesh.top_h=1e-4", "mesh.top_extent=3", "mesh.top_spread=0.3", "mesh.top_rate=0.6"]
    cfg, x, hist, _ = _run_fem(PORO + MESH + strip + ["time.t_end=1e-3", "time.dt_first=1e-6",
                                                      "time.steps_per_block=8"])
    t = np.array([h[0] for h in hist])
    uy = np.array([h[1].uy[h[1].at(0.0)] for h in hist])
    ex = FourierLayer(cfg.params, material=cfg.material).fields(Case.GROWTH, t, [0.0])["uy"][:, 0]
    assert t[1] == pytest.approx(1e-6) and len(t) > 50
    assert np.max(np.abs(uy / ex - 1)) < 2e-4


def test_fem_block_start_iterated_equals_factorised():
    """BDF2's block starts by GMRES on the block's factorisation: the same steps as their own
    factorisations, to the GMRES tolerance ([fem] block_start_rtol = 1e-12; 1e-9 relative)."""
    base = PORO + MESH + ["time.t_end=2e-3", "time.steps_per_block=4"]
    _, _, a, _ = _run_fem(base)
    _, _, b, _ = _run_fem(base + ['fem.block_start="factorise"'])
    ua = np.array([h[1].uy[h[1].at(0.0)] for h in a])
    ub = np.array([h[1].uy[h[1].at(0.0)] for h in b])
    assert len(ua) == len(ub) and np.max(np.abs(ua - ub)) < 1e-9 * np.max(np.abs(ub))


@pytest.mark.parametrize("case", ["growth", "decay"])
def test_fem_sealed_top_follows_the_exact_history_from_the_first_step(case):
    """Sealed, the top has no drained boundary layer to resolve: the FEM on the coarse mesh
    follows the exact growth and decay (integrated directly, from the drained static state)
    over the whole history, 0⁺ included (measured 2.0e-5 and 3.4e-5 to t = 1; 1e-4 is the
    issue's target)."""
    cfg, x, hist, _ = _run_fem(PORO + MESH + ['material.top="sealed"', f'case="{case}"',
                                              "time.t_end=0.2"])
    t = np.array([h[0] for h in hist])
    uy = np.array([h[1].uy[h[1].at(0.0)] for h in hist])
    ex = FourierLayer(cfg.params, material=cfg.material).fields(Case(case), t, [0.0])["uy"][:, 0]
    assert np.max(np.abs(uy / ex - 1)) < 1e-4
